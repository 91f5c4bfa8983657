"""Recorder node: polled raw readers -> queue -> writer thread -> segmented rosbag2 recording.

Readers are raw (serialized CDR bytes, no deserialise-serialise round trip) with the QoS of
the contract, on a node no executor spins (rig_tools.raw_io): a timer takes every sample
received since its last tick in one batch, with the middleware's receive stamp as the bag's log
time, and enqueues the batch (one wake-up per poll, not per sample). One writer thread owns the
:class:`~rig_tools.bag.SegmentedBagWriter`, so a slow disk or a segment roll-over never blocks
the executor. SIGINT and SIGTERM stop the node; the open segment is closed in ``finally``.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile

from rig_tools import contract, diagnostics
from rig_tools.bag import (
    BagError,
    Compression,
    SegmentedBagWriter,
    Storage,
    TopicInfo,
    make_typestore,
    msg_dirs_of_packages,
)
from rig_tools.node_main import run_node, spin_then_close
from rig_tools.params import (
    EXIT_CONFIG,
    ConfigError,
    declare_float,
    declare_int,
    declare_str,
    declare_str_list,
)
from rig_tools.raw_io import RawIo, RawReader

NODE_NAME = "recorder"
#: Interface packages whose .msg files are registered in the bag's typestore.
CUSTOM_INTERFACE_PACKAGES = ("rig_msgs",)

_Item = list[tuple[int, str, bytes]] | TopicInfo  # a batch (log time, topic, data) or a topic


class _WriterThread(threading.Thread):
    """Drains the queue into the bag; the only thread touching the writer."""

    def __init__(self, writer: SegmentedBagWriter, items: queue.SimpleQueue[_Item | None]) -> None:
        super().__init__(name="bag_writer", daemon=True)
        self.writer = writer
        self.items = items
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            while True:
                item = self.items.get()
                if item is None:
                    break
                if isinstance(item, TopicInfo):
                    self.writer.add_topic(item.topic, item.msgtype, item.qos)
                else:
                    write = self.writer.write
                    for log_ns, topic, data in item:
                        write(topic, log_ns, data)
        except BaseException as exc:  # reported by the node, which then stops
            self.error = exc
        finally:
            try:
                self.writer.close()
            except BaseException as exc:
                self.error = self.error or exc


class Recorder(Node):
    """Records topics into a segmented rosbag2 recording (see rig_tools.bag for the layout)."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        output = declare_str(
            self, "output", "", "recording folder to create (must not exist); "
            "empty: rig_<date>_<time> in the working directory"
        )
        self.topic_names = declare_str_list(
            self, "topics", contract.DEFAULT_RECORD_TOPICS, "topics to record"
        )
        storage = declare_str(
            self, "storage", "mcap", "storage plugin", choices=[s.value for s in Storage]
        )
        compression = declare_str(
            self, "compression", "zstd", "zstd chunk compression (MCAP) or none",
            choices=[c.value for c in Compression],
        )
        segment_s = declare_float(
            self, "segment_duration_s", 30.0, "bag time per segment [s]", low=0.1, high=86400.0
        )
        segment_mb = declare_float(
            self, "segment_size_mb", 256.0, "uncompressed message data per segment [MiB]",
            low=0.01, high=65536.0,
        )
        self.discovery_period = declare_float(
            self, "discovery_period_s", 1.0,
            "how often topics of unknown type are looked up in the graph [s]", low=0.05, high=60.0,
        )
        self.poll_period = declare_float(
            self, "poll_period_s", 0.01,
            "how often received samples are taken and queued for the writer (the bag's times "
            "are the middleware's receive stamps, so this sets only the batch size) [s]",
            low=0.001, high=1.0,
        )
        self.history_depth = declare_int(
            self, "history_depth", 5000,
            "reader history per topic (messages the middleware holds while Python is busy); "
            "reliability and durability follow the contract's QoS", low=1, high=1_000_000,
        )
        self.max_queue = declare_int(
            self, "max_queue", 200_000, "messages waiting for the writer before it is an error",
            low=100, high=10_000_000,
        )
        if not self.topic_names:
            raise ConfigError("parameter topics = [] is out of range: at least one topic")
        for topic in self.topic_names:
            if not topic.startswith("/"):
                raise ConfigError(
                    f"parameter topics: {topic!r} is out of range: absolute names (/...)"
                )
        root = Path(output) if output else Path(time.strftime("rig_%Y%m%d_%H%M%S"))
        if root.exists():
            raise BagError(f"output path {root.resolve()} exists already, not overwriting")

        self.typestore = make_typestore(msg_dirs_of_packages(CUSTOM_INTERFACE_PACKAGES))
        self.writer = SegmentedBagWriter(
            root,
            typestore=self.typestore,
            storage=Storage(storage),
            compression=Compression(compression),
            segment_duration_ns=int(segment_s * 1e9),
            segment_bytes=int(segment_mb * 2**20),
            custom_data={"recorder": NODE_NAME, "topics": ",".join(self.topic_names)},
            on_segment_closed=self._segment_closed,
        )
        self.items: queue.SimpleQueue[_Item | None] = queue.SimpleQueue()
        self.received: dict[str, int] = dict.fromkeys(self.topic_names, 0)
        self._closed_log: list[tuple[str, int]] = []
        self._closed_lock = threading.Lock()
        self.thread = _WriterThread(self.writer, self.items)
        self._raw_subs: dict[str, RawReader] = {}
        self._io = RawIo(self)
        self.writer.open()
        try:
            for topic in self.topic_names:
                if topic in contract.TOPIC_TYPES:
                    self.writer.add_topic(topic, contract.TOPIC_TYPES[topic])
            self.thread.start()
            for topic in self.topic_names:
                if topic in contract.TOPIC_TYPES:
                    self._subscribe(topic, contract.TOPIC_TYPES[topic])
        except BaseException:
            if self.thread.is_alive():
                self.items.put(None)
                self.thread.join()
            else:
                self.writer.close()
            raise
        self._pending = [t for t in self.topic_names if t not in self._raw_subs]
        if self._pending:
            self.create_timer(self.discovery_period, self._discover)
        self.diag_pub = self.create_publisher(
            DiagnosticArray, contract.DIAGNOSTICS, contract.COMMAND_QOS
        )
        self.create_timer(self.poll_period, self.poll)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(
            f"recording {len(self.topic_names)} topics into {root.resolve()} "
            f"({storage}, {compression}, segments of {segment_s:g} s / {segment_mb:g} MiB)"
        )

    # --- subscriptions ----------------------------------------------------------------------
    def _subscribe(self, topic: str, msgtype: str) -> None:
        cls = contract.message_class(msgtype)
        base: QoSProfile = contract.TOPIC_QOS.get(topic, contract.COMMAND_QOS)
        # Same reliability and durability as the publisher, a deeper history: the middleware's
        # receive thread keeps taking samples while the executor (GIL) is briefly busy.
        qos = QoSProfile(
            reliability=base.reliability,
            durability=base.durability,
            history=HistoryPolicy.KEEP_LAST,
            depth=max(base.depth, self.history_depth),
        )
        self._raw_subs[topic] = self._io.reader(cls, topic, qos)

    def poll(self) -> None:
        """Enqueue every sample received since the last poll, in receive order."""
        batch: list[tuple[int, str, bytes]] = []
        counts = self.received
        for topic, reader in self._raw_subs.items():
            n = len(batch)
            batch.extend((received, topic, data) for data, received in reader.take())
            counts[topic] += len(batch) - n
        if batch:
            batch.sort(key=lambda item: item[0])
            self.items.put(batch)

    def _discover(self) -> None:
        if not self._pending:
            return
        graph = dict(self.get_topic_names_and_types())
        for topic in list(self._pending):
            types = graph.get(topic)
            if not types:
                continue
            msgtype = types[0]
            try:
                if msgtype not in self.typestore.fielddefs:
                    raise BagError(f"type {msgtype} is unknown to the typestore")
                # the writer thread owns the bag: it adds the connection before the first message
                self.items.put(TopicInfo(topic, msgtype))
                self._subscribe(topic, msgtype)
            except (BagError, ValueError, ImportError) as exc:
                self.get_logger().error(f"cannot record {topic} ({msgtype}): {exc}")
            self._pending.remove(topic)

    # --- reporting --------------------------------------------------------------------------
    def _segment_closed(self, path: Path, messages: int) -> None:  # writer thread
        with self._closed_lock:
            self._closed_log.append((str(path), messages))

    @property
    def failed(self) -> bool:
        return self.thread.error is not None or not self.thread.is_alive()

    def _publish_diagnostics(self) -> None:
        with self._closed_lock:
            closed, self._closed_log = self._closed_log, []
        for path, messages in closed:
            self.get_logger().info(f"closed segment {path} ({messages} messages)")
        depth = self.items.qsize()
        level, message = diagnostics.OK, "recording"
        if self.thread.error is not None:
            level, message = diagnostics.ERROR, f"writer failed: {self.thread.error}"
        elif depth > self.max_queue:
            level, message = diagnostics.ERROR, f"writer behind by {depth} messages"
        elif self._pending:
            level, message = diagnostics.WARN, f"waiting for {', '.join(self._pending)}"
        values: dict[str, object] = {
            "segment": str(self.writer.segment_path),
            "segments_closed": self.writer.segments_closed,
            "messages_written": self.writer.messages_written,
            "queue_depth": depth,
        }
        values.update({f"received {t}": n for t, n in self.received.items()})
        self.diag_pub.publish(
            diagnostics.array(
                self.get_clock().now().to_msg(),
                diagnostics.status(f"{NODE_NAME}: bag", level, message, values),
            )
        )
        if depth > self.max_queue:
            self.get_logger().error(f"writer behind by {depth} messages; stopping")
            self.thread.error = self.thread.error or BagError(f"queue over {self.max_queue}")

    def finish(self) -> BaseException | None:
        """Take the last samples, stop, let the writer drain the queue and close the bag."""
        self.poll()
        self._raw_subs.clear()
        self._io.destroy()
        self.items.put(None)
        self.thread.join()
        return self.thread.error

    def close_run(self) -> int:
        """End the recording (:meth:`finish`), log how it went; the process exit code."""
        error = self.finish()
        if error is not None:
            self.get_logger().error(f"recording failed: {error}")
            return 1
        self.get_logger().info(
            f"recording closed: {self.writer.messages_written} messages in "
            f"{self.writer.segments_closed} segment(s) under {self.writer.root.resolve()}"
        )
        return 0


def _record(node: Recorder, stop: threading.Event) -> int:
    return spin_then_close(node, stop=stop)


def main(args: Sequence[str] | None = None) -> int:
    return run_node(NODE_NAME, args, Recorder, _record, errors={BagError: EXIT_CONFIG})


if __name__ == "__main__":
    sys.exit(main())

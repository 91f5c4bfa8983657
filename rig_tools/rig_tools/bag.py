"""Segmented rosbag2 recordings with ``rosbags`` (no rclpy in here; the recorder node is thin).

Layout of a recording ``<root>`` (the recorder's ``output`` parameter)::

    <root>/                          created by the recorder; an existing path is refused
        <root.name>_0000/            segment 0: a complete rosbag2 bag (version 9)
            metadata.yaml            written when the segment is closed
            <root.name>_0000.mcap    MCAP, zstd-compressed chunks, message definitions inside
        <root.name>_0001/            segment 1 ...

Each segment is a bag of its own (``ros2 bag info``/``play``, Foxglove or any MCAP reader open it).
A segment is closed and a new one opened every ``segment_duration`` of bag time or
``segment_bytes`` of (uncompressed) message data, so a hard kill loses at most the open segment.
With the sqlite3 storage each segment holds ``<root.name>_NNNN.db3`` instead.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

BAG_VERSION = 9


class BagError(RuntimeError):
    """A recording cannot be made or read (existing path, unknown type, no segment...)."""


class Storage(enum.Enum):
    MCAP = "mcap"
    SQLITE3 = "sqlite3"


class Compression(enum.Enum):
    ZSTD = "zstd"
    NONE = "none"


def msg_dirs_of_packages(packages: Sequence[str]) -> list[Path]:
    """``share/<pkg>/msg`` of each installed interface package (via the ament index)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    dirs = []
    for package in packages:
        try:
            dirs.append(Path(get_package_share_directory(package)) / "msg")
        except PackageNotFoundError as exc:
            raise BagError(f"interface package {package!r} is not installed") from exc
    return dirs


def make_typestore(msg_dirs: Sequence[Path] = ()) -> Typestore:
    """The Jazzy typestore plus every ``<pkg>/msg/*.msg`` of ``msg_dirs`` (the same .msg text
    the ROS build used, so the definitions stored in a bag match what is on the wire)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, object] = {}
    for directory in msg_dirs:
        package = directory.parent.name
        for path in sorted(directory.glob("*.msg")):
            types.update(get_types_from_msg(path.read_text(), f"{package}/msg/{path.stem}"))
    store.register(types)
    return store


def segment_name(root: Path, index: int) -> str:
    return f"{root.name}_{index:04d}"


def list_segments(path: Path) -> tuple[list[Path], list[Path]]:
    """(complete bags, incomplete segment folders) of a recording or of a single bag.

    ``path`` may be one bag (a folder with ``metadata.yaml``) or a recording folder whose
    sub-folders are bags; those without ``metadata.yaml`` (the segment open at a hard kill)
    are returned as incomplete.
    """
    if not path.is_dir():
        raise BagError(f"bag path {path} does not exist or is not a folder")
    if (path / "metadata.yaml").is_file():
        return [path], []
    subdirs = sorted(p for p in path.iterdir() if p.is_dir())
    complete = [p for p in subdirs if (p / "metadata.yaml").is_file()]
    incomplete = [p for p in subdirs if not (p / "metadata.yaml").is_file()]
    if not complete:
        raise BagError(f"{path} holds no complete bag (no */metadata.yaml)")
    return complete, incomplete


@dataclass(frozen=True, slots=True)
class TopicInfo:
    topic: str
    msgtype: str
    qos: tuple[Qos, ...] = ()


class SegmentedBagWriter:
    """Writes raw CDR messages into a segmented recording (see the module doc for the layout).

    Not thread-safe: one thread (the recorder's writer thread) calls every method.

    Args:
        root: recording folder; must not exist.
        typestore: knows every type that will be written (see :func:`make_typestore`).
        storage: MCAP (default) or sqlite3.
        compression: zstd chunk compression (MCAP) / per-message zstd (sqlite3), or none.
        segment_duration_ns: bag time per segment [ns], > 0.
        segment_bytes: uncompressed message bytes per segment, > 0.
        custom_data: written into every segment's metadata (string values).
    """

    def __init__(
        self,
        root: Path,
        *,
        typestore: Typestore,
        storage: Storage = Storage.MCAP,
        compression: Compression = Compression.ZSTD,
        segment_duration_ns: int = 60_000_000_000,
        segment_bytes: int = 512 * 2**20,
        custom_data: dict[str, str] | None = None,
        on_segment_closed: Callable[[Path, int], None] | None = None,
    ) -> None:
        if segment_duration_ns <= 0:
            raise BagError(f"segment_duration_ns = {segment_duration_ns} is out of range: > 0")
        if segment_bytes <= 0:
            raise BagError(f"segment_bytes = {segment_bytes} is out of range: > 0")
        self.root = Path(root)
        self.typestore = typestore
        self.storage = storage
        self.compression = compression
        self.segment_duration_ns = segment_duration_ns
        self.segment_bytes = segment_bytes
        self.custom_data = dict(custom_data or {})
        self.on_segment_closed = on_segment_closed
        self.topics: dict[str, TopicInfo] = {}
        self.segments_closed = 0
        self.messages_written = 0
        self._writer: Writer | None = None
        self._connections: dict[str, Connection] = {}
        self._segment_index = -1
        self._segment_start_ns: int | None = None
        self._segment_bytes = 0
        self._segment_messages = 0

    def open(self) -> None:
        """Create the recording folder (refusing an existing path) and the first segment."""
        try:
            self.root.mkdir(parents=True, exist_ok=False)
        except FileExistsError:
            raise BagError(f"output path {self.root} exists already, not overwriting") from None
        self._open_segment()

    @property
    def segment_path(self) -> Path | None:
        if self._writer is None:
            return None
        return self.root / segment_name(self.root, self._segment_index)

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        if topic in self.topics:
            return
        if msgtype not in self.typestore.fielddefs:
            raise BagError(f"topic {topic}: type {msgtype} is unknown to the typestore")
        self.topics[topic] = TopicInfo(topic, msgtype, tuple(qos))
        if self._writer is not None:
            self._add_connection(self.topics[topic])

    def _add_connection(self, info: TopicInfo) -> None:
        assert self._writer is not None
        self._connections[info.topic] = self._writer.add_connection(
            info.topic, info.msgtype, typestore=self.typestore, offered_qos_profiles=info.qos
        )

    def _open_segment(self) -> None:
        self._segment_index += 1
        path = self.root / segment_name(self.root, self._segment_index)
        plugin = StoragePlugin.MCAP if self.storage is Storage.MCAP else StoragePlugin.SQLITE3
        writer = Writer(path, version=BAG_VERSION, storage_plugin=plugin)
        if self.compression is Compression.ZSTD:
            mode = (
                CompressionMode.STORAGE if self.storage is Storage.MCAP else CompressionMode.MESSAGE
            )
            writer.set_compression(mode, CompressionFormat.ZSTD)
        for key, value in self.custom_data.items():
            writer.set_custom_data(key, value)
        writer.set_custom_data("segment", str(self._segment_index))
        writer.open()
        self._writer = writer
        self._connections = {}
        for info in self.topics.values():
            self._add_connection(info)
        self._segment_start_ns = None
        self._segment_bytes = 0
        self._segment_messages = 0

    def _close_segment(self) -> None:
        writer, self._writer = self._writer, None
        if writer is None:
            return
        path = writer.path
        try:
            writer.close()
        except BaseException:
            writer.abort()
            raise
        self.segments_closed += 1
        if self.on_segment_closed is not None:
            self.on_segment_closed(path, self._segment_messages)

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write one serialized message; rolls over to a new segment when one is full."""
        if self._writer is None:
            raise BagError("the recording is not open")
        if self._segment_start_ns is not None and (
            timestamp_ns - self._segment_start_ns >= self.segment_duration_ns
            or self._segment_bytes >= self.segment_bytes
        ):
            self._close_segment()
            self._open_segment()
        if self._segment_start_ns is None:
            self._segment_start_ns = timestamp_ns
        self._writer.write(self._connections[topic], timestamp_ns, data)
        self._segment_bytes += len(data)
        self._segment_messages += 1
        self.messages_written += 1

    def close(self) -> None:
        """Close the open segment (metadata.yaml, MCAP footer). Idempotent."""
        self._close_segment()


@dataclass(frozen=True, slots=True)
class BagMessage:
    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


def read_recording(
    path: Path,
    *,
    topics: Sequence[str] = (),
    start_ns: int | None = None,
    on_skip: Callable[[Path], None] | None = None,
) -> Iterator[BagMessage]:
    """Every message of a bag or a segmented recording, in time order per segment.

    Args:
        path: a bag folder or a recording folder (see :func:`list_segments`).
        topics: only these topics (all when empty).
        start_ns: skip messages before this bag time [ns].
        on_skip: called with each incomplete segment folder that is skipped.
    """
    complete, incomplete = list_segments(path)
    for folder in incomplete:
        if on_skip is not None:
            on_skip(folder)
    wanted = set(topics)
    for folder in complete:
        with Reader(folder) as reader:
            conns = [c for c in reader.connections if not wanted or c.topic in wanted]
            if not conns:
                continue
            for conn, timestamp, data in reader.messages(connections=conns, start=start_ns):
                yield BagMessage(conn.topic, conn.msgtype, timestamp, data)


def recording_info(path: Path) -> dict[str, object]:
    """Start, end [ns since epoch], message count and topics (name -> type) of a recording."""
    complete, incomplete = list_segments(path)
    start, end, count = 2**63 - 1, 0, 0
    topics: dict[str, str] = {}
    for folder in complete:
        with Reader(folder) as reader:
            if reader.message_count:
                start = min(start, reader.start_time)
                end = max(end, reader.end_time)
            count += reader.message_count
            for conn in reader.connections:
                topics[conn.topic] = conn.msgtype
    return {
        "start_ns": start if count else None,
        "end_ns": end if count else None,
        "message_count": count,
        "topics": topics,
        "segments": [str(p) for p in complete],
        "incomplete_segments": [str(p) for p in incomplete],
    }


def wall_clock_ns() -> int:
    """Bag timestamps are receive times on the system clock, as rosbag2 records them."""
    return time.time_ns()

"""Counts the BrakeCommand samples it takes on each topic named on its command line; on SIGINT
prints the counts as JSON on its last line (a test process: the test stops and resumes it).

Reads as the recorder does: contract reliability and durability, a deep reader history."""

from __future__ import annotations

import json
import signal
import sys
import threading

from rig_tools.dds_profile import use_project_profile


def main() -> int:
    use_project_profile()
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from rclpy.signals import SignalHandlerOptions
    from rig_tools.raw_io import RawIo

    from rig_msgs.msg import BrakeCommand
    from rig_tools import contract

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    node = Node("stall_counter")
    io = RawIo(node)
    q = contract.COMMAND_QOS
    deep = QoSProfile(
        reliability=q.reliability, durability=q.durability, history=q.history, depth=5000
    )
    readers = {topic: io.reader(BrakeCommand, topic, deep) for topic in sys.argv[1:]}
    wait = io.wait_on(list(readers.values()))
    counts = dict.fromkeys(readers, 0)
    print("ready", flush=True)
    while not stop.is_set():
        if wait.wait(0.1):
            for topic, reader in readers.items():
                counts[topic] += sum(1 for _ in reader.take())
    print(json.dumps(counts), flush=True)
    io.destroy()
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Publishes every custom rig_msgs sample at 20 Hz until SIGINT or SIGTERM (a test process)."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from rig_testing.samples import sample_messages


def main() -> int:
    rclpy.init()
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = Node("contract_sender")
    messages = sample_messages()
    publishers = {
        topic: node.create_publisher(type(msg), topic, 10) for topic, msg in messages.items()
    }

    def publish_all() -> None:
        for topic, msg in messages.items():
            publishers[topic].publish(msg)

    node.create_timer(0.05, publish_all)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A recording subscriber to the plant topics, for system tests and tools that watch rig_sim.

``PlantProbe(node)`` subscribes (on a node the caller spins) to joint states, rig state, step
timing, contacts, /clock and the ``rig_sim: plant`` status, and keeps every message received
with its monotonic receipt time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from rig_msgs.msg import ContactStates, RigState, StepTiming
from rig_tools import contract

STATUS_NAME = "rig_sim: plant"


def stamp_ns(msg: Any) -> int:
    """``header.stamp`` of a message in integer ns."""
    return contract.stamp_to_ns(msg.header.stamp)


@dataclass
class Received:
    """Messages of one topic with their receipt times [monotonic ns]."""

    messages: list[Any] = field(default_factory=list)
    received_ns: list[int] = field(default_factory=list)

    def add(self, msg: Any) -> None:
        self.messages.append(msg)
        self.received_ns.append(time.monotonic_ns())

    def __len__(self) -> int:
        return len(self.messages)


class PlantProbe:
    """Records the plant topics on ``node`` (the caller spins it)."""

    def __init__(self, node: Any, *, clock: bool = False, depth: int = 10000) -> None:
        self.joints = Received()
        self.state = Received()
        self.timing = Received()
        self.contacts = Received()
        self.clock = Received()
        self.status = Received()
        # A deep reader history: a Python test process may lag behind 4 kHz of messages.
        qos = QoSProfile(
            reliability=contract.STREAM_QOS.reliability,
            durability=contract.STREAM_QOS.durability,
            history=contract.STREAM_QOS.history,
            depth=depth,
        )
        self._node = node
        self._subscriptions = {
            "joints": node.create_subscription(
                JointState, contract.JOINT_STATES, self.joints.add, qos
            ),
            "state": node.create_subscription(RigState, contract.RIG_STATE, self.state.add, qos),
            "timing": node.create_subscription(
                StepTiming, contract.STEP_TIMING, self.timing.add, qos
            ),
            "contacts": node.create_subscription(
                ContactStates, contract.CONTACTS, self.contacts.add, qos
            ),
        }
        if clock:
            node.create_subscription(Clock, contract.CLOCK, self.clock.add, contract.CLOCK_QOS)
        node.create_subscription(
            DiagnosticArray, contract.DIAGNOSTICS, self._on_diag, contract.COMMAND_QOS
        )

    def stop_recording(self, *streams: str) -> None:
        """Unsubscribe from ``streams`` ("joints", "state", "timing", "contacts"); what they
        received stays. A Python probe takes about 150 us per sample: with fewer 1 kHz
        streams it keeps up with the live ones on a loaded machine."""
        for name in streams:
            self._node.destroy_subscription(self._subscriptions.pop(name))

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == STATUS_NAME:
                self.status.add(status)

    def last_values(self) -> dict[str, str]:
        """Key-values of the latest ``rig_sim: plant`` status ({} if none yet)."""
        if not self.status.messages:
            return {}
        return {kv.key: kv.value for kv in self.status.messages[-1].values}

    def last_level(self) -> int | None:
        if not self.status.messages:
            return None
        level = self.status.messages[-1].level
        return level[0] if isinstance(level, (bytes, bytearray)) else int(level)

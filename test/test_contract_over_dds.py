"""Every custom rig_msgs message crosses a process boundary over DDS with all its fields intact."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pytest
from rig_testing.samples import assert_same_message, sample_messages

pytestmark = pytest.mark.system

SENDER = Path(__file__).resolve().parent / "nodes" / "contract_sender.py"


def test_each_custom_message_crosses_processes(processes: Any, ros: Any) -> None:
    expected = sample_messages()
    received: dict[str, Any] = {}
    node = ros.node("contract_receiver")
    for topic, msg in expected.items():
        node.create_subscription(
            type(msg), topic, lambda m, t=topic: received.setdefault(t, m), 10
        )
    sender = processes.start([sys.executable, SENDER], name="contract_sender")

    assert ros.spin_until(lambda: len(received) == len(expected), timeout=20.0), (
        f"received only {sorted(received)} of {sorted(expected)}; sender alive: {sender.alive()}"
    )
    for topic, msg in expected.items():
        assert_same_message(msg, received[topic], path=topic)
    assert sender.stop() == 0, "the sender did not exit cleanly on SIGINT"

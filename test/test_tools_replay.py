"""Replay system tests: timing of a played bag, and a recorded run driving the controller again.

Timing tolerance (stated in docs/tools.md): the schedule error of each message, measured at a
subscriber in this process, has a median below 1 ms and a 95th percentile below 5 ms, and the
playback does not drift: the median error of the last tenth of the messages is within 1 ms of
that of the first tenth.
"""

from __future__ import annotations

import re
import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

NODES = Path(__file__).resolve().parent / "nodes"
sys.path.insert(0, str(NODES))

from tools_bagcheck import read_messages, segment_files, stamp_ns  # noqa: E402

pytestmark = pytest.mark.system

PUBLISHER = NODES / "tools_publisher.py"
MS = 1_000_000
EPOCH = 1_700_000_000 * 1_000_000_000


def write_synthetic_bag(root: Path) -> list[int]:
    """/rig/state at irregular bag times (2 segments) plus /rig/joint_states; returns the
    bag times of the states."""
    from rclpy.serialization import serialize_message
    from rig_tools.bag import SegmentedBagWriter, make_typestore, msg_dirs_of_packages
    from sensor_msgs.msg import JointState

    from rig_msgs.msg import RigState

    writer = SegmentedBagWriter(
        root, typestore=make_typestore(msg_dirs_of_packages(["rig_msgs"])),
        segment_duration_ns=400 * MS,
    )
    writer.open()
    writer.add_topic("/rig/state", "rig_msgs/msg/RigState")
    writer.add_topic("/rig/joint_states", "sensor_msgs/msg/JointState")
    gaps = [1 * MS, 3 * MS, MS // 2, 7 * MS, 2 * MS]
    t = EPOCH
    times = []
    try:
        for seq in range(1, 401):
            t += gaps[seq % len(gaps)] + (100 * MS if seq == 200 else 0)
            state = RigState(sequence=seq, sim_time=seq * 1e-3)
            writer.write("/rig/state", t, serialize_message(state))
            writer.write("/rig/joint_states", t, serialize_message(JointState()))
            times.append(t)
    finally:
        writer.close()
    return times


def test_replay_reproduces_the_timing_with_rate_offset_selection_remap_and_clock(
    processes: Any, ros: Any, tmp_path: Path
) -> None:
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from rig_msgs.msg import RigState
    from rig_tools import contract

    bag = tmp_path / "synthetic"
    times = write_synthetic_bag(bag)
    assert len(list(bag.glob("*/metadata.yaml"))) >= 2
    rate, offset_s = 2.0, 0.1
    arrivals: list[tuple[int, int]] = []
    joints: list[Any] = []
    clocks: list[int] = []
    node = ros.node("replay_probe")
    node.create_subscription(
        RigState, "/replayed/state",
        lambda m: arrivals.append((time.monotonic_ns(), int(m.sequence))), contract.STREAM_QOS,
    )
    node.create_subscription(JointState, contract.JOINT_STATES, joints.append, contract.STREAM_QOS)
    node.create_subscription(
        Clock, contract.CLOCK, lambda m: clocks.append(contract.stamp_to_ns(m.clock)),
        contract.CLOCK_QOS,
    )
    replay = processes.start_node(
        "rig_tools", "replay",
        ros_args=["-p", f"bag:={bag}", "-p", f"rate:={rate}", "-p", f"start_offset_s:={offset_s}",
                  "-p", "topics:=[/rig/state]", "-p", "remap:=['/rig/state:=/replayed/state']",
                  "-p", "publish_clock:=true", "-p", "wait_for_subscribers:=1",
                  "-p", "start_delay_s:=1.0"],
    )
    deadline = time.monotonic() + 40.0
    while replay.alive() and time.monotonic() < deadline:
        ros.spin_for(0.05)
    ros.spin_for(0.3)
    assert replay.wait(1.0) == 0, replay.output()

    start = times[0] + int(offset_s * 1e9)
    expected = [(t, seq) for seq, t in enumerate(times, start=1) if t >= start]
    assert [s for _, s in arrivals] == [s for _, s in expected], "messages lost or reordered"
    assert joints == [], "a topic that was not selected was played"
    bag_t = np.array([t for t, _ in expected], dtype=np.int64)
    arr_t = np.array([a for a, _ in arrivals], dtype=np.int64)
    schedule = (bag_t - bag_t[0]) / rate
    error = (arr_t - arr_t[0]) - schedule
    error -= np.median(error)  # the first message's own delay is not a schedule error
    assert np.median(np.abs(error)) < 1 * MS, (
        f"median error {np.median(np.abs(error)) / MS} ms; errors [ms] {np.round(error / MS, 2)}"
    )
    assert np.percentile(np.abs(error), 95) < 5 * MS
    tenth = len(error) // 10
    drift = np.median(error[-tenth:]) - np.median(error[:tenth])
    assert abs(drift) < 1 * MS, f"playback drifts by {drift / MS} ms over {schedule[-1] / 1e9} s"
    # /clock carries the bag time of what is played, never earlier than the start offset
    assert clocks and min(clocks) >= start and max(clocks) == bag_t[-1]
    assert clocks == sorted(clocks)


def test_replay_drives_the_controller_to_the_same_commands(
    processes: Any, ros: Any, tmp_path: Path
) -> None:
    """Record a run of the real brake controller, replay its inputs into a fresh one.

    The stand-in plant pauses after 0.1 s for 2.5 s: the controller's first frames pay its
    JIT warm-up, the pause makes it go stale and reset its law, and from the first frame after
    the pause both controllers start from the same state. Commands are compared from there.
    """
    from rig_msgs.msg import BrakeCommand
    from rig_tools import contract

    controller_args = [
        "--params-file",
        str(Path(__import__("ament_index_python").get_package_share_directory("rig_brake"))
            / "config" / "brake_controller.yaml"),
        # brake from the first frame; a roller radius that puts the stand-in's slip (about 5 %)
        # below the 10 % reference, so the PI law ramps the torque up
        "-p", "brake_on_start:=true", "-p", "roller_radius:=0.1215", "-p", "input_timeout:=0.3",
    ]
    node = ros.node("command_probe")

    def controller_ready() -> bool:
        return node.count_publishers(contract.BRAKE_COMMAND) >= 1

    # 1. the recorded run: stand-in plant -> brake_controller, all recorded
    out = tmp_path / "run"
    rec = processes.start_node("rig_tools", "recorder", name="recorder",
                               ros_args=["-p", f"output:={out}"])
    first = processes.start_node("rig_brake", "brake_controller", name="controller_1",
                                 ros_args=controller_args)
    assert ros.spin_until(controller_ready, 20.0), first.output()
    ros.spin_for(1.5)
    pub = processes.start(
        [sys.executable, PUBLISHER, "--frames", "700", "--rate", "250", "--wait-subscribers", "1",
         "--wait-state-subscribers", "2", "--wait-joint-subscribers", "2",
         "--stall-at", "0.1", "--stall-for", "2.5"],
        name="publisher",
    )
    assert pub.wait(60.0) == 0, pub.output()
    time.sleep(0.5)
    assert first.stop(signal.SIGINT) == 0, first.output()
    assert rec.stop(signal.SIGINT) == 0, rec.output()
    match = re.search(r"stall at seq (\d+)", pub.output())
    assert match, pub.output()
    resume_ns = int(match.group(1)) * MS  # stamp of the first frame after the pause
    assert "stale" in first.output(), "the pause did not reset the controller"
    recorded = {
        stamp_ns(c): c for _, c in read_messages(segment_files(out))["/rig/brake_command"]
        if resume_ns <= stamp_ns(c) <= 700 * MS  # answers to frames, not watchdog outputs
    }
    assert len(recorded) > 500, f"only {len(recorded)} commands recorded"
    assert max(max(c.torque) for c in recorded.values()) > 0.0, "the law never braked"

    # 2. replay the plant topics into a fresh controller and collect its answers here
    replayed: dict[int, Any] = {}
    node.create_subscription(
        BrakeCommand, contract.BRAKE_COMMAND,
        lambda c: replayed.setdefault(contract.stamp_to_ns(c.header.stamp), c), 100,
    )
    second = processes.start_node("rig_brake", "brake_controller", name="controller_2",
                                  ros_args=controller_args)
    assert ros.spin_until(controller_ready, 20.0), second.output()
    ros.spin_for(1.5)
    replay = processes.start_node(
        "rig_tools", "replay",
        ros_args=["-p", f"bag:={out}", "-p", "topics:=[/rig/joint_states, /rig/state]",
                  "-p", "wait_for_subscribers:=1"],
    )
    deadline = time.monotonic() + 40.0
    while replay.alive() and time.monotonic() < deadline:
        ros.spin_for(0.05)
    ros.spin_for(0.5)
    assert replay.wait(1.0) == 0, replay.output()
    second.stop(signal.SIGINT)

    missing = sorted(set(recorded) - set(replayed))
    assert not missing, f"{len(missing)} recorded commands not reproduced, e.g. {missing[:5]}"
    for stamp, c in recorded.items():
        r = replayed[stamp]
        assert list(r.torque) == list(c.torque), f"stamp {stamp}: {r.torque} != {c.torque}"
        assert r.enable == c.enable and r.command_type == c.command_type

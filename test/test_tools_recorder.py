"""Recorder system tests: recordings read back by an independent MCAP reader.

The stand-in publisher (test/nodes/tools_publisher.py) sends frames whose content is a function
of the sequence number (test/nodes/tools_frames.py), so every recorded message can be checked
field by field; the closed-loop test runs the real simulator with a stand-in controller.
"""

from __future__ import annotations

import json
import re
import signal
import sys
import time
from pathlib import Path
from typing import Any

import pytest

NODES = Path(__file__).resolve().parent / "nodes"
sys.path.insert(0, str(NODES))

import tools_frames as frames  # noqa: E402
from rig_testing.processes import wait_for  # noqa: E402
from tools_bagcheck import read_messages, segment_files, stamp_ns, summary_of  # noqa: E402

pytestmark = pytest.mark.system

PUBLISHER = NODES / "tools_publisher.py"
ECHO = NODES / "tools_echo_controller.py"
PLANT = ("/rig/joint_states", "/rig/state", "/rig/step_timing", "/rig/contacts")


def start_recorder(processes: Any, out: Path, *extra: str, name: str = "recorder") -> Any:
    proc = processes.start_node(
        "rig_tools", "recorder", name=name,
        ros_args=["-p", f"output:={out}", *extra],
    )
    assert wait_for(lambda: "recording" in proc.output() or not proc.alive(), 20.0)
    assert proc.alive(), proc.output()
    return proc


def sequences(msgs: list[tuple[int, Any]]) -> list[int]:
    return [int(m.sequence) for _, m in msgs]


def assert_contiguous(seqs: list[int], first: int = 1, step: int = 1) -> None:
    assert seqs, "no message"
    expected = list(range(seqs[0], seqs[0] + step * len(seqs), step))
    assert seqs[0] == first or first < 0, f"first sequence {seqs[0]} != {first}"
    if seqs != expected:
        missing = sorted(set(expected) - set(seqs))[:10]
        pytest.fail(f"sequence gaps or disorder; missing e.g. {missing}")


def test_recording_at_1khz_matches_what_was_published(processes: Any, tmp_path: Path) -> None:
    out = tmp_path / "rec"
    rec = start_recorder(processes, out, "-p", "segment_duration_s:=1.0")
    ctl_log = tmp_path / "echo.json"
    ctl = processes.start([sys.executable, ECHO, ctl_log], name="echo_controller")
    assert wait_for(lambda: "command publisher matched" in ctl.output(), 20.0), ctl.output()
    time.sleep(0.5)  # the reader side of the match
    pub_log = tmp_path / "pub.json"
    n_frames = 3000
    pub = processes.start(
        [sys.executable, PUBLISHER, "--frames", str(n_frames), "--wait-subscribers", "1",
         "--wait-state-subscribers", "2", "--log", pub_log],
        name="publisher",
    )
    assert pub.wait(60.0) == 0, pub.output()
    time.sleep(0.5)
    assert ctl.stop() == 0
    assert rec.stop(signal.SIGINT) == 0, rec.output()
    published = json.loads(pub_log.read_text())["counts"]
    commands_sent = json.loads(ctl_log.read_text())["published"]

    files = segment_files(out)
    assert len(files) >= 3, f"expected segments of 1 s, got {files}"
    assert all(summary_of(f) is not None for f in files)
    msgs = read_messages(files)

    for topic in PLANT:
        assert len(msgs[topic]) == published[topic], f"{topic}: recorded {len(msgs[topic])}"
    states = msgs["/rig/state"]
    assert_contiguous(sequences(states))
    assert len(states) == n_frames
    for _, s in states:
        seq = int(s.sequence)
        assert stamp_ns(s) == frames.stamp_ns(seq)
        assert s.sim_time == frames.stamp_ns(seq) / 1e9
        assert list(s.wheelset_slip) == frames.slip(seq)
        assert s.friction_set == "rig_wet" and s.healthy
    joints = msgs["/rig/joint_states"]
    assert [stamp_ns(j) // frames.PERIOD_NS for _, j in joints] == list(range(1, n_frames + 1))
    for _, j in joints:
        seq = stamp_ns(j) // frames.PERIOD_NS
        assert list(j.name) == list(frames.JOINTS)
        assert list(j.velocity) == frames.joint_velocity(seq)
        assert list(j.position) == frames.joint_position(seq)
        assert list(j.effort) == [float(seq % 7)] * 6
    assert_contiguous(sequences(msgs["/rig/step_timing"]))
    assert_contiguous(sequences(msgs["/rig/contacts"]), first=10, step=10)
    assert all(int(t.period_ns) == 1_000_000 for _, t in msgs["/rig/step_timing"])

    commands = msgs["/rig/brake_command"]
    assert len(commands) == commands_sent > 0
    for _, c in commands:
        seq = int(c.state_sequence)
        assert stamp_ns(c) == frames.stamp_ns(seq)
        assert list(c.torque) == frames.command_torque(frames.slip(seq))
    assert any(
        st.name == "recorder: bag" for _, d in msgs["/diagnostics"] for st in d.status
    )

    # self-describing: every schema is ros2msg text, the custom ones from rig_msgs
    with open(files[0], "rb") as f:
        from mcap.reader import make_reader

        summary = make_reader(f).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert {"rig_msgs/msg/RigState", "sensor_msgs/msg/JointState"} <= set(schemas)
    assert all(s.encoding == "ros2msg" for s in schemas.values())
    assert b"uint64 sequence" in schemas["rig_msgs/msg/RigState"].data
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}


def test_closed_loop_run_recording_matches_the_wire(
    processes: Any, ros: Any, tmp_path: Path
) -> None:
    """rig_sim (real time) closed with a stand-in controller; a witness in this process."""
    from rig_msgs.msg import RigState

    out = tmp_path / "rec"
    rec = start_recorder(processes, out, "-p", "segment_duration_s:=1.0")
    ctl_log = tmp_path / "echo.json"
    ctl = processes.start([sys.executable, ECHO, ctl_log], name="echo_controller")
    assert wait_for(lambda: "command publisher matched" in ctl.output(), 20.0), ctl.output()
    witness: list[Any] = []
    node = ros.node("witness")
    from rig_tools import contract

    # a deep history: the witness must not drop what it is the witness of
    node.create_subscription(RigState, contract.RIG_STATE, witness.append, 5000)
    ros.spin_for(2.0)  # discovery of recorder, controller and witness
    sim = processes.start_node(
        "rig_sim", "rig_sim_node",
        ros_args=["-p", "duration:=2.0", "-p", "exit_when_done:=true"],
    )
    deadline = time.monotonic() + 60.0
    while sim.alive() and time.monotonic() < deadline:
        ros.spin_for(0.1)
    assert sim.wait(1.0) == 0, sim.output()
    ros.spin_for(1.0)
    assert ctl.stop() == 0
    assert rec.stop(signal.SIGTERM) == 0, rec.output()
    match = re.search(r"(\d+) frames", sim.output())
    assert match, sim.output()
    n_frames = int(match.group(1))
    commands_sent = json.loads(ctl_log.read_text())["published"]

    msgs = read_messages(segment_files(out))
    states = msgs["/rig/state"]
    # rig_sim starts publishing at once: frames sent before the recorder's reader was matched
    # (volatile durability) cannot be in the bag. From the first recorded frame on, every one is.
    # (discovery of the new participant took up to 0.5 s on the loaded 2-core machine)
    first = int(states[0][1].sequence)
    assert first <= n_frames // 2, f"the recording starts only at frame {first}"
    assert_contiguous(sequences(states), first=first)
    assert int(states[-1][1].sequence) == n_frames
    assert_contiguous(sequences(msgs["/rig/step_timing"]), first=-1)
    assert int(msgs["/rig/step_timing"][-1][1].sequence) == n_frames
    state_stamps = [stamp_ns(s) for _, s in states]
    joint_stamps = sorted(stamp_ns(j) for _, j in msgs["/rig/joint_states"])
    assert [t for t in joint_stamps if t >= state_stamps[0]] == sorted(state_stamps)
    # the controller's answers are all there and each answers a recorded state by the law
    commands = msgs["/rig/brake_command"]
    assert len(commands) == commands_sent > 0
    slip_of = {int(s.sequence): list(s.wheelset_slip) for _, s in states}
    for _, c in commands:
        assert list(c.torque) == frames.command_torque(slip_of[int(c.state_sequence)])
    # what the witness saw on the wire is in the bag, field for field
    assert witness, "the witness received no state"
    by_seq = {int(s.sequence): s for _, s in states}
    start = max(first, int(witness[0].sequence))
    seen = [w for w in witness if int(w.sequence) >= start]
    assert start <= n_frames // 2, f"the witness started only at frame {start}"
    assert [int(w.sequence) for w in seen] == list(range(start, n_frames + 1))
    for w in seen:
        r = by_seq[int(w.sequence)]
        assert stamp_ns(r) == contract.stamp_to_ns(w.header.stamp)
        assert r.sim_time == w.sim_time and r.healthy == w.healthy
        for field in ("roller_surface_speed", "wheelset_slip", "wheelset_lateral",
                      "wheelset_yaw", "friction_condition"):
            assert list(getattr(r, field)) == list(getattr(w, field)), field
        assert r.friction_set == w.friction_set


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_during_recording_leaves_a_readable_bag(
    processes: Any, tmp_path: Path, sig: int
) -> None:
    out = tmp_path / "rec"
    rec = start_recorder(processes, out, "-p", "segment_duration_s:=1.0")
    pub = processes.start(
        [sys.executable, PUBLISHER, "--duration", "30", "--wait-subscribers", "1"],
        name="publisher",
    )
    assert wait_for(lambda: "publishing" in pub.output(), 30.0), pub.output()
    time.sleep(1.5)  # frames flowing at 1 kHz, at least one segment closed
    assert rec.stop(sig) == 0, rec.output()
    pub.stop()
    folders = sorted(p for p in out.iterdir() if p.is_dir())
    assert all((f / "metadata.yaml").is_file() for f in folders), "a segment was left open"
    files = segment_files(out)
    assert len(files) == len(folders)
    assert all(summary_of(f) is not None for f in files)
    msgs = read_messages(files)
    assert len(msgs["/rig/state"]) > 500
    assert_contiguous(sequences(msgs["/rig/state"]))
    assert_contiguous(sequences(msgs["/rig/step_timing"]))


def test_hard_kill_loses_at_most_the_open_segment(processes: Any, tmp_path: Path) -> None:
    from rig_tools.bag import list_segments

    out = tmp_path / "rec"
    rec = start_recorder(processes, out, "-p", "segment_duration_s:=0.5")
    pub = processes.start(
        [sys.executable, PUBLISHER, "--duration", "30", "--wait-subscribers", "1"],
        name="publisher",
    )
    assert wait_for(lambda: "publishing" in pub.output(), 30.0), pub.output()
    time.sleep(2.2)  # several 0.5 s segments of frames closed, one open
    assert rec.stop(signal.SIGKILL) == -signal.SIGKILL
    pub.stop()
    complete, incomplete = list_segments(out)
    assert len(complete) >= 3
    assert len(incomplete) <= 1
    files = segment_files(out)
    assert all(summary_of(f) is not None for f in files)
    msgs = read_messages(files)
    assert len(msgs["/rig/state"]) > 1000
    # closed segments follow each other without a gap: nothing lost up to the open segment
    assert_contiguous(sequences(msgs["/rig/state"]))
    assert_contiguous(sequences(msgs["/rig/step_timing"]))


@pytest.mark.parametrize("kind", ["folder", "file"])
def test_existing_output_path_is_refused(processes: Any, tmp_path: Path, kind: str) -> None:
    out = tmp_path / "existing"
    if kind == "folder":
        out.mkdir()
        (out / "keep.txt").write_text("precious")
    else:
        out.write_text("precious")
    proc = processes.start_node("rig_tools", "recorder", ros_args=["-p", f"output:={out}"])
    assert proc.wait(20.0) == 2, proc.output()
    assert "exists already, not overwriting" in proc.output()
    if kind == "folder":
        assert [p.name for p in out.iterdir()] == ["keep.txt"]
        assert (out / "keep.txt").read_text() == "precious"
    else:
        assert out.read_text() == "precious"

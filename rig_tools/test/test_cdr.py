"""CDR byte layouts against rclpy's own serializer, for every message of the 1 kHz streams."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from rig_msgs.msg import BrakeCommand, ContactState, ContactStates, RigState, StepTiming
from rig_tools import cdr


def sample_messages() -> list[object]:
    js = JointState(name=["front_wheelset", "rear_wheelset", "r"], position=[1.0, 2.0, 3.0],
                    velocity=[4.0, 5.0, 6.0], effort=[])
    js.header.frame_id = "rig"
    state = RigState(sequence=7, sim_time=0.007, friction_set="rig_wet", healthy=True)
    state.header.frame_id = "a"  # odd lengths move every later field
    contacts = ContactStates(sequence=3, contacts=[
        ContactState(wheelset=1, side=0, point=2, active=True, normal_force=370.5,
                     semi_axis_b=1e-3) for _ in range(3)])
    cmd = BrakeCommand(state_sequence=9, enable=True, command_type=2, torque=[1.5, 2.5],
                       slip_reference=[0.2, 0.1], compute_time_ns=123)
    timing = StepTiming(sequence=2**40, steps=4, period_ns=1_000_000, lateness_ns=-5,
                        overrun=True, total_ns=77)
    return [js, state, contacts, cmd, timing, Clock()]


@pytest.mark.parametrize("msg", sample_messages(), ids=lambda m: type(m).__name__)
def test_image_equals_rclpy_serialization_and_writes_in_place(msg: object) -> None:
    image = cdr.MessageImage(msg)
    assert deserialize_message(image.payload(), type(msg)) == msg
    reference = serialize_message(msg)  # its alignment bytes are uninitialised memory
    assert len(image.payload()) <= len(reference)
    # write every scalar field through its view and read it back through rclpy
    rng = np.random.default_rng(1)
    expected = {}
    for path, f in image.fields.items():
        view = image.view(path)
        values = rng.integers(0, 2, f.count) if f.dtype == "u1" else rng.integers(1, 100, f.count)
        view[:] = values
        expected[path] = values
    back = deserialize_message(image.payload(), type(msg))
    for path, values in expected.items():
        obj = back
        for part in path.replace("]", "").replace("[", ".").split("."):
            obj = obj[int(part)] if part.isdigit() else getattr(obj, part)
        got = np.atleast_1d(np.asarray(obj, dtype=float))
        np.testing.assert_array_equal(got, np.asarray(values, dtype=float), err_msg=path)


def test_reader_follows_layout_changes() -> None:
    reader = cdr.LayoutReader(JointState, ["header.stamp.sec", "velocity"])
    for frame_id, names in [("rig", ["a", "b"]), ("rig", ["a", "b"]), ("x" * 5, ["abc", "d"]),
                            ("", ["a", "b", "c"])]:
        js = JointState(name=names, velocity=[float(i) + 0.5 for i in range(len(names))])
        js.header.frame_id = frame_id
        js.header.stamp.sec = len(frame_id)
        sec, vel = reader.read(serialize_message(js))
        assert sec == len(frame_id)
        np.testing.assert_array_equal(vel, js.velocity)


def test_stamp_and_unknown_field() -> None:
    msg = RigState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
    assert cdr.stamp_ns(serialize_message(msg)) == 12_000_000_345
    image = cdr.MessageImage(RigState())
    image.set_stamp(7_000_000_042)
    assert cdr.stamp_ns(image.payload()) == 7_000_000_042
    with pytest.raises(cdr.CdrLayoutError, match=r"no primitive field 'header\.stamp\.sec'"):
        cdr.MessageImage(Clock()).set_stamp(1)
    with pytest.raises(cdr.CdrLayoutError, match="no primitive field 'nope'"):
        cdr.MessageImage(msg).view("nope")
    with pytest.raises(cdr.CdrLayoutError, match=r"no primitive fields \['nope'\]"):
        cdr.LayoutReader(RigState, ["nope"]).read(serialize_message(msg))


def _joint_states(rng: np.random.Generator, n: int) -> list[bytes]:
    """Joint states of a few shapes (name lengths, counts, frame ids), mostly the first."""
    shapes = [(["front_wheelset", "rear_wheelset"], "rig"), (["front_wheelset", "rear_wheelsex"],
              "rig"), (["a", "b", "c"], "rig"), (["front_wheelset", "rear_wheelset"], "rig2")]
    out = []
    for k in range(n):
        names, frame_id = shapes[0] if rng.random() < 0.7 else shapes[int(rng.integers(0, 4))]
        js = JointState(name=names, position=[float(k)] * len(names),
                        velocity=[0.5 * k] * len(names), effort=[])
        js.header.frame_id = frame_id
        js.header.stamp.sec, js.header.stamp.nanosec = k, int(rng.integers(0, 10**9))
        out.append(serialize_message(js))
    return out


@pytest.mark.parametrize("check_strings", [False, True])
def test_read_many_equals_read_of_each(check_strings: bool) -> None:
    rng = np.random.default_rng(5)
    samples = _joint_states(rng, 400)
    paths = ["header.stamp.nanosec", "header.stamp.sec"]
    batch = cdr.LayoutReader(JointState, paths, check_strings=check_strings)
    loop = cdr.LayoutReader(JointState, paths, check_strings=check_strings)
    a = 0
    while a < len(samples):
        b = a + int(rng.choice([1, 2, 7, 40]))
        got = batch.read_many(samples[a:b])
        expected = [loop.read(d) for d in samples[a:b]]
        for slot, column in enumerate(got):
            assert column == [row[slot] for row in expected]
        a = b
    assert batch.relayouts > 10  # the shapes changed within batches
    assert len(batch.read_many(samples[:1] * 50)[0]) == 50


def test_read_many_of_the_stream_messages() -> None:
    timings = [StepTiming(sequence=2**40 + k, frame_start_ns=-k, deadline_ns=k % 2,
                          lateness_ns=-5 * k, overrun=k % 3 == 0, total_ns=77 + k)
               for k in range(20)]
    fields = ["sequence", "frame_start_ns", "deadline_ns", "lateness_ns", "overrun", "total_ns"]
    reader = cdr.LayoutReader(StepTiming, fields)
    got = reader.read_many([serialize_message(m) for m in timings])
    for path, column in zip(fields, got, strict=True):
        assert column == [int(getattr(m, path)) for m in timings], path
    assert reader.relayouts == 1
    cmds = [BrakeCommand(state_sequence=k, compute_time_ns=3 * k, torque=[1.0, 2.0])
            for k in range(5)]
    for cmd in cmds:
        cmd.header.frame_id = "x" * (len(cmds) % 3)
    sequence, compute = cdr.LayoutReader(BrakeCommand, ["state_sequence", "compute_time_ns"]
                                         ).read_many([serialize_message(m) for m in cmds])
    assert sequence == list(range(5)) and compute == [0, 3, 6, 9, 12]
    assert reader.read_many([]) == [[]] * len(fields)
    with pytest.raises(cdr.CdrLayoutError, match=r"scalars only, not \['torque'\]"):
        cdr.LayoutReader(BrakeCommand, ["torque"]).read_many([serialize_message(cmds[0])])


def test_read_many_tells_layouts_of_one_length_apart() -> None:
    # the same number of bytes, but the sequence moves with the frame id's length
    shapes = [("a", "x" * 17), ("a" * 12, "x")]
    samples, expected = [], []
    for k in range(12):
        frame_id, friction_set = shapes[k % 3 == 2]
        msg = RigState(sequence=1000 + k, friction_set=friction_set, healthy=k % 2 == 0)
        msg.header.frame_id = frame_id
        samples.append(serialize_message(msg))
        expected.append((1000 + k, int(k % 2 == 0)))
    assert len({len(d) for d in samples}) == 1
    offsets = {cdr.layout_of(deserialize_message(d, RigState)).fields["sequence"].offset
               for d in samples}
    assert len(offsets) == 2
    sequence, healthy = cdr.LayoutReader(RigState, ["sequence", "healthy"]).read_many(samples)
    assert list(zip(sequence, healthy, strict=True)) == expected

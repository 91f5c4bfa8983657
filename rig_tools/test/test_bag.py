"""Segmented recordings without ROS nodes: layout, roll-over, refusal, reading back."""

from __future__ import annotations

from pathlib import Path

import pytest
from rig_tools.bag import (
    BagError,
    Compression,
    SegmentedBagWriter,
    Storage,
    list_segments,
    make_typestore,
    msg_dirs_of_packages,
    read_recording,
    recording_info,
)

MS = 1_000_000
T0 = 1_700_000_000 * 1_000_000_000


@pytest.fixture(scope="module")
def typestore() -> object:
    return make_typestore(msg_dirs_of_packages(["rig_msgs"]))


def state_bytes(typestore: object, seq: int) -> bytes:
    import numpy as np

    cls = typestore.types["rig_msgs/msg/RigState"]  # type: ignore[attr-defined]
    header = typestore.types["std_msgs/msg/Header"](  # type: ignore[attr-defined]
        stamp=typestore.types["builtin_interfaces/msg/Time"](sec=0, nanosec=seq * MS),  # type: ignore[attr-defined]
        frame_id="rig",
    )
    msg = cls(
        header=header, sequence=seq, sim_time=seq * 1e-3,
        roller_surface_speed=np.zeros(4), wheelset_slip=np.array([0.1, 0.2]),
        wheelset_lateral=np.zeros(2), wheelset_yaw=np.zeros(2),
        friction_condition=np.zeros(4, dtype=np.uint8), friction_set="x", healthy=True,
    )
    return bytes(typestore.serialize_cdr(msg, "rig_msgs/msg/RigState"))  # type: ignore[attr-defined]


def write(root: Path, typestore: object, n: int, **kwargs: object) -> SegmentedBagWriter:
    writer = SegmentedBagWriter(root, typestore=typestore, **kwargs)  # type: ignore[arg-type]
    writer.open()
    writer.add_topic("/rig/state", "rig_msgs/msg/RigState")
    try:
        for seq in range(1, n + 1):
            writer.write("/rig/state", T0 + seq * MS, state_bytes(typestore, seq))
    finally:
        writer.close()
    return writer


def test_segments_roll_over_by_bag_time_and_read_back_in_order(
    tmp_path: Path, typestore: object
) -> None:
    root = tmp_path / "run"
    writer = write(root, typestore, 1000, segment_duration_ns=250 * MS)
    complete, incomplete = list_segments(root)
    assert [p.name for p in complete] == [f"run_{i:04d}" for i in range(4)]
    assert incomplete == [] and writer.segments_closed == 4
    assert all((p / f"{p.name}.mcap").is_file() for p in complete)
    msgs = list(read_recording(root))
    assert [m.timestamp_ns for m in msgs] == [T0 + s * MS for s in range(1, 1001)]
    info = recording_info(root)
    assert info["message_count"] == 1000 and info["start_ns"] == T0 + MS
    later = list(read_recording(root, start_ns=T0 + 600 * MS))
    assert later[0].timestamp_ns == T0 + 600 * MS and len(later) == 401


def test_segments_roll_over_by_size(tmp_path: Path, typestore: object) -> None:
    size = len(state_bytes(typestore, 1))
    write(tmp_path / "run", typestore, 100, segment_bytes=10 * size)
    complete, _ = list_segments(tmp_path / "run")
    assert len(complete) == 10


def test_sqlite3_storage_without_compression(tmp_path: Path, typestore: object) -> None:
    root = tmp_path / "run"
    write(root, typestore, 50, storage=Storage.SQLITE3, compression=Compression.NONE)
    (segment,) = list_segments(root)[0]
    assert (segment / f"{segment.name}.db3").is_file()
    assert len(list(read_recording(root))) == 50


def test_existing_path_is_refused_and_left_alone(tmp_path: Path, typestore: object) -> None:
    root = tmp_path / "run"
    root.mkdir()
    (root / "keep").write_text("x")
    writer = SegmentedBagWriter(root, typestore=typestore)  # type: ignore[arg-type]
    with pytest.raises(BagError, match="exists already, not overwriting"):
        writer.open()
    assert [p.name for p in root.iterdir()] == ["keep"]


def test_incomplete_segment_is_reported_and_skipped(tmp_path: Path, typestore: object) -> None:
    root = tmp_path / "run"
    write(root, typestore, 300, segment_duration_ns=100 * MS)
    broken = root / "run_0099"
    broken.mkdir()
    (broken / "run_0099.mcap").write_bytes(b"\x89MCAP0\r\n")  # a hard kill: no footer
    complete, incomplete = list_segments(root)
    assert incomplete == [broken] and len(complete) == 3
    skipped: list[Path] = []
    assert len(list(read_recording(root, on_skip=skipped.append))) == 300
    assert skipped == [broken]


def test_unknown_type_and_bad_sizes_are_rejected(tmp_path: Path, typestore: object) -> None:
    writer = SegmentedBagWriter(tmp_path / "a", typestore=typestore)  # type: ignore[arg-type]
    with pytest.raises(BagError, match="unknown to the typestore"):
        writer.add_topic("/x", "nope_msgs/msg/Nothing")
    with pytest.raises(BagError, match="segment_duration_ns = 0"):
        SegmentedBagWriter(tmp_path / "b", typestore=typestore, segment_duration_ns=0)  # type: ignore[arg-type]
    with pytest.raises(BagError, match="does not exist"):
        list_segments(tmp_path / "missing")

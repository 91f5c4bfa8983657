"""Reads recordings for the rig_tools system tests with the independent ``mcap`` readers
(``mcap`` + ``mcap-ros2-support``), not with rosbags, which wrote them."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def segment_files(root: Path, *, closed_only: bool = True) -> list[Path]:
    """The MCAP file of every segment folder under ``root`` (closed: with metadata.yaml)."""
    out = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        if closed_only and not (folder / "metadata.yaml").is_file():
            continue
        out.extend(sorted(folder.glob("*.mcap")))
    return out


def read_messages(files: list[Path]) -> dict[str, list[tuple[int, Any]]]:
    """topic -> [(log time ns, decoded message)] over the files, in file order."""
    out: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    for path in files:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _schema, channel, message, decoded in reader.iter_decoded_messages():
                out[channel.topic].append((message.log_time, decoded))
    return out


def summary_of(path: Path) -> Any:
    """The MCAP summary (None when the file has no footer/summary, i.e. was not closed)."""
    with open(path, "rb") as f:
        return make_reader(f).get_summary()


def stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)

"""Byte layouts of serialized ROS messages, for the 1 kHz paths that cannot afford rclpy's
per-message Python objects.

rclpy builds a Python message for every sample it takes and checks every field in the
setters; at 4 topics of 1 kHz that is a quarter of a core per node. The hot paths here work on
the serialized bytes instead: a writer fills a preallocated byte image of a message in place
(numpy views at fixed offsets) and publishes it raw; a reader finds the fields of a received
sample at offsets computed once per layout.

The encoding is what the ROS 2 middlewares use on the wire: CDR (XCDR1) little endian behind
a 4-byte encapsulation header; a primitive is aligned to its size (at most 8) counted from the
end of that header; a string is a uint32 length (including the terminating NUL) then the bytes;
a sequence is a uint32 count then its elements; a fixed array has no count. Every layout is
checked once against ``rclpy.serialization.serialize_message`` (writer) or against the
message's own structure (reader), so a mismatch fails at start-up, never silently.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: CDR little endian (XCDR1) encapsulation header.
ENCAPSULATION = b"\x00\x01\x00\x00"
_HEADER = len(ENCAPSULATION)

#: ROS IDL primitive -> numpy little-endian dtype.
_PRIMITIVES: dict[str, str] = {
    "boolean": "u1", "octet": "u1", "char": "u1", "uint8": "u1", "int8": "i1",
    "uint16": "<u2", "int16": "<i2", "uint32": "<u4", "int32": "<i4",
    "uint64": "<u8", "int64": "<i8", "float": "<f4", "double": "<f8",
}
_ARRAY = re.compile(r"^(?P<elem>.+)\[(?P<n>\d+)\]$")
_SEQUENCE = re.compile(r"^sequence<(?P<elem>[^,>]+)(?:,\s*\d+)?>$")
_BOUNDED_STRING = re.compile(r"^string<=\d+$")


class CdrLayoutError(ValueError):
    """A message cannot be laid out (unsupported type) or its layout does not match rclpy's."""


@dataclass(frozen=True)
class Field:
    """Where a primitive field (or the data of a primitive array / sequence) lies."""

    offset: int  # from the start of the serialized bytes, encapsulation header included
    dtype: str
    count: int  # elements
    scalar: bool  # a single value (not an array or sequence)


def _align(pos: int, size: int) -> int:
    rel = pos - _HEADER
    return pos + (-rel) % min(size, 8)


class _Builder:
    """Walks a message instance in wire order, writing its bytes and recording field places."""

    def __init__(self) -> None:
        self.buf = bytearray(ENCAPSULATION)
        self.fields: dict[str, Field] = {}
        self.lengths: list[int] = []  # offsets of every uint32 length / count
        self.padding: list[int] = []  # offsets of alignment bytes (their value is unspecified)
        self.strings: list[tuple[int, int]] = []  # [start, end) of each string's bytes

    def _pad(self, size: int) -> None:
        n = _align(len(self.buf), size) - len(self.buf)
        self.padding.extend(range(len(self.buf), len(self.buf) + n))
        self.buf.extend(b"\x00" * n)

    def _length(self, n: int) -> None:
        self._pad(4)
        self.lengths.append(len(self.buf))
        self.buf.extend(int(n).to_bytes(4, "little"))

    def _primitives(
        self, path: str, dtype: str, values: Any, count: int, *, scalar: bool = False
    ) -> None:
        size = np.dtype(dtype).itemsize
        if count:  # Fast CDR does not align an empty array
            self._pad(size)
        self.fields[path] = Field(len(self.buf), dtype, count, scalar)
        data = np.asarray(values, dtype=dtype).reshape(count) if count else np.empty(0, dtype)
        self.buf.extend(data.tobytes())

    def _string(self, value: str) -> None:
        raw = value.encode("utf-8") + b"\x00"
        self._length(len(raw))
        self.strings.append((len(self.buf), len(self.buf) + len(raw)))
        self.buf.extend(raw)

    def value(self, path: str, type_name: str, value: Any) -> None:
        if type_name in _PRIMITIVES:
            self._primitives(path, _PRIMITIVES[type_name], [value], 1, scalar=True)
        elif type_name == "string" or _BOUNDED_STRING.match(type_name):
            self._string(value)
        elif m := _ARRAY.match(type_name):
            self._elements(path, m["elem"], value, int(m["n"]), counted=False)
        elif m := _SEQUENCE.match(type_name):
            self._elements(path, m["elem"], value, len(value), counted=True)
        elif "/" in type_name:
            self.message(path, value)
        else:
            raise CdrLayoutError(f"field {path}: type {type_name!r} is not supported")

    def _elements(self, path: str, elem: str, values: Any, n: int, *, counted: bool) -> None:
        if counted:
            self._length(n)
        if elem in _PRIMITIVES:
            self._primitives(path, _PRIMITIVES[elem], list(values), n)
        else:
            for i, item in enumerate(values):
                self.value(f"{path}[{i}]", elem, item)

    def message(self, prefix: str, msg: Any) -> None:
        for name, type_name in msg.get_fields_and_field_types().items():
            path = f"{prefix}.{name}" if prefix else name
            self.value(path, type_name, getattr(msg, name))


def layout_of(msg: Any) -> _Builder:
    """``msg`` walked in wire order: its serialized bytes (``buf``), the place of each
    primitive field by dotted path (``fields``: ``header.stamp.sec``, ``velocity``,
    ``contacts[2].normal_force``), the offsets of every length prefix (``lengths``), of the
    alignment bytes (``padding``) and the byte range of every string (``strings``)."""
    builder = _Builder()
    builder.message("", msg)
    return builder


def _same_content(builder: _Builder, data: bytes) -> bool:
    """Whether ``data`` holds the bytes laid out in ``builder``, alignment bytes aside (rclpy
    leaves them uninitialised). rclpy's buffer may also end in a few unused bytes: its size
    estimate reserves alignment for empty arrays that the serializer then skips."""
    ours = np.frombuffer(bytes(builder.buf), np.uint8)
    theirs = np.frombuffer(data, np.uint8)
    n = len(ours)
    if not n <= len(theirs) < n + 8 * (len(builder.lengths) + 1):
        return False
    mask = np.ones(n, bool)
    mask[builder.padding] = False
    return bool(np.array_equal(ours[mask], theirs[:n][mask]))


class MessageImage:
    """A preallocated serialized message whose primitive fields are written in place.

    The strings and sequence lengths stay those of ``msg`` (names, frame id, number of
    contacts): the 1 kHz streams have a fixed shape. ``view(path)`` gives a writable numpy
    array over a field; ``payload()`` the bytes to hand to ``Publisher.publish``.
    """

    def __init__(self, msg: Any) -> None:
        from rclpy.serialization import serialize_message

        layout = layout_of(msg)
        self.buf, self.fields = layout.buf, layout.fields
        expected = serialize_message(msg)
        if not _same_content(layout, expected):
            raise CdrLayoutError(
                f"{type(msg).__name__}: computed CDR layout differs from rclpy's serialization "
                f"({len(self.buf)} against {len(expected)} bytes)"
            )
        self.msg_type = type(msg)
        self._stamp: tuple[np.ndarray, np.ndarray] | None = None

    def set_stamp(self, ns: int) -> None:
        """Write ``header.stamp`` [ns] (messages that start with a std_msgs/Header)."""
        if self._stamp is None:
            self._stamp = (self.view("header.stamp.sec"), self.view("header.stamp.nanosec"))
        self._stamp[0][0], self._stamp[1][0] = divmod(ns, 1_000_000_000)

    def view(self, path: str) -> np.ndarray:
        try:
            f = self.fields[path]
        except KeyError:
            raise CdrLayoutError(
                f"{self.msg_type.__name__} has no primitive field {path!r}"
            ) from None
        return np.frombuffer(self.buf, dtype=f.dtype, count=f.count, offset=f.offset)

    def payload(self) -> bytes:
        return bytes(self.buf)

    def elements(self, dtype: str) -> np.ndarray:
        """The whole message body as an array of ``dtype`` (from the end of the encapsulation
        header, where CDR alignment counts from), to write many fields in one indexed store."""
        size = np.dtype(dtype).itemsize
        return np.frombuffer(
            self.buf, dtype=dtype, count=(len(self.buf) - _HEADER) // size, offset=_HEADER
        )

    def element_index(self, paths: list[str], dtype: str) -> np.ndarray:
        """Indices into ``elements(dtype)`` of the scalar fields ``paths`` (all of ``dtype``)."""
        size = np.dtype(dtype).itemsize
        index = []
        for path in paths:
            f = self.fields.get(path)
            if f is None or np.dtype(f.dtype) != np.dtype(dtype) or not f.scalar:
                raise CdrLayoutError(f"{self.msg_type.__name__}.{path} is not a {dtype} scalar")
            index.append((f.offset - _HEADER) // size)  # aligned: divides exactly
        return np.array(index, dtype=np.intp)


class LayoutReader:
    """Reads primitive fields of received samples of one type, at cached offsets.

    A layout depends only on the values of the length prefixes (string lengths, sequence
    counts); the reader keeps the layout of the last shape seen and recomputes it (by
    deserializing once) when a sample's prefixes differ. Scalars are unpacked by one
    precompiled ``struct`` call, arrays come as numpy views on the sample.
    """

    def __init__(self, msg_type: Any, paths: list[str], *, check_strings: bool = False) -> None:
        self.msg_type = msg_type
        self.paths = list(paths)
        #: also treat a change of any string's content as a new layout (for callers that
        #: derive something from the strings, e.g. joint names -> indices)
        self.check_strings = check_strings
        #: the sample deserialized at the last relayout (its strings are those of every sample
        #: read since, when check_strings is set)
        self.message: Any = None
        self.relayouts = 0
        self._size = -1
        self._prefixes = struct.Struct("<")
        self._prefix_values: tuple[int, ...] = ()
        self._strings: list[tuple[int, int, bytes]] = []
        self._scalars = struct.Struct("<")
        self._scalar_slots: list[int] = []
        self._arrays: list[tuple[int, Field]] = []
        # read_many: one struct over a whole sample of the current layout, which column holds
        # each path, and the columns that must hold these values (length prefixes; strings
        # with check_strings) for a sample to have this layout
        self._rows = struct.Struct("<")
        self._columns: list[int] = []
        self._fixed_columns: list[tuple[int, object]] = []

    def _relayout(self, data: bytes) -> None:
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(data, self.msg_type)
        builder = layout_of(msg)
        if not _same_content(builder, data):
            raise CdrLayoutError(
                f"{self.msg_type.__name__}: a received sample does not match its computed layout"
            )
        missing = [p for p in self.paths if p not in builder.fields]
        if missing:
            raise CdrLayoutError(f"{self.msg_type.__name__} has no primitive fields {missing}")
        fields = [builder.fields[p] for p in self.paths]
        scalars = sorted((f.offset, slot, f) for slot, f in enumerate(fields) if f.scalar)
        self._scalars = struct.Struct(_struct_format([(off, f.dtype) for off, _, f in scalars]))
        self._scalar_slots = [slot for _, slot, _ in scalars]
        self._arrays = [(slot, f) for slot, f in enumerate(fields) if not f.scalar]
        self._prefixes = struct.Struct(_struct_format([(o, "<u4") for o in builder.lengths]))
        self._prefix_values = self._prefixes.unpack_from(data)
        self._size = len(data)
        self._strings = (
            [(a, b, bytes(data[a:b])) for a, b in builder.strings] if self.check_strings else []
        )
        self._rows_of(builder, fields, data)
        self.message = msg
        self.relayouts += 1

    def _rows_of(self, builder: _Builder, fields: list[Field], data: bytes) -> None:
        items: dict[int, tuple[str, int]] = {}  # offset -> (struct code, size)
        for f in fields:
            if f.scalar:
                items[f.offset] = (_STRUCT_CODES[f.dtype], np.dtype(f.dtype).itemsize)
        for offset in builder.lengths:
            items[offset] = ("I", 4)
        for a, b, _ in self._strings:
            items[a] = (f"{b - a}s", b - a)
        fmt, pos = ["<"], 0
        column = {}
        for k, offset in enumerate(sorted(items)):
            code, size = items[offset]
            if offset > pos:
                fmt.append(f"{offset - pos}x")
            fmt.append(code)
            pos = offset + size
            column[offset] = k
        fmt.append(f"{len(data) - pos}x")
        self._rows = struct.Struct("".join(fmt))
        self._columns = [column[f.offset] if f.scalar else -1 for f in fields]
        row = self._rows.unpack(data)
        fixed = [*builder.lengths, *(a for a, _, _ in self._strings)]
        self._fixed_columns = [(column[o], row[column[o]]) for o in fixed]

    def _same_layout(self, data: bytes) -> bool:
        if len(data) != self._size or self._prefixes.unpack_from(data) != self._prefix_values:
            return False
        return all(data[a:b] == content for a, b, content in self._strings)

    def read(self, data: bytes) -> list[Any]:
        """Values of the requested paths: Python scalars for scalars (booleans as 0 / 1),
        numpy arrays (read-only views on ``data``) for arrays and sequences."""
        if not self._same_layout(data):
            self._relayout(data)
        out: list[Any] = [None] * len(self.paths)
        for slot, value in zip(self._scalar_slots, self._scalars.unpack_from(data), strict=True):
            out[slot] = value
        for slot, f in self._arrays:
            out[slot] = np.frombuffer(data, dtype=f.dtype, count=f.count, offset=f.offset)
        return out

    def read_many(self, samples: Sequence[bytes]) -> list[list[Any]]:
        """The requested paths (scalars only) of many samples: one list per path, one value
        per sample in order, the values ``read`` gives for each.

        When every sample has the layout of the first one, their joined bytes are unpacked
        by one precompiled ``struct`` over a whole sample; otherwise each is read by ``read``.
        """
        n = len(samples)
        if n == 0:
            return [[] for _ in self.paths]
        if not self._same_layout(samples[0]):
            self._relayout(samples[0])
        if self._arrays:
            raise CdrLayoutError(
                f"{self.msg_type.__name__}: read_many reads scalars only, not "
                f"{[self.paths[slot] for slot, _ in self._arrays]}"
            )
        size = self._size
        if all(len(d) == size for d in samples):
            columns = list(zip(*self._rows.iter_unpack(b"".join(samples)), strict=True))
            if all(columns[c].count(value) == n for c, value in self._fixed_columns):
                return [list(columns[c]) for c in self._columns]
        rows = [self.read(d) for d in samples]  # layouts differ: one by one
        return [list(column) for column in zip(*rows, strict=True)]


_STRUCT_CODES = {
    "u1": "B", "i1": "b", "<u2": "H", "<i2": "h", "<u4": "I", "<i4": "i",
    "<u8": "Q", "<i8": "q", "<f4": "f", "<f8": "d",
}


def _struct_format(items: list[tuple[int, str]]) -> str:
    """A little-endian struct format reading the scalars at (offset, dtype), sorted by offset."""
    fmt, pos = ["<"], 0
    for offset, dtype in sorted(items):
        if offset > pos:
            fmt.append(f"{offset - pos}x")
        fmt.append(_STRUCT_CODES[dtype])
        pos = offset + np.dtype(dtype).itemsize
    return "".join(fmt)


def stamp_ns(data: bytes) -> int:
    """``header.stamp`` of a serialized message whose first field is a std_msgs/Header [ns]."""
    sec = int.from_bytes(data[4:8], "little", signed=True)
    nanosec = int.from_bytes(data[8:12], "little")
    return time_ns(sec, nanosec)


def time_ns(sec: int, nanosec: int) -> int:
    """A builtin_interfaces/Time given as its two fields, in ns."""
    return sec * 1_000_000_000 + nanosec

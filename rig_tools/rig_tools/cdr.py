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


def layout_of(msg: Any) -> tuple[bytearray, dict[str, Field], list[int]]:
    """Serialized bytes of ``msg``, the place of each primitive field by dotted path
    (``header.stamp.sec``, ``velocity``, ``contacts[2].normal_force``) and the offsets of
    every length prefix."""
    builder = _Builder()
    builder.message("", msg)
    return builder.buf, builder.fields, builder.lengths


def _same_content(msg: Any, data: bytes) -> bool:
    """Whether ``data`` is ``msg`` serialized as laid out here, alignment bytes aside (rclpy
    leaves them uninitialised). rclpy's buffer may also end in a few unused bytes: its size
    estimate reserves alignment for empty arrays that the serializer then skips."""
    builder = _Builder()
    builder.message("", msg)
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

        self.buf, self.fields, _ = layout_of(msg)
        expected = serialize_message(msg)
        if not _same_content(msg, expected):
            raise CdrLayoutError(
                f"{type(msg).__name__}: computed CDR layout differs from rclpy's serialization "
                f"({len(self.buf)} against {len(expected)} bytes)"
            )
        self.msg_type = type(msg)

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
    deserializing once) when a sample's prefixes differ.
    """

    def __init__(self, msg_type: Any, paths: list[str]) -> None:
        self.msg_type = msg_type
        self.paths = list(paths)
        self._prefix_index: np.ndarray | None = None
        self._prefix_values: np.ndarray | None = None
        self._fields: list[Field] = []
        self._size = -1

    def _relayout(self, data: bytes) -> None:
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(data, self.msg_type)
        _, fields, lengths = layout_of(msg)
        if not _same_content(msg, data):
            raise CdrLayoutError(
                f"{self.msg_type.__name__}: a received sample does not match its computed layout"
            )
        missing = [p for p in self.paths if p not in fields]
        if missing:
            raise CdrLayoutError(f"{self.msg_type.__name__} has no primitive fields {missing}")
        self._fields = [fields[p] for p in self.paths]
        self._prefix_index = np.array([o // 4 for o in lengths], dtype=np.intp)
        self._prefix_values = np.frombuffer(data, "<u4", count=len(data) // 4)[
            self._prefix_index
        ].copy()
        self._size = len(data)

    def _same_layout(self, data: bytes) -> bool:
        if len(data) != self._size or self._prefix_index is None or self._prefix_values is None:
            return False
        if not len(self._prefix_index):
            return True
        words = np.frombuffer(data, "<u4", count=len(data) // 4)
        return bool(np.array_equal(words[self._prefix_index], self._prefix_values))

    def read(self, data: bytes) -> list[Any]:
        """Values of the requested paths: Python scalars for scalars, numpy arrays otherwise."""
        if not self._same_layout(data):
            self._relayout(data)
        out: list[Any] = []
        for f in self._fields:
            arr = np.frombuffer(data, dtype=f.dtype, count=f.count, offset=f.offset)
            out.append(arr[0].item() if f.scalar else arr)
        return out


def stamp_ns(data: bytes) -> int:
    """``header.stamp`` of a serialized message whose first field is a std_msgs/Header [ns]."""
    sec = int.from_bytes(data[4:8], "little", signed=True)
    nanosec = int.from_bytes(data[8:12], "little")
    return sec * 1_000_000_000 + nanosec

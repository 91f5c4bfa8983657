"""A fixed-capacity ring buffer of integer samples (numpy, preallocated; batches wait in a
bounded list until the ring is read)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]

#: ``extend`` collects at most this many samples in a Python list before writing them
_MAX_PENDING = 4096


class RingBuffer:
    """The newest ``capacity`` int64 samples; appending never allocates.

    ``extend`` (a batch) only collects the samples in a list, and they are written into the
    ring together when it is read, appended to or the list is long: one numpy write per
    report instead of one per batch of a few samples. What the ring holds is the same.

    Args:
        capacity: number of samples kept, >= 1.
    """

    __slots__ = ("_data", "_head", "_pending", "_size")

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity = {capacity} is out of range: must be >= 1")
        self._data: IntArray = np.zeros(int(capacity), dtype=np.int64)
        self._head = 0  # index the next sample goes to
        self._size = 0
        self._pending: list[int] = []  # extended, not yet written (oldest first)

    @property
    def capacity(self) -> int:
        return int(self._data.shape[0])

    def __len__(self) -> int:
        return min(self._size + len(self._pending), int(self._data.shape[0]))

    def append(self, value: int) -> None:
        if self._pending:
            self._flush()
        self._data[self._head] = value
        self._head = (self._head + 1) % self._data.shape[0]
        if self._size < self._data.shape[0]:
            self._size += 1

    def extend(self, values: Sequence[int] | IntArray) -> None:
        """Append ``values`` in order (as ``append`` of each)."""
        self._pending += values.tolist() if isinstance(values, np.ndarray) else values
        if len(self._pending) >= min(_MAX_PENDING, self._data.shape[0]):
            self._flush()

    def _flush(self) -> None:
        values = self._pending
        n = len(values)
        if n == 0:
            return
        self._pending = []
        cap = int(self._data.shape[0])
        if n >= cap:  # only the newest capacity of them stay
            self._data[:] = values[n - cap :]
            self._head = 0
            self._size = cap
            return
        head = self._head
        first = min(n, cap - head)
        self._data[head : head + first] = values[:first]
        if first < n:
            self._data[: n - first] = values[first:]
        self._head = (head + n) % cap
        self._size = min(cap, self._size + n)

    def clear(self) -> None:
        self._head = 0
        self._size = 0
        self._pending = []

    def last(self, n: int | None = None) -> IntArray:
        """The newest ``n`` samples (all kept ones when ``n`` is None), oldest first (a copy)."""
        self._flush()
        k = self._size if n is None else max(0, min(int(n), self._size))
        if k == 0:
            return np.empty(0, dtype=np.int64)
        start = (self._head - k) % self._data.shape[0]
        if start + k <= self._data.shape[0]:
            return self._data[start : start + k].copy()
        return np.concatenate((self._data[start:], self._data[: self._head]))

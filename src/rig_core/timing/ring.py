"""A fixed-capacity ring buffer of integer samples (numpy, preallocated, no growth)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]


class RingBuffer:
    """The newest ``capacity`` int64 samples; appending never allocates.

    Args:
        capacity: number of samples kept, >= 1.
    """

    __slots__ = ("_data", "_head", "_size")

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity = {capacity} is out of range: must be >= 1")
        self._data: IntArray = np.zeros(int(capacity), dtype=np.int64)
        self._head = 0  # index the next sample goes to
        self._size = 0

    @property
    def capacity(self) -> int:
        return int(self._data.shape[0])

    def __len__(self) -> int:
        return self._size

    def append(self, value: int) -> None:
        self._data[self._head] = value
        self._head = (self._head + 1) % self._data.shape[0]
        if self._size < self._data.shape[0]:
            self._size += 1

    def extend(self, values: npt.ArrayLike) -> None:
        """Append ``values`` in order (as many ``append`` calls); only the newest ``capacity``
        of them can stay, so a longer batch writes just its tail."""
        v = np.asarray(values, dtype=np.int64).reshape(-1)
        n = int(v.shape[0])
        cap = int(self._data.shape[0])
        if n == 0:
            return
        if n >= cap:
            self._data[:] = v[n - cap :]
            self._head = 0
            self._size = cap
            return
        head = self._head
        first = min(n, cap - head)
        self._data[head : head + first] = v[:first]
        if first < n:
            self._data[: n - first] = v[first:]
        self._head = (head + n) % cap
        self._size = min(cap, self._size + n)

    def clear(self) -> None:
        self._head = 0
        self._size = 0

    def last(self, n: int | None = None) -> IntArray:
        """The newest ``n`` samples (all kept ones when ``n`` is None), oldest first (a copy)."""
        k = self._size if n is None else max(0, min(int(n), self._size))
        if k == 0:
            return np.empty(0, dtype=np.int64)
        start = (self._head - k) % self._data.shape[0]
        if start + k <= self._data.shape[0]:
            return self._data[start : start + k].copy()
        return np.concatenate((self._data[start:], self._data[: self._head]))

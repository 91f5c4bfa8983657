"""Timing statistics of periodic streams: periods, jitter, lateness, reserve, losses, latency.

Everything is integer nanoseconds. Time comes from an injected clock (a callable returning
integer nanoseconds), so the same code runs on the steady clock in a node and on a fake clock
in a unit test. Samples go into preallocated ring buffers (:class:`RingBuffer`);
nothing grows with the length of a run.

Two scopes are reported:

* ``"run"``: since the start (or the last reset) of the stream. Counts, sums, maxima and minima
  are exact over the whole run; percentiles and the standard deviation are over the newest
  ``window`` samples (the ring).
* ``"interval"``: since the last :meth:`StreamStats.end_interval` (the monitor calls it after each
  report, about once a second). Every figure of an interval is exact as long as the interval holds
  at most ``window`` samples.

A stream resets (everything but the reset counter) when its time goes backwards or its sequence
number does not increase, as ``ros2 topic hz`` does when time jumps back: a new run has begun.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np

from rig_core.timing.ring import RingBuffer

#: A clock: returns the current time in integer nanoseconds (e.g. ``time.monotonic_ns``).
Clock = Callable[[], int]
Scope = Literal["run", "interval"]

_MAX_WINDOW = 10_000_000


def _p99(values: np.ndarray) -> int:
    """Nearest-rank 99th percentile (a value that occurred), 0 for no values."""
    if values.size == 0:
        return 0
    return int(np.percentile(values, 99.0, method="inverted_cdf"))


@dataclass(frozen=True, slots=True)
class SeriesStats:
    """Statistics of one series of integer samples [ns]; all 0 when ``n`` is 0."""

    n: int
    mean: float
    std: float
    p99: int
    max: int
    min: int


_EMPTY = SeriesStats(n=0, mean=0.0, std=0.0, p99=0, max=0, min=0)


class _Series:
    """One series: exact run totals, an interval accumulator and a ring of the newest samples."""

    __slots__ = ("_int_max", "_int_min", "_int_n", "_max", "_min", "_n", "_ring", "_sum")

    def __init__(self, window: int) -> None:
        self._ring = RingBuffer(window)
        self.clear()

    def clear(self) -> None:
        self._ring.clear()
        self._n = 0
        self._sum = 0
        self._max = -(2**63)
        self._min = 2**63 - 1
        self.end_interval()

    def end_interval(self) -> None:
        self._int_n = 0
        self._int_max = -(2**63)
        self._int_min = 2**63 - 1

    def add(self, value: int) -> None:
        v = int(value)
        self._ring.append(v)
        self._n += 1
        self._sum += v
        self._int_n += 1
        # The run's extremes bound the interval's: test the interval first (1 kHz path).
        if v > self._int_max:
            self._int_max = v
            self._max = max(self._max, v)
        if v < self._int_min:
            self._int_min = v
            self._min = min(self._min, v)

    @property
    def count(self) -> int:
        return self._n

    def stats(self, scope: Scope) -> SeriesStats:
        if scope == "run":
            if self._n == 0:
                return _EMPTY
            window = self._ring.last()
            return SeriesStats(
                n=self._n,
                mean=self._sum / self._n,
                std=float(np.std(window)) if window.size > 1 else 0.0,
                p99=_p99(window),
                max=self._max,
                min=self._min,
            )
        if self._int_n == 0:
            return _EMPTY
        window = self._ring.last(self._int_n)
        return SeriesStats(
            n=self._int_n,
            mean=float(np.mean(window)),
            std=float(np.std(window)) if window.size > 1 else 0.0,
            p99=_p99(window),
            max=self._int_max,
            min=self._int_min,
        )


@dataclass(frozen=True, slots=True)
class StreamConfig:
    """What a stream is expected to do.

    Attributes:
        name: stream name (a loop such as ``sim_frame`` or a topic such as ``/rig/state``).
        nominal_period_ns: expected period [ns], > 0.
        deadline_ns: relative deadline [ns] used when a sample brings no lateness of its own:
            a sample is late by ``period - deadline_ns`` (default: twice the nominal period).
        budget_ns: compute budget per sample [ns] for the time reserve ``budget - compute``
            (default: the nominal period).
        window: ring size (samples kept for percentiles), 2 ... 10 000 000.
    """

    name: str
    nominal_period_ns: int
    deadline_ns: int | None = None
    budget_ns: int | None = None
    window: int = 10_000

    def __post_init__(self) -> None:
        if self.nominal_period_ns <= 0:
            raise ValueError(
                f"nominal_period_ns = {self.nominal_period_ns} is out of range: must be > 0"
            )
        if self.deadline_ns is not None and self.deadline_ns <= 0:
            raise ValueError(f"deadline_ns = {self.deadline_ns} is out of range: must be > 0")
        if self.budget_ns is not None and self.budget_ns <= 0:
            raise ValueError(f"budget_ns = {self.budget_ns} is out of range: must be > 0")
        if not 2 <= self.window <= _MAX_WINDOW:
            raise ValueError(f"window = {self.window} is out of range: 2 ... {_MAX_WINDOW}")

    @property
    def relative_deadline_ns(self) -> int:
        return self.deadline_ns if self.deadline_ns is not None else 2 * self.nominal_period_ns

    @property
    def compute_budget_ns(self) -> int:
        return self.budget_ns if self.budget_ns is not None else self.nominal_period_ns


@dataclass(frozen=True, slots=True)
class StreamSummary:
    """Timing figures of one stream over one scope. Durations in integer ns unless noted.

    ``None`` means "not measured" (no sample carried that quantity, or no sample at all).
    """

    name: str
    scope: str
    samples: int
    period_mean_ns: float | None
    period_p99_ns: int | None
    period_max_ns: int | None
    jitter_ns: float | None  # standard deviation of the period
    lateness_p99_ns: int | None  # > 0: after the deadline
    lateness_max_ns: int | None
    deadline_misses: int
    deadline_miss_percent: float
    reserve_min_ns: int | None  # smallest budget - compute time
    compute_max_ns: int | None
    samples_lost: int  # from sequence gaps
    lost_percent: float
    latency_mean_ns: float | None
    latency_p99_ns: int | None
    latency_max_ns: int | None
    age_ns: int | None  # clock time since the last sample
    resets: int
    first_sequence: int | None = None  # of the run (since the last reset), if sequenced
    last_sequence: int | None = None

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


class StreamStats:
    """Timing statistics of one periodic stream, fed one call per sample.

    Args:
        config: what the stream should do.
        clock: the time source [ns]; arrival times default to it and the age of the newest
            sample is measured on it.
    """

    def __init__(self, config: StreamConfig, *, clock: Clock) -> None:
        self.config = config
        self._clock = clock
        self._periods = _Series(config.window)
        self._lateness = _Series(config.window)
        self._compute = _Series(config.window)
        self._latency = _Series(config.window)
        self.resets = 0
        self._reset_state()

    def _reset_state(self) -> None:
        for series in (self._periods, self._lateness, self._compute, self._latency):
            series.clear()
        self._samples = 0
        self._int_samples = 0
        self._misses = 0
        self._int_misses = 0
        self._lost = 0
        self._int_lost = 0
        self._last_t: int | None = None
        self._last_seq: int | None = None
        self._first_seq: int | None = None
        self._last_arrival: int | None = None

    def reset(self) -> None:
        """Start a new run (counted in ``resets``)."""
        self.resets += 1
        self._reset_state()

    def record(
        self,
        *,
        t_ns: int | None = None,
        sequence: int | None = None,
        lateness_ns: int | None = None,
        overrun: bool = False,
        compute_ns: int | None = None,
        latency_ns: int | None = None,
    ) -> None:
        """Add one sample.

        Args:
            t_ns: time of the sample [ns] for the period (default: the clock now). A value older
                than the previous one resets the stream first.
            sequence: frame sequence number, if the stream has one; a gap counts lost samples,
                a number not above the previous one starts a new run.
            lateness_ns: the sample's own lateness after its deadline [ns] (e.g. StepTiming);
                when None, the lateness is ``period - deadline_ns`` of the config.
            overrun: the sample reports a missed deadline of its own (counts as a miss).
            compute_ns: compute time of the sample [ns], for the reserve.
            latency_ns: loop latency of the sample [ns] (state in to command out).
        """
        arrival = self._clock()
        t = arrival if t_ns is None else int(t_ns)
        if self._last_t is not None and t < self._last_t:
            self.reset()
        if sequence is not None:
            seq = int(sequence)
            if self._last_seq is not None:
                if seq <= self._last_seq:
                    self.reset()
                else:
                    gap = seq - self._last_seq - 1
                    self._lost += gap
                    self._int_lost += gap
            self._last_seq = seq
            if self._first_seq is None:
                self._first_seq = seq

        late: int | None = None
        if self._last_t is not None:
            period = t - self._last_t
            self._periods.add(period)
            late = period - self.config.relative_deadline_ns
        if lateness_ns is not None:
            late = int(lateness_ns)
        if late is not None:
            self._lateness.add(late)
        if (late is not None and late > 0) or overrun:
            self._misses += 1
            self._int_misses += 1
        if compute_ns is not None:
            self._compute.add(int(compute_ns))
        if latency_ns is not None:
            self._latency.add(int(latency_ns))

        self._samples += 1
        self._int_samples += 1
        self._last_t = t
        self._last_arrival = arrival

    def end_interval(self) -> None:
        """Close the current interval; the next ``summary("interval")`` starts from here."""
        for series in (self._periods, self._lateness, self._compute, self._latency):
            series.end_interval()
        self._int_samples = 0
        self._int_misses = 0
        self._int_lost = 0

    def age_ns(self) -> int | None:
        """Clock time since the newest sample arrived [ns], None before the first one."""
        if self._last_arrival is None:
            return None
        return self._clock() - self._last_arrival

    def summary(self, scope: Scope = "run") -> StreamSummary:
        run = scope == "run"
        samples = self._samples if run else self._int_samples
        misses = self._misses if run else self._int_misses
        lost = self._lost if run else self._int_lost
        periods = self._periods.stats(scope)
        lateness = self._lateness.stats(scope)
        compute = self._compute.stats(scope)
        latency = self._latency.stats(scope)
        judged = lateness.n if lateness.n else samples
        budget = self.config.compute_budget_ns
        return StreamSummary(
            name=self.config.name,
            scope=scope,
            samples=samples,
            period_mean_ns=periods.mean if periods.n else None,
            period_p99_ns=periods.p99 if periods.n else None,
            period_max_ns=periods.max if periods.n else None,
            jitter_ns=periods.std if periods.n else None,
            lateness_p99_ns=lateness.p99 if lateness.n else None,
            lateness_max_ns=lateness.max if lateness.n else None,
            deadline_misses=misses,
            deadline_miss_percent=100.0 * misses / judged if judged else 0.0,
            reserve_min_ns=budget - compute.max if compute.n else None,
            compute_max_ns=compute.max if compute.n else None,
            samples_lost=lost,
            lost_percent=100.0 * lost / (lost + samples) if lost + samples else 0.0,
            latency_mean_ns=latency.mean if latency.n else None,
            latency_p99_ns=latency.p99 if latency.n else None,
            latency_max_ns=latency.max if latency.n else None,
            age_ns=self.age_ns(),
            resets=self.resets,
            first_sequence=self._first_seq,
            last_sequence=self._last_seq,
        )


class LatencyMatcher:
    """Matches commands to the states they answer; gives the state-to-command latency.

    States are remembered in a ring indexed by ``sequence % capacity``; a command names its state
    by ``state_sequence`` or, when that is 0, by the state's stamp.

    Args:
        capacity: states remembered (the oldest state a command may still answer), >= 1.
    """

    def __init__(self, capacity: int = 4096) -> None:
        if capacity < 1:
            raise ValueError(f"capacity = {capacity} is out of range: must be >= 1")
        self._seq = np.full(capacity, -1, dtype=np.int64)
        self._stamp = np.full(capacity, -1, dtype=np.int64)
        self._t = np.zeros(capacity, dtype=np.int64)
        self._next = 0  # slot for states without a usable sequence
        self.matched = 0
        self.unmatched = 0

    def clear(self) -> None:
        self._seq.fill(-1)
        self._stamp.fill(-1)
        self.matched = 0
        self.unmatched = 0

    def state(self, *, sequence: int, stamp_ns: int, t_ns: int) -> None:
        """Remember a state: its sequence (> 0, or 0 if none), its stamp and its arrival time."""
        n = self._seq.shape[0]
        if sequence > 0:
            slot = int(sequence) % n
        else:
            slot = self._next
            self._next = (self._next + 1) % n
        self._seq[slot] = int(sequence)
        self._stamp[slot] = int(stamp_ns)
        self._t[slot] = int(t_ns)

    def command(self, *, state_sequence: int, stamp_ns: int, t_ns: int) -> int | None:
        """Latency [ns] from the state's arrival to this command's, None if the state is unknown."""
        slot: int | None = None
        if state_sequence > 0:
            candidate = int(state_sequence) % self._seq.shape[0]
            if self._seq[candidate] == state_sequence:
                slot = candidate
        else:
            hits = np.flatnonzero(self._stamp == int(stamp_ns))
            if hits.size:
                slot = int(hits[np.argmax(self._t[hits])])
        if slot is None:
            self.unmatched += 1
            return None
        self.matched += 1
        return int(t_ns) - int(self._t[slot])


class RealTimeFactor:
    """Simulated time advanced per steady time elapsed, over the run and over a recent window.

    Fed pairs (simulated time, steady time) in ns; resets when either goes backwards.

    Args:
        window: number of newest pairs for the recent factor, >= 2.
    """

    def __init__(self, *, window: int = 1000) -> None:
        if window < 2:
            raise ValueError(f"window = {window} is out of range: must be >= 2")
        self._sim = RingBuffer(window)
        self._steady = RingBuffer(window)
        self.resets = 0
        self._first: tuple[int, int] | None = None
        self._last: tuple[int, int] | None = None

    def record(self, *, sim_ns: int, steady_ns: int) -> None:
        if self._last is not None and (sim_ns < self._last[0] or steady_ns < self._last[1]):
            self.resets += 1
            self._sim.clear()
            self._steady.clear()
            self._first = None
        if self._first is None:
            self._first = (int(sim_ns), int(steady_ns))
        self._last = (int(sim_ns), int(steady_ns))
        self._sim.append(sim_ns)
        self._steady.append(steady_ns)

    @staticmethod
    def _ratio(d_sim: int, d_steady: int) -> float | None:
        return d_sim / d_steady if d_steady > 0 else None

    def run(self) -> float | None:
        """Factor since the start of the run (None until steady time has advanced)."""
        if self._first is None or self._last is None:
            return None
        return self._ratio(self._last[0] - self._first[0], self._last[1] - self._first[1])

    def recent(self) -> float | None:
        """Factor over the newest ``window`` pairs."""
        if len(self._sim) < 2:
            return None
        sim = self._sim.last()
        steady = self._steady.last()
        return self._ratio(int(sim[-1] - sim[0]), int(steady[-1] - steady[0]))


def finite_or_none(value: float | None) -> float | None:
    """``value`` if it is a finite number, else None (for JSON output)."""
    if value is None or not math.isfinite(value):
        return None
    return value

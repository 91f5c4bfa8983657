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

import itertools
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from rig_core.timing.ring import RingBuffer

#: A clock: returns the current time in integer nanoseconds (e.g. ``time.monotonic_ns``).
Clock = Callable[[], int]
Scope = Literal["run", "interval"]

_MAX_WINDOW = 10_000_000

#: In the batch forms (``record_many``, ``LatencyMatcher.batch``): the element of an optional
#: quantity that a sample does not carry (where the per-sample form takes or returns None).
MISSING = -(2**63)

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


def _as_int64(values: npt.ArrayLike) -> IntArray:
    return np.asarray(values, dtype=np.int64).reshape(-1)


def _int64(values: npt.ArrayLike | None) -> IntArray | None:
    return None if values is None else _as_int64(values)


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

    def add_many(self, values: IntArray) -> None:
        """``add`` of every element of ``values`` (int64, 1-D) in order, in a few array calls."""
        n = int(values.shape[0])
        if n == 0:
            return
        self._ring.extend(values)
        hi = int(values.max())
        lo = int(values.min())
        # int64 sum when it cannot wrap around, else exact in Python integers
        total = int(values.sum()) if n * max(abs(hi), abs(lo)) < 2**63 else sum(values.tolist())
        self._n += n
        self._sum += total
        self._int_n += n
        if hi > self._int_max:
            self._int_max = hi
            self._max = max(self._max, hi)
        if lo < self._int_min:
            self._int_min = lo
            self._min = min(self._min, lo)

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

    def record_many(
        self,
        *,
        t_ns: npt.ArrayLike | None = None,
        sequence: npt.ArrayLike | None = None,
        lateness_ns: npt.ArrayLike | None = None,
        overrun: npt.ArrayLike | None = None,
        compute_ns: npt.ArrayLike | None = None,
        latency_ns: npt.ArrayLike | None = None,
    ) -> None:
        """Add a batch of samples, oldest first: the same as ``record`` of each in order.

        Every argument is a 1-D array of one value per sample (all of the same length, at
        least one given), or None when no sample of the batch carries that quantity. In
        ``lateness_ns``, ``compute_ns`` and ``latency_ns`` the value :data:`MISSING` stands
        for None of that one sample. ``t_ns`` None: every sample's time is the clock now
        (read once for the batch, as is the arrival time of all its samples). A sample
        whose time goes backwards or whose sequence does not increase resets the stream
        before it is recorded, as in ``record``: the batch is split there.

        Args:
            t_ns: sample times [ns], int64.
            sequence: frame sequence numbers, int64.
            lateness_ns: each sample's own lateness [ns] (int64, MISSING: from the period).
            overrun: bool per sample.
            compute_ns: compute time per sample [ns] (int64, MISSING: none).
            latency_ns: loop latency per sample [ns] (int64, MISSING: none).
        """
        t_in = _int64(t_ns)
        seq = _int64(sequence)
        late_in = _int64(lateness_ns)
        comp = _int64(compute_ns)
        lat = _int64(latency_ns)
        over = None if overrun is None else np.asarray(overrun, dtype=np.bool_).reshape(-1)
        given = [a for a in (t_in, seq, late_in, over, comp, lat) if a is not None]
        if not given:
            raise ValueError("record_many: no array given (the batch size is unknown)")
        n = len(given[0])
        if any(len(a) != n for a in given):
            raise ValueError(f"record_many: arrays of different lengths {[len(a) for a in given]}")
        if n == 0:
            return
        arrival = self._clock()
        t = np.full(n, arrival, dtype=np.int64) if t_in is None else t_in
        # where a sample resets the stream: against the sample before it (or the stream's last)
        restart = np.empty(n, dtype=np.bool_)
        restart[1:] = t[1:] < t[:-1]
        restart[0] = self._last_t is not None and int(t[0]) < self._last_t
        if seq is not None:
            restart[1:] |= seq[1:] <= seq[:-1]
            if self._last_seq is not None and int(seq[0]) <= self._last_seq:
                restart[0] = True
        starts = np.flatnonzero(restart).tolist()
        bounds = ([0] if not starts or starts[0] != 0 else []) + starts + [n]
        for a, b in itertools.pairwise(bounds):
            if restart[a]:
                self.reset()
            self._record_run(
                t[a:b],
                None if seq is None else seq[a:b],
                None if late_in is None else late_in[a:b],
                None if over is None else over[a:b],
                None if comp is None else comp[a:b],
                None if lat is None else lat[a:b],
            )
            self._last_arrival = arrival

    def _record_run(
        self,
        t: IntArray,
        seq: IntArray | None,
        lateness: IntArray | None,
        overrun: BoolArray | None,
        compute: IntArray | None,
        latency: IntArray | None,
    ) -> None:
        """Samples that do not reset the stream (times non-decreasing, sequences increasing)."""
        m = int(t.shape[0])
        if seq is not None:
            first, last = int(seq[0]), int(seq[-1])
            # sequences increase strictly here: the gaps add up to the span minus the samples
            gap = last - first - (m - 1)
            if self._last_seq is not None:
                gap += first - self._last_seq - 1
            self._lost += gap
            self._int_lost += gap
            self._last_seq = last
            if self._first_seq is None:
                self._first_seq = first

        late: IntArray | None = None
        if self._last_t is not None:
            periods = np.diff(t, prepend=np.int64(self._last_t))
            self._periods.add_many(periods)
            late = periods - self.config.relative_deadline_ns
        elif m > 1:
            periods = np.diff(t)
            self._periods.add_many(periods)
            late = np.empty(m, dtype=np.int64)
            late[0] = MISSING
            late[1:] = periods - self.config.relative_deadline_ns
        if lateness is not None:
            late = lateness if late is None else np.where(lateness != MISSING, lateness, late)
        if late is not None:
            known = late != MISSING
            self._lateness.add_many(late if known.all() else late[known])
            missed = late > 0  # MISSING is negative
            if overrun is not None:
                missed |= overrun
            misses = int(np.count_nonzero(missed))
        else:
            misses = 0 if overrun is None else int(np.count_nonzero(overrun))
        self._misses += misses
        self._int_misses += misses
        for series, values in ((self._compute, compute), (self._latency, latency)):
            if values is not None:
                known = values != MISSING
                series.add_many(values if known.all() else values[known])

        self._samples += m
        self._int_samples += m
        self._last_t = int(t[-1])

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

    def batch(
        self,
        *,
        state_sequence: npt.ArrayLike,
        state_stamp_ns: npt.ArrayLike,
        state_t_ns: npt.ArrayLike,
        command_state_sequence: npt.ArrayLike,
        command_stamp_ns: npt.ArrayLike,
        command_t_ns: npt.ArrayLike,
    ) -> IntArray:
        """States and commands of one batch, as ``state`` and ``command`` calls in the order of
        a stable sort by arrival time of the states followed by the commands (so a command sees
        every state that arrived before it or at the same time, and no later one).

        Returns the latency of each command [ns] (int64), :data:`MISSING` where ``command``
        returns None. Vectorised when every state has a sequence (> 0), every command names
        one, the states of the batch have distinct slots and each kind arrives in time order;
        otherwise the calls are made one by one.
        """
        seq, stamp, t = (_as_int64(a) for a in (state_sequence, state_stamp_ns, state_t_ns))
        cseq, cstamp, ct = (
            _as_int64(a) for a in (command_state_sequence, command_stamp_ns, command_t_ns)
        )
        ns, nc = int(seq.shape[0]), int(cseq.shape[0])
        if not (stamp.shape[0] == t.shape[0] == ns and cstamp.shape[0] == ct.shape[0] == nc):
            raise ValueError("LatencyMatcher.batch: arrays of one kind differ in length")
        cap = int(self._seq.shape[0])
        fast = (
            (ns == 0 or (int(seq[0]) > 0 and bool(np.all(seq[1:] > seq[:-1]))
                         and int(seq[-1]) - int(seq[0]) < cap and bool(np.all(t[1:] >= t[:-1]))))
            and (nc == 0 or (bool(np.all(cseq > 0)) and bool(np.all(ct[1:] >= ct[:-1]))))
        )
        if not fast:
            return self._batch_in_order(seq, stamp, t, cseq, cstamp, ct)
        out = np.full(nc, MISSING, dtype=np.int64)
        if nc:
            slot = cseq % cap
            occupant_seq = self._seq[slot]
            occupant_t = self._t[slot]
            if ns:
                # the batch state that takes the command's slot (distinct slots: at most one),
                # if it came before the command
                s0 = int(seq[0])
                candidate = s0 + (slot - s0 % cap) % cap
                j = np.minimum(np.searchsorted(seq, candidate), ns - 1)
                seen = np.searchsorted(t, ct, side="right")
                take = (seq[j] == candidate) & (j < seen)
                occupant_seq = np.where(take, seq[j], occupant_seq)
                occupant_t = np.where(take, t[j], occupant_t)
            hit = occupant_seq == cseq
            out[hit] = ct[hit] - occupant_t[hit]
            matched = int(np.count_nonzero(hit))
            self.matched += matched
            self.unmatched += nc - matched
        if ns:
            slots = seq % cap
            self._seq[slots] = seq
            self._stamp[slots] = stamp
            self._t[slots] = t
        return out

    def _batch_in_order(
        self,
        seq: IntArray,
        stamp: IntArray,
        t: IntArray,
        cseq: IntArray,
        cstamp: IntArray,
        ct: IntArray,
    ) -> IntArray:
        out = np.full(cseq.shape[0], MISSING, dtype=np.int64)
        events = sorted(
            [(v, 0, i) for i, v in enumerate(t.tolist())]
            + [(v, 1, i) for i, v in enumerate(ct.tolist())],
            key=lambda e: e[0],
        )
        for _, kind, i in events:
            if kind == 0:
                self.state(sequence=int(seq[i]), stamp_ns=int(stamp[i]), t_ns=int(t[i]))
            else:
                latency = self.command(
                    state_sequence=int(cseq[i]), stamp_ns=int(cstamp[i]), t_ns=int(ct[i])
                )
                if latency is not None:
                    out[i] = latency
        return out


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

    def record_many(self, *, sim_ns: npt.ArrayLike, steady_ns: npt.ArrayLike) -> None:
        """``record`` of each pair of a batch, in order (int64 arrays of one length)."""
        sim, steady = _as_int64(sim_ns), _as_int64(steady_ns)
        n = int(sim.shape[0])
        if steady.shape[0] != n:
            raise ValueError("RealTimeFactor.record_many: arrays of different lengths")
        if n == 0:
            return
        back = np.empty(n, dtype=np.bool_)
        back[1:] = (sim[1:] < sim[:-1]) | (steady[1:] < steady[:-1])
        back[0] = self._last is not None and (
            int(sim[0]) < self._last[0] or int(steady[0]) < self._last[1]
        )
        restarts = np.flatnonzero(back)
        start = 0
        if restarts.size:
            self.resets += int(restarts.size)
            self._sim.clear()
            self._steady.clear()
            start = int(restarts[-1])
            self._first = None
        if self._first is None:
            self._first = (int(sim[start]), int(steady[start]))
        self._last = (int(sim[-1]), int(steady[-1]))
        self._sim.extend(sim[start:])
        self._steady.extend(steady[start:])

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

"""ROS-free pieces of a plant's real-time loop: pacing, command watchdog, command checks, latency.

The simulator node (``rig_sim``) is thin: it owns the ROS I/O and calls these. A hardware driver
can use the same pieces. Everything here works in integer nanoseconds of an injected monotonic
clock (so tests drive it with a fake clock) and allocates nothing per frame where it matters.

Pieces:
    * :class:`DeadlinePacer` - absolute deadlines ``t0 + k * period`` of a monotonic clock (no
      drift: a late frame does not shift the schedule; a backlog larger than a bound re-anchors).
    * :func:`check_brake_command` - a brake command's verdict: the torque to apply, hold, or the
      reason it is rejected (NaN, infinite, negative, above the maximum, unknown type).
    * :class:`BrakeArbiter` - which torque a frame applies: the latest valid command while it is
      fresh, the configured safe state (release or hold) once it is older than the timeout.
    * :class:`CommandMailbox` - the commands received between two frames of the loop, and the
      latest frame any of them answered (what the lockstep wait needs).
    * :class:`LatencyHistogram` - fixed-bin histogram of durations with quantiles.
"""

from __future__ import annotations

import enum
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "BrakeArbiter",
    "CommandMailbox",
    "CommandState",
    "CommandVerdict",
    "DeadlinePacer",
    "FrameSlot",
    "LatencyHistogram",
    "PacingError",
    "RawBrakeCommand",
    "RejectReason",
    "SafeState",
    "check_brake_command",
]

#: Constants of ``rig_msgs/BrakeCommand`` (duplicated here so the core needs no ROS import).
TYPE_TORQUE = 0
TYPE_RELEASE = 1
TYPE_HOLD = 2


class PacingError(ValueError):
    """A bad argument to one of the pacing pieces (names the parameter, value and range)."""


# --------------------------------------------------------------------------------------------
# Absolute-deadline pacing
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class FrameSlot:
    """One scheduled frame of the paced loop (integer ns of the pacer's clock).

    Attributes:
        start_ns: scheduled start of the frame (``t0 + (k - 1) * period``).
        deadline_ns: the frame's output is due by then (``start_ns + period``).
        woke_ns: when the loop actually woke for the frame (>= start_ns unless re-anchored).
    """

    start_ns: int
    deadline_ns: int
    woke_ns: int


class DeadlinePacer:
    """Paces a loop on absolute deadlines of a monotonic clock.

    Frame ``k`` (1-based) is scheduled to start at ``t0 + (k - 1) * period`` and is due at
    ``t0 + k * period``. A late frame does not move later ones (no drift): the loop catches up by
    running the next frames without sleeping. If the loop falls more than ``max_backlog``
    periods behind (a stall), the schedule is re-anchored at the current time and the event is
    counted in :attr:`resyncs`, so a stall never turns into a long burst.

    With ``spin_ns`` > 0 the loop sleeps only until ``spin_ns`` before the start and busy-waits
    the rest. On a virtual machine a timer wake-up from an idle vCPU is late by tens of us even
    on a quiet host (the hypervisor must schedule the vCPU again), and the first frame after an
    idle period runs on cold caches; waking early absorbs both at the cost of ``spin_ns`` of CPU
    per period (bench/bench_wakeup.py measures the trade on a machine).

    Args:
        period_ns: frame period [ns], > 0.
        max_backlog: periods of backlog tolerated before re-anchoring, >= 1.
        spin_ns: busy-wait margin before each start [ns], in ``[0, period_ns)``.
        clock: monotonic clock in integer ns (``time.monotonic_ns`` by default).
        sleep: sleep function in seconds (``time.sleep`` by default).
    """

    def __init__(
        self,
        *,
        period_ns: int,
        max_backlog: int = 100,
        spin_ns: int = 0,
        clock: Callable[[], int] = time.monotonic_ns,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if period_ns <= 0:
            raise PacingError(f"period_ns={period_ns} out of range: must be > 0")
        if max_backlog < 1:
            raise PacingError(f"max_backlog={max_backlog} out of range: must be >= 1")
        if not 0 <= spin_ns < period_ns:
            raise PacingError(
                f"spin_ns={spin_ns} out of range: must be in [0, period_ns={period_ns})"
            )
        self.period_ns = int(period_ns)
        self.max_backlog = int(max_backlog)
        self.spin_ns = int(spin_ns)
        self._clock = clock
        self._sleep = sleep
        self._next_start: int | None = None
        self.resyncs = 0

    def start(self, at_ns: int | None = None) -> None:
        """Anchor the schedule: the first frame starts at ``at_ns`` (now by default)."""
        self._next_start = self._clock() if at_ns is None else int(at_ns)

    def next_slot(self) -> FrameSlot:
        """Sleep until the next frame's scheduled start (if it is ahead) and return its slot."""
        if self._next_start is None:
            self.start()
        start = self._next_start
        assert start is not None
        clock = self._clock
        now = clock()
        if now < start:
            wake = start - self.spin_ns
            if now < wake:
                self._sleep((wake - now) * 1e-9)
                now = clock()
            while now < start:  # the busy-wait margin (none when spin_ns is 0 or overslept)
                now = clock()
        elif now - start > self.max_backlog * self.period_ns:
            self.resyncs += 1
            start = now
        self._next_start = start + self.period_ns
        return FrameSlot(start_ns=start, deadline_ns=start + self.period_ns, woke_ns=now)


# --------------------------------------------------------------------------------------------
# Brake commands
# --------------------------------------------------------------------------------------------
class SafeState(enum.Enum):
    """What the rig does when the brake command goes stale."""

    RELEASE = "release"  # zero brake torque
    HOLD = "hold"  # keep the torque applied when the command went stale


class RejectReason(enum.Enum):
    """Why a brake command was rejected (keys of the rejection counters)."""

    NON_FINITE = "non_finite"
    NEGATIVE = "negative"
    ABOVE_MAX = "above_max"
    BAD_TYPE = "bad_type"


@dataclass(frozen=True, slots=True)
class CommandVerdict:
    """Outcome of :func:`check_brake_command`.

    Attributes:
        accepted: the command is valid.
        hold: the command asks to keep the torque currently applied (TYPE_HOLD).
        torque: torque per wheelset [N m] to apply (accepted and not hold), else None.
        reason: why it was rejected, else None.
        detail: human-readable detail of the rejection ("" when accepted).
    """

    accepted: bool
    hold: bool
    torque: tuple[float, float] | None
    reason: RejectReason | None
    detail: str = ""


_RELEASE_VERDICT = CommandVerdict(accepted=True, hold=False, torque=(0.0, 0.0), reason=None)
_HOLD_VERDICT = CommandVerdict(accepted=True, hold=True, torque=None, reason=None)


def check_brake_command(
    *, enable: bool, command_type: int, torque: Sequence[float], max_torque: float
) -> CommandVerdict:
    """Verdict on one brake command (rules of docs/interfaces.md).

    ``enable`` false or TYPE_RELEASE releases (torque fields ignored); TYPE_HOLD keeps the
    applied torque; TYPE_TORQUE needs two finite torques in ``[0, max_torque]`` N m.
    """
    if not enable:
        return _RELEASE_VERDICT
    if command_type == TYPE_RELEASE:
        return _RELEASE_VERDICT
    if command_type == TYPE_HOLD:
        return _HOLD_VERDICT
    if command_type != TYPE_TORQUE:
        return CommandVerdict(
            accepted=False,
            hold=False,
            torque=None,
            reason=RejectReason.BAD_TYPE,
            detail=f"command_type={command_type} not one of 0 (torque), 1 (release), 2 (hold)",
        )
    if len(torque) != 2:
        return CommandVerdict(
            accepted=False,
            hold=False,
            torque=None,
            reason=RejectReason.BAD_TYPE,
            detail=f"torque has {len(torque)} values, expected 2",
        )
    t0 = float(torque[0])
    t1 = float(torque[1])
    if not (math.isfinite(t0) and math.isfinite(t1)):
        return CommandVerdict(
            accepted=False,
            hold=False,
            torque=None,
            reason=RejectReason.NON_FINITE,
            detail=f"torque=[{t0}, {t1}] not finite",
        )
    if t0 < 0.0 or t1 < 0.0:
        return CommandVerdict(
            accepted=False,
            hold=False,
            torque=None,
            reason=RejectReason.NEGATIVE,
            detail=f"torque=[{t0}, {t1}] out of range [0, {max_torque}] N m",
        )
    if t0 > max_torque or t1 > max_torque:
        return CommandVerdict(
            accepted=False,
            hold=False,
            torque=None,
            reason=RejectReason.ABOVE_MAX,
            detail=f"torque=[{t0}, {t1}] out of range [0, {max_torque}] N m",
        )
    return CommandVerdict(accepted=True, hold=False, torque=(t0, t1), reason=None)


class CommandState(enum.Enum):
    """State of the brake command path, as reported on /diagnostics."""

    NO_COMMAND = "no_command"  # no valid command yet: brakes released
    FRESH = "fresh"  # the latest valid command is younger than the timeout
    STALE = "stale"  # older than the timeout: the safe state is applied


#: Time of the last valid command after :meth:`BrakeArbiter.expire` (older than any timeout).
_EXPIRED = -1.0e300


class BrakeArbiter:
    """Decides the brake torque of each frame from the valid commands and their age.

    Ages are measured in the plant's own time (simulated time in simulation), from the frame at
    which the loop took the command, so the behaviour is the same in every pacing mode and
    reproducible in lockstep.

    Args:
        timeout: a command older than this [s] is stale, > 0.
        safe_state: what a stale command leads to.
    """

    def __init__(self, *, timeout: float, safe_state: SafeState) -> None:
        if not (math.isfinite(timeout) and timeout > 0.0):
            raise PacingError(f"timeout={timeout} out of range: must be a finite value > 0 s")
        self.timeout = float(timeout)
        self.safe_state = safe_state
        self.state = CommandState.NO_COMMAND
        self.applied = np.zeros(2)
        self._commanded = np.zeros(2)
        self._last_valid_time = -math.inf
        self.accepted = 0
        self.stale_events = 0
        self.recoveries = 0
        self.rejected: dict[RejectReason, int] = dict.fromkeys(RejectReason, 0)
        self.last_reject_detail = ""

    @property
    def last_valid_time(self) -> float:
        """Plant time [s] at which the last valid command was taken (-inf: none yet)."""
        return self._last_valid_time

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def offer(self, verdict: CommandVerdict, *, now: float) -> bool:
        """Offer one command's verdict at plant time ``now`` [s]; True if it was accepted."""
        if not verdict.accepted:
            assert verdict.reason is not None
            self.rejected[verdict.reason] += 1
            self.last_reject_detail = verdict.detail
            return False
        self.accepted += 1
        self._last_valid_time = now
        if verdict.hold:
            self._commanded[:] = self.applied
        else:
            assert verdict.torque is not None
            self._commanded[0] = verdict.torque[0]
            self._commanded[1] = verdict.torque[1]
        return True

    def expire(self) -> None:
        """Make the current command stale at once (a lockstep answer that never came)."""
        if self._last_valid_time != -math.inf:
            self._last_valid_time = _EXPIRED  # any age is > timeout

    def torque_at(self, now: float) -> npt.NDArray[np.float64]:
        """The torque to apply for the frame at plant time ``now`` [s] (updates :attr:`state`).

        Returns the internal array (do not keep it across frames).
        """
        if self._last_valid_time == -math.inf:
            self.applied[:] = 0.0
            self.state = CommandState.NO_COMMAND
            return self.applied
        age = now - self._last_valid_time
        # A small tolerance keeps "timeout = n frames" exact despite float sums of the period.
        if age > self.timeout + 1e-9:
            if self.state is not CommandState.STALE:
                self.stale_events += 1
                if self.safe_state is SafeState.RELEASE:
                    self.applied[:] = 0.0
                # HOLD: self.applied keeps the torque of the last fresh frame.
            self.state = CommandState.STALE
            return self.applied
        if self.state is CommandState.STALE:
            self.recoveries += 1
        self.state = CommandState.FRESH
        self.applied[:] = self._commanded
        return self.applied


# --------------------------------------------------------------------------------------------
# Hand-over between the I/O thread and the loop thread
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class RawBrakeCommand:
    """The fields of a ``BrakeCommand`` the loop needs, copied out of the message on receipt."""

    stamp_ns: int
    state_sequence: int
    #: frame sequence this command answers (state_sequence, or derived from the stamp; 0: none)
    answers: int
    enable: bool
    command_type: int
    torque: tuple[float, float]
    received_ns: int


class CommandMailbox:
    """Queue of received commands between two frames of the loop thread, drained once per frame.

    The loop thread itself fills it (rig_sim takes the commands from the middleware at the
    start of each frame), so it needs no lock. ``capacity`` bounds the queue (the oldest are
    dropped and counted in :attr:`dropped`).
    """

    def __init__(self, *, capacity: int = 64) -> None:
        if capacity < 1:
            raise PacingError(f"capacity={capacity} out of range: must be >= 1")
        self._queue: deque[RawBrakeCommand] = deque(maxlen=capacity)
        self.dropped = 0
        #: Highest frame sequence answered by any command received so far (0: none); a command
        #: answers ``RawBrakeCommand.answers`` (its ``state_sequence``, or the frame its stamp
        #: names), and drained commands keep counting: the lockstep wait reads it.
        self.latest_answer = 0

    def put(self, command: RawBrakeCommand) -> None:
        if len(self._queue) == self._queue.maxlen:
            self.dropped += 1  # the deque drops the oldest
        self._queue.append(command)
        self.latest_answer = max(self.latest_answer, command.answers)

    def drain(self) -> list[RawBrakeCommand]:
        """All commands received since the last drain, oldest first."""
        if not self._queue:
            return []
        items = list(self._queue)
        self._queue.clear()
        return items


# --------------------------------------------------------------------------------------------
# Latency statistics
# --------------------------------------------------------------------------------------------
class LatencyHistogram:
    """Histogram of durations in fixed bins (integer ns), with quantiles.

    Args:
        bin_ns: bin width [ns], > 0.
        max_ns: upper end of the last bin [ns]; larger values land in an overflow bin.
    """

    def __init__(self, *, bin_ns: int = 10_000, max_ns: int = 100_000_000) -> None:
        if bin_ns <= 0:
            raise PacingError(f"bin_ns={bin_ns} out of range: must be > 0")
        if max_ns <= bin_ns:
            raise PacingError(f"max_ns={max_ns} out of range: must be > bin_ns={bin_ns}")
        self.bin_ns = int(bin_ns)
        self._n_bins = -(-int(max_ns) // self.bin_ns)
        self.counts = np.zeros(self._n_bins + 1, dtype=np.int64)  # last = overflow
        self.count = 0
        self.max_seen_ns = 0

    def add(self, value_ns: int) -> None:
        """Record one duration (negative values count as 0)."""
        v = value_ns if value_ns > 0 else 0
        i = v // self.bin_ns
        self.counts[i if i < self._n_bins else self._n_bins] += 1
        self.count += 1
        self.max_seen_ns = max(self.max_seen_ns, v)

    def quantile(self, q: float) -> float:
        """The ``q``-quantile [ns] (upper edge of its bin; overflow -> the largest value seen).

        NaN when empty.
        """
        if not 0.0 <= q <= 1.0:
            raise PacingError(f"q={q} out of range [0, 1]")
        if self.count == 0:
            return math.nan
        rank = max(1, math.ceil(q * self.count))
        cumulative = np.cumsum(self.counts)
        i = int(np.searchsorted(cumulative, rank))
        if i >= self._n_bins:
            return float(self.max_seen_ns)
        return float(min((i + 1) * self.bin_ns, self.max_seen_ns))

    def reset(self) -> None:
        self.counts[:] = 0
        self.count = 0
        self.max_seen_ns = 0

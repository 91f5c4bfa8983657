"""Slip reference by friction condition, and when braking starts.

The paper's case 3 (sec. 5.2.3) tracks a slip reference of 0.2 in wet and 0.1 in dry
conditions and applies the brake when the speed is 5.56 km/h. Here both are run-time inputs:
the operator's friction condition (``rig_msgs/FrictionCondition`` on the rig) picks the
reference per wheel, and braking starts on a command or when the roller speed reaches a set
speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from rig_core.control.errors import ControlConfigError
from rig_core.plant import N_ROLLERS, N_WHEELSETS, FrictionCondition

FloatArray = npt.NDArray[np.float64]

#: Paper sec. 5.2.3: slip reference 0.2 for wet, 0.1 for dry conditions.
PAPER_SLIP_REFERENCE_WET = 0.2
PAPER_SLIP_REFERENCE_DRY = 0.1
#: Paper sec. 5.2.3: the brake is applied at 5.56 km/h.
PAPER_BRAKE_START_SPEED = 5.56 / 3.6


def _check_slip(name: str, value: float) -> None:
    if not (math.isfinite(value) and 0.0 < value < 1.0):
        raise ControlConfigError(f"{name} = {value!r} is out of range: allowed > 0 and < 1 [-]")


class FrictionReference:
    """Per-wheel friction condition and the slip reference each wheelset tracks.

    A wheelset tracks the smaller reference of its two wheels (the more cautious one when the
    wheels see different conditions). A finite ``override`` in :meth:`apply` replaces the
    condition's value for those wheels until the next :meth:`apply` on them.
    """

    def __init__(
        self,
        *,
        wet: float = PAPER_SLIP_REFERENCE_WET,
        dry: float = PAPER_SLIP_REFERENCE_DRY,
        custom: float = PAPER_SLIP_REFERENCE_DRY,
        initial: FrictionCondition = FrictionCondition.DRY,
    ) -> None:
        _check_slip("slip_reference_wet", wet)
        _check_slip("slip_reference_dry", dry)
        _check_slip("slip_reference_custom", custom)
        self._by_condition = {
            FrictionCondition.DRY: float(dry),
            FrictionCondition.WET: float(wet),
            FrictionCondition.CUSTOM: float(custom),
        }
        self._conditions = [FrictionCondition(initial)] * N_ROLLERS
        self._wheel_ref = np.full(N_ROLLERS, self._by_condition[FrictionCondition(initial)])
        self._wheelset_ref = self._wheelset_values()

    def apply(self, *, wheel: int, condition: int, override: float = math.nan) -> None:
        """Set the condition of ``wheel`` (0..3, -1 all); a finite ``override`` is used instead.

        Raises:
            ControlConfigError: wheel, condition or override out of range.
        """
        if wheel not in (-1, 0, 1, 2, 3):
            raise ControlConfigError(f"wheel = {wheel!r} is out of range: allowed -1 or 0..3")
        try:
            cond = FrictionCondition(condition)
        except ValueError:
            raise ControlConfigError(
                f"condition = {condition!r} is not one of "
                f"{[f'{c.value} ({c.name})' for c in FrictionCondition]}"
            ) from None
        if math.isnan(override):
            ref = self._by_condition[cond]
        else:
            _check_slip("slip_reference override", override)
            ref = float(override)
        wheels = range(N_ROLLERS) if wheel == -1 else (wheel,)
        for i in wheels:
            self._conditions[i] = cond
            self._wheel_ref[i] = ref
        self._wheelset_ref = self._wheelset_values()

    @property
    def conditions(self) -> tuple[FrictionCondition, ...]:
        return tuple(self._conditions)

    def wheelset_references(self) -> FloatArray:
        """Slip reference per wheelset [-], shape (2,)."""
        return np.array(self._wheelset_ref)

    @property
    def wheelset_reference_values(self) -> tuple[float, ...]:
        """The same as plain floats, kept from the last :meth:`apply` (the 1 kHz path)."""
        return self._wheelset_ref

    def _wheelset_values(self) -> tuple[float, ...]:
        # a wheelset brakes to the lower (more cautious) of its two wheels' references
        r = self._wheel_ref.tolist()
        return tuple(min(r[2 * w], r[2 * w + 1]) for w in range(N_WHEELSETS))


@dataclass(slots=True, kw_only=True)
class BrakeTrigger:
    """Whether braking is on: by command, or once when the speed reaches ``start_speed``.

    Attributes:
        start_speed: roller surface speed that starts braking [m/s]; 0 disables the automatic
            start. Braking starts at the first sample within ``tolerance`` of it, or when the
            speed crosses it between two samples (run-up or run-down alike).
        tolerance: half-width of the start band [m/s], >= 0.
        braking: the current state; set initially by ``brake_on_start``.
    """

    start_speed: float = 0.0
    tolerance: float = 0.02
    braking: bool = False
    _armed: bool = field(default=True, repr=False)
    _last_offset: float = field(default=math.nan, repr=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.start_speed) and 0.0 <= self.start_speed <= 100.0):
            raise ControlConfigError(
                f"brake_start_speed = {self.start_speed!r} is out of range: allowed >= 0 and "
                "<= 100 [m/s] (0: no automatic start)"
            )
        if not (math.isfinite(self.tolerance) and 0.0 <= self.tolerance <= 10.0):
            raise ControlConfigError(
                f"brake_start_tolerance = {self.tolerance!r} is out of range: allowed >= 0 and "
                "<= 10 [m/s]"
            )

    def command(self, on: bool) -> None:
        """Start (True) or stop (False) braking. Stopping also disarms the automatic start."""
        self.braking = bool(on)
        if not on:
            self._armed = False

    def rearm(self) -> None:
        """Allow the automatic start again (after a :meth:`command` False)."""
        self._armed = True
        self._last_offset = math.nan

    def update(self, speed: float) -> bool:
        """Feed the current roller surface speed [m/s]; returns whether braking is on."""
        if self.braking or not self._armed or self.start_speed <= 0.0 or not math.isfinite(speed):
            return self.braking
        offset = speed - self.start_speed
        crossed = not math.isnan(self._last_offset) and (offset > 0.0) != (self._last_offset > 0.0)
        if abs(offset) <= self.tolerance or crossed:
            self.braking = True
        self._last_offset = offset
        return self.braking

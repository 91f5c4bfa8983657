"""Validated configuration of the PI slip brake controller (section 4.4 of the paper).

The paper (Shrestha, Spiryagin, Wu 2020, sec. 4.4 and Fig. 12) gives the structure: slip
estimate ``lambda = 1 - omega * r / v`` (its eq. 2), a proportional-integral controller on the
slip error and a first-order lag on the brake torque. It publishes no gains, limits or time
constants; the defaults here are our own, tuned on the project's real-time model for the
braking case of its sec. 5.2.3 (see docs/brake_control.md for the tuning and its figures).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from rig_core.control.errors import ControlConfigError

FloatArray = npt.NDArray[np.float64]


class AntiWindup(enum.IntEnum):
    """How the integrator is kept from winding up while the output is limited."""

    #: Integrate only while the limited output follows the PI output, or the error drives it
    #: back inside the limits (clamping).
    CONDITIONAL = 0
    #: Feed the limited-minus-unlimited output back into the integrator with gain 1/T_t.
    BACK_CALCULATION = 1
    #: No protection (the integrator keeps integrating); for comparison in tests only.
    NONE = 2


class LowSpeedAction(enum.IntEnum):
    """What the controller does while the slip estimate is not trusted (v below min_speed)."""

    #: The torque demand goes to zero (through the lag and the rate limit), integrator reset.
    RELEASE = 0
    #: The torque demand stays at its last value, integrator frozen.
    HOLD = 1


# Index layout of the flat parameter array the kernel reads (written once, names generated).
PARAM_NAMES: tuple[str, ...] = (
    "kp",
    "ki",
    "lag_time_constant",
    "torque_min",
    "torque_max",
    "torque_rate_limit",
    "min_speed",
    "anti_windup",
    "tracking_time_constant",
    "low_speed_action",
    "nominal_wheel_radius",
    "roller_radius",
)
P = {name: i for i, name in enumerate(PARAM_NAMES)}
N_PARAMS = len(PARAM_NAMES)

#: Nominal rolling radius r0 [m] of the 1:4 wheel (920 mm full-scale wheel / 4; the paper's
#: wheelset centre height 0.115 m, Table 3). Kept equal to rig_core.model's value by a test.
DEFAULT_NOMINAL_WHEEL_RADIUS = 0.115
#: Roller radius [m] (the paper's roller CG height 0.20 m, Table 3).
DEFAULT_ROLLER_RADIUS = 0.200


def _check(name: str, value: float, *, low: float, high: float = math.inf,
           low_open: bool = False, allow_inf: bool = False, unit: str = "") -> None:
    ok = math.isfinite(value) or (allow_inf and value == math.inf)
    ok = ok and (value > low if low_open else value >= low) and value <= high
    if not ok:
        lo = f"> {low:g}" if low_open else f">= {low:g}"
        hi = "" if high == math.inf else f" and <= {high:g}"
        unit_txt = f" [{unit}]" if unit else ""
        raise ControlConfigError(
            f"{name} = {value!r} is out of range: allowed {lo}{hi}{unit_txt}"
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class SlipControllerConfig:
    """Gains, time constants and limits of the slip controller (SI units).

    Attributes:
        kp: proportional gain [N m per unit slip], >= 0.
        ki: integral gain [N m per (unit slip s)], >= 0; kp and ki not both zero.
        lag_time_constant: first-order lag on the torque command tau [s], >= 0 (0: no lag).
        torque_min: lower torque limit [N m], >= 0.
        torque_max: upper torque limit [N m], > torque_min.
        torque_rate_limit: largest torque change per second [N m/s], > 0 (inf: none).
        min_speed: roller surface speed below which the slip estimate is not trusted [m/s], > 0.
        anti_windup: AntiWindup mode.
        tracking_time_constant: back-calculation time constant T_t [s], > 0.
        low_speed_action: LowSpeedAction while the estimate is not trusted.
        nominal_wheel_radius: r0 of the slip estimate [m], > 0.
        roller_radius: roller radius [m] (roller surface speed = omega_roller * radius), > 0.
    """

    kp: float = 120.0
    ki: float = 1500.0
    lag_time_constant: float = 0.010
    torque_min: float = 0.0
    torque_max: float = 40.0
    torque_rate_limit: float = 400.0
    min_speed: float = 0.2
    anti_windup: AntiWindup = AntiWindup.BACK_CALCULATION
    tracking_time_constant: float = 0.02
    low_speed_action: LowSpeedAction = LowSpeedAction.RELEASE
    nominal_wheel_radius: float = DEFAULT_NOMINAL_WHEEL_RADIUS
    roller_radius: float = DEFAULT_ROLLER_RADIUS

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("anti_windup", "low_speed_action"):
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ControlConfigError(
                    f"{f.name} = {value!r} must be a number, not {type(value).__name__}"
                )
        if not isinstance(self.anti_windup, AntiWindup):
            raise ControlConfigError(
                f"anti_windup = {self.anti_windup!r} is not one of "
                f"{[m.name.lower() for m in AntiWindup]}"
            )
        if not isinstance(self.low_speed_action, LowSpeedAction):
            raise ControlConfigError(
                f"low_speed_action = {self.low_speed_action!r} is not one of "
                f"{[m.name.lower() for m in LowSpeedAction]}"
            )
        _check("kp", self.kp, low=0.0, unit="N m per unit slip")
        _check("ki", self.ki, low=0.0, unit="N m per unit slip and second")
        if self.kp == 0.0 and self.ki == 0.0:
            raise ControlConfigError("kp = 0 and ki = 0: at least one gain must be > 0")
        _check("lag_time_constant", self.lag_time_constant, low=0.0, high=10.0, unit="s")
        _check("torque_min", self.torque_min, low=0.0, high=1e4, unit="N m")
        _check("torque_max", self.torque_max, low=self.torque_min, high=1e4, low_open=True,
               unit="N m (above torque_min)")
        _check("torque_rate_limit", self.torque_rate_limit, low=0.0, low_open=True,
               allow_inf=True, unit="N m/s (inf: no rate limit)")
        _check("min_speed", self.min_speed, low=0.0, high=100.0, low_open=True, unit="m/s")
        _check("tracking_time_constant", self.tracking_time_constant, low=0.0, high=10.0,
               low_open=True, unit="s")
        _check("nominal_wheel_radius", self.nominal_wheel_radius, low=0.0, high=2.0,
               low_open=True, unit="m")
        _check("roller_radius", self.roller_radius, low=0.0, high=5.0, low_open=True, unit="m")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> SlipControllerConfig:
        """Build from a mapping (a YAML section, ROS parameters); modes may be given by name."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ControlConfigError(
                f"unknown controller parameter(s) {unknown}; known: {sorted(known)}"
            )
        kwargs: dict[str, Any] = dict(values)
        if "anti_windup" in kwargs:
            kwargs["anti_windup"] = _enum_from(AntiWindup, "anti_windup", kwargs["anti_windup"])
        if "low_speed_action" in kwargs:
            kwargs["low_speed_action"] = _enum_from(
                LowSpeedAction, "low_speed_action", kwargs["low_speed_action"]
            )
        for key, value in list(kwargs.items()):
            if isinstance(value, int) and not isinstance(value, (bool, enum.Enum)):
                kwargs[key] = float(value)
        return cls(**kwargs)

    def to_array(self) -> FloatArray:
        """The flat float64 parameter array of the kernel (layout PARAM_NAMES)."""
        out = np.empty(N_PARAMS)
        for name, i in P.items():
            out[i] = float(getattr(self, name))
        return out


_E = Any


def _enum_from(enum_type: _E, name: str, value: object) -> _E:
    if isinstance(value, enum_type):
        return value
    if isinstance(value, str):
        try:
            return enum_type[value.strip().upper()]
        except KeyError:
            pass
    allowed = [m.name.lower() for m in enum_type]
    raise ControlConfigError(f"{name} = {value!r} is not one of {allowed}")

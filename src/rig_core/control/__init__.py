"""Brake slip control law of the rig (paper sec. 4.4): PI on the slip error with anti-windup,
first-order lag, torque and rate limits, slip reference by friction condition. ROS-free."""

from rig_core.control.config import (
    DEFAULT_NOMINAL_WHEEL_RADIUS,
    DEFAULT_ROLLER_RADIUS,
    AntiWindup,
    LowSpeedAction,
    SlipControllerConfig,
)
from rig_core.control.errors import ControlConfigError, ControlError
from rig_core.control.law import (
    FLAG_BRAKING,
    FLAG_RATE_LIMITED,
    FLAG_SATURATED,
    FLAG_TRUSTED,
    SlipController,
    slip_estimate,
)
from rig_core.control.reference import (
    PAPER_BRAKE_START_SPEED,
    PAPER_SLIP_REFERENCE_DRY,
    PAPER_SLIP_REFERENCE_WET,
    BrakeTrigger,
    FrictionReference,
)

__all__ = [
    "DEFAULT_NOMINAL_WHEEL_RADIUS",
    "DEFAULT_ROLLER_RADIUS",
    "FLAG_BRAKING",
    "FLAG_RATE_LIMITED",
    "FLAG_SATURATED",
    "FLAG_TRUSTED",
    "PAPER_BRAKE_START_SPEED",
    "PAPER_SLIP_REFERENCE_DRY",
    "PAPER_SLIP_REFERENCE_WET",
    "AntiWindup",
    "BrakeTrigger",
    "ControlConfigError",
    "ControlError",
    "FrictionReference",
    "LowSpeedAction",
    "SlipController",
    "SlipControllerConfig",
    "slip_estimate",
]

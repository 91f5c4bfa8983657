"""Validation of the controller configuration: every bad value names itself and its range."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from rig_core.control import (
    AntiWindup,
    ControlConfigError,
    LowSpeedAction,
    SlipControllerConfig,
)
from rig_core.control.config import N_PARAMS, P


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("kp", -1.0),
        ("kp", math.nan),
        ("ki", -0.1),
        ("ki", math.inf),
        ("lag_time_constant", -0.01),
        ("lag_time_constant", 11.0),
        ("torque_min", -1.0),
        ("torque_max", 0.0),
        ("torque_rate_limit", 0.0),
        ("torque_rate_limit", -5.0),
        ("min_speed", 0.0),
        ("min_speed", math.nan),
        ("tracking_time_constant", 0.0),
        ("nominal_wheel_radius", 0.0),
        ("roller_radius", -0.2),
    ],
)
def test_bad_value_names_parameter_value_and_range(name: str, value: float) -> None:
    with pytest.raises(ControlConfigError, match=re.escape(f"{name} = {value!r} is out of range")):
        SlipControllerConfig(**{name: value})  # type: ignore[arg-type]


def test_torque_max_must_exceed_torque_min() -> None:
    msg = re.escape("torque_max = 5.0 is out of range: allowed > 5")
    with pytest.raises(ControlConfigError, match=msg):
        SlipControllerConfig(torque_min=5.0, torque_max=5.0)


def test_gains_not_both_zero_and_types() -> None:
    with pytest.raises(ControlConfigError, match="kp = 0 and ki = 0"):
        SlipControllerConfig(kp=0.0, ki=0.0)
    with pytest.raises(ControlConfigError, match="kp = 'x' must be a number"):
        SlipControllerConfig(kp="x")  # type: ignore[arg-type]
    with pytest.raises(ControlConfigError, match="anti_windup"):
        SlipControllerConfig(anti_windup=3)  # type: ignore[arg-type]


def test_from_mapping_names_and_unknown_keys() -> None:
    c = SlipControllerConfig.from_mapping(
        {"kp": 50, "anti_windup": "conditional", "low_speed_action": "HOLD"}
    )
    assert c.kp == 50.0 and c.anti_windup is AntiWindup.CONDITIONAL
    assert c.low_speed_action is LowSpeedAction.HOLD
    with pytest.raises(ControlConfigError, match="anti_windup = 'sometimes' is not one of"):
        SlipControllerConfig.from_mapping({"anti_windup": "sometimes"})
    with pytest.raises(ControlConfigError, match=r"unknown controller parameter\(s\) \['kd'\]"):
        SlipControllerConfig.from_mapping({"kd": 1.0})


def test_array_layout_follows_the_names() -> None:
    c = SlipControllerConfig()
    arr = c.to_array()
    assert arr.shape == (N_PARAMS,)
    for name, i in P.items():
        assert arr[i] == float(getattr(c, name))
    assert np.all(np.isfinite(arr))

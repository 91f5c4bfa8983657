"""Slip reference by friction condition and the brake start logic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig_core.control import (
    PAPER_BRAKE_START_SPEED,
    BrakeTrigger,
    ControlConfigError,
    FrictionReference,
)
from rig_core.plant import FrictionCondition


def test_paper_references_and_switching() -> None:
    ref = FrictionReference(initial=FrictionCondition.WET)
    np.testing.assert_array_equal(ref.wheelset_references(), [0.2, 0.2])
    ref.apply(wheel=-1, condition=FrictionCondition.DRY)
    np.testing.assert_array_equal(ref.wheelset_references(), [0.1, 0.1])
    # One wet wheel of the rear wheelset: that wheelset keeps the smaller (dry) reference.
    ref.apply(wheel=3, condition=FrictionCondition.WET)
    np.testing.assert_array_equal(ref.wheelset_references(), [0.1, 0.1])
    ref.apply(wheel=2, condition=FrictionCondition.WET)
    np.testing.assert_array_equal(ref.wheelset_references(), [0.1, 0.2])
    ref.apply(wheel=0, condition=FrictionCondition.CUSTOM, override=0.15)
    ref.apply(wheel=1, condition=FrictionCondition.CUSTOM, override=0.15)
    np.testing.assert_array_equal(ref.wheelset_references(), [0.15, 0.2])
    assert ref.wheelset_reference_values == (0.15, 0.2)  # the 1 kHz path's cached floats
    assert ref.conditions[0] is FrictionCondition.CUSTOM


def test_reference_rejects_bad_values() -> None:
    with pytest.raises(ControlConfigError, match=r"slip_reference_wet = 1\.2 is out of range"):
        FrictionReference(wet=1.2)
    ref = FrictionReference()
    with pytest.raises(ControlConfigError, match="wheel = 4"):
        ref.apply(wheel=4, condition=0)
    with pytest.raises(ControlConfigError, match="condition = 7"):
        ref.apply(wheel=0, condition=7)
    with pytest.raises(ControlConfigError, match="override"):
        ref.apply(wheel=0, condition=0, override=-0.1)


def test_trigger_at_speed_band_and_crossing() -> None:
    vs = PAPER_BRAKE_START_SPEED
    trig = BrakeTrigger(start_speed=vs, tolerance=0.01)
    assert not trig.update(vs - 0.5)
    assert not trig.update(vs - 0.02)
    assert trig.update(vs - 0.005)  # inside the band
    # Crossing between two samples (run-down through the speed, never inside the band).
    trig = BrakeTrigger(start_speed=vs, tolerance=0.0)
    assert not trig.update(3.0)
    assert not trig.update(2.0)
    assert trig.update(1.0)
    # Command stop disarms the automatic start until rearmed.
    trig.command(False)
    assert not trig.update(vs)
    trig.rearm()
    assert trig.update(vs)


def test_trigger_disabled_and_command_only() -> None:
    trig = BrakeTrigger(start_speed=0.0)
    for v in np.linspace(0.0, 5.0, 50):
        assert not trig.update(float(v))
    trig.command(True)
    assert trig.update(math.nan)
    with pytest.raises(ControlConfigError, match=r"brake_start_speed = -1\.0"):
        BrakeTrigger(start_speed=-1.0)

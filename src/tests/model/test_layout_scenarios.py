"""State layout and scenario file."""

from __future__ import annotations

import numpy as np
import pytest

from rig_core.model import ParameterError, layout, list_scenarios, load_scenario
from rig_core.model.scenarios import parse_scenario
from rig_core.plant import FrictionCondition


def test_layout_indices_are_contiguous_and_generated():
    assert [e.index for e in layout.STATE] == list(range(layout.N_STATE))
    assert len(set(layout.STATE_INDEX)) == layout.N_STATE
    assert layout.INDEX_CONSTANTS["IDX_WHEELSET_FRONT_Y"] == layout.STATE_INDEX["wheelset_front.y"]
    pm = layout.position_map()
    free = pm[pm >= 0]
    assert sorted(free.tolist()) == list(range(layout.N_Q))
    # Table 2: car body x, roll, pitch and wheelset pitch constrained
    assert pm[layout.BODY_CAR, 0] == -1 and pm[layout.BODY_CAR, 3] == -1
    assert pm[layout.BODY_WS_FRONT, 4] == -1
    with pytest.raises(KeyError, match="unknown state name"):
        layout.index("nope")


def test_all_scenarios_load():
    names = list_scenarios()
    for required in (
        "braking",
        "static_equilibrium",
        "quasi_static_vertical",
        "quasi_static_lateral",
        "critical_speed_rundown",
        "lateral_850_both",
        "lateral_850_rear",
        "lateral_850_front",
        "validation_35_disturbed",
        "validation_54_6_undisturbed",
        "validation_67_disturbed",
    ):
        assert required in names
    for n in names:
        assert load_scenario(n).duration > 0


def test_braking_schedule():
    s = load_scenario("braking")
    assert s.initial_speed == pytest.approx(5.56 / 3.6, rel=1e-3)
    assert np.all(s.inputs_at(1.0).friction == FrictionCondition.WET)
    assert np.all(s.inputs_at(5.0).friction == FrictionCondition.DRY)
    assert s.inputs_at(0.1).brake_torque.tolist() == [0.0, 0.0]
    assert s.inputs_at(8.5).brake_torque.tolist() == [0.0, 0.0]
    assert s.inputs_at(2.0).brake_torque[0] > 0
    r = load_scenario("critical_speed_rundown")
    assert r.speed_at(1.0) == pytest.approx((67 - 3) / 3.6, rel=1e-3)
    f = load_scenario("lateral_850_front").inputs_at(1.0).external_force
    assert f is not None
    assert f[4, 1] == 850.0 and f[5, 1] == 0.0


def test_bad_scenario_messages():
    with pytest.raises(ParameterError, match="duration = -1"):
        parse_scenario("x", {"duration": -1, "speed": {"initial": 1.0}})
    with pytest.raises(ParameterError, match=r"forces\[0\]\.body"):
        parse_scenario(
            "x",
            {
                "duration": 1,
                "speed": {"initial": 1.0},
                "forces": [{"body": "moon", "start": 0, "duration": 1, "force": [0, 0, 0]}],
            },
        )
    with pytest.raises(ParameterError, match="unknown scenario"):
        load_scenario("nope")

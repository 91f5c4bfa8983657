"""Parameter file validation and the Table 1 similitude."""

from __future__ import annotations

import copy

import pytest

from rig_core.model import ParameterError, load_parameters
from rig_core.model.parameters import SCHEMA, default_parameter_path, parse_parameters, safe_load
from rig_core.model.similitude import Quantity, factor, to_full_scale, to_model


def _tree():
    return safe_load(default_parameter_path().read_text())


def test_default_file_loads_with_every_key_sourced(params):
    assert set(params.values) == set(SCHEMA)
    assert all(params.sources[k].strip() for k in SCHEMA)


def test_table1_factors():
    # Shrestha et al. 2020, Table 1, scale 1:4
    assert factor(Quantity.MASS) == 1 / 64
    assert factor(Quantity.FORCE) == 1 / 256
    assert factor(Quantity.TORQUE) == 1 / 1024
    assert factor(Quantity.STIFFNESS) == 1 / 64
    assert factor(Quantity.DAMPING) == 1 / 64
    assert factor(Quantity.INERTIA) == 1 / 1024
    assert factor(Quantity.LENGTH) == 1 / 4
    assert factor(Quantity.VELOCITY) == 1 / 4
    # consistency: stiffness = force / length, damping = force / velocity
    assert factor(Quantity.STIFFNESS) == factor(Quantity.FORCE) / factor(Quantity.LENGTH)
    assert factor(Quantity.DAMPING) == factor(Quantity.FORCE) / factor(Quantity.VELOCITY)
    assert to_full_scale(to_model(175e6, Quantity.STIFFNESS), Quantity.STIFFNESS) == 175e6


def test_full_scale_entries_are_converted(params):
    # primary vertical 175 MN/m full scale ([MB]) -> /64
    assert params.f("primary.kz") == pytest.approx(175e6 / 64)
    assert params.f("geometry.semi_wheelbase") == pytest.approx(1.829 / 2 / 4)
    assert params.f("primary.k_roll") == pytest.approx(5.5e4 / 1024)


def test_out_of_range_value_names_key_value_and_range():
    tree = _tree()
    tree["primary"]["kz"] = {"value": -5.0, "unit": "N/m", "source": "test"}
    with pytest.raises(ParameterError) as exc:
        parse_parameters(tree)
    msg = str(exc.value)
    assert "primary.kz" in msg and "-5.0" in msg and "[1000, 1e+08]" in msg


def test_unknown_missing_and_unsourced_keys_fail():
    t1 = _tree()
    t1["primary"]["kq"] = {"value": 1.0, "unit": "-", "source": "x"}
    with pytest.raises(ParameterError, match=r"unknown parameter key.*primary\.kq"):
        parse_parameters(t1)
    t2 = _tree()
    del t2["drive"]["kp"]
    with pytest.raises(ParameterError, match=r"missing parameter key.*drive\.kp"):
        parse_parameters(t2)
    t3 = copy.deepcopy(_tree())
    t3["gravity"]["source"] = ""
    with pytest.raises(ParameterError, match=r"gravity.*source"):
        parse_parameters(t3)


def test_bad_file_path_and_replace(params, tmp_path):
    with pytest.raises(ParameterError, match="cannot read"):
        load_parameters(tmp_path / "none.yaml")
    assert params.replace(primary__kz=2e6).f("primary.kz") == 2e6
    with pytest.raises(ParameterError, match=r"primary\.kz"):
        params.replace(primary__kz=1e12)

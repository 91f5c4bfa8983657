"""First checks of the contact kernel's conventions (signs, symmetry, equilibrium)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig_core.contact import ContactModel, WheelsetState
from rig_core.contact import kernels as kn

V = 1.54
R_ROLLER = 0.200


@pytest.fixture(scope="module")
def model1() -> ContactModel:
    return ContactModel.from_config(n_points=1)


def _static_z(model: ContactModel, load: float) -> float:
    i = round(-model.y_min / model.dy)
    ch = model.geom[0, kn.G_CH, i]
    gam = model.geom[0, kn.G_GAMMA, i]
    return -((load / ch) ** (2.0 / 3.0)) / math.cos(gam)


def test_braking_signs(model1: ContactModel) -> None:
    z = _static_z(model1, 370.0)
    r0 = model1.config.wheel_radius
    ws = WheelsetState(z=z, spin=0.9 * V / r0)  # wheel slower than roller: braking, nu_x = 0.1
    res = model1.evaluate(side="left", wheelset=ws, roller_omega=V / R_ROLLER, friction_set="dry")
    p = res.points[0]
    assert p.active
    assert p.normal_force == pytest.approx(370.0, rel=1e-3)
    assert p.creepage_longitudinal == pytest.approx(0.1, rel=1e-9)
    assert p.creep_force_longitudinal < 0.0  # opposes creepage
    assert res.load[kn.L_MY] > 0.0  # roller drives the braked wheel up to speed
    assert res.roller_torque < 0.0  # and is slowed down by it
    assert res.roller_torque == pytest.approx(R_ROLLER * res.load[kn.L_FX])
    assert res.load[kn.L_MY] == pytest.approx(-r0 * res.load[kn.L_FX])


def test_left_right_mirror(model1: ContactModel) -> None:
    z = _static_z(model1, 370.0)
    ws = WheelsetState(y=0.002, z=z, yaw=0.001, vy=0.01, spin=0.95 * V / 0.115, yaw_rate=0.02)
    wsm = WheelsetState(y=-0.002, z=z, yaw=-0.001, vy=-0.01, spin=0.95 * V / 0.115, yaw_rate=-0.02)
    om = V / R_ROLLER
    left = model1.evaluate(side="left", wheelset=ws, roller_omega=om, friction_set="dry")
    right = model1.evaluate(side="right", wheelset=wsm, roller_omega=om, friction_set="dry")
    mirror = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    np.testing.assert_allclose(right.load, mirror * left.load, rtol=1e-12, atol=1e-9)
    assert right.roller_torque == pytest.approx(left.roller_torque, rel=1e-12)

"""Hertz contact: closed form for circles, an independent SciPy solution, roller effect."""

from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from rig_core.contact.hertz import (
    elliptic_ke,
    hertz_coefficients,
    plane_strain_modulus,
    wheel_roller_curvatures,
)

E, NU = 2.1e11, 0.28
E_STAR = plane_strain_modulus(E, NU, E, NU)


def test_plane_strain_modulus_equal_steels() -> None:
    assert pytest.approx(E / (2.0 * (1.0 - NU**2)), rel=1e-14) == E_STAR


@pytest.mark.parametrize("m", [0.0, 1e-6, 0.1, 0.5, 0.9, 0.999])
def test_elliptic_integrals_match_scipy(m: float) -> None:
    k, e = elliptic_ke(m)
    assert k == pytest.approx(float(ellipk(m)), rel=1e-13)
    assert e == pytest.approx(float(ellipe(m)), rel=1e-13)


@pytest.mark.parametrize("radius", [0.02, 0.075, 0.5])
@pytest.mark.parametrize("load", [10.0, 370.0, 5000.0])
def test_circular_closed_form(radius: float, load: float) -> None:
    # sphere of radius R on a plane: A = B = 1/(2R), a = (3 N R / (4 E*))^(1/3), delta = a^2/R
    hc = hertz_coefficients(a_rel=0.5 / radius, b_rel=0.5 / radius, e_star=E_STAR)
    a_exp = (3.0 * load * radius / (4.0 * E_STAR)) ** (1.0 / 3.0)
    a, b = hc.semi_axes(load)
    assert a == pytest.approx(a_exp, rel=1e-12)
    assert b == pytest.approx(a_exp, rel=1e-12)
    delta = (load / hc.c_h) ** (2.0 / 3.0)
    assert delta == pytest.approx(a_exp**2 / radius, rel=1e-12)


def _scipy_hertz(a_rel: float, b_rel: float, load: float) -> tuple[float, float, float]:
    """Independent reference: Johnson (1985) eqs. 4.39 with SciPy's elliptic integrals."""
    lo, hi = sorted((a_rel, b_rel))

    def f(k: float) -> float:
        m = 1.0 - k * k
        kk, ee = ellipk(m), ellipe(m)
        return (ee / k**2 - kk) / (kk - ee) - hi / lo

    k = brentq(f, 1e-4, 1.0 - 1e-9, xtol=1e-15)
    m = 1.0 - k * k
    kk, ee = ellipk(m), ellipe(m)
    c_long = (3.0 * load * (kk - ee) / (2.0 * math.pi * E_STAR * lo * m)) ** (1.0 / 3.0)
    delta = lo * m * c_long**2 * kk / (kk - ee)
    if a_rel <= b_rel:
        return c_long, k * c_long, delta
    return k * c_long, c_long, delta


@pytest.mark.parametrize(
    ("a_rel", "b_rel"), [(4.35, 6.67), (6.85, 6.67), (6.85, 30.0), (30.0, 2.0)]
)
def test_elliptic_matches_independent_solution(a_rel: float, b_rel: float) -> None:
    load = 370.0
    hc = hertz_coefficients(a_rel=a_rel, b_rel=b_rel, e_star=E_STAR)
    a, b = hc.semi_axes(load)
    a_ref, b_ref, d_ref = _scipy_hertz(a_rel, b_rel, load)
    assert a == pytest.approx(a_ref, rel=1e-6)
    assert b == pytest.approx(b_ref, rel=1e-6)
    assert hc.c_h * d_ref**1.5 == pytest.approx(load, rel=1e-5)


def test_roller_curvature_shortens_patch() -> None:
    # wheel r = 0.115 m on a 75 mm crown; on a rail the rolling-direction curvature of the
    # counter body is 0, on the 0.2 m roller it adds 1/(2 R_r).
    args = {
        "wheel_radius": 0.115,
        "contact_angle": 0.05,
        "wheel_profile_curvature": 0.0,
        "roller_profile_curvature": 1.0 / 0.075,
    }
    a_rail, b_rel = wheel_roller_curvatures(roller_radius=0.0, **args)
    a_roll, b_rel2 = wheel_roller_curvatures(roller_radius=0.2, **args)
    assert b_rel2 == b_rel
    assert a_roll / a_rail == pytest.approx(1.0 + 0.115 / 0.2, rel=1e-12)
    load = 370.0
    on_rail = hertz_coefficients(a_rel=a_rail, b_rel=b_rel, e_star=E_STAR).semi_axes(load)
    on_roller = hertz_coefficients(a_rel=a_roll, b_rel=b_rel, e_star=E_STAR).semi_axes(load)
    ref_rail = _scipy_hertz(a_rail, b_rel, load)
    ref_roller = _scipy_hertz(a_roll, b_rel, load)
    ratio = on_roller[0] / on_rail[0]
    assert ratio == pytest.approx(ref_roller[0] / ref_rail[0], rel=1e-6)
    assert 0.7 < ratio < 0.85  # about 23 % shorter on this rig (R_r/R_w = 1.74)
    # the patch area (and with it G a b C_ij) shrinks; the ellipse turns towards the lateral
    assert on_roller[0] * on_roller[1] < on_rail[0] * on_rail[1]
    assert on_roller[0] / on_roller[1] < on_rail[0] / on_rail[1]

"""FASTSIM reference: linear theory at small creep, saturation at large creep."""

from __future__ import annotations

import pytest

from rig_core.contact.fastsim import fastsim
from rig_core.contact.kalker import kalker_coefficients_checked

G = 8.2e10
Q = 370.0
MU = 0.3


@pytest.mark.parametrize(("a", "b"), [(0.56e-3, 0.60e-3), (0.3e-3, 0.9e-3), (0.9e-3, 0.3e-3)])
def test_linear_limit(a: float, b: float) -> None:
    c11, c22, c23 = kalker_coefficients_checked(a_over_b=a / b, nu=0.28)
    fx, fy, _ = fastsim(1e-7, 0.0, 0.0, Q, a, b, c11, c22, c23, G, MU, 200, 200)
    assert fx == pytest.approx(-G * a * b * c11 * 1e-7, rel=1e-2)
    assert fy == 0.0
    fx, fy, _ = fastsim(0.0, 1e-7, 0.0, Q, a, b, c11, c22, c23, G, MU, 200, 200)
    assert fy == pytest.approx(-G * a * b * c22 * 1e-7, rel=1e-2)
    fx, fy, _ = fastsim(0.0, 0.0, 1e-5, Q, a, b, c11, c22, c23, G, MU, 200, 200)
    assert fy == pytest.approx(-G * (a * b) ** 1.5 * c23 * 1e-5, rel=1e-2)


def test_saturation() -> None:
    a, b = 0.56e-3, 0.6e-3
    c11, c22, c23 = kalker_coefficients_checked(a_over_b=a / b, nu=0.28)
    fx, _, _ = fastsim(1.0, 0.0, 0.0, Q, a, b, c11, c22, c23, G, MU, 200, 200)
    assert -fx == pytest.approx(MU * Q, rel=1e-2)

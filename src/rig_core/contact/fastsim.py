"""FASTSIM, Kalker's simplified theory of rolling contact, as an independent reference.

J. J. Kalker, "A fast algorithm for the simplified theory of rolling contact", Vehicle System
Dynamics 11 (1982) 1-13. The contact ellipse (semi-axes a along the rolling direction x, b
lateral) is cut into ``n_y`` strips; along each strip the tangential traction grows from the
leading edge x = +a(y) as the material moves backwards through the patch,

    p(x - dx) = p(x) - (rigid slip / L) dx,   rigid slip: (nu_x - phi y, nu_y + phi x),

with the flexibilities L1 = 8a/(3 G C11), L2 = 8a/(3 G C22), L3 = pi a sqrt(a/b)/(4 G C23),
and is limited to mu times the parabolic pressure 2Q/(pi a b) (1 - x^2/a^2 - y^2/b^2). The
tractions act on the wheel and oppose the creepage (same convention as the Polach kernel),
so that at small creepage F_x = -G a b C11 nu_x and F_y = -G a b C22 nu_y - G (ab)^1.5 C23 phi.
Midpoint rule in y, uniform steps in x per strip (our own implementation).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def fastsim(
    nu_x: float,
    nu_y: float,
    phi: float,
    q: float,
    a: float,
    b: float,
    c11: float,
    c22: float,
    c23: float,
    g_mod: float,
    mu: float,
    n_x: int,
    n_y: int,
) -> tuple[float, float, float]:
    """(F_x, F_y, M_z) [N, N, N m] on the wheel by FASTSIM with n_x x n_y elements."""
    l1 = 8.0 * a / (3.0 * g_mod * c11)
    l2 = 8.0 * a / (3.0 * g_mod * c22)
    l3 = math.pi * a * math.sqrt(a / b) / (4.0 * g_mod * c23)
    p0 = 2.0 * q / (math.pi * a * b)
    dyy = 2.0 * b / n_y
    fx = 0.0
    fy = 0.0
    mz = 0.0
    for j in range(n_y):
        y = -b + (j + 0.5) * dyy
        ay = a * math.sqrt(max(1.0 - (y / b) ** 2, 0.0))
        dx = 2.0 * ay / n_x
        px = 0.0
        py = 0.0
        for i in range(n_x):
            x = ay - (i + 1) * dx  # trailing end of the element
            xm = x + 0.5 * dx
            px -= (nu_x / l1 - phi * y / l3) * dx
            py -= (nu_y / l2 + phi * xm / l3) * dx
            bound = mu * p0 * max(1.0 - (x / a) ** 2 - (y / b) ** 2, 0.0)
            pt = math.sqrt(px * px + py * py)
            if pt > bound and pt > 0.0:
                px *= bound / pt
                py *= bound / pt
            # element traction taken at its trailing end; integrate with weight dx dy
            fx += px * dx * dyy
            fy += py * dx * dyy
            mz += (xm * py - y * px) * dx * dyy
    return fx, fy, mz

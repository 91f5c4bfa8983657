"""Kalker's linear creep coefficients C11, C22, C23 for elliptical Hertzian contacts.

Source: J. J. Kalker, *Three-dimensional elastic bodies in rolling contact*, Kluwer 1990,
Table E.3 (the coefficients of the linear theory of rolling contact). The 19 distinct rows
(a/b = 0.1 ... 1.0 and b/a = 0.1 ... 1.0, the row a/b = 1 being shared) and the three Poisson
ratios 0, 0.25, 0.5 are transcribed from the table as reproduced in the public code of
CONTACT (E. Vollebregt, repository eve70a/CONTACT, file ``src/m_hertz.f90``, subroutine
``linrol``). Our own implementation follows the same interpolation scheme described there:

* linear interpolation in g = min(a/b, b/a) within the table range 0.1 <= g <= 1,
* quadratic (Lagrange) interpolation in nu on the reciprocals 1/C,
* Kalker's asymptotic expressions for g < 0.1 (slender ellipses).

One older revision of that file has C23(a/b = 0.8, nu = 0.25) = 1.15; the current revision has
1.25, which is also what the smooth trend of the column requires (1.03, 1.14, -, 1.36, 1.47);
we use 1.25.

Here ``a`` is the semi-axis in the rolling direction and ``b`` the lateral one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Poisson ratios of the table columns.
KALKER_NU = np.array([0.0, 0.25, 0.5])
#: g values of the table rows (g = a/b for a <= b, g = b/a for a > b).
KALKER_G = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])

# KALKER_TABLE[case, row, coefficient, nu]: case 0 a <= b (row g = a/b), case 1 a > b
# (row g = b/a); coefficient 0 = C11, 1 = C22, 2 = C23; nu index as KALKER_NU.
KALKER_TABLE = np.array(
    [
        [  # a/b = 0.1 ... 1.0
            [[2.51, 3.31, 4.85], [2.51, 2.52, 2.53], [0.334, 0.473, 0.731]],
            [[2.59, 3.37, 4.81], [2.59, 2.63, 2.66], [0.483, 0.603, 0.809]],
            [[2.68, 3.44, 4.80], [2.68, 2.75, 2.81], [0.607, 0.715, 0.889]],
            [[2.78, 3.53, 4.82], [2.78, 2.88, 2.98], [0.720, 0.823, 0.977]],
            [[2.88, 3.62, 4.83], [2.88, 3.01, 3.14], [0.827, 0.929, 1.07]],
            [[2.98, 3.72, 4.91], [2.98, 3.14, 3.31], [0.930, 1.03, 1.18]],
            [[3.09, 3.81, 4.97], [3.09, 3.28, 3.48], [1.03, 1.14, 1.29]],
            [[3.19, 3.91, 5.05], [3.19, 3.41, 3.65], [1.13, 1.25, 1.40]],
            [[3.29, 4.01, 5.12], [3.29, 3.54, 3.82], [1.23, 1.36, 1.51]],
            [[3.40, 4.12, 5.20], [3.40, 3.67, 3.98], [1.33, 1.47, 1.63]],
        ],
        [  # b/a = 0.1 ... 1.0, i.e. a/b = 10, 5, 3.33, 2.5, 2, 1.67, 1.43, 1.25, 1.11, 1
            [[10.7, 11.7, 12.9], [10.7, 12.8, 16.0], [12.2, 14.6, 18.0]],
            [[6.96, 7.78, 8.82], [6.96, 8.14, 9.79], [5.72, 6.63, 7.89]],
            [[5.57, 6.34, 7.34], [5.57, 6.40, 7.51], [3.79, 4.32, 5.01]],
            [[4.84, 5.57, 6.57], [4.84, 5.48, 6.31], [2.88, 3.24, 3.70]],
            [[4.37, 5.10, 6.11], [4.37, 4.90, 5.56], [2.35, 2.62, 2.96]],
            [[4.06, 4.78, 5.80], [4.06, 4.50, 5.04], [2.01, 2.23, 2.50]],
            [[3.82, 4.54, 5.58], [3.82, 4.21, 4.67], [1.76, 1.95, 2.18]],
            [[3.65, 4.36, 5.42], [3.65, 3.99, 4.39], [1.58, 1.75, 1.94]],
            [[3.51, 4.22, 5.30], [3.51, 3.81, 4.16], [1.44, 1.59, 1.77]],
            [[3.40, 4.12, 5.20], [3.40, 3.67, 3.98], [1.33, 1.47, 1.63]],
        ],
    ],
    dtype=np.float64,
)


@njit(cache=True)
def _nu_interp(c0: float, c25: float, c50: float, nu: float) -> float:
    """Quadratic Lagrange interpolation of 1/C through nu = 0, 0.25, 0.5."""
    inv = (
        8.0 * (nu - 0.25) * (nu - 0.5) / c0
        - 16.0 * nu * (nu - 0.5) / c25
        + 8.0 * nu * (nu - 0.25) / c50
    )
    return 1.0 / inv


@njit(cache=True)
def kalker_coefficients(
    a_over_b: float, nu: float, table: np.ndarray
) -> tuple[float, float, float]:
    """Kalker's C11, C22, C23 for semi-axis ratio a/b (a rolling direction) and Poisson ratio nu.

    ``table`` is :data:`KALKER_TABLE`. Valid for a/b > 0 and 0 <= nu <= 0.5 (not checked here;
    see :func:`kalker_coefficients_checked`).
    """
    pi = math.pi
    if a_over_b <= 1.0:
        g = a_over_b
        case = 0
    else:
        g = 1.0 / a_over_b
        case = 1
    if g < 0.1:
        # Kalker's asymptotes for slender ellipses (Kalker 1990, appendix E).
        if case == 0:
            c11 = pi * pi / (4.0 * (1.0 - nu))
            c22 = pi * pi / 4.0
            c23 = pi * math.sqrt(g) / (3.0 * (1.0 - nu)) * (1.0 + nu * (math.log(16.0 / g) - 5.0))
        else:
            al = math.log(16.0 / (g * g))
            c11 = 2.0 * pi / ((al - 2.0 * nu) * g) * (1.0 + (3.0 - math.log(4.0)) / (al - 2.0 * nu))
            den = (1.0 - nu) * al + 2.0 * nu
            c22 = 2.0 * pi / g * (1.0 + (1.0 - nu) * (3.0 - math.log(4.0)) / den) / den
            c23 = 2.0 * pi / (3.0 * g**1.5 * ((1.0 - nu) * al - 2.0 + 4.0 * nu))
        return c11, c22, c23
    x = (g - 0.1) * 10.0  # 0 .. 9
    i0 = math.floor(x)
    i0 = min(max(i0, 0), 8)
    t = x - i0
    out0 = 0.0
    out1 = 0.0
    out2 = 0.0
    for k in range(3):
        cv0 = (1.0 - t) * table[case, i0, k, 0] + t * table[case, i0 + 1, k, 0]
        cv1 = (1.0 - t) * table[case, i0, k, 1] + t * table[case, i0 + 1, k, 1]
        cv2 = (1.0 - t) * table[case, i0, k, 2] + t * table[case, i0 + 1, k, 2]
        c = _nu_interp(cv0, cv1, cv2, nu)
        if k == 0:
            out0 = c
        elif k == 1:
            out1 = c
        else:
            out2 = c
    return out0, out1, out2


def kalker_coefficients_checked(*, a_over_b: float, nu: float) -> tuple[float, float, float]:
    """Validated Python entry point of :func:`kalker_coefficients`.

    Args:
        a_over_b: semi-axis ratio a/b (a in the rolling direction), > 0.
        nu: Poisson ratio, 0 <= nu <= 0.5.

    Returns:
        (C11, C22, C23), dimensionless.
    """
    if not (math.isfinite(a_over_b) and a_over_b > 0.0):
        raise ValueError(f"a_over_b must be finite and > 0, got {a_over_b!r}")
    if not (0.0 <= nu <= 0.5):
        raise ValueError(f"nu must be in [0, 0.5], got {nu!r}")
    c11, c22, c23 = kalker_coefficients(float(a_over_b), float(nu), KALKER_TABLE)
    return float(c11), float(c22), float(c23)

"""Hertz normal contact of two elastic bodies with elliptical contact (build-time code).

Formulas: K. L. Johnson, *Contact Mechanics*, Cambridge 1985, section 4.2 (eqs. 4.36-4.40 in
the 1985 printing). The gap between the undeformed surfaces near the contact point is
h = A x^2 + B y^2 with A, B the relative curvatures (half the sums of the principal curvatures
of both bodies, convex positive). With the long semi-axis c_l along the direction of the
smaller of A, B, the short one c_s, k = c_s/c_l, e^2 = 1 - k^2 and K(e), E(e) the complete
elliptic integrals of the first and second kind:

    B'/A' = ((1/k)^2 E - K) / (K - E)           (A' <= B' the sorted curvatures)
    c_l^3 = 3 N (K - E) / (2 pi E* A' e^2)
    delta = A' e^2 c_l^2 K / (K - E)              (approach of distant points)

so c_l = alpha N^(1/3), delta = beta N^(2/3) and N = C_H delta^(3/2), C_H = beta^(-3/2).
E* is the plane-strain modulus of the pair, 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2.

The wheel-roller specifics (curvature of the roller in the rolling direction) enter through A;
see :func:`wheel_roller_curvatures`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def elliptic_ke(m: float) -> tuple[float, float]:
    """Complete elliptic integrals K(m), E(m) of parameter m = e^2 (0 <= m < 1) by the AGM.

    Abramowitz & Stegun 17.6: K = pi/(2 M(1, sqrt(1-m))), E = K (1 - sum 2^(n-1) c_n^2).
    """
    if not (0.0 <= m < 1.0):
        raise ValueError(f"elliptic parameter m must be in [0, 1), got {m!r}")
    a = 1.0
    b = math.sqrt(1.0 - m)
    c = math.sqrt(m)
    s = 0.5 * c * c
    p = 1.0
    for _ in range(40):
        if abs(c) < 1e-17:
            break
        an = 0.5 * (a + b)
        bn = math.sqrt(a * b)
        c = 0.5 * (a - b)
        a, b = an, bn
        p *= 2.0
        s += 0.5 * p * c * c
    k_int = math.pi / (2.0 * a)
    return k_int, k_int * (1.0 - s)


def _k_minus_e_over_m(m: float) -> tuple[float, float, float]:
    """(K, E, (K - E)/m), the last computed without cancellation for small m."""
    if m < 1e-4:
        # Series: K = pi/2 (1 + m/4 + 9m^2/64 + ...), E = pi/2 (1 - m/4 - 3m^2/64 - ...)
        k_int = 0.5 * math.pi * (1.0 + m / 4.0 + 9.0 * m * m / 64.0)
        e_int = 0.5 * math.pi * (1.0 - m / 4.0 - 3.0 * m * m / 64.0)
        return k_int, e_int, 0.5 * math.pi * (0.5 + 12.0 * m / 64.0)
    k_int, e_int = elliptic_ke(m)
    return k_int, e_int, (k_int - e_int) / m


def _curvature_ratio(k: float) -> float:
    """B'/A' as a function of k = c_s/c_l in (0, 1]."""
    m = 1.0 - k * k
    if m < 1e-4:
        # Series of ((1/k^2) E - K)/(K - E) about m = 0 to second order in K and E
        return (1.0 + 1.125 * m) / (1.0 + 0.375 * m)
    k_int, e_int = elliptic_ke(m)
    return (e_int / (k * k) - k_int) / (k_int - e_int)


@dataclass(frozen=True, slots=True)
class HertzCoefficients:
    """Load-independent Hertz coefficients of one contact.

    Attributes:
        c_h: N = c_h * delta**1.5 [N/m^1.5].
        a_coef: semi-axis in the rolling direction a = a_coef * N**(1/3) [m/N^(1/3)].
        b_coef: lateral semi-axis b = b_coef * N**(1/3) [m/N^(1/3)].
    """

    c_h: float
    a_coef: float
    b_coef: float

    def semi_axes(self, normal_force: float) -> tuple[float, float]:
        """(a, b) [m] at normal force [N]."""
        n3 = normal_force ** (1.0 / 3.0)
        return self.a_coef * n3, self.b_coef * n3

    def normal_force(self, penetration: float) -> float:
        """Hertz normal force [N] at penetration [m] (0 when separated)."""
        return self.c_h * max(penetration, 0.0) ** 1.5


def plane_strain_modulus(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """E* of the pair [Pa]: 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2."""
    return 1.0 / ((1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2)


def hertz_coefficients(*, a_rel: float, b_rel: float, e_star: float) -> HertzCoefficients:
    """Hertz coefficients from the relative curvatures.

    Args:
        a_rel: relative curvature A in the rolling direction (x) [1/m], > 0.
        b_rel: relative curvature B in the lateral direction (y) [1/m], > 0.
        e_star: plane-strain modulus E* of the pair [Pa], > 0.
    """
    for name, val in (("a_rel", a_rel), ("b_rel", b_rel), ("e_star", e_star)):
        if not (math.isfinite(val) and val > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {val!r}")
    a_small = min(a_rel, b_rel)
    ratio = max(a_rel, b_rel) / a_small
    if ratio - 1.0 < 1e-12:
        k = 1.0
    else:
        # bisection on k in (0, 1]: the curvature ratio decreases monotonically in k
        lo, hi = 1e-6, 1.0
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if _curvature_ratio(mid) > ratio:
                lo = mid
            else:
                hi = mid
        k = 0.5 * (lo + hi)
    m = 1.0 - k * k
    k_int, _e_int, kme_over_m = _k_minus_e_over_m(m)
    # c_l^3 = 3 N (K - E) / (2 pi E* A' e^2) = 3 N kme_over_m / (2 pi E* A')
    alpha = (3.0 * kme_over_m / (2.0 * math.pi * e_star * a_small)) ** (1.0 / 3.0)
    # delta = A' e^2 c_l^2 K/(K - E) = A' alpha^2 K / kme_over_m * N^(2/3)
    beta = a_small * alpha * alpha * k_int / kme_over_m
    c_h = beta ** (-1.5)
    long_ax, short_ax = alpha, k * alpha
    if a_rel <= b_rel:  # smaller curvature in x: long axis along x
        return HertzCoefficients(c_h=c_h, a_coef=long_ax, b_coef=short_ax)
    return HertzCoefficients(c_h=c_h, a_coef=short_ax, b_coef=long_ax)


def wheel_roller_curvatures(
    *,
    wheel_radius: float,
    roller_radius: float,
    contact_angle: float,
    wheel_profile_curvature: float,
    roller_profile_curvature: float,
) -> tuple[float, float]:
    """Relative curvatures (A, B) [1/m] of a wheel on a roller at one contact point.

    Rolling direction: both bodies are surfaces of revolution about lateral axes; at a contact
    point with contact angle delta the normal curvature along x is cos(delta)/r (Meusnier), so
    A = cos(delta)/(2 r_wheel) + cos(delta)/(2 r_roller) (on a rail the second term is 0).
    Lateral direction: B = (k_wheel + k_roller)/2 with the profile curvatures measured in the
    contact normal plane, convex positive (a concave wheel flange root has k_wheel < 0).
    """
    c = math.cos(contact_angle)
    a_rel = 0.5 * c / wheel_radius + (0.5 * c / roller_radius if roller_radius > 0.0 else 0.0)
    b_rel = 0.5 * (wheel_profile_curvature + roller_profile_curvature)
    return a_rel, b_rel

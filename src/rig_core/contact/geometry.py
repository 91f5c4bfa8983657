"""Wheel-roller contact geometry lookup tables (build-time code, NumPy).

First version: a conical tread only (one point), replaced by the profile search below.
"""

from __future__ import annotations

import math

import numpy as np

from rig_core.contact import kernels as kn
from rig_core.contact.hertz import hertz_coefficients, plane_strain_modulus, wheel_roller_curvatures
from rig_core.contact.kalker import kalker_coefficients_checked
from rig_core.contact.model import ContactConfig
from rig_core.plant import MAX_POINTS_PER_WHEEL, FloatArray


def _fill_point(
    geom: FloatArray,
    p: int,
    i: int,
    *,
    gap: float,
    yw: float,
    yprof: float,
    r: float,
    gamma: float,
    rr: float,
    k_wheel: float,
    k_roller: float,
    cfg: ContactConfig,
) -> None:
    e_star = plane_strain_modulus(
        cfg.youngs_modulus, cfg.poisson_ratio, cfg.youngs_modulus, cfg.poisson_ratio
    )
    a_rel, b_rel = wheel_roller_curvatures(
        wheel_radius=r,
        roller_radius=rr,
        contact_angle=gamma,
        wheel_profile_curvature=k_wheel,
        roller_profile_curvature=k_roller,
    )
    b_rel = max(b_rel, 1e-3 * a_rel)  # near-conformal guard
    hc = hertz_coefficients(a_rel=a_rel, b_rel=b_rel, e_star=e_star)
    c11, c22, c23 = kalker_coefficients_checked(
        a_over_b=hc.a_coef / hc.b_coef, nu=cfg.poisson_ratio
    )
    geom[p, kn.G_VALID, i] = 1.0
    geom[p, kn.G_GAP, i] = gap
    geom[p, kn.G_YW, i] = yw
    geom[p, kn.G_YPROF, i] = yprof
    geom[p, kn.G_RW, i] = r
    geom[p, kn.G_GAMMA, i] = gamma
    geom[p, kn.G_RR, i] = rr
    geom[p, kn.G_CH, i] = hc.c_h
    geom[p, kn.G_AC, i] = hc.a_coef
    geom[p, kn.G_BC, i] = hc.b_coef
    geom[p, kn.G_C11, i] = c11
    geom[p, kn.G_C22, i] = c22
    geom[p, kn.G_C23, i] = c23


def build_geometry_table(cfg: ContactConfig, *, n_points: int) -> tuple[FloatArray, float, float]:
    """Geometry table of the left wheel: (geom[3, N_GEOM, n_y], y_min, dy)."""
    n_y = cfg.table_n_y
    ys = np.linspace(cfg.table_y_min, cfg.table_y_max, n_y)
    dy = float(ys[1] - ys[0])
    geom = np.zeros((MAX_POINTS_PER_WHEEL, kn.N_GEOM, n_y))
    lam = float(cfg.profile.get("tread_slope", 0.05))
    gamma = math.atan(lam)
    for i, y in enumerate(ys):
        _fill_point(
            geom,
            0,
            i,
            gap=-lam * y,
            yw=cfg.contact_half_distance - y,
            yprof=y,
            r=cfg.wheel_radius + lam * y,
            gamma=gamma,
            rr=cfg.roller_radius,
            k_wheel=0.0,
            k_roller=1.0 / cfg.roller_crown_radius,
            cfg=cfg,
        )
    return geom, float(ys[0]), dy

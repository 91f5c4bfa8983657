"""Contact geometry: symmetry, flange contact position, conicity of the tables."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rig_core.contact import ContactModel, WheelsetState, load_contact_config
from rig_core.contact import kernels as kn
from rig_core.contact.geometry import (
    TRACK_DU_MAX,
    equivalent_conicity,
    geometry_from_config,
    rolling_radius_difference,
)
from rig_core.contact.profiles import ZONE_TREAD

CFG = load_contact_config()
GEO = geometry_from_config(CFG)

# The worn profile of the 2026-12-13 calibration (docs/validation.md), fixed here: with it the
# zone rule of the old multi-point table moved the flange point between rows while in contact.
WORN_PROFILE = {
    "tread_slope": 0.0287,
    "tread_radius": 0.2259,
    "root_radius": 0.0065,
    "root_u": 0.004653,
}
WORN_CFG = dataclasses.replace(
    CFG, profile={**CFG.profile, **WORN_PROFILE}, roller_crown_radius=0.130
)


@pytest.fixture(scope="module")
def m1() -> ContactModel:
    return ContactModel.from_config(config=CFG, n_points=1)


@pytest.fixture(scope="module")
def m3() -> ContactModel:
    return ContactModel.from_config(config=CFG, n_points=3)


def test_centred_contact_at_tape_circle() -> None:
    c = GEO.contact_points(0.0, n_points=1)[0]
    assert c is not None
    assert c.gap == pytest.approx(0.0, abs=1e-9)
    assert c.u == pytest.approx(0.0, abs=2e-6)
    assert c.rolling_radius == pytest.approx(CFG.wheel_radius, abs=1e-8)
    assert c.contact_angle == pytest.approx(math.atan(GEO.wheel.tread_slope), abs=1e-4)
    assert c.roller_radius == pytest.approx(CFG.roller_radius, abs=1e-9)
    assert c.y_wheel == pytest.approx(CFG.contact_half_distance, abs=2e-6)


@pytest.mark.parametrize("n_points", [1, 3])
def test_centred_wheelset_gives_symmetric_contacts(n_points: int, m1, m3) -> None:
    m = m1 if n_points == 1 else m3
    i = round(-m.y_min / m.dy)
    z = -((370.0 / m.geom[0, kn.G_CH, i]) ** (2.0 / 3.0)) / math.cos(m.geom[0, kn.G_GAMMA, i])
    ws = WheelsetState(z=z, spin=1.54 / 0.115)
    om = 1.54 / 0.2
    left = m.evaluate(side="left", wheelset=ws, roller_omega=om, friction_set="dry")
    right = m.evaluate(side="right", wheelset=ws, roller_omega=om, friction_set="dry")
    # same normal force, rolling radius, angle; lateral force and yaw/roll moments mirrored
    np.testing.assert_allclose(left.contacts[:, kn.CF_N], right.contacts[:, kn.CF_N], rtol=1e-12)
    np.testing.assert_allclose(left.contacts[:, kn.CF_RW], right.contacts[:, kn.CF_RW], rtol=1e-12)
    total = left.load + right.load
    assert total[kn.L_FY] == pytest.approx(0.0, abs=1e-9)
    assert total[kn.L_MX] == pytest.approx(0.0, abs=1e-9)
    assert total[kn.L_MZ] == pytest.approx(0.0, abs=1e-9)
    c = left.contacts[0]
    assert c[kn.CF_N] == pytest.approx(370.0, rel=1e-9)
    fz_expected = 2.0 * (
        c[kn.CF_N] * math.cos(c[kn.CF_GAMMA]) + c[kn.CF_FY] * math.sin(c[kn.CF_GAMMA])
    )
    assert total[kn.L_FZ] == pytest.approx(fz_expected, rel=1e-12)


def _brute_force_gaps(y: float) -> tuple[float, float, float]:
    """Independent check: min vertical gap over tread and flange side, by sampling the WHEEL
    profile and interpolating the roller surface (the table samples the roller instead); plus
    the contact angle at the flange-side minimum."""
    w = GEO.wheel
    u = np.linspace(-0.009, w.u_tip, 200001)
    h, dh, _ = w.evaluate(u)
    s_roller = u + GEO.s_nominal - y  # roller offset below each wheel point
    s_grid = np.linspace(-GEO.roller.face_end, GEO.roller.face_end, 400001)
    d_grid, _, _ = GEO.roller.by_offset(s_grid)
    d = np.interp(s_roller, s_grid, d_grid, left=np.inf, right=np.inf)
    d0 = GEO.roller.by_offset(np.array([GEO.s_nominal]))[0][0]
    gap = (d - d0) - h
    tread = u < w.root_u
    k = int(np.argmin(np.where(tread, np.inf, gap)))
    return float(np.min(gap[tread])), float(gap[k]), math.atan(float(dh[k]))


# Flange-side contact must begin below the paper's 3.5 mm front displacement under 850 N
# (Sec. 3.3; the flange is what bounds it) and leave the tread to the small amplitudes of the
# linear hunting analysis (conicity quoted at 1 mm).
FLANGE_CONTACT_RANGE = (0.001, 0.0035)


def test_flange_contact_appears_at_expected_displacement(m1) -> None:
    # expected: where the independent brute-force flange-side gap falls below the tread gap
    ys = np.arange(0.0005, 0.0040, 0.00002)
    diff = np.array([np.subtract(*_brute_force_gaps(float(y))[:2]) for y in ys])
    k = int(np.argmax(diff > 0.0))
    assert k > 0
    y_exp = ys[k - 1] + (ys[k] - ys[k - 1]) * (-diff[k - 1]) / (diff[k] - diff[k - 1])
    # table, single point: the point leaves the tread zone when the flange takes over
    yprof = m1.geom[0, kn.G_YPROF]
    grid = m1.y_min + m1.dy * np.arange(m1.geom.shape[2])
    on_flange = (yprof >= GEO.wheel.root_u) & (grid > 0)
    y_tab = grid[np.argmax(on_flange)]
    assert abs(y_tab - y_exp) <= m1.dy + 1e-6
    assert FLANGE_CONTACT_RANGE[0] < y_exp < FLANGE_CONTACT_RANGE[1]
    # the contact angle jumps from the tread to the flange-side point of the brute force
    i = int(np.argmax(on_flange))
    assert m1.geom[0, kn.G_GAMMA, i - 1] < 0.15
    gam_flange = _brute_force_gaps(float(grid[i]))[2]
    assert gam_flange > 0.3
    assert m1.geom[0, kn.G_GAMMA, i] == pytest.approx(gam_flange, abs=0.01)


def test_multi_point_two_point_contact_near_flange(m3) -> None:
    # at the flange-contact displacement both the tread and the flange-side row exist,
    # and their gaps are equal there (two-point contact)
    grid = m3.y_min + m3.dy * np.arange(m3.geom.shape[2])
    both = (m3.geom[0, kn.G_VALID] > 0.5) & (m3.geom[1, kn.G_VALID] > 0.5)
    dgap = m3.geom[1, kn.G_GAP] - m3.geom[0, kn.G_GAP]
    k = np.nonzero(both[:-1] & (dgap[:-1] > 0) & (dgap[1:] <= 0))[0]
    assert len(k) == 1
    assert FLANGE_CONTACT_RANGE[0] < grid[k[0]] < FLANGE_CONTACT_RANGE[1]
    # no tread point on the flange side of the profile, and row 0 is on the tread while centred
    i0 = round(-m3.y_min / m3.dy)
    assert GEO.wheel.zone(np.array([m3.geom[0, kn.G_YPROF, i0]]))[0] == ZONE_TREAD


def _assert_no_point_appears_or_vanishes_in_contact(m: ContactModel) -> None:
    # rigid wheelset resting on its lowest point: every row that changes validity between
    # neighbouring nodes must be separated (gap above the minimum) there
    g = np.where(m.geom[:, kn.G_VALID] > 0.5, m.geom[:, kn.G_GAP], np.inf)
    gmin = g.min(axis=0)
    for p in range(3):
        v = m.geom[p, kn.G_VALID] > 0.5
        for i in np.nonzero(v[:-1] != v[1:])[0]:
            j = i if v[i] else i + 1
            assert g[p, j] - gmin[j] > 5e-6, (p, i)


def _assert_rows_continuous(m: ContactModel) -> None:
    # Envelope theorem: a point that continues between two nodes has d gap/dy = -tan(gamma).
    # For tan(gamma) monotonic over the step, the trapezoid rule misses by at most half the
    # step times its change; a row that switches to another point breaks this by far.
    tg = np.tan(m.geom[:, kn.G_GAMMA])
    gap = m.geom[:, kn.G_GAP]
    for p in range(3):
        v = m.geom[p, kn.G_VALID] > 0.5
        for i in np.nonzero(v[:-1] & v[1:])[0]:
            pred = -0.5 * m.dy * (tg[p, i] + tg[p, i + 1])
            bound = 0.5 * m.dy * abs(tg[p, i + 1] - tg[p, i]) + 1e-8
            assert abs(gap[p, i + 1] - gap[p, i] - pred) <= bound, (p, i)


def test_no_point_appears_or_vanishes_in_contact(m3) -> None:
    _assert_no_point_appears_or_vanishes_in_contact(m3)


def test_multi_point_rows_follow_each_point(m3) -> None:
    _assert_rows_continuous(m3)


def test_worn_profile_flange_point_keeps_its_row() -> None:
    """The old failure: on the calibrated worn profile the single contact slides from the wide
    flange root onto the flank (y about 3.2 - 3.6 mm); it must stay in one row."""
    m = ContactModel.from_config(config=WORN_CFG, n_points=3)
    _assert_no_point_appears_or_vanishes_in_contact(m)
    _assert_rows_continuous(m)
    geo = geometry_from_config(WORN_CFG)
    grid = m.y_min + m.dy * np.arange(m.geom.shape[2])
    i = int(np.argmin(np.abs(grid - 0.005)))
    # at 5 mm the only point is on the flange flank or tip, in the row it took on the root
    p = int(np.argmax(m.geom[:, kn.G_VALID, i]))
    assert m.geom[:, kn.G_VALID, i].sum() == 1.0
    assert m.geom[p, kn.G_YPROF, i] > geo.wheel.u_root_end
    v = m.geom[p, kn.G_VALID] > 0.5
    k = i
    while v[k - 1]:
        k -= 1
    assert m.geom[p, kn.G_YPROF, k] < geo.wheel.u_root_end  # the row began on the root side


def _direct_radius(y: float) -> float:
    c = GEO.contact_points(y, n_points=1)[0]
    assert c is not None
    return c.rolling_radius


def _jump_in_interval(m, y: float) -> float:
    """|r jump| if the single contact jumps to another point within the table interval of y."""
    i = math.floor((y - m.y_min) / m.dy)
    y0 = m.y_min + i * m.dy
    a, b = (GEO.contact_points(yy, n_points=1)[0] for yy in (y0, y0 + m.dy))
    assert a is not None and b is not None
    return abs(b.rolling_radius - a.rolling_radius) if abs(b.u - a.u) > TRACK_DU_MAX else 0.0


def test_conicity_from_tables_matches_direct_computation(m1) -> None:
    n = 64
    t = (np.arange(n) + 0.5) * (2.0 * math.pi / n)
    for amp in (0.0005, 0.001, 0.002, 0.003):
        lam_tab = equivalent_conicity(m1.geom, m1.y_min, m1.dy, amp, n_phase=n)
        ys = amp * np.sin(t)
        dr = np.array([_direct_radius(y) - _direct_radius(-y) for y in ys])
        lam_dir = float(np.sum(0.5 * dr * np.sin(t)) * (2 * math.pi / n) / (math.pi * amp))
        # Where the contact jumps (tread -> flange root) the table interpolates linearly over
        # the one 50 um interval that holds the jump, while the direct search steps: a phase
        # sample in that interval may be off by up to the jump height J. Its weight in the
        # harmonic sum is |sin t| / (n A) (half of dr, times 2 pi / n, over pi A).
        jump_bound = sum(
            (_jump_in_interval(m1, y) + _jump_in_interval(m1, -y)) * abs(math.sin(x)) / (n * amp)
            for x, y in zip(t, ys, strict=True)
        )
        assert abs(lam_tab - lam_dir) <= 2e-3 * abs(lam_dir) + jump_bound, amp
    # small-amplitude conicity of the hollow-worn tread: R_t/(R_t - R_c) times the cone slope
    w = GEO.wheel
    lam0 = equivalent_conicity(m1.geom, m1.y_min, m1.dy, 0.0002)
    expected = w.tread_slope * w.tread_radius / (w.tread_radius - CFG.roller_crown_radius)
    assert lam0 == pytest.approx(expected, rel=0.03)


def test_cone_limit_rolling_radius_difference(m1) -> None:
    dr = rolling_radius_difference(m1.geom, m1.y_min, m1.dy, 0.0)
    assert dr == 0.0

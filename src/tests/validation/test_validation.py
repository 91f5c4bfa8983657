"""Validation rows against the paper (real-time variant, shortened run-down) and linear checks.

Tolerances (issue 9): critical speed 2 km/h, lateral displacements 0.3 mm, adhesion 0.02,
stable/hunting outcomes exactly. Rows the calibrated model cannot reach are marked
``xfail(strict=True)`` with the reason (they run, and the test fails if they start passing
unnoticed); see docs/validation.md.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rig_core.validation import ValidationReport, run_validation
from rig_core.validation import runs as vr
from rig_core.validation.linear import linear_stability, make_linear_model, mode_at
from rig_core.validation.report import (
    ADHESION_TOL,
    CRITICAL_SPEED_TOL_KMH,
    LATERAL_TOL_MM,
    PAPER_CRITICAL_SPEED_KMH,
    Row,
    numeric_row,
    outcome_row,
)


@pytest.fixture(scope="module")
def report() -> ValidationReport:
    return run_validation(variants=("realtime",), quick=True)


def _row(rep: ValidationReport, target: str) -> Row:
    (r,) = [r for r in rep.rows if r.target == target]
    return r


@pytest.mark.parametrize(
    "target",
    [
        "stable_35_undisturbed",
        "stable_35_disturbed",
        "stable_54_6_undisturbed",
        "hunting_54_6_disturbed",
        "hunting_67_undisturbed",
        "onset_67_undisturbed",
        "lateral_850_max_front",
        "braking_slip_minus_ref_wet",
        "braking_slip_minus_ref_dry",
        "braking_adhesion_wet",
        "braking_adhesion_dry",
    ],
)
def test_row_passes(report: ValidationReport, target: str) -> None:
    r = _row(report, target)
    assert r.passed, r


def test_critical_speed_rundown(report: ValidationReport) -> None:
    r = _row(report, "critical_speed_rundown")
    assert isinstance(r.model, float) and abs(r.model - 31.0) <= CRITICAL_SPEED_TOL_KMH


def test_full_variant_critical_speed_rundown() -> None:
    """The full model's run-down row (3 s of CPU): [P] Sec. 5.1 gives 33 km/h for its SBTR."""
    sc = vr.rundown_scenario()
    tr = vr.run(sc, variant="full")
    v, amplitude = vr.critical_speed(tr)
    assert tr.healthy, tr.fault
    assert abs(v - PAPER_CRITICAL_SPEED_KMH["full"]) <= CRITICAL_SPEED_TOL_KMH, (v, amplitude)


def test_rundown_shows_hysteresis(report: ValidationReport) -> None:
    """Subcritical hunting: the limit cycle survives far below the linear critical speed."""
    r = _row(report, "critical_speed_rundown")
    v_lin = report.linear["realtime"].critical_speed * 3.6
    assert isinstance(r.model, float) and r.model <= v_lin - 15.0


@pytest.mark.xfail(
    strict=True,
    reason=(
        "850 N exceeds a wheelset's creep-force capacity, so a pushed rear wheelset rides on "
        "its flange at about 59 degrees (3.5 mm in cases 'rear' and 'both', real-time and full "
        "alike), where the roller's spin creep pushes it outwards; 2.5 mm would need about "
        "200 N of inward creep at the flange. Paper 2.5 mm, see docs/validation.md"
    ),
)
def test_lateral_rear(report: ValidationReport) -> None:
    r = _row(report, "lateral_850_max_rear")
    assert isinstance(r.model, float) and abs(r.model - 2.5) <= LATERAL_TOL_MM


def test_tolerances_are_the_issue_ones(report: ValidationReport) -> None:
    tol = {r.target: r.tolerance for r in report.rows}
    assert tol["critical_speed_rundown"] == 2.0
    assert tol["lateral_850_max_front"] == tol["lateral_850_max_rear"] == 0.3
    assert tol["braking_adhesion_wet"] == tol["braking_adhesion_dry"] == ADHESION_TOL == 0.02
    assert all(r.tolerance is None for r in report.rows if r.unit == "outcome")


def test_report_text_and_json(report: ValidationReport) -> None:
    text = report.to_text()
    assert "braking_adhesion_dry" in text and ("PASS" in text) and ("FAIL" in text)
    js = json.loads(json.dumps(report.to_json()))
    assert len(js["rows"]) == len(report.rows) == 13
    assert js["passed"] is report.passed is False
    assert js["linear_stability"]["realtime"]["critical_speed_kmh"] > 0


def test_row_logic() -> None:
    assert numeric_row("x", "realtime", 3.5, 3.79, 0.3, "mm").passed
    assert not numeric_row("x", "realtime", 3.5, 3.81, 0.3, "mm").passed
    assert not numeric_row("x", "realtime", 3.5, math.nan, 0.3, "mm").passed
    assert outcome_row("x", "realtime", "stable", "stable").passed
    assert not outcome_row("x", "realtime", "stable", "unsettled").passed


def test_critical_speed_detector_on_synthetic_trace() -> None:
    """A 3 mm, 5 Hz cycle that dies at t = 8 s of a ramp 67 - 3 t km/h -> 43 km/h."""
    t = np.arange(0.0, 12.0, 1e-3)
    amp = np.where(t < 8.0, 3e-3, 3e-3 * np.exp(-5.0 * (t - 8.0)))
    y = amp * np.sin(2 * np.pi * 5.0 * t)
    tr = vr.Trace(time=t, y_front=y, y_rear=y, speed=(67.0 - 3.0 * t) / 3.6, healthy=True, fault="")
    v, a = vr.critical_speed(tr)
    # envelope half value 1.5 mm reached 0.139 s after 8 s, plus half the window (0.25 s);
    # |y| crests come every 0.1 s (half period), i.e. every 0.3 km/h of the ramp
    assert a == pytest.approx(3.0, abs=0.01)
    assert v == pytest.approx(67.0 - 3.0 * (8.0 + math.log(2) / 5.0 + 0.25), abs=0.3)


# ---------------------------------------------------------------- linear stability cross-checks
@pytest.fixture(scope="module")
def linear() -> object:
    return linear_stability(variant="realtime", speeds_kmh=(40, 55, 70))


def test_linear_critical_speed_between_paper_runs(linear: object) -> None:
    """The paper's constant-speed runs: stable at 54.6 km/h undisturbed, self-excited at 67."""
    v = linear.critical_speed * 3.6  # type: ignore[attr-defined]
    assert 54.6 < v < 67.0


def test_linear_growth_predicts_onset(linear: object) -> None:
    """Growth rate at 67 km/h predicts the nonlinear run's onset from a 1 um imperfection."""
    m = make_linear_model(params=None, variant="realtime")
    sigma = mode_at(m, 67.0 / 3.6).real
    assert sigma > 0.0
    t_lin = math.log(vr.HUNT_MM * 1e-3 / vr.IMPERFECTION) / sigma
    tr = vr.run(
        vr.validation_scenario("validation_67_undisturbed", duration=9.0),
        variant="realtime",
        initial_lateral=vr.IMPERFECTION,
    )
    t_nl = vr.onset_time(tr)
    # the initial offset first projects onto all modes, so allow +-30 %
    assert t_nl == pytest.approx(t_lin, rel=0.3)


def test_hunting_frequency_near_klingel(linear: object) -> None:
    """At the critical speed the hunting frequency lies between the rigid-bogie and the
    free-wheelset kinematic (Klingel) frequencies, near the latter (stiff bogie yaw restraint
    to the car body, soft warp)."""
    ls = linear
    f, fw, fb = (
        ls.critical_frequency,
        ls.klingel_wheelset_frequency,  # type: ignore[attr-defined]
        ls.klingel_bogie_frequency,
    )  # type: ignore[attr-defined]
    assert fb < f < 1.3 * fw

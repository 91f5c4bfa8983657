"""Kalker coefficients against the rows of Kalker's table E.3."""

from __future__ import annotations

import numpy as np
import pytest

from rig_core.contact.kalker import (
    KALKER_G,
    KALKER_NU,
    KALKER_TABLE,
    kalker_coefficients,
    kalker_coefficients_checked,
)

# A few rows typed in independently from Kalker (1990) Table E.3 as quoted in the physics notes:
# (a/b, nu) -> (C11, C22, C23)
NOTES_ROWS = {
    (0.1, 0.0): (2.51, 2.51, 0.334),
    (0.5, 0.25): (3.62, 3.01, 0.929),
    (1.0, 0.5): (5.20, 3.98, 1.63),
    (2.0, 0.25): (5.10, 4.90, 2.62),
    (10.0, 0.5): (12.9, 16.0, 18.0),
}


def test_table_has_19_distinct_rows() -> None:
    rows = {round(g, 6) for g in KALKER_G} | {round(1.0 / g, 6) for g in KALKER_G}
    assert len(rows) == 19
    np.testing.assert_array_equal(KALKER_TABLE[0, -1], KALKER_TABLE[1, -1])  # a/b = 1 shared


@pytest.mark.parametrize("case", [0, 1])
@pytest.mark.parametrize("row", range(10))
@pytest.mark.parametrize("inu", range(3))
def test_reproduces_every_row(case: int, row: int, inu: int) -> None:
    g = KALKER_G[row]
    aob = g if case == 0 else 1.0 / g
    c = kalker_coefficients(aob, KALKER_NU[inu], KALKER_TABLE)
    np.testing.assert_allclose(c, KALKER_TABLE[case, row, :, inu], rtol=1e-12)


@pytest.mark.parametrize(("key", "expected"), list(NOTES_ROWS.items()))
def test_matches_rows_quoted_in_notes(key: tuple[float, float], expected: tuple) -> None:
    aob, nu = key
    np.testing.assert_allclose(
        kalker_coefficients_checked(a_over_b=aob, nu=nu), expected, rtol=1e-9
    )


def test_linear_in_g_between_rows() -> None:
    c_lo = np.array(kalker_coefficients(0.3, 0.25, KALKER_TABLE))
    c_hi = np.array(kalker_coefficients(0.4, 0.25, KALKER_TABLE))
    c_mid = np.array(kalker_coefficients(0.35, 0.25, KALKER_TABLE))
    np.testing.assert_allclose(c_mid, 0.5 * (c_lo + c_hi), rtol=1e-12)


def test_nu_interpolation_on_reciprocals() -> None:
    # between the columns the reciprocal 1/C follows the Lagrange parabola through 0, .25, .5
    nu = 0.28
    c = np.array(kalker_coefficients(1.0, nu, KALKER_TABLE))
    inv = 1.0 / KALKER_TABLE[0, -1]  # [coef, nu]
    coeffs = [np.polyfit(KALKER_NU, inv[k], 2) for k in range(3)]
    expected = np.array([1.0 / np.polyval(p, nu) for p in coeffs])
    np.testing.assert_allclose(c, expected, rtol=1e-12)
    assert np.all(c > KALKER_TABLE[0, -1, :, 1]) and np.all(c < KALKER_TABLE[0, -1, :, 2])


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.5])
def test_asymptotes_join_table_for_slender_ellipses(nu: float) -> None:
    # Kalker's asymptotic formulas below g = 0.1 agree with the g = 0.1 rows to a few percent
    for aob in (0.0999, 1.0 / 0.0999):
        c_asym = np.array(kalker_coefficients(aob, nu, KALKER_TABLE))
        c_tab = np.array(kalker_coefficients(0.1 if aob < 1 else 10.0, nu, KALKER_TABLE))
        np.testing.assert_allclose(c_asym, c_tab, rtol=0.12)


def test_checked_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="a_over_b"):
        kalker_coefficients_checked(a_over_b=-1.0, nu=0.3)
    with pytest.raises(ValueError, match="nu"):
        kalker_coefficients_checked(a_over_b=1.0, nu=0.6)

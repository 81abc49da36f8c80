"""NACA 0012 table against its sources' key values, symmetry, and the Mach correction."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from autorot.sim6dof.airfoil import CompressibilityModel, _parse_table, load_naca0012

FOIL = load_naca0012()
FOIL_M0 = load_naca0012(CompressibilityModel(enabled=False))


def coeffs(alpha_deg, mach=0.0, foil=FOIL):
    cl, cd = foil.coefficients(np.radians(alpha_deg), mach)
    return cl, cd


def test_lift_slope_at_m0():
    # key M = 0 value (spec B.2, after Sheldahl & Klimas SAND80-2114 / NACA TN-3361): dcl/da ~ 6.0 /rad;
    # least-squares slope over the linear range 0..8 deg; 2 % covers the reconstruction's rounding
    a = np.arange(0.0, 8.01, 1.0)
    cl, _ = coeffs(a)
    slope = np.polyfit(np.radians(a), cl, 1)[0]
    assert slope == pytest.approx(6.0, rel=0.02)


def test_maximum_lift_and_its_angle():
    # key value: cl_max ~ 1.33 at 13 deg (abrupt leading-edge stall of NACA 0012 near Re 2e6)
    a = np.arange(0.0, 30.01, 0.5)
    cl, _ = coeffs(a)
    assert float(cl.max()) == pytest.approx(1.33, abs=0.01)
    assert float(a[np.argmax(cl)]) == pytest.approx(13.0, abs=0.5)


def test_minimum_drag_and_flat_plate_drag():
    # key values: cd0 ~ 0.008; cd(90 deg) ~ 2.0 (NACA TN-3361)
    _, cd = coeffs(np.array([0.0, 90.0, -90.0]))
    assert cd[0] == pytest.approx(0.008, abs=0.0005)
    assert cd[1] == pytest.approx(2.0, abs=0.05)
    assert cd[2] == cd[1]


def test_reverse_flow_lift():
    # key value: |cl| ~ 0.78 near +-172 deg (flow from the trailing edge)
    cl, _ = coeffs(np.array([172.0, -172.0]))
    assert abs(cl[0]) == pytest.approx(0.78, abs=0.03)
    assert cl[0] == -cl[1]
    assert cl[0] < 0.0  # alpha = 180 - 8 deg: the section is at -8 deg to the reversed flow


@given(st.floats(-720.0, 720.0), st.floats(0.0, 0.95))
def test_symmetry_and_periodicity(a, m):
    cl_p, cd_p = coeffs(a, m)
    cl_n, cd_n = coeffs(-a, m)
    assert cl_n == pytest.approx(-cl_p, abs=1e-12)
    assert cd_n == pytest.approx(cd_p, abs=1e-12)
    cl_w, cd_w = coeffs(a + 360.0, m)
    assert cl_w == pytest.approx(cl_p, abs=1e-9)
    assert cd_w == pytest.approx(cd_p, abs=1e-9)
    assert np.isfinite(cl_p) and cd_p > 0.0


def test_continuous_in_alpha():
    # the interpolant is continuous; the largest step on a 0.01 deg grid is the stall drop 13 -> 14 deg
    a = np.arange(-180.0, 180.0, 0.01)
    for m in (0.0, 0.4, 0.7):
        cl, cd = coeffs(a, m)
        assert np.max(np.abs(np.diff(cl))) < 0.004
        assert np.max(np.abs(np.diff(cd))) < 0.002


def test_prandtl_glauert_on_attached_slope():
    # attached flow (|alpha| <= 15 deg, below cl_max(M)): cl(M) = cl(0) / sqrt(1 - M^2)
    for m in (0.3, 0.5):
        cl0, _ = coeffs(np.array([2.0, 4.0]), 0.0)
        cl, _ = coeffs(np.array([2.0, 4.0]), m)
        np.testing.assert_allclose(cl, cl0 / math.sqrt(1 - m * m), rtol=1e-12)
    # fully separated flow is not scaled
    cl0, _ = coeffs(np.array([40.0, 90.0, 130.0]), 0.0)
    cl, _ = coeffs(np.array([40.0, 90.0, 130.0]), 0.6)
    np.testing.assert_allclose(cl, cl0, atol=1e-12)


def test_lift_bounded_by_clmax_of_mach():
    a = np.arange(0.0, 15.01, 0.25)
    comp = CompressibilityModel()
    for m in (0.5, 0.6, 0.7, 0.8):
        cl, _ = coeffs(a, m)
        clmax = np.interp(m, comp.clmax_mach, comp.clmax_values)
        assert float(cl.max()) <= clmax + 1e-12


def test_drag_divergence():
    # no wave drag below M_dd(alpha) = 0.74 - 0.86 |alpha|; 12.5 (M - M_dd)^3 above (Prouty 1986)
    _, cd_lo = coeffs(0.0, 0.70)
    _, cd_0 = coeffs(0.0, 0.0)
    assert cd_lo == cd_0
    _, cd_hi = coeffs(0.0, 0.84)
    assert cd_hi - cd_0 == pytest.approx(12.5 * 0.1**3, rel=1e-9)


def test_disabled_compressibility_ignores_mach():
    cl1, cd1 = coeffs(np.array([3.0, 20.0]), 0.8, FOIL_M0)
    cl0, cd0 = coeffs(np.array([3.0, 20.0]), 0.0, FOIL_M0)
    np.testing.assert_array_equal(cl1, cl0)
    np.testing.assert_array_equal(cd1, cd0)


def test_table_header_cites_its_sources():
    from importlib import resources

    text = (resources.files("autorot.sim6dof") / "data" / "naca0012.csv").read_text()
    assert "SAND80-2114" in text and "TN-3361" in text and "RECONSTRUCTION" in text


def test_malformed_tables_are_rejected():
    good = "# autorot-airfoil/1\nalpha_deg,cl,cd\n0,0,0.01\n90,0,2\n180,0,0.02\n"
    assert _parse_table(good, "t", CompressibilityModel(), 0.5).cl.shape == (361,)
    with pytest.raises(ValueError, match="format tag"):
        _parse_table(good.replace("autorot-airfoil/1", "x"), "t", CompressibilityModel(), 0.5)
    with pytest.raises(ValueError, match="multiple"):
        _parse_table(good.replace("90,0,2", "90.3,0,2"), "t", CompressibilityModel(), 0.5)
    with pytest.raises(ValueError, match="0 to 180"):
        _parse_table(good.replace("180,0,0.02", "170,0,0.02"), "t", CompressibilityModel(), 0.5)
    with pytest.raises(ValueError, match="cl = 0"):
        _parse_table(good.replace("180,0,0.02", "180,0.1,0.02"), "t", CompressibilityModel(), 0.5)

"""Pitt-Peters dynamic inflow and the empirical vortex-ring inflow on their own."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from autorot.sim6dof.inflow import (
    PP_MASS,
    induced_velocity_ratio,
    inflow_derivative,
    lt_inverse,
    lt_matrix,
    mass_flow,
    momentum_ratio,
    quasi_steady_inflow,
)

RHO = 1.225
R = 8.53
AREA = math.pi * R * R
T_HOVER = 44130.0  # N, the S-58 weight
NU_H = math.sqrt(T_HOVER / (2 * RHO * AREA))

# spec model.md sec. 3: f_I = nu/nu_h; rows descent w/nu_h (-1, 0, 1, 1.5, 2, 3), columns u/nu_h (0, .5, 1, 2, 3)
F_TABLE = np.array(
    [
        [0.618, 0.597, 0.544, 0.409, 0.306],
        [1.000, 0.940, 0.786, 0.486, 0.331],
        [1.618, 1.465, 1.000, 0.484, 0.325],
        [1.728, 1.503, 0.831, 0.442, 0.310],
        [1.000, 0.735, 0.574, 0.389, 0.290],
        [0.382, 0.374, 0.353, 0.297, 0.246],
    ]
)
DESCENT = np.array([-1.0, 0.0, 1.0, 1.5, 2.0, 3.0])
EDGEWISE = np.array([0.0, 0.5, 1.0, 2.0, 3.0])


def test_empirical_inflow_reproduces_the_spec_table():
    f = induced_velocity_ratio(-DESCENT[:, None], EDGEWISE[None, :], blend=False)
    np.testing.assert_allclose(f, F_TABLE, atol=1e-3)
    # with the blend: the same away from the blend band; (w, u) = (2, 0) lies on the ellipse
    fb = induced_velocity_ratio(-DESCENT[:, None], EDGEWISE[None, :], blend=True)
    np.testing.assert_allclose(fb, F_TABLE, atol=1.5e-3)


def test_momentum_root_selection_matches_the_quartic(rng):
    for _ in range(300):
        vc, vx = rng.uniform(-4, 3), rng.uniform(0, 3)
        if (2 * vc + 3) ** 2 + vx**2 < 1.05:  # inside (or at the edge of) the vortex-ring ellipse
            continue
        roots = np.roots([1.0, 2 * vc, vc * vc + vx * vx, 0.0, -1.0])
        pos = np.sort(roots[(np.abs(roots.imag) < 1e-9) & (roots.real > 0)].real)
        expect = pos[-1] if vc >= -1.5 else pos[0]
        assert momentum_ratio(vc, vx) == pytest.approx(expect, rel=1e-9, abs=1e-12)


@given(st.floats(-8.0, 8.0), st.floats(0.0, 8.0))
def test_empirical_inflow_is_finite_and_positive(vc, vx):
    f = float(induced_velocity_ratio(vc, vx))
    assert math.isfinite(f) and f > 0.0


def integrate_inflow(v, thrust, vx, vc, kappa, vrs, moments=(0.0, 0.0), t_end=20.0, dt=2e-3):
    forcing = np.array([thrust, moments[0], moments[1]])
    for _ in range(round(t_end / dt)):

        def f(w):
            v1, vm, chi = mass_flow(w[0], thrust, vx, vc, RHO, AREA, kappa, vrs, 0.5)
            return inflow_derivative(w, forcing, v1, vm, chi, RHO, AREA, R)

        k1 = f(v)
        k2 = f(v + 0.5 * dt * k1)
        k3 = f(v + 0.5 * dt * k2)
        k4 = f(v + dt * k3)
        v = v + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return v


@pytest.mark.parametrize("vrs", [False, True])
def test_hover_steady_state_is_momentum_theory(vrs):
    # Pitt-Peters in hover: steady v0 = sqrt(T / (2 rho A)) (momentum theory), with or without the VRS
    # mass flow (kappa = 1: the empirical inflow is momentum theory at vc = vx = 0)
    v = integrate_inflow(np.array([2.0, 0.5, -0.5]), T_HOVER, 0.0, 0.0, 1.0, vrs)
    assert v[0] == pytest.approx(NU_H, rel=1e-9)
    np.testing.assert_allclose(v[1:], 0.0, atol=1e-9)


def test_hover_with_induced_power_factor():
    v = integrate_inflow(np.array([5.0, 0.0, 0.0]), T_HOVER, 0.0, 0.0, 1.15, True)
    assert v[0] == pytest.approx(1.15 * NU_H, rel=1e-9)  # model.md eq 9: nu = kappa nu_h f_I


@pytest.mark.parametrize("vrs", [False, True])
@pytest.mark.parametrize("vx", [10.0, 20.0, 40.0])
def test_forward_flight_quasi_steady_longitudinal_gradient(vx, vrs):
    # quasi-steady Pitt-Peters (spec B.3): lambda_c = (15 pi / 32) tan(chi/2) lambda_0 with no moments
    v = integrate_inflow(np.array([NU_H, 0.0, 0.0]), T_HOVER, vx, -1.0, 1.0, vrs)
    _, _, chi = mass_flow(v[0], T_HOVER, vx, -1.0, RHO, AREA, 1.0, vrs, 0.5)
    assert v[2] / v[0] == pytest.approx(15 * math.pi / 32 * math.tan(chi / 2), rel=1e-8)
    assert v[1] == pytest.approx(0.0, abs=1e-10)
    # and the mean inflow equals momentum theory in forward flight (Glauert): v0 = T / (2 rho A V_T)
    vt = math.hypot(vx, -1.0 + v[0])
    assert v[0] == pytest.approx(T_HOVER / (2 * RHO * AREA * vt), rel=1e-8)


def test_l_matrix_is_regular_for_every_wake_skew():
    # with the published sign of L13 (inflow.py docstring) det(Lt) = 2 cos(chi)/(1 + cos(chi)) * ... > 0
    for chi in np.linspace(0.0, math.pi / 2, 91):
        lt = lt_matrix(chi)
        assert np.linalg.det(lt) > 0.1
        np.testing.assert_allclose(lt_inverse(chi), np.linalg.inv(lt), rtol=1e-12, atol=1e-12)
    # the spec's transcription (L13 = +L31) would be singular at chi = 77.7 deg: document why we differ
    chi_s = 2 * math.atan(1 / math.sqrt(1 + (15 * math.pi / 64) ** 2))
    lt = lt_matrix(chi_s)
    lt[0, 2] = -lt[0, 2]
    assert abs(np.linalg.det(lt)) < 1e-12


def test_steady_state_is_l_times_forcing():
    forcing = np.array([T_HOVER, 3000.0 / R, -2000.0 / R])
    v1, vm, chi = 12.0, 15.0, 1.2
    v = quasi_steady_inflow(forcing, v1, vm, chi, RHO, AREA)
    np.testing.assert_allclose(inflow_derivative(v, forcing, v1, vm, chi, RHO, AREA, R), 0.0, atol=1e-10)
    # more lift on the advancing side -> more inflow there; more lift aft -> more inflow aft
    assert v[1] > 0


def test_hover_time_constant():
    # linearised hover: dv0/dt = (T/(rho A) - 2 v0^2)/(R M11) -> time constant R M11 / (4 v0)
    eps = 1e-4

    def f0(v0):
        v = np.array([v0, 0.0, 0.0])
        v1, vm, chi = mass_flow(v0, T_HOVER, 0.0, 0.0, RHO, AREA, 1.0, False, 0.5)
        return inflow_derivative(v, np.array([T_HOVER, 0.0, 0.0]), v1, vm, chi, RHO, AREA, R)[0]

    rate = -(f0(NU_H + eps) - f0(NU_H - eps)) / (2 * eps)
    assert 1.0 / rate == pytest.approx(R * PP_MASS[0] / (4 * NU_H), rel=1e-6)


def test_vortex_ring_steady_state_follows_the_empirical_curve():
    # axial descent at 1.5 nu_h, deep in the vortex ring: with the correction (spec B.4) the steady
    # inflow is kappa nu_h f_I(-1.5, 0) = 1.728 nu_h (model.md table) instead of momentum theory
    v = integrate_inflow(np.array([NU_H, 0.0, 0.0]), T_HOVER, 0.0, -1.5 * NU_H, 1.0, True, t_end=40.0)
    assert v[0] / NU_H == pytest.approx(1.728, abs=2e-3)


@given(st.floats(-30.0, 30.0), st.floats(-1e5, 1e5), st.floats(0.0, 80.0), st.floats(-40.0, 40.0), st.booleans())
def test_mass_flow_has_no_singularity(v0, thrust, vx, vc, vrs):
    # spec B.4: no singularity at V_T -> 0 (zero thrust, zero flow, vortex ring, windmill)
    v1, vm, chi = mass_flow(v0, thrust, vx, vc, RHO, AREA, 1.15, vrs, 0.5)
    assert math.isfinite(v1) and math.isfinite(vm) and 0.0 <= chi <= math.pi / 2
    assert v1 >= 0.5 and vm >= v1
    d = inflow_derivative(np.array([v0, 1.0, -1.0]), np.array([thrust, 100.0, -100.0]), v1, vm, chi, RHO, AREA, R)
    assert np.all(np.isfinite(d))

"""Tests of the ADRC building blocks (spec tracking_and_sixdof.md part A; Han 2009, IEEE TIE 56(3)).

Every check is either an exact property of Han's construction (equal forms, dead-beat arrival, oddness,
continuity), or compared with an independent oracle (linear-systems theory: observer transfer functions,
the continuous-time closed loop by matrix exponential), with the tolerance derived in the test. None depends
on our tuning of the 6-DOF tracker.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.linalg import expm

from autorot.tracking.adrc import (
    HAN_ESO_ALPHA,
    PAPER_CHANNELS,
    TABLE3_NLSEF,
    TABLE4_ESO_TD,
    TABLE4_REFERENCE_TD_SPEED,
    TABLE5_INNER_LOOP,
    ADRCChannel,
    ADRCError,
    ESOIndex,
    TD3Index,
    TrackingDifferentiator,
    bandwidth_feedback_gains,
    eso_step,
    fal,
    fhan,
    fhan_book,
    leso_gains,
    nlsef,
    paper_adrc_channel,
    td2_step,
    td3_outputs,
    td3_step,
)

EPS = np.finfo(float).eps

pytestmark = pytest.mark.usefixtures("strict_numpy")


# ----------------------------------------------------------------------------------------------------------
# fhan: the two forms, exact properties
# ----------------------------------------------------------------------------------------------------------


def _fhan_condition(x1, x2, r, h):
    """Scale of rounding differences between two exact-arithmetic-equal fhan formulas.

    In the linear zone fhan = −(x1 + 2 h x2)/h², so a relative perturbation eps of the inputs moves it by
    eps (|x1|/h² + 2|x2|/h) = eps r (|x1|/(r h²) + 2|x2|/(r h)); outside it fhan = ∓r exactly. Any two
    algebraically equal forms can therefore differ by ~eps · r · κ with κ below, and by no less.
    """
    return r * (1.0 + np.abs(x1) / (r * h * h) + 2.0 * np.abs(x2) / (r * h))


# 1e-12 relative to fhan's scale r·κ: ~4500 eps, ample for the ~20 rounded operations of each form (the
# observed maximum over 4e6 random points is ~1.5 eps); on unit-scale states it is 1e-12 absolute.
FHAN_RTOL = 1e-12


def test_fhan_forms_agree_on_dense_grid():
    # grid in units of the linear zone (x1 ~ d = r h², x2 ~ r h) to hit both branches and their borders
    r = np.array([0.5, 1.0, 100.0, 1000.0])[:, None, None, None]
    h = np.array([1e-3, 1e-2, 0.1])[None, :, None, None]
    xi = np.linspace(-5.0, 5.0, 81)
    x1 = xi[None, None, :, None] * r * h * h
    x2 = xi[None, None, None, :] * r * h
    f_han, f_book = fhan(x1, x2, r, h), fhan_book(x1, x2, r, h)
    assert f_han.shape == (4, 3, 81, 81)
    np.testing.assert_array_less(np.abs(f_han - f_book), FHAN_RTOL * _fhan_condition(x1, x2, r, h))
    assert np.any(np.abs(f_han) < 0.99 * r) and np.any(np.abs(f_han) == r)  # both branches were exercised


def test_fhan_forms_agree_on_random_physical_states(rng):
    n = 200_000
    x1, x2 = rng.uniform(-10.0, 10.0, n), rng.uniform(-10.0, 10.0, n)
    r, h = 10.0 ** rng.uniform(-1.0, 3.0, n), 10.0 ** rng.uniform(-3.0, -1.0, n)
    diff = np.abs(fhan(x1, x2, r, h) - fhan_book(x1, x2, r, h))
    np.testing.assert_array_less(diff, FHAN_RTOL * _fhan_condition(x1, x2, r, h))


@given(
    x1=st.floats(-1e3, 1e3),
    x2=st.floats(-1e3, 1e3),
    r=st.floats(1e-2, 1e4),
    h=st.floats(1e-4, 1.0),
)
def test_fhan_forms_agree_property(x1, x2, r, h):
    with np.errstate(all="raise", under="ignore"):
        f_han, f_book = float(fhan(x1, x2, r, h)), float(fhan_book(x1, x2, r, h))
    assert abs(f_han - f_book) <= FHAN_RTOL * _fhan_condition(x1, x2, r, h)
    assert abs(f_han) <= r * (1.0 + 4 * EPS)  # the control bound of the time-optimal synthesis
    assert float(fhan(-x1, -x2, r, h)) == -f_han  # odd (sign(0) = 0 keeps the origin fixed)


def test_fhan_on_branch_borders_is_continuous():
    # |y| = d: a1 = 3d, so the nonlinear branch a2 equals the linear a0 + y (Han's switch sy = 1/2 there)
    r, h = 100.0, 0.01
    d = r * h * h
    for y in (d, -d):
        for x2 in (-3.0, 0.0, 2.0):
            x1 = y - h * x2
            inside = fhan(x1 * (1 - 1e-9), x2, r, h)
            on = fhan(x1, x2, r, h)
            assert abs(on - inside) <= 1e-6 * r
            assert abs(on - fhan_book(x1, x2, r, h)) <= FHAN_RTOL * _fhan_condition(x1, x2, r, h)


def test_fhan_is_dead_beat_in_its_linear_zone():
    # Han's discrete synthesis: inside the linear zone u = −(x1 + 2 h x2)/h², which takes the double
    # integrator x1 += h x2, x2 += h u to the origin in exactly two steps (exactness test, to round-off)
    r, h = 100.0, 0.01
    d = r * h * h
    for x1, x2 in [(0.1 * d, 0.0), (-0.2 * d, 0.05 * r * h), (0.0, -0.1 * r * h), (0.15 * d, -0.1 * r * h)]:
        state = np.array([x1, x2])
        for _ in range(2):
            u = float(fhan(state[0], state[1], r, h))
            assert abs(u) < r  # stayed in the linear zone
            state = state + h * np.array([state[1], u])
        np.testing.assert_allclose(state, 0.0, atol=1e-14 * d / h)


def test_fhan_degenerate_d_zero():
    x1 = np.array([1.0, -1.0, 0.0, 0.0, 2.0, -0.5])
    x2 = np.array([0.0, 0.0, 1.0, 0.0, -1.0, 3.0])
    # r = 0: no acceleration allowed
    assert np.all(fhan(x1, x2, 0.0, 0.01) == 0.0) and np.all(fhan_book(x1, x2, 0.0, 0.01) == 0.0)
    # h = 0: continuous time-optimal bang-bang, −r sign(x1 + x2|x2|/(2r)) off the switching curve
    r = 4.0
    expected = -r * np.sign(x1 + x2 * np.abs(x2) / (2 * r))
    np.testing.assert_array_equal(fhan(x1, x2, r, 0.0), expected)
    np.testing.assert_array_equal(fhan_book(x1, x2, r, 0.0), expected)
    # and it is the limit of the discrete synthesis as h → 0 (points are off the switching curve)
    np.testing.assert_array_equal(fhan(x1, x2, r, 1e-9), expected)


def test_fhan_scalars_give_scalars():
    assert isinstance(fhan(1.0, 0.0, 1.0, 0.1), np.floating)
    assert isinstance(fhan_book(1.0, 0.0, 1.0, 0.1), np.floating)
    assert isinstance(fal(1.0, 0.5, 0.1), np.floating)


# ----------------------------------------------------------------------------------------------------------
# fal
# ----------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.0, 0.125, 0.25, 0.5, 1.0, 1.3, 2.4])
@pytest.mark.parametrize("delta", [1e-3, 0.06, 1.0])
def test_fal_continuous_at_plus_minus_delta(alpha, delta):
    for e in (delta, -delta):
        inner = e * delta ** (alpha - 1.0)  # linear branch value at |e| = δ
        outer = abs(e) ** alpha * math.copysign(1.0, e)  # power branch value at |e| = δ
        assert inner == pytest.approx(outer, rel=4 * EPS)
        # one-sided limits: fal is Lipschitz near ±δ with slope ≤ max(1, α) δ^(α−1), so the jump across
        # ±δ(1 ± 1e-9) must be below 2e-9 · max(1, α) · δ^α (plus rounding)
        below, above = fal(e * (1 - 1e-9), alpha, delta), fal(e * (1 + 1e-9), alpha, delta)
        bound = 2e-9 * max(1.0, alpha) * delta**alpha * 1.01 + 8 * EPS * delta**alpha
        assert abs(above - below) <= bound
        assert fal(e, alpha, delta) == pytest.approx(outer, rel=4 * EPS)


@given(e=st.floats(-1e6, 1e6), alpha=st.floats(0.0, 3.0), delta=st.floats(1e-6, 10.0))
def test_fal_odd_monotone_and_finite(e, alpha, delta):
    with np.errstate(all="raise", under="ignore"):
        value = float(fal(e, alpha, delta))
        assert math.isfinite(value)
        assert float(fal(-e, alpha, delta)) == -value
        assert float(fal(e + 0.5 * abs(e) + 1e-3, alpha, delta)) >= value  # non-decreasing


def test_fal_alpha_one_is_identity_and_broadcasts():
    e = np.linspace(-3.0, 3.0, 13)
    np.testing.assert_array_equal(fal(e, 1.0, 0.5), e)
    out = fal(e[:, None], np.array(HAN_ESO_ALPHA), 0.06)
    assert out.shape == (13, 4)


# ----------------------------------------------------------------------------------------------------------
# Tracking differentiator
# ----------------------------------------------------------------------------------------------------------


def _td_step_response(amplitude, r, h, h0=None, factor=3.0):
    h0 = h if h0 is None else h0
    n = int(factor * 2.0 * math.sqrt(abs(amplitude) / r) / h) + 10
    state, history = np.zeros(2), np.empty((n, 2))
    for k in range(n):
        state = td2_step(state, amplitude, r, h0, h)
        history[k] = state
    return history


@pytest.mark.parametrize(
    ("amplitude", "r", "h"),
    [(1.0, 100.0, 1e-3), (1.0, 100.0, 1e-2), (1.0, 1.0, 1e-2), (5.0, 100.0, 1e-3), (0.3, 0.8, 1e-3),
     (-2.0, 50.0, 1e-3), (1.0, 1000.0, 1e-4)],
)  # fmt: skip
def test_td_step_settles_in_two_over_sqrt_r_without_overshoot(amplitude, r, h):
    history = _td_step_response(amplitude, r, h)
    # continuous time-optimal reference: accelerate at r for half the way, brake for the other half:
    # T = 2 sqrt(|A|/r) (2/sqrt(r) for a unit step). The discrete synthesis is minimum-time for the sampled
    # double integrator with |u| ≤ r, so it cannot beat T by a full step and finishes within the two
    # dead-beat steps of its linear zone after ceil(T/h): T − h ≤ t_settle ≤ T + 3h.
    big_t = 2.0 * math.sqrt(abs(amplitude) / r)
    off = np.nonzero(np.abs(history[:, 0] - amplitude) > 1e-9 * abs(amplitude))[0]
    t_settle = (off[-1] + 2) * h  # history[k] is the state at t = (k + 1) h
    assert big_t - h <= t_settle <= big_t + 3 * h
    # no overshoot beyond the resolution of the discrete synthesis: its final linear zone has half-width
    # d = r h² in position, so the approach may not pass the target by more than that
    overshoot = np.max(np.sign(amplitude) * (history[:, 0] - amplitude))
    assert overshoot <= r * h * h
    np.testing.assert_allclose(history[-1], [amplitude, 0.0], atol=1e-9 * abs(amplitude) / h)


def test_td_filter_factor_slows_but_does_not_overshoot():
    fast = _td_step_response(1.0, 100.0, 1e-3)
    slow = _td_step_response(1.0, 100.0, 1e-3, h0=5e-3, factor=5.0)
    t_fast = np.argmax(fast[:, 0] >= 1.0 - 1e-3)
    t_slow = np.argmax(slow[:, 0] >= 1.0 - 1e-3)
    assert t_slow > t_fast
    assert slow[:, 0].max() <= 1.0 + 100.0 * 1e-6


def test_td_config_wrapper_matches_pure_function_and_vectorises():
    r = np.array([1.0, 100.0, 0.8])
    td = TrackingDifferentiator(r=r, h=1e-2)
    state = td.initial_state(np.zeros(3))
    ref = np.array([1.0, -1.0, 0.5])
    manual = [np.zeros(2) for _ in range(3)]
    for _ in range(50):
        state = td.step(state, ref)
        manual = [td2_step(m, ref[i], r[i], 1e-2, 1e-2) for i, m in enumerate(manual)]
    np.testing.assert_array_equal(state, np.array(manual))
    np.testing.assert_array_equal(td.outputs(state), state)


def test_td3_cascade_differentiates_twice():
    # cascade reading of eq 23: (v1, v2, v3) → (sin, cos, −sin). With r = 1000 ≫ |v''| = 1 both stages stay
    # in their linear zone, where each is dead-beat: v1 lags by ≤ 2 steps, and the second stage adds ≤ 2
    # more for v3; with unit-amplitude derivatives that is an error ≤ 4h in each output.
    r, h = 1000.0, 1e-3
    td = TrackingDifferentiator(r=r, h=h, order=3)
    state = td.initial_state(0.0)
    state[TD3Index.V2] = state[TD3Index.W1] = 1.0  # start on the sine's derivative
    t = np.arange(1, int(4 * math.pi / h) + 1) * h
    out = np.empty((t.size, 3))
    for k in range(t.size):
        state = td.step(state, math.sin((k) * h))
        out[k] = td.outputs(state)
    settled = t > 2.0
    truth = np.stack((np.sin(t), np.cos(t), -np.sin(t)), axis=-1)
    np.testing.assert_array_less(np.abs(out[settled] - truth[settled]), 4 * h)


def test_td3_step_is_two_td2_steps():
    rng = np.random.default_rng(3)
    state = rng.normal(size=(5, 4))
    v = rng.normal(size=5)
    new = td3_step(state, v, 100.0, 0.01, 0.01)
    first = td2_step(state[:, :2], v, 100.0, 0.01, 0.01)
    second = td2_step(state[:, 2:], state[:, TD3Index.V2], 100.0, 0.01, 0.01)
    np.testing.assert_array_equal(new, np.concatenate((first, second), axis=-1))
    np.testing.assert_array_equal(td3_outputs(new), new[:, [0, 1, 3]])


# ----------------------------------------------------------------------------------------------------------
# Extended state observer on a chain of three integrators
# ----------------------------------------------------------------------------------------------------------


def _run_eso(beta, alpha, h, *, c, amp, omega, b0=2.0, u=0.5, duration=10.0):
    """Observe y⁽³⁾ = b0 u + w(t), w = c + amp sin(omega t), sampled exactly; return t, z4 − w and z1 − y.

    The known input u is held constant: it then adds b0 u t³/6 to y, which the ESO cancels exactly through
    its |b0| u term (a wrong b0 path would bias z4 by b0 u = 1). A time-varying u would add the Euler
    truncation error O(h b0 u̇), which is not what these tests are about.
    """
    n = int(round(duration / h))
    t = np.arange(n) * h
    # y_w(t) = c t³/6 + amp (t²/(2ω) + (cos ωt − 1)/ω³): triple integral of w from rest
    y = (b0 * u + c) * t**3 / 6 + amp * (t**2 / (2 * omega) + (np.cos(omega * t) - 1) / omega**3)
    z = np.zeros(4)
    err, innovation = np.empty(n), np.empty(n)
    for k in range(n):
        innovation[k] = z[ESOIndex.Z1] - y[k]
        z = eso_step(z, y[k], u, beta=beta, b0=b0, h=h, delta=6 * h, alpha=alpha)
        err[k] = z[ESOIndex.Z4] - (c + amp * math.sin(omega * t[k]))
    return t, err, innovation


def _eso_error_amplitude(gains, amp, omega):
    """Continuous-time theory: Z4/W = β4/(s⁴ + β1 s³ + β2 s² + β3 s + β4); error amplitude |1 − Z4/W| amp."""
    return amp * abs(1.0 - gains[3] / np.polyval(np.r_[1.0, gains], 1j * omega))


def _euler_eso_error_amplitude(gains, h, amp, omega):
    """Exact oracle for the sampled linear ESO: z(k+1) = F z(k) + G y(k), F = I + h(A − L e1ᵀ), G = h L.

    The sampled y of the sine part is amp·Im(e^(jωt)/(jω)³) (the polynomial parts are tracked exactly), so
    z4(k+1) − w(k) has amplitude amp |G_d(ζ)/(jω)³ − 1| with G_d(ζ) = ζ e4ᵀ (ζI − F)⁻¹ G at ζ = e^(jωh).
    """
    gains = np.asarray(gains, dtype=float)
    f = np.eye(4) + h * (np.diag(np.ones(3), 1) - np.outer(gains, [1.0, 0.0, 0.0, 0.0]))
    zeta = np.exp(1j * omega * h)
    g_d = zeta * np.linalg.solve(zeta * np.eye(4) - f, h * gains)[ESOIndex.Z4]
    return amp * abs(g_d / (1j * omega) ** 3 - 1.0)


# sampled maximum of a sinusoid reads its amplitude low by at most 1 − cos(ωh/2) < 1e-5 here, and the
# transients have decayed by e^(−50) or more where the error is measured
ESO_RTOL = 1e-5


def test_linear_eso_estimates_constant_plus_sine_disturbance():
    # Gao's LESO, all poles at −ωo. Constant: zero steady error (the extended state is an integrator).
    # Sine: the amplitude is the sampled system's exactly, and within 3 % (O(h ωo), h ωo = 0.04) of the
    # continuous-time design value ≈ 4 ω/ωo · amp = 0.1 — small, as the observer is 20× faster than w.
    omega_o, h = 40.0, 1e-3
    gains = leso_gains(omega_o)
    t, err, _ = _run_eso(gains, np.ones(4), h, c=1.0, amp=0.5, omega=2.0)
    after = t > 2.0  # (ωo t)³ e^(−ωo t) < 1e-29
    measured = np.abs(err[after]).max()
    assert measured == pytest.approx(_euler_eso_error_amplitude(gains, h, 0.5, 2.0), rel=ESO_RTOL)
    assert measured == pytest.approx(_eso_error_amplitude(gains, 0.5, 2.0), rel=0.03)
    # constant alone: round-off only (y ∝ t³ reaches 170, its eps-level error times the observer's
    # high-frequency gain ~ωo³ is ~1e-9)
    _, err_const, _ = _run_eso(gains, np.ones(4), h, c=1.0, amp=0.0, omega=2.0)
    assert np.abs(err_const[after]).max() < 1e-7


def test_han_nonlinear_eso_with_table4_gains_matches_its_linearisation():
    # Han's ESO (eq 24, Table 4 gains, δ = 6h, h = 0.01 s as β01 = 1/h suggests). While |e| ≤ δ every fal is
    # linear with slope δ^(α−1), so the observer is exactly the sampled LESO with gains β0i δ^(α_i − 1);
    # its poles (≈ −4.5, −4.2 ± 6j, −87 rad/s) show the tuned observer is slow, hence the large error at
    # 2 rad/s (0.34 of 0.5) and the small one at 0.2 rad/s (0.037).
    h = 0.01
    beta = np.array(TABLE4_ESO_TD["vxb"].beta)
    linearised = beta * (6 * h) ** (np.array(HAN_ESO_ALPHA) - 1.0)
    for omega, amp in [(2.0, 0.5), (0.2, 0.5)]:
        t, err, innovation = _run_eso(beta, HAN_ESO_ALPHA, h, c=1.0, amp=amp, omega=omega, duration=80.0)
        after = t > 40.0  # slowest pole −4.2 rad/s: e^(−170)
        assert np.abs(innovation[after]).max() < 6 * h  # premise: inside fal's linear zone
        measured = np.abs(err[after]).max()
        assert measured == pytest.approx(_euler_eso_error_amplitude(linearised, h, amp, omega), rel=ESO_RTOL)
        # Euler sampling at h·87 = 0.87 on the fast pole moves it 6–7 % from the continuous-time value
        assert measured == pytest.approx(_eso_error_amplitude(linearised, amp, omega), rel=0.08)
    # constant: zero steady error once the nonlinear transient from z = 0 is over
    t, err_const, _ = _run_eso(beta, HAN_ESO_ALPHA, h, c=1.0, amp=0.0, omega=1.0, duration=60.0)
    assert np.abs(err_const[t > 30.0]).max() < 1e-6


def test_eso_generic_order_and_b0_path():
    # 3rd-order ESO of a 2nd-order channel: |b0| u enters z2 (the last non-extended state)
    z = eso_step(np.zeros(3), 0.0, 1.0, beta=[1.0, 1.0, 1.0], b0=-2.0, h=0.1, delta=0.6, alpha=[1.0, 1.0, 1.0])
    np.testing.assert_allclose(z, [0.0, 0.2, 0.0])


# ----------------------------------------------------------------------------------------------------------
# Closed loop: TD + ESO + NLSEF on a known 3rd-order plant
# ----------------------------------------------------------------------------------------------------------

# plant y''' = −a0 y − a1 y' − a2 y'' + b u + w; the controller knows only b0 (the a's are "disturbance")
A0, A1, A2, B = 0.5, 2.0, 1.0, 2.0


def _plant_step(x, u, w, h, substeps=4):
    """RK4 over one controller step with zero-order-hold u and w (error O(h⁴), negligible here)."""

    def f(s):
        return (s[1], s[2], -A0 * s[0] - A1 * s[1] - A2 * s[2] + B * u + w)

    dt = h / substeps
    for _ in range(substeps):
        k1 = f(x)
        k2 = f([x[i] + dt / 2 * k1[i] for i in range(3)])
        k3 = f([x[i] + dt / 2 * k2[i] for i in range(3)])
        k4 = f([x[i] + dt * k3[i] for i in range(3)])
        x = [x[i] + dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(3)]
    return x


def _closed_loop(ctrl, *, duration, ref, disturbance_at, w, y0=0.0):
    """Fly the plant with the ADRC; return sample times and outputs (the plant starts at rest at y0)."""
    h = ctrl.h
    n = int(round(duration / h))
    x = [y0, 0.0, 0.0]
    state = ctrl.initial_state(y0=y0, u0=A0 * y0 / B)  # trim: b u0 = a0 y0
    t, y = (np.arange(n) + 1) * h, np.empty(n)
    for k in range(n):
        state, u = ctrl.step(state, ref, x[0])
        x = _plant_step(x, float(u[0]), w if k * h >= disturbance_at else 0.0, h)
        y[k] = x[0]
    return t, y


def _continuous_ladrc_response(*, b0, omega_c, omega_o, w, h, n):
    """Oracle: the continuous-time plant + LESO + bandwidth feedback, step disturbance w, sampled exactly.

    State (x1, x2, x3, z1..z4) in deviations from the trimmed equilibrium at the reference; the response
    is X(t) = ∫₀ᵗ e^(Ms) g w ds, taken from the matrix exponential of the augmented matrix [[M, g w], [0, 0]].
    """
    k, gains = bandwidth_feedback_gains(omega_c), leso_gains(omega_o)
    u_row = np.zeros(7)
    u_row[3:6], u_row[6] = -k / b0, -1.0 / b0  # u = (−k·z[:3] − z4)/b0
    m = np.zeros((7, 7))
    m[0, 1] = m[1, 2] = 1.0
    m[2, :3] = [-A0, -A1, -A2]
    m[2] += B * u_row
    m[3, 4] = m[4, 5] = m[5, 6] = 1.0
    m[3:7, 0] += gains
    m[3:7, 3] -= gains
    m[5] += b0 * u_row
    g = np.zeros(7)
    g[2] = w
    aug = np.zeros((8, 8))
    aug[:7, :7], aug[:7, 7] = m, g
    step = expm(aug * h)
    x, y = np.zeros(7), np.empty(n)
    for i in range(n):
        x = step[:7, :7] @ x + step[:7, 7]
        y[i] = x[0]
    assert np.all(np.linalg.eigvals(m).real < 0)  # the oracle loop is stable …
    assert abs(np.linalg.solve(m, g)[0]) < 1e-12  # … and rejects a constant disturbance exactly
    return y


@pytest.mark.parametrize("b0", [B, 1.5 * B])  # exact and 50 % over-estimated input gain
def test_linear_adrc_rejects_step_disturbance_and_converges_to_continuous_loop(b0):
    # Gao 2003 bandwidth parameterisation, ωc = 5, ωo = 4 ωc; plant trimmed at y = r = 1, then w = 1
    omega_c, omega_o, w, duration = 5.0, 20.0, 1.0, 4.0
    deviations, peaks = [], []
    for h in (4e-3, 2e-3):
        ctrl = ADRCChannel.from_bandwidth(h=h, b0=b0, omega_c=omega_c, omega_o=omega_o, td_r=100.0)
        t, y = _closed_loop(ctrl, duration=duration, ref=1.0, disturbance_at=0.0, w=w, y0=1.0)
        oracle = _continuous_ladrc_response(b0=b0, omega_c=omega_c, omega_o=omega_o, w=w, h=h, n=t.size)
        peak = np.abs(oracle).max()
        deviations.append(np.abs((y - 1.0) - oracle).max() / peak)
        peaks.append(peak)
        # the disturbance acted (peak ≈ 5e-3) and was rejected: the oracle's slowest pole is ≈ −2 rad/s,
        # so 3 s after the step its response is below ~1e-2 of the peak; 2 % allows the O(h) deviation
        assert np.abs(y[t >= 3.0] - 1.0).max() <= 0.02 * peak
    # the sampled controller converges to the continuous design at first order in h (Euler ESO, ZOH)
    assert deviations[0] <= 0.05
    assert 1.6 <= deviations[0] / deviations[1] <= 2.5


def test_linear_adrc_without_extended_state_keeps_an_offset():
    # the same loop with β04 = 0 (no disturbance estimate) must leave a steady error: shows that the
    # rejection above is the ESO's doing, not the plant's
    h = 4e-3
    base = ADRCChannel.from_bandwidth(h=h, b0=B, omega_c=5.0, omega_o=20.0, td_r=100.0)
    no_z4 = dataclasses.replace(base, eso_beta=base.eso_beta * np.array([1.0, 1.0, 1.0, 0.0]))
    t, y = _closed_loop(no_z4, duration=4.0, ref=1.0, disturbance_at=0.0, w=1.0, y0=1.0)
    # (≈ 0.018: 100× the rejection tolerance of the test above, 4× the ESO loop's transient peak)
    assert np.abs(y[t >= 3.0] - 1.0).min() > 0.01


def test_han_nonlinear_adrc_tracks_step_and_rejects_step_disturbance():
    # Han's full nonlinear ADRC: cascaded TD (r = 100), the paper's Table 4 ESO at h = 0.01 s, and an NLSEF
    # with 0 < α1 < 1 < α3 (Han 2009's pattern) whose linearisation in |e| ≤ δ is the bandwidth
    # controller ωc = 1.5 rad/s (a third of the observer's slow poles, ≈ −4.5 rad/s).
    # Tolerance: the slowest linearised mode is (ωc t)² e^(−ωc t)/2: 10 s after an event it is ~2e-5 of
    # the peak; 1e-3 absolute (1.4 % of the 0.07 disturbance peak) leaves room for the fal nonlinearity.
    h, omega_c = 0.01, 1.5
    delta = 6 * h
    alpha = np.array([0.75, 1.0, 1.25])
    ctrl = ADRCChannel(
        h=h,
        b0=B,
        td_r=100.0,
        eso_beta=TABLE4_ESO_TD["vxb"].beta,
        nlsef_beta=bandwidth_feedback_gains(omega_c) * delta ** (1.0 - alpha),
        nlsef_alpha=alpha,
    )
    t, y = _closed_loop(ctrl, duration=30.0, ref=1.0, disturbance_at=15.0, w=1.0)
    assert np.abs(y[(t >= 10.0) & (t < 15.0)] - 1.0).max() <= 1e-3  # reference reached
    assert np.abs(y[t >= 15.0] - 1.0).max() >= 0.02  # the disturbance acted …
    assert np.abs(y[t >= 25.0] - 1.0).max() <= 1e-3  # … and was rejected


# ----------------------------------------------------------------------------------------------------------
# ADRCChannel: vectorisation, bumpless start, paper gains
# ----------------------------------------------------------------------------------------------------------


def test_channels_run_in_parallel_exactly_as_separately(rng):
    bank = paper_adrc_channel(h=0.01)
    singles = [paper_adrc_channel(h=0.01, channels=(c,)) for c in PAPER_CHANNELS]
    state = bank.initial_state(y0=[0.1, -0.2, 0.3])
    states = [s.initial_state(y0=y0) for s, y0 in zip(singles, [0.1, -0.2, 0.3], strict=True)]
    for _ in range(200):
        v, y = rng.normal(size=3), rng.normal(size=3)
        state, u = bank.step(state, v, y)
        for i, single in enumerate(singles):
            states[i], u_i = single.step(states[i], v[i], y[i])
            assert u_i.shape == (1,)
            np.testing.assert_allclose(u[i], u_i[0], rtol=1e-14, atol=1e-300)


def test_initial_state_is_bumpless_at_trim():
    ctrl = ADRCChannel.from_bandwidth(h=0.01, b0=[2.0, 5.0], omega_c=3.0, omega_o=12.0, td_r=50.0)
    u0 = np.array([0.3, -1.2])
    state = ctrl.initial_state(y0=[1.0, 2.0], u0=u0)
    np.testing.assert_array_equal(state.eso[:, ESOIndex.Z4], -ctrl.b0 * u0)
    for _ in range(10):  # a plant at rest at its trim: nothing moves
        state, u = ctrl.step(state, [1.0, 2.0], [1.0, 2.0])
        np.testing.assert_allclose(u, u0, rtol=1e-14)


def test_step_does_not_modify_its_input_state():
    ctrl = paper_adrc_channel()
    state = ctrl.initial_state(y0=np.zeros(3))
    copies = [a.copy() for a in state]
    ctrl.step(state, np.ones(3), np.zeros(3))
    for a, b in zip(state, copies, strict=True):
        np.testing.assert_array_equal(a, b)


def test_paper_gains_are_the_published_tables():
    # Wang et al. 2020, Appendix: Table 3 (NLSEF), Table 4 (ESO/TD), Table 5 (inner loop)
    assert TABLE3_NLSEF["vxb"].b0 == 113.0 and TABLE3_NLSEF["vyb"].beta == (0.20, 0.08, 0.02)
    assert TABLE3_NLSEF["vzb"].alpha == (0.2, 0.58, 0.8)
    assert all(TABLE4_ESO_TD[c].beta == (100.0, 300.0, 1000.0, 1800.0) for c in PAPER_CHANNELS)
    assert TABLE4_REFERENCE_TD_SPEED["vzb_ref"] == 0.8
    assert TABLE5_INNER_LOOP["r"].damping == 4.8
    ctrl = paper_adrc_channel(h=0.02, channels=("vzb", "vxb"))
    np.testing.assert_array_equal(ctrl.b0, [1.6, 113.0])
    np.testing.assert_array_equal(ctrl.nlsef_alpha[1], [1.3, 1.76, 2.4])
    assert ctrl.delta == pytest.approx(0.12) and ctrl.td_h0 == 0.02
    with pytest.raises(TypeError):
        TABLE3_NLSEF["vxb"] = TABLE3_NLSEF["vyb"]  # read-only mapping


def test_bandwidth_gains_place_all_poles_at_minus_omega():
    for order in (2, 3, 4):
        np.testing.assert_allclose(np.roots(np.r_[1.0, leso_gains(7.0, order)]), -7.0, rtol=0.02)
        # feedback gains on (e1..en) are the coefficients of (s + ω)^n from the constant term up
        k = bandwidth_feedback_gains(3.0, order)
        np.testing.assert_allclose(np.roots(np.r_[1.0, k[::-1]]), -3.0, rtol=0.02)


def test_nlsef_compensates_the_disturbance_estimate():
    z = [[0.0, 0.0, 0.0, 4.0], [0.0, 0.0, 0.0, -2.0]]
    u = nlsef(np.zeros((2, 3)), z, beta=[1, 1, 1], alpha=[1, 1, 1], b0=[2.0, 4.0], delta=0.1)
    np.testing.assert_array_equal(u, [-2.0, 0.5])


def test_config_is_frozen_and_read_only():
    ctrl = paper_adrc_channel()
    with pytest.raises(dataclasses.FrozenInstanceError):
        ctrl.h = 0.1  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        ctrl.b0[0] = 1.0


# ----------------------------------------------------------------------------------------------------------
# Input validation
# ----------------------------------------------------------------------------------------------------------

_GOOD = dict(h=0.01, b0=2.0, td_r=100.0, eso_beta=(100, 300, 1000, 1800), nlsef_beta=(1, 1, 1), nlsef_alpha=(1, 1, 1))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"h": 0.0}, r"ADRCChannel\.h must be > 0"),
        ({"h": float("nan")}, r"ADRCChannel\.h must be finite"),
        ({"b0": -113.0}, r"ADRCChannel\.b0 must be > 0"),
        ({"b0": "fast"}, r"ADRCChannel\.b0 must be a number"),
        ({"td_r": [100.0, 0.0]}, r"ADRCChannel\.td_r must be > 0"),
        ({"td_h0": 0.001}, r"ADRCChannel\.td_h0 must be >= h"),
        ({"eso_beta": (100, 300, 1000)}, r"ADRCChannel\.eso_beta must have shape \(4,\)"),
        ({"eso_beta": (100, -300, 1000, 1800)}, r"ADRCChannel\.eso_beta must be >= 0"),
        ({"nlsef_alpha": (1, -1, 1)}, r"ADRCChannel\.nlsef_alpha must be >= 0"),
        ({"nlsef_beta": np.ones((2, 2, 3))}, r"ADRCChannel\.nlsef_beta must have shape"),
        ({"b0": [[1.0]]}, r"ADRCChannel\.b0 must be a scalar or 1-D"),
        ({"b0": [1.0, 2.0], "td_r": [1.0, 2.0, 3.0]}, r"disagree on the number of channels"),
        ({"delta_over_h": 0.0}, r"ADRCChannel\.delta_over_h must be > 0"),
    ],
)
def test_adrc_channel_validation(change, message):
    with pytest.raises(ADRCError, match=message):
        ADRCChannel(**(_GOOD | change))


def test_adrc_channel_broadcasts_shared_gains():
    ctrl = ADRCChannel(**(_GOOD | {"b0": [1.0, 2.0, 3.0]}))
    assert ctrl.n_channels == 3
    assert ctrl.eso_beta.shape == (3, 4) and ctrl.td_r.shape == (3,)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"r": 0.0, "h": 0.01}, r"TrackingDifferentiator\.r must be > 0"),
        ({"r": 1.0, "h": -0.01}, r"TrackingDifferentiator\.h must be > 0"),
        ({"r": 1.0, "h": 0.01, "h0": 0.001}, r"TrackingDifferentiator\.h0 must be >= h"),
        ({"r": 1.0, "h": 0.01, "order": 4}, r"TrackingDifferentiator\.order must be 2 or 3"),
    ],
)
def test_tracking_differentiator_validation(kwargs, message):
    with pytest.raises(ADRCError, match=message):
        TrackingDifferentiator(**kwargs)


def test_paper_channel_validation():
    with pytest.raises(ADRCError, match="channels must be a non-empty subset"):
        paper_adrc_channel(channels=("vxb", "psi"))
    with pytest.raises(ADRCError, match="must be > 0"):
        ADRCChannel.from_bandwidth(h=0.01, b0=1.0, omega_c=0.0, omega_o=10.0, td_r=1.0)

"""Magnitudes of every term of the 3-DOF model against independent references.

Each reference is computed here from published constants and textbook formulas, never by calling the function
under test, and is evaluated where a 10-20 % change of the model's constant moves the result far outside the
tolerance (docs/testing.md lists the constant mutations that were checked to fail these tests). Published inputs
(paper Table 1, ISA sea level) are written out as literals so that a changed vehicle file fails too.

References
----------
[CB] Cheeseman, I. C. & Bennett, W. E., "The effect of the ground on a helicopter rotor in forward flight",
     ARC R&M 3021, 1955: the image-vortex result that ground effect reduces the induced velocity at a given
     thrust by the factor 1 - (R/4z)^2, hence T/T_inf = 1/(1 - (R/4z)^2) at fixed induced velocity.
[L]  Leishman, J. G., *Principles of Helicopter Aerodynamics*, 2nd ed., Cambridge 2006, ch. 2-3 (modified
     momentum theory in hover, C_P = kappa C_T^1.5/sqrt(2) + sigma C_d0/8; Glauert's forward-flight inflow).
[J]  Johnson, W., *Helicopter Theory*, Princeton 1980 (Dover 1994), sec. 5.2 (profile torque of a blade
     element: C_Q0 = (sigma c_d/8)(1 + mu^2)); sec. 5.x / 11.x (flapping due to shaft pitch rate in hover
     beta_1c = (16/gamma)(q/Omega), the disc lags the shaft).
[P]  Padfield, G. D., *Helicopter Flight Dynamics*, 2nd ed., Blackwell 2007, sec. 3.2.1 and 4.3 (centre-spring
     hub moment (N_b/2) e S_b Omega^2 beta; hover pitch damping M_q = -(16/(gamma Omega))(K_beta + T h_R)/I_yy).
[TM] Johnson, W., "Helicopter optimal descent and landing after power loss", NASA TM-73244, 1977 (the
     vortex-ring fit f = vc (0.373 vc^2 + 0.598 vx^2 - 1.991); kappa = 1.15).
[W]  Wang, Jiang, Deng & Wang, Int. J. Aerospace Eng. 2020, art. 1372052, Table 1 (S-58 data).
"""

import dataclasses

import numpy as np
import pytest
from bet_quadrature import bet_coefficients
from scipy.optimize import brentq

from autorot.model import ModelOptions, ModelParams, State, loads, normalize_state, rhs
from autorot.model.longitudinal import inflow_solution
from autorot.model.trim import trim_level

P = ModelParams()
V = P.vehicle

# [W] Table 1 and ISA sea level, written out (not read from the vehicle file)
RHO = 1.225  # kg/m^3
G = 9.80665  # m/s^2
MASS = 4500.0  # kg
R = 8.53  # m
CHORD = 0.417  # m
N_B = 4
E_HINGE = 0.3048  # m
I_R = 7101.2  # kg m^2
I_YY = 48796.0  # kg m^2
OMEGA0 = 235.0 * 2.0 * np.pi / 60.0  # rad/s
Z0 = 4.36  # m, hub height with the wheels on the ground
FLAT_PLATE = 3.55  # m^2
S_H = 1.15  # m^2
A_H = 3.73  # 1/rad
AREA = np.pi * R * R
SIGMA = N_B * CHORD / (np.pi * R)  # 0.0622 (model.md sec. 4)
# [E] estimates of model.md sec. 4 (the vehicle file's [E] fields), written out
LIFT_SLOPE = 5.73
C_D = 0.012
KAPPA = 1.15
TIP_LOSS = 0.97
S_BLADE = 290.0  # kg m, blade first moment about the hinge
H_R = 2.4  # m, hub above the CG
L_R = 0.175  # m, hub aft of the CG
L_H = 9.5  # m, tail arm
LOCK = RHO * LIFT_SLOPE * CHORD * R**4 / (I_R / N_B)  # gamma = rho a c R^4 / I_b, model.md: about 8.73


def hover_state(height_m: float) -> np.ndarray:
    """Hub `height_m` above the ground, no motion, level attitude, nominal rotor speed."""
    return np.array([Z0 - height_m, 0.0, 0.0, 0.0, 0.0, OMEGA0])


def test_published_inputs_are_the_vehicle_file():
    # the literals above are the model's inputs: a changed vehicle file fails here, not silently below
    assert (V.mass, V.rotor_radius, V.blade_chord, V.n_blades, V.hinge_offset) == (MASS, R, CHORD, N_B, E_HINGE)
    assert (V.rotor_inertia, V.inertia_yy, V.hub_height_on_ground) == (I_R, I_YY, Z0)
    assert (V.flat_plate_area, V.htail_area, V.htail_lift_slope, V.air_density) == (FLAT_PLATE, S_H, A_H, RHO)
    assert V.rotor_speed_nominal == pytest.approx(OMEGA0, rel=1e-12)
    assert LOCK == pytest.approx(8.73, abs=0.01)  # model.md sec. 4


# ---------------------------------------------------------------- ground effect [CB]
# [CB] induced-velocity factor 1 - (R/4z)^2 at h/R = 0.5, 0.75, 1, 1.5, 2 (z: rotor height above the ground);
# h/R = 0.5 is below the S-58's on-ground hub height (0.511 R), so the lowest point tested is on the ground.
CB_HEIGHTS = [Z0 / R, 0.75, 1.0, 1.5, 2.0]


def cheeseman_bennett_velocity_factor(h_over_r: float) -> float:
    return 1.0 - (1.0 / (4.0 * h_over_r)) ** 2


@pytest.mark.parametrize("h_over_r", CB_HEIGHTS)
def test_ground_effect_reduces_induced_velocity_by_cheeseman_bennett(h_over_r):
    # in hover f_I = 1, so the model's nu = kappa f_G sqrt(T/(2 rho A)) (eq 9): the ratio to the OGE
    # momentum value at the same thrust is [CB]'s factor. R/(4h) -> R/(5h) moves it by 3-9 % (tolerance 1e-9).
    x = hover_state(h_over_r * R)
    ld = loads(x, np.radians([8.0, 0.0]), P)
    nu_oge_same_thrust = KAPPA * np.sqrt(float(ld.thrust) / (2.0 * RHO * AREA))
    assert float(ld.induced_velocity) / nu_oge_same_thrust == pytest.approx(
        cheeseman_bennett_velocity_factor(h_over_r), rel=1e-9
    )


def test_ground_effect_factor_on_the_ground_is_the_spec_value():
    # model.md sec. 3: f_G = 0.761 at touchdown (hub at z0 = 4.36 m)
    assert cheeseman_bennett_velocity_factor(Z0 / R) == pytest.approx(0.761, abs=5e-4)
    ld = loads(hover_state(Z0), np.radians([8.0, 0.0]), P)
    assert float(ld.induced_velocity) / (KAPPA * np.sqrt(float(ld.thrust) / (2 * RHO * AREA))) == pytest.approx(
        0.761, abs=5e-4
    )


def _hover_power(collective: float, height: float) -> tuple[float, float]:
    ld = loads(hover_state(height), np.array([collective, 0.0]), P)
    return float(ld.torque) * OMEGA0, float(ld.thrust)


@pytest.mark.parametrize("h_over_r", CB_HEIGHTS)
def test_hover_thrust_gain_at_fixed_power_in_ground_effect(h_over_r):
    """At the OGE hover power, the thrust in ground effect follows from [CB]'s velocity factor and momentum.

    P = T nu + P_0 with nu = kappa f_CB sqrt(T/(2 rho A)) and P_0 = rho A (Omega R)^3 sigma c_d / 8 [L]: at fixed
    power and rotor speed, T^1.5 f_CB is fixed, so T/T_inf = f_CB^(-2/3) (1.20 on the ground). [CB]'s own
    T/T_inf = 1/f_CB (1.31 on the ground) is the first-order form that holds the induced velocity fixed instead
    of the thrust-velocity relation; the model, by eq 9, follows momentum theory.
    """
    theta_oge, h_oge = np.radians(8.0), 200.0 * R  # f_CB = 1 - 1.6e-6 there: kept in the reference
    power, thrust_oge = _hover_power(theta_oge, h_oge)
    h = h_over_r * R
    theta = brentq(lambda c: _hover_power(c, h)[0] - power, np.radians(-2.0), np.radians(14.0), xtol=1e-14)
    ratio = _hover_power(theta, h)[1] / thrust_oge
    f_ratio = cheeseman_bennett_velocity_factor(h_over_r) / cheeseman_bennett_velocity_factor(h_oge / R)
    assert ratio == pytest.approx(f_ratio ** (-2.0 / 3.0), rel=1e-8)
    assert 1.0 < ratio < 1.0 / cheeseman_bennett_velocity_factor(h_over_r)


# ---------------------------------------------------------------- hover power, induced and profile [L]
def test_hover_power_is_modified_momentum_theory():
    # [L] ch. 2: P = kappa T^1.5/sqrt(2 rho A) + rho A (Omega R)^3 sigma c_d/8, here 450 + 241 kW. A 10 % change
    # of kappa moves P by 6.5 %, of c_d by 3.5 %; the model must agree to round-off (hover: mu = 0, f_I = 1).
    t = trim_level(0.0, P)
    ld = loads(t.state, t.control, P)
    thrust = float(ld.thrust)
    f_cb = cheeseman_bennett_velocity_factor((Z0 - t.state[State.Z]) / R)  # trimmed at 500 m: 1 - 1.8e-5
    induced = KAPPA * f_cb * thrust**1.5 / np.sqrt(2.0 * RHO * AREA)
    profile = RHO * AREA * (OMEGA0 * R) ** 3 * SIGMA * C_D / 8.0
    assert profile / 1e3 == pytest.approx(241.0, abs=1.0)
    assert float(ld.torque) * OMEGA0 == pytest.approx(induced + profile, rel=1e-9)
    assert thrust == pytest.approx(MASS * G, rel=2e-3)  # hover: thrust carries the weight (H tilt < 0.1 %)


# ---------------------------------------------------------------- forward flight, blade-element references
def _forward_flight_states(rng, n):
    x = np.zeros((n, 6))
    x[:, State.Z] = -200.0
    x[:, State.VX] = rng.uniform(5.0, 35.0, n)
    x[:, State.VZ] = rng.uniform(-3.0, 15.0, n)
    x[:, State.THETA] = np.radians(rng.uniform(-10.0, 10.0, n))
    x[:, State.OMEGA] = OMEGA0 * rng.uniform(0.85, 1.1, n)
    u = np.column_stack([np.radians(rng.uniform(2.0, 12.0, n)), np.radians(rng.uniform(-5.0, 3.0, n))])
    return x, u


def _profile_torque_by_quadrature(mu: float) -> float:
    """[J] sec. 5.2: C_Q0 = sigma avg_psi int_0^1 r (c_d/2) U_T^2 dr (drag on the in-plane velocity, no tip loss)."""
    xg, wg = np.polynomial.legendre.leggauss(6)
    r, wr = 0.5 * (xg + 1.0), 0.5 * wg
    psi = np.arange(16) * 2.0 * np.pi / 16
    ut = r[:, None] + mu * np.sin(psi)[None, :]
    return SIGMA * np.sum(wr[:, None] * r[:, None] * 0.5 * C_D * ut**2) / psi.size


def test_profile_and_induced_torque_are_the_blade_element_integrals(rng):
    """C_Q - (lam C_T - mu C_Hi) is the profile torque [J]; C_Hi, C_T from an independent quadrature.

    The induced parts come from tests/model/bet_quadrature.py at the model's own (lam, mu, beta0, beta1c), so
    what is checked is the torque and H assembly of eqs 14 and 17; the profile torque (sigma c_d/8)(1 + mu^2)
    is ~30 % of C_Q at these states, so a 10 % change in c_d fails by 100x the tolerance.
    """
    x, u = _forward_flight_states(rng, 40)
    ld = loads(x, u, P)
    for i in range(len(x)):
        mu, lam = float(ld.advance_ratio[i]), float(ld.inflow_ratio[i])
        c_t, c_hi, _, _ = bet_coefficients(
            u[i, 0], u[i, 1], mu, lam, float(ld.beta0[i]), float(ld.beta1c[i]),
            sigma=SIGMA, a=LIFT_SLOPE, twist=np.radians(-8.0), b=TIP_LOSS,
        )  # fmt: skip
        assert float(ld.c_t[i]) == pytest.approx(c_t, rel=1e-12)
        profile_q = _profile_torque_by_quadrature(mu)
        assert profile_q == pytest.approx(SIGMA * C_D / 8.0 * (1.0 + mu * mu), rel=1e-12)
        assert float(ld.c_q[i]) == pytest.approx(lam * c_t - mu * c_hi + profile_q, rel=1e-9, abs=1e-12)
        # profile H-force of eq 14 (model.md sec. 3: (sigma c_d/8)(3 mu + 1.98 mu^2))
        assert float(ld.c_h[i]) - c_hi == pytest.approx(SIGMA * C_D / 8.0 * (3 * mu + 1.98 * mu * mu), rel=1e-9)
        # the coefficients are the loads over rho A (Omega R)^2 (and R for the torque), sec. 1
        q_dyn = RHO * AREA * (x[i, State.OMEGA] * R) ** 2
        assert float(ld.thrust[i]) == pytest.approx(q_dyn * c_t, rel=1e-12)
        assert float(ld.torque[i]) == pytest.approx(q_dyn * R * float(ld.c_q[i]), rel=1e-12)


def _glauert_inflow_ratio(vc: float, vx: float) -> float:
    """Momentum theory (Glauert) f = nu/nu_h: the largest positive root of f^2 ((vc + f)^2 + vx^2) = 1 [L]."""
    roots = np.roots([1.0, 2.0 * vc, vc * vc + vx * vx, 0.0, -1.0])
    return float(np.max(roots[(np.abs(roots.imag) < 1e-9) & (roots.real > 0)].real))


def test_forward_flight_induced_velocity_is_kappa_times_glauert(rng):
    # nu = kappa nu_h f(vc, vx) with nu_h = sqrt(T/(2 rho A)), vc = -w/nu_h, vx = u/nu_h (eqs 9-11), out of
    # ground effect and in the normal working state (well outside the vortex-ring ellipse and its blend)
    x, u = _forward_flight_states(rng, 300)
    ld = loads(x, u, P)
    checked = 0
    for i in range(len(x)):
        th = x[i, State.THETA]
        ub = x[i, State.VX] * np.cos(th) - x[i, State.VZ] * np.sin(th)
        wb = x[i, State.VX] * np.sin(th) + x[i, State.VZ] * np.cos(th)
        thrust = float(ld.thrust[i])
        if thrust < 0.3 * MASS * G:
            continue
        nu_h = np.sqrt(thrust / (2.0 * RHO * AREA))
        vc, vx = -wb / nu_h, ub / nu_h
        if vc < -0.5 or (2 * vc + 3) ** 2 + vx * vx < 2.0:
            continue
        f = _glauert_inflow_ratio(vc, vx)
        f_g = cheeseman_bennett_velocity_factor((Z0 + 200.0) / R)
        assert float(ld.induced_velocity[i]) == pytest.approx(KAPPA * f_g * nu_h * f, rel=1e-9)
        checked += 1
    assert checked > 100


@pytest.mark.parametrize(("descent_over_nu_h", "forward_over_nu_h"), [(1.5, 0.0), (1.5, 0.4), (1.7, 0.2)])
def test_vortex_ring_induced_velocity_is_johnsons_fit(descent_over_nu_h, forward_over_nu_h):
    """Inside the vortex-ring ellipse the model's nu is kappa nu_h times [TM]'s fit, through the full solve.

    The state is chosen by iterating on the model's thrust so that w/nu_h and u/nu_h hit the target; the fit
    at (1.5, 0) is 1.728 and a 10 % change of 0.373 moves it by 0.08 (tolerance 1e-6).
    """
    theta0 = np.radians(6.0)
    nu_h = 8.9
    for _ in range(60):  # fixed point: the thrust sets nu_h, nu_h sets the flow
        x = np.array([-200.0, forward_over_nu_h * nu_h, descent_over_nu_h * nu_h, 0.0, 0.0, OMEGA0])
        ld = loads(x, np.array([theta0, 0.0]), P)
        nu_h_new = np.sqrt(float(ld.thrust) / (2.0 * RHO * AREA))
        if abs(nu_h_new - nu_h) < 1e-13:
            break
        nu_h = nu_h_new
    vc, vx = -descent_over_nu_h, forward_over_nu_h
    assert (2 * vc + 3) ** 2 + vx * vx < 1.0  # inside the ellipse
    fit = vc * (0.373 * vc * vc + 0.598 * vx * vx - 1.991)
    f_g = cheeseman_bennett_velocity_factor((Z0 + 200.0) / R)
    assert float(ld.induced_velocity) / (KAPPA * f_g * nu_h) == pytest.approx(fit, rel=1e-6)


def _mean_flap_moment(theta0, theta1s, mu, lam, b):
    """avg_psi int_0^b r (theta U_T^2 - U_P U_T)/2 dr: the aerodynamic flap moment per a, by quadrature [J].

    U_T = r + mu sin(psi), U_P = lam (the flapping terms of U_P average out of the zeroth harmonic);
    theta = theta0 + tw (r - 3/4) + theta1s sin(psi); lift up to the tip-loss radius b, as in eq 13.
    Polynomial in r (degree 4) and psi: 6 x 16 points are exact.
    """
    xg, wg = np.polynomial.legendre.leggauss(6)
    r, wr = 0.5 * b * (xg + 1.0), 0.5 * b * wg
    psi = np.arange(16) * 2.0 * np.pi / 16
    r, psi = np.meshgrid(r, psi, indexing="ij")
    tw = np.radians(-8.0)
    theta = theta0 + tw * (r - 0.75) + theta1s * np.sin(psi)
    ut = r + mu * np.sin(psi)
    return np.sum(wr[:, None] * r * 0.5 * (theta * ut**2 - lam * ut)) / psi.shape[1]


def _coning_error(params, b, rng):
    x, u = _forward_flight_states(rng, 30)
    ld = loads(x, u, params)
    err = []
    for i in range(len(x)):
        mu, lam, omega = float(ld.advance_ratio[i]), float(ld.inflow_ratio[i]), x[i, State.OMEGA]
        ref = LOCK * _mean_flap_moment(u[i, 0], u[i, 1], mu, lam, b) - 1.5 * G / (omega**2 * R)
        err.append(float(ld.beta0[i]) / ref - 1.0)
    return np.max(np.abs(err))


def test_coning_is_the_mean_flap_moment_balance(rng):
    """beta_0 = gamma M_F - (3/2) g/(Omega^2 R) [J]: the mean aerodynamic flap moment against the centrifugal
    stiffness, minus the weight moment of a uniform blade (m g R/2 over m R^2 Omega^2/3); ~3.6 deg in hover.

    Checked without tip loss (B = 1), where eq 15 is the integral exactly; with B = 0.97 see the xfail below.
    """
    no_tip_loss = ModelParams(vehicle=dataclasses.replace(V, tip_loss=1.0))
    assert _coning_error(no_tip_loss, 1.0, rng) < 1e-9
    t = trim_level(0.0, P)
    assert np.degrees(float(loads(t.state, t.control, P).beta0)) == pytest.approx(3.57, abs=0.02)


@pytest.mark.xfail(
    raises=AssertionError,
    strict=True,
    reason="eq 15 (model.md, rotor.coning) puts the tip loss on its mu^2 terms as B^4 and B^5 where the lift "
    "integrated to B (as eq 13 does) gives B^2 and B^3: beta_0 is off by up to 0.26 % at B = 0.97, mu <= 0.2",
)
def test_coning_with_tip_loss_is_the_mean_flap_moment_balance(rng):
    assert _coning_error(P, TIP_LOSS, rng) < 1e-9


# ---------------------------------------------------------------- airframe: drag, tail lift, hub moment
def test_fuselage_drag_and_tail_lift_magnitudes(rng):
    x, u = _forward_flight_states(rng, 50)
    ld = loads(x, u, P)
    v2 = x[:, State.VX] ** 2 + x[:, State.VZ] ** 2
    # [W] Table 1: D_F = 1/2 rho V^2 f with f = 3.55 m^2 (1.2 kN at 25 m/s)
    assert np.allclose(ld.drag, 0.5 * RHO * v2 * FLAT_PLATE, rtol=1e-13)
    assert 0.5 * RHO * 25.0**2 * FLAT_PLATE == pytest.approx(1359.0, abs=1.0)
    th = x[:, State.THETA]
    alpha = np.arctan2(x[:, State.VX] * np.sin(th) + x[:, State.VZ] * np.cos(th),
                       x[:, State.VX] * np.cos(th) - x[:, State.VZ] * np.sin(th))  # fmt: skip
    assert np.allclose(ld.alpha_f, alpha, rtol=1e-13, atol=1e-15)
    # [W] Table 1: L_H = 1/2 rho V^2 S_H a_H alpha_F with S_H = 1.15 m^2, a_H = 3.73 /rad
    assert np.allclose(ld.tail_lift, 0.5 * RHO * v2 * S_H * A_H * alpha, rtol=1e-13, atol=1e-12)


def test_hub_moment_is_the_centre_spring_of_the_hinge_offset(rng):
    # [P] sec. 3.2.1: M = -(N_b/2) e S_b Omega^2 beta_1c; stiffness 1.07e5 N m/rad at 235 rpm (model.md sec. 2)
    k_beta = 0.5 * N_B * E_HINGE * S_BLADE * OMEGA0**2
    assert k_beta == pytest.approx(1.07e5, rel=5e-3)
    x, u = _forward_flight_states(rng, 30)
    ld = loads(x, u, P)
    expected = -0.5 * N_B * E_HINGE * S_BLADE * x[:, State.OMEGA] ** 2 * ld.beta1c
    assert np.allclose(ld.hub_moment, expected, rtol=1e-13)


def test_equations_of_motion_assemble_the_loads(rng):
    """Eq 8 (model.md sec. 2) written out from the loads, with the geometry of [W] and model.md sec. 4."""
    x, u = _forward_flight_states(rng, 50)
    x[:, State.Q] = rng.uniform(-0.3, 0.3, len(x))
    x[::5, State.Z] = -rng.uniform(0.0, 10.0, 10)  # some in ground effect
    ld = loads(x, u, P)
    d = rhs(x, u, P)
    th, vx, vz = x[:, State.THETA], x[:, State.VX], x[:, State.VZ]
    speed = np.hypot(vx, vz)
    t, h, drag = ld.thrust, ld.h_force, ld.drag
    assert np.allclose(d[:, State.Z], vz, rtol=0, atol=0)
    assert np.allclose(d[:, State.THETA], x[:, State.Q], rtol=0, atol=0)
    assert np.allclose(d[:, State.VX], -(t * np.sin(th) + h * np.cos(th) + drag * vx / speed) / MASS, rtol=1e-12)
    assert np.allclose(d[:, State.VZ], -(t * np.cos(th) - h * np.sin(th) + drag * vz / speed) / MASS + G,
                       rtol=1e-12)  # fmt: skip
    pitch = ld.hub_moment - t * L_R + h * H_R - ld.tail_lift * np.cos(ld.alpha_f) * L_H
    assert np.allclose(d[:, State.Q], pitch / I_YY, rtol=1e-11, atol=1e-14)
    assert np.allclose(d[:, State.OMEGA], -ld.torque / I_R, rtol=1e-12)


# ---------------------------------------------------------------- pitch damping [J], [P]
def _d_dq(fn, x, u, h=1e-4):
    xp, xm = x.copy(), x.copy()
    xp[State.Q] += h
    xm[State.Q] -= h
    return (fn(xp, u) - fn(xm, u)) / (2 * h)


@pytest.mark.parametrize("speed", [0.0, 20.0, 35.0])
def test_flapping_lags_the_pitch_rate_by_16_over_gamma(speed):
    # [J]: beta_1c = (16/gamma)(q/Omega) in hover (disc tilts forward relative to the shaft in a nose-up
    # pitch), divided by (1 - mu^2/2) in forward flight (model.md sec. 2). 16 -> 14 fails by 12 %.
    t = trim_level(speed, P)
    mu = speed * np.cos(t.theta) / (OMEGA0 * R)
    slope = _d_dq(lambda xx, uu: float(loads(xx, uu, P).beta1c), t.state, t.control)
    assert slope == pytest.approx(16.0 / LOCK / OMEGA0 / (1.0 - 0.5 * mu * mu), rel=1e-6)
    off = ModelParams(options=ModelOptions(pitch_damping=False))
    assert _d_dq(lambda xx, uu: float(loads(xx, uu, off).beta1c), t.state, t.control) == pytest.approx(0.0, abs=1e-9)


def test_hub_moment_part_of_the_pitch_damping():
    # the centre-spring part of [P]'s hover M_q: dM_hub/dq = -K_beta (16/(gamma Omega)) = -7.97e3 N m s
    t = trim_level(0.0, P)
    k_beta = 0.5 * N_B * E_HINGE * S_BLADE * OMEGA0**2
    slope = _d_dq(lambda xx, uu: float(loads(xx, uu, P).hub_moment), t.state, t.control)
    assert slope == pytest.approx(-k_beta * 16.0 / (LOCK * OMEGA0), rel=1e-6)


@pytest.mark.xfail(
    raises=AssertionError,
    strict=True,
    reason="hover M_q is 72 % of Padfield's -(16/(gamma Omega))(K_beta + T h_R)/I_yy: measured -0.233 /s against "
    "-0.325 /s. The hub moment part is exact; the hub-plane H-force of eq 14 at the pitch-rate flapping gives "
    "dH/dbeta_1c = -0.43 T instead of the thrust tilt -T, since eq 14 has no pitch-rate term in U_P",
)
def test_hover_pitch_damping_is_padfields():
    t = trim_level(0.0, P)
    k_beta = 0.5 * N_B * E_HINGE * S_BLADE * OMEGA0**2
    thrust = float(loads(t.state, t.control, P).thrust)
    m_q = _d_dq(lambda xx, uu: float(rhs(xx, uu, P)[State.Q]), t.state, t.control)
    reference = -(16.0 / (LOCK * OMEGA0)) * (k_beta + thrust * H_R) / I_YY
    assert m_q == pytest.approx(reference, rel=0.10)


# ---------------------------------------------------------------- options and geometry not in the default vehicle
def test_the_three_torque_forms_agree_in_hover_and_energy_is_the_power_balance(rng):
    """Eq 17: in hover (mu = mu_V = 0, w = v_z = 0) forms (a), (b), (c) are one expression, lam C_T + profile;
    in forward flight form (b) is the power balance P = T (nu - v_z) + P_0 (1 + 4.6 mu_V^2) + D_F V [L]."""
    forms = {k: ModelParams(options=ModelOptions(torque=k)) for k in ("exact", "paper", "energy")}
    x = np.array([-200.0, 0.0, 0.0, 0.0, 0.0, OMEGA0])
    q = {k: float(loads(x, np.radians([6.0, 0.0]), p).torque) for k, p in forms.items()}
    assert q["paper"] == pytest.approx(q["exact"], rel=1e-12) and q["energy"] == pytest.approx(q["exact"], rel=1e-12)
    xs, us = _forward_flight_states(rng, 20)
    ld = loads(xs, us, forms["energy"])
    for i in range(len(xs)):
        omega_r = xs[i, State.OMEGA] * R
        speed = np.hypot(xs[i, State.VX], xs[i, State.VZ])
        mu_v = speed / omega_r
        thrust, nu = float(ld.thrust[i]), float(ld.induced_velocity[i])
        p0 = RHO * AREA * omega_r**3 * SIGMA * C_D / 8.0
        power = thrust * (nu - xs[i, State.VZ]) + p0 * (1.0 + 4.6 * mu_v**2) + 0.5 * RHO * FLAT_PLATE * speed**3
        assert float(ld.torque[i]) * xs[i, State.OMEGA] == pytest.approx(power, rel=1e-9)


def test_shaft_tilt_turns_the_rotor_with_the_shaft_and_its_moment_arms_are_the_cross_product(rng):
    """A shaft tilted forward by delta sees the flow of a fuselage pitched by theta - delta (rotor loads equal);
    the pitch moment of T (along the shaft) and H (rearward in the hub plane) applied at the hub (l_R aft, h_R
    up) is r x F in body axes (x forward, z up): M = r_x F_z - r_z F_x."""
    delta = np.radians(5.0)
    tilted = ModelParams(vehicle=dataclasses.replace(V, shaft_tilt=delta))
    x, u = _forward_flight_states(rng, 20)
    ld = loads(x, u, tilted)
    x0 = x.copy()
    x0[:, State.THETA] -= delta
    ref = loads(x0, u, P)
    for name in ("thrust", "h_force", "torque", "beta1c", "induced_velocity"):
        np.testing.assert_allclose(getattr(ld, name), getattr(ref, name), rtol=1e-9, atol=1e-12, err_msg=name)
    t, h = ld.thrust, ld.h_force
    f_x = t * np.sin(delta) - h * np.cos(delta)  # body axes: shaft (sin d, cos d), hub-plane forward (cos d, -sin d)
    f_z = t * np.cos(delta) + h * np.sin(delta)
    r_x, r_z = -L_R, H_R
    pitch = ld.hub_moment + (r_x * f_z - r_z * f_x) - ld.tail_lift * np.cos(ld.alpha_f) * L_H
    d = rhs(x, u, tilted)
    np.testing.assert_allclose(d[:, State.Q], pitch / I_YY, rtol=1e-10, atol=1e-13)
    # earth axes (x forward, z up): the body force rotated by theta, drag opposing the velocity
    th = x[:, State.THETA]
    speed = np.hypot(x[:, State.VX], x[:, State.VZ])
    fx_e = f_x * np.cos(th) - f_z * np.sin(th) - ld.drag * x[:, State.VX] / speed
    fz_e = f_x * np.sin(th) + f_z * np.cos(th) + ld.drag * x[:, State.VZ] / speed  # v_z is down
    np.testing.assert_allclose(d[:, State.VX], fx_e / MASS, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(d[:, State.VZ], G - fz_e / MASS, rtol=1e-10, atol=1e-12)


def test_normalisation_scales_are_eq_18(rng):
    # eq 18: x1 = z/(10 R), x2 = 100 v_x/(Omega0 R), x3 = 100 v_z/(Omega0 R), x4 = 10 theta, x5 = 1000 q/Omega0,
    # x6 = Omega/Omega0, with R = 8.53 m and Omega0 R = 209.9 m/s written out
    x = np.array([-55.0, 20.0, 3.0, 0.1, 0.02, 20.0])
    xn = normalize_state(x, P)
    expected = [-55.0 / 85.3, 2000.0 / (OMEGA0 * R), 300.0 / (OMEGA0 * R), 1.0, 20.0 / OMEGA0, 20.0 / OMEGA0]
    np.testing.assert_allclose(xn, expected, rtol=1e-12)
    assert OMEGA0 * R == pytest.approx(209.9, abs=0.05)


def test_inflow_solution_columns_are_the_signed_nu_h_and_the_inflow_ratios(rng):
    """(tau, f_I, f_momentum, iterations): tau = sign(T) sqrt(|T|/(2 rho A)) (momentum theory, eq 9) and
    f_I tau the ideal induced velocity; out of the vortex-ring band f_I is Glauert's root at (vc, vx)."""
    x, u = _forward_flight_states(rng, 40)
    sol = inflow_solution(x, u, P)
    ld = loads(x, u, P)
    thrust = np.asarray(ld.thrust)
    tau = np.sign(thrust) * np.sqrt(np.abs(thrust) / (2.0 * RHO * AREA))
    np.testing.assert_allclose(sol[:, 0], tau, rtol=1e-9)
    f_g = cheeseman_bennett_velocity_factor((Z0 + 200.0) / R)
    np.testing.assert_allclose(sol[:, 0] * sol[:, 1] * KAPPA * f_g, ld.induced_velocity, rtol=1e-9)
    assert np.all(sol[:, 3] >= 1)
    for i in range(len(x)):
        th = x[i, State.THETA]
        ub = x[i, State.VX] * np.cos(th) - x[i, State.VZ] * np.sin(th)
        wb = x[i, State.VX] * np.sin(th) + x[i, State.VZ] * np.cos(th)
        vc, vx = -wb / sol[i, 0], abs(ub) / abs(sol[i, 0])
        if vc >= -0.5 and (2 * vc + 3) ** 2 + vx * vx >= 2.0:
            assert sol[i, 2] == pytest.approx(_glauert_inflow_ratio(vc, vx), rel=1e-9)


def test_a_small_positive_rotor_speed_is_a_state_not_an_error():
    # only Omega <= 0 is refused (model.md: the rotor speed must be positive); 0.5 rad/s is a (dire) state
    x = np.array([-50.0, 10.0, 5.0, 0.0, 0.0, 0.5])
    assert np.all(np.isfinite(rhs(x, np.radians([5.0, 0.0]), P)))

"""Longitudinal 3-DOF autorotation dynamics (spec model.md sec. 2, paper eq 8) and the normalisation (eq 18).

State ``x = (z, v_x, v_z, theta, q, Omega)`` (m, m/s, m/s, rad, rad/s, rad/s; z down, v_z > 0 descending),
control ``u = (theta0, theta1s)`` (rad; collective at 0.75 R and longitudinal cyclic, theta1s < 0 forward).

:func:`rhs` is the batched right-hand side used by everything numerical. It solves the implicit coupling of
induced velocity and thrust per state with a bracketed Illinois iteration inside a numba kernel, then evaluates
the shared equations of :mod:`autorot.model.rotor` and :func:`derivatives_given_inflow`. The same shared
functions, called with CasADi symbols and the induced velocity as an algebraic variable, give the direct method
its model, so the equations exist once.

Examples
--------
>>> import numpy as np
>>> from autorot.model import ModelParams, rhs, State
>>> params = ModelParams()
>>> x = np.array([[-55.0, 20.0, 0.0, np.radians(-3.7), 0.0, params.vehicle.rotor_speed_nominal]])
>>> xdot = rhs(x, np.radians([[5.0, -2.0]]), params)
>>> xdot.shape, bool(xdot[0, State.OMEGA] < 0)  # engine off: the rotor slows down
((1, 6), True)
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numba
import numpy as np
from numba.extending import register_jitable

from ._inflow import MAX_ITERATIONS, momentum_inflow_ratio, solve_hover_inflow, solve_hover_inflow_from
from ._params import ModelParams, Param
from .rotor import (
    coning,
    ground_effect_factor,
    h_force_induced,
    h_force_profile,
    limited_thrust_coefficient,
    longitudinal_flapping,
    torque_coefficient,
)

__all__ = [
    "Control",
    "Loads",
    "State",
    "control_scale",
    "derivatives_given_inflow",
    "denormalize_control",
    "denormalize_state",
    "induced_velocity",
    "inflow_solution",
    "loads",
    "normalize_control",
    "normalize_state",
    "normalized_rhs",
    "rhs",
    "rk4",
    "state_scale",
]


class State(IntEnum):
    """Indices of the 3-DOF state vector."""

    Z = 0  # m, down positive (z = -height)
    VX = 1  # m/s, forward
    VZ = 2  # m/s, down positive (descent rate)
    THETA = 3  # rad, nose-up positive
    Q = 4  # rad/s, pitch rate
    OMEGA = 5  # rad/s, rotor speed


class Control(IntEnum):
    """Indices of the control vector."""

    COLLECTIVE = 0  # rad, theta0 at 0.75 R
    CYCLIC = 1  # rad, theta1s (negative = forward stick)


N_STATE = len(State)
N_CONTROL = len(Control)


# ---------------------------------------------------------------------------------------------------------
# Shared equations (numpy arrays, numba scalars, CasADi symbols)
# ---------------------------------------------------------------------------------------------------------
@register_jitable
def air_velocity(vx, vz, p):
    """(v_x, v_z) relative to the air from the ground-relative ones: minus the steady wind (m/s).

    The aerodynamics see only these; in still air the subtraction of 0.0 returns its operand bit for bit.
    """
    return vx - p[Param.WIND_X], vz - p[Param.WIND_Z]


@register_jitable
def hub_plane_velocities(vx, vz, theta, p):
    """(u, w): air velocities along and normal to the hub plane, w down positive (eq 11, shaft tilt included).

    ``vx``, ``vz`` are air-relative (:func:`air_velocity`).
    """
    ts = theta - p[Param.SHAFT_TILT]
    return vx * np.cos(ts) - vz * np.sin(ts), vx * np.sin(ts) + vz * np.cos(ts)


@register_jitable
def wheel_depths(theta, p):
    """Depths below the CG (m) of the main and the tail wheels at pitch ``theta`` (nose-up positive)."""
    c, s = np.cos(theta), np.sin(theta)
    main = p[Param.GEAR_MAIN_BELOW] * c - p[Param.GEAR_MAIN_FWD] * s
    tail = p[Param.GEAR_TAIL_BELOW] * c + p[Param.GEAR_TAIL_AFT] * s
    return main, tail


@register_jitable
def wheel_offset(theta, p):
    """D(theta): how far the lowest wheel is below the reference point (the main wheels at level attitude), m.

    0 at level attitude; for the S-58 (tail wheel 9 m aft, 1.44 m below the CG; main wheels 1 m ahead, 1.96 m
    below) the tail wheel is the lowest above ~3 deg nose up, D(12 deg) = 1.32 m, D(24 deg) = 3.02 m.
    """
    main, tail = wheel_depths(theta, p)
    return np.maximum(main, tail) - p[Param.GEAR_MAIN_BELOW]


@register_jitable
def wheel_offset_slope(theta, p):
    """dD/dtheta (m/rad) of :func:`wheel_offset`: that of the lowest wheel (the mean of both where they tie)."""
    main, tail = wheel_depths(theta, p)
    c, s = np.cos(theta), np.sin(theta)
    d_main = -p[Param.GEAR_MAIN_BELOW] * s - p[Param.GEAR_MAIN_FWD] * c
    d_tail = -p[Param.GEAR_TAIL_BELOW] * s + p[Param.GEAR_TAIL_AFT] * c
    return 0.5 * (d_main + d_tail) + 0.5 * np.sign(tail - main) * (d_tail - d_main)


@register_jitable
def reference_point_z(z, theta, p):
    """The reference point's z (m, down) from the state's: z itself, or ``z - D(theta)`` when z is the lowest
    wheel's (``ModelOptions.touchdown = "wheel"``). The ground effect is a function of the reference point's."""
    if p[Param.WHEEL_TOUCHDOWN] == 0.0:
        return z
    return z - wheel_offset(theta, p)


@register_jitable
def height_rate(vz, theta, q, p):
    """z' (m/s, down) of the state's height: v_z, plus ``D'(theta) q`` when z is the lowest wheel's."""
    if p[Param.WHEEL_TOUCHDOWN] == 0.0:
        return vz
    return vz + wheel_offset_slope(theta, p) * q


@register_jitable
def induced_velocity_inputs(z, vx, vz, theta, omega, p):
    """(u, w, Omega R, kappa f_G): what the inflow solve needs from the (ground-relative) state."""
    vxa, vza = air_velocity(vx, vz, p)
    u, w = hub_plane_velocities(vxa, vza, theta, p)
    return u, w, omega * p[Param.RADIUS], p[Param.KAPPA] * ground_effect_factor(reference_point_z(z, theta, p), p)


@register_jitable
def rotor_and_airframe_loads(z, vx, vz, theta, q, omega, theta0, theta1s, nu_m, p):
    """All loads of eq 8 given the ideal induced velocity ``nu_m`` (m/s), at the ground-relative state.

    Returns ``(T, H, Q, M_Y, D_F, L_H, alpha_F, c_t, c_h, c_q, beta0, beta1c, lam, mu, nu)``: thrust, H-force (N,
    rearward positive), rotor torque (N m, positive absorbing), hub moment (N m, nose-up positive), fuselage drag
    (N), tail lift (N), fuselage angle of attack (rad), coefficients, flapping (rad), inflow ratio, advance ratio,
    actual induced velocity (m/s).
    """
    u, w, omega_r, kappa_fg = induced_velocity_inputs(z, vx, vz, theta, omega, p)
    mu = u / omega_r
    nu = kappa_fg * nu_m  # eq 9: kappa applied once, inside nu
    lam = (nu - w) / omega_r  # eq 16
    c_t = limited_thrust_coefficient(theta0, theta1s, mu, lam, p)
    beta0 = coning(theta0, theta1s, mu, lam, omega, p)
    beta1c = longitudinal_flapping(theta0, theta1s, mu, lam, q, omega, p)
    c_hi = h_force_induced(theta0, theta1s, mu, lam, beta0, beta1c, p)
    c_h = h_force_profile(mu, p) + c_hi
    vxa, vza = air_velocity(vx, vz, p)  # the airframe loads see the air, as the rotor does
    speed = np.sqrt(vxa * vxa + vza * vza)
    c_q = torque_coefficient(c_t, c_hi, mu, lam, nu, w, vza, speed, omega_r, p)
    rho_a_vt2 = p[Param.RHO] * p[Param.DISC_AREA] * omega_r * omega_r
    thrust = rho_a_vt2 * c_t
    h_force = rho_a_vt2 * c_h
    torque = rho_a_vt2 * p[Param.RADIUS] * c_q
    # articulated-rotor hub moment from the hinge offset (Padfield's centre-spring form), nose-up positive
    hub_moment = -0.5 * p[Param.HINGE_OFFSET] * p[Param.N_BLADES] * omega * omega * p[Param.BLADE_MOMENT] * beta1c
    drag = 0.5 * p[Param.RHO] * p[Param.FLAT_PLATE] * speed * speed
    ub = vxa * np.cos(theta) - vza * np.sin(theta)
    wb = vxa * np.sin(theta) + vza * np.cos(theta)
    alpha_f = np.arctan2(wb, ub)
    tail_lift = 0.5 * p[Param.RHO] * speed * speed * p[Param.HT_AREA] * p[Param.HT_SLOPE] * alpha_f
    return (
        thrust,
        h_force,
        torque,
        hub_moment,
        drag,
        tail_lift,
        alpha_f,
        c_t,
        c_h,
        c_q,
        beta0,
        beta1c,
        lam,
        mu,
        nu,
    )


@register_jitable
def derivatives_given_inflow(z, vx, vz, theta, q, omega, theta0, theta1s, nu_m, p):
    """Eq 8: the six state derivatives given the ideal induced velocity ``nu_m`` (the inflow residual = 0).

    The state is ground-relative and so are z' (:func:`height_rate`: v_z, or the lowest wheel's rate) and the
    accelerations (a steady wind moves the frame uniformly); the loads are those of the air-relative velocity
    (:func:`air_velocity`).
    """
    ld = rotor_and_airframe_loads(z, vx, vz, theta, q, omega, theta0, theta1s, nu_m, p)
    thrust, h_force, torque, hub_moment, tail_lift, alpha_f = ld[0], ld[1], ld[2], ld[3], ld[5], ld[6]
    m = p[Param.MASS]
    ts = theta - p[Param.SHAFT_TILT]
    vxa, vza = air_velocity(vx, vz, p)
    speed = np.sqrt(vxa * vxa + vza * vza)
    # D_F opposes the air velocity: D cos(gamma_v) = 0.5 rho f V v_x, D sin(gamma_v) = 0.5 rho f V v_z
    half_rho_f_v = 0.5 * p[Param.RHO] * p[Param.FLAT_PLATE] * speed
    vx_dot = -(thrust * np.sin(ts) + h_force * np.cos(ts) + half_rho_f_v * vxa) / m
    vz_dot = -(thrust * np.cos(ts) - h_force * np.sin(ts) + half_rho_f_v * vza) / m + p[Param.GRAVITY]
    tilt = p[Param.SHAFT_TILT]
    arm_t = p[Param.HUB_AFT] * np.cos(tilt) + p[Param.HUB_HEIGHT] * np.sin(tilt)
    arm_h = p[Param.HUB_HEIGHT] * np.cos(tilt) - p[Param.HUB_AFT] * np.sin(tilt)
    q_dot = (hub_moment - thrust * arm_t + h_force * arm_h - tail_lift * np.cos(alpha_f) * p[Param.HT_ARM]) / p[
        Param.IYY
    ]
    omega_dot = -torque / p[Param.ROTOR_INERTIA]
    return height_rate(vz, theta, q, p), vx_dot, vz_dot, q, q_dot, omega_dot


# ---------------------------------------------------------------------------------------------------------
# Numeric kernels
# ---------------------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def ideal_induced_velocity(z, vx, vz, theta, omega, theta0, theta1s, p):
    """nu_m = nu_h f_I (m/s) from the coupled inflow solve; returns (nu_m, iterations)."""
    uu, ww, omega_r, kappa_fg = induced_velocity_inputs(z, vx, vz, theta, omega, p)
    tau, f_i, it = solve_hover_inflow(uu, ww, theta0, theta1s, omega_r, kappa_fg, p)
    return tau * f_i, it


@numba.njit(cache=True)
def _solve_batch(x, u, p, nu_out, it_out):
    for i in range(x.shape[0]):
        nu_out[i], it_out[i] = ideal_induced_velocity(x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 5], u[i, 0], u[i, 1], p)


@numba.njit(cache=True)
def derivative_given_inflow_into(x, u0, u1, nu_m, p, out):
    """:func:`derivatives_given_inflow` at one SI state ``x`` (6,) into ``out`` (6,) (which may be ``x``)."""
    d = derivatives_given_inflow(x[0], x[1], x[2], x[3], x[4], x[5], u0, u1, nu_m, p)
    for k in range(6):
        out[k] = d[k]


@numba.njit(cache=True)
def derivative_into(x, u0, u1, p, out):
    """Eq 8 at one SI state ``x`` (6,) and control (u0, u1) into ``out`` (6,); True if the inflow solve failed.

    The cold solve (:func:`~autorot.model._inflow.solve_hover_inflow`): what :func:`rhs` and :func:`rk4` use.
    """
    nu_m, it = ideal_induced_velocity(x[0], x[1], x[2], x[3], x[5], u0, u1, p)
    derivative_given_inflow_into(x, u0, u1, nu_m, p, out)
    return it > MAX_ITERATIONS


@numba.njit(cache=True)
def derivative_from_into(x, u0, u1, p, out, tau_start, f_start):
    """:func:`derivative_into` with the thrust balance warm-started from a nearby solution: ``tau_start`` (m/s)
    and the momentum root ``f_start`` (NaN and -1: none; :func:`~autorot.model._inflow.solve_hover_inflow_from`).

    Returns (failed, tau, f_momentum): this solve's, to warm-start the next. The root is the cold solve's to
    ~1e-12 m/s wherever the balance has one; the bits of the derivative may differ from :func:`derivative_into`'s
    in the last digits.
    """
    uu, ww, omega_r, kappa_fg = induced_velocity_inputs(x[0], x[1], x[2], x[3], x[5], p)
    tau, f_i, f_mom, it = solve_hover_inflow_from(uu, ww, u0, u1, omega_r, kappa_fg, p, tau_start, f_start)
    derivative_given_inflow_into(x, u0, u1, tau * f_i, p, out)
    return it > MAX_ITERATIONS, tau, f_mom


@numba.njit(cache=True)
def rk4_into(x, u0, u1, dt, p, out, work):
    """One classical RK4 step of eq 8 from the SI state ``x`` (6,), the control held, into ``out`` (6,).

    ``work`` is scratch (5, 6). The arithmetic is written in the order of the numpy expression
    ``x + dt / 6 (k1 + 2 k2 + 2 k3 + k4)`` with stages at ``x + 0.5 dt k``, so both give the same bits.
    Returns status bits: 1 an inflow solve failed, 2 a stage reached a non-positive rotor speed.
    """
    k1, k2, k3, k4, xi = work[0], work[1], work[2], work[3], work[4]
    half = 0.5 * dt
    bad = 1 if derivative_into(x, u0, u1, p, k1) else 0
    for k in range(6):
        xi[k] = x[k] + half * k1[k]
    bad |= 2 if xi[5] <= 0.0 else (1 if derivative_into(xi, u0, u1, p, k2) else 0)
    for k in range(6):
        xi[k] = x[k] + half * k2[k]
    bad |= 2 if xi[5] <= 0.0 else (1 if derivative_into(xi, u0, u1, p, k3) else 0)
    for k in range(6):
        xi[k] = x[k] + dt * k3[k]
    bad |= 2 if xi[5] <= 0.0 else (1 if derivative_into(xi, u0, u1, p, k4) else 0)
    sixth = dt / 6.0
    for k in range(6):
        out[k] = x[k] + sixth * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])
    return bad


@numba.njit(cache=True)
def _rk4_batch(x, u, dt, p, out):
    work = np.empty((5, 6))
    bad = 0
    for i in range(x.shape[0]):
        bad |= rk4_into(x[i], u[i, 0], u[i, 1], dt, p, out[i], work)
    return bad


@numba.njit(cache=True)
def _rhs_batch(x, u, p, out):
    bad = 0
    for i in range(x.shape[0]):
        if derivative_into(x[i], u[i, 0], u[i, 1], p, out[i]):
            bad += 1
    return bad


def _as_batch(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    x = np.asarray(x, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    if x.shape[-1] != N_STATE or u.shape[-1] != N_CONTROL:
        raise ValueError(f"state must end in axis {N_STATE} and control in {N_CONTROL}; got {x.shape}, {u.shape}")
    shape = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
    xb = np.ascontiguousarray(np.broadcast_to(x, (*shape, N_STATE)).reshape(-1, N_STATE))
    ub = np.ascontiguousarray(np.broadcast_to(u, (*shape, N_CONTROL)).reshape(-1, N_CONTROL))
    if np.any(xb[:, State.OMEGA] <= 0.0):
        raise ValueError("rotor speed Omega must be positive")
    return xb, ub, shape


def rk4(x: np.ndarray, u: np.ndarray, dt: float, params: ModelParams) -> np.ndarray:
    """One classical RK4 step of length ``dt`` (s) of eq 8, controls held, for a batch (leading axes broadcast).

    The compiled form of ``x + dt/6 (k1 + 2 k2 + 2 k3 + k4)`` with :func:`rhs` at the four stages (the same
    bits; tests/model); it raises where :func:`rhs` would at any stage.
    """
    xb, ub, shape = _as_batch(x, u)
    out = np.empty_like(xb)
    bad = _rk4_batch(xb, ub, float(dt), params.vector, out)
    if bad & 2:
        raise ValueError("rotor speed Omega must be positive")
    if bad & 1:
        raise FloatingPointError("inflow solve failed to converge in an RK4 stage")
    return out.reshape(*shape, N_STATE)


def rhs(x: np.ndarray, u: np.ndarray, params: ModelParams) -> np.ndarray:
    """State derivative dx/dt of eq 8 for a batch (leading axes broadcast between ``x`` and ``u``).

    Parameters
    ----------
    x : array (..., 6)
        States (z m, v_x m/s, v_z m/s, theta rad, q rad/s, Omega rad/s).
    u : array (..., 2)
        Controls (theta0 rad at 0.75 R, theta1s rad).
    params : ModelParams

    Returns
    -------
    array (..., 6), in SI units per second.
    """
    xb, ub, shape = _as_batch(x, u)
    out = np.empty_like(xb)
    bad = _rhs_batch(xb, ub, params.vector, out)
    if bad:
        raise FloatingPointError(f"inflow solve failed to converge for {bad} state(s)")
    return out.reshape(*shape, N_STATE)


def induced_velocity(x: np.ndarray, u: np.ndarray, params: ModelParams) -> np.ndarray:
    """Ideal induced velocity nu_m (m/s) solving the inflow residual; the actual one is kappa f_G nu_m."""
    xb, ub, shape = _as_batch(x, u)
    nu = np.empty(xb.shape[0])
    it = np.empty(xb.shape[0], dtype=np.int64)
    _solve_batch(xb, ub, params.vector, nu, it)
    if np.any(it > MAX_ITERATIONS):
        raise FloatingPointError("inflow solve failed to converge")
    return nu.reshape(shape)


@dataclass(frozen=True, kw_only=True)
class Loads:
    """Rotor and airframe loads at a batch of states (SI units; angles in rad)."""

    thrust: np.ndarray
    h_force: np.ndarray
    torque: np.ndarray
    hub_moment: np.ndarray
    drag: np.ndarray
    tail_lift: np.ndarray
    alpha_f: np.ndarray
    c_t: np.ndarray
    c_h: np.ndarray
    c_q: np.ndarray
    beta0: np.ndarray
    beta1c: np.ndarray
    inflow_ratio: np.ndarray
    advance_ratio: np.ndarray
    induced_velocity: np.ndarray


def loads(x: np.ndarray, u: np.ndarray, params: ModelParams) -> Loads:
    """All loads of eq 8 at a batch of states (vectorised numpy evaluation of the shared equations)."""
    nu_m = induced_velocity(x, u, params)
    xb, ub, shape = _as_batch(x, u)
    cols = [xb[:, k] for k in range(N_STATE)] + [ub[:, 0], ub[:, 1]]
    values = rotor_and_airframe_loads(*cols, nu_m.reshape(-1), params.vector)
    names = [
        "thrust", "h_force", "torque", "hub_moment", "drag", "tail_lift", "alpha_f", "c_t", "c_h", "c_q",
        "beta0", "beta1c", "inflow_ratio", "advance_ratio", "induced_velocity",
    ]  # fmt: skip
    return Loads(**{n: np.broadcast_to(v, xb.shape[:1]).reshape(shape) for n, v in zip(names, values, strict=True)})


# ---------------------------------------------------------------------------------------------------------
# Normalisation (eq 18): x1 = z/(10R), x2 = 100 v_x/(Omega0 R), x3 = 100 v_z/(Omega0 R), x4 = 10 theta,
# x5 = 1000 q/Omega0, x6 = Omega/Omega0; u1 = 10 theta0, u2 = 10 theta1s. Time stays in seconds.
# ---------------------------------------------------------------------------------------------------------
def state_scale(params: ModelParams) -> np.ndarray:
    """Factors s with x_normalised = s * x (eq 18)."""
    v = params.vehicle
    vt = v.tip_speed_nominal
    return np.array(
        [1.0 / (10.0 * v.rotor_radius), 100.0 / vt, 100.0 / vt, 10.0, 1000.0 / v.rotor_speed_nominal,
         1.0 / v.rotor_speed_nominal]
    )  # fmt: skip


def control_scale(params: ModelParams) -> np.ndarray:
    """Factors with u_normalised = s * u (eq 18)."""
    del params
    return np.array([10.0, 10.0])


def normalize_state(x: np.ndarray, params: ModelParams) -> np.ndarray:
    return np.asarray(x, dtype=float) * state_scale(params)


def denormalize_state(xn: np.ndarray, params: ModelParams) -> np.ndarray:
    return np.asarray(xn, dtype=float) / state_scale(params)


def normalize_control(u: np.ndarray, params: ModelParams) -> np.ndarray:
    return np.asarray(u, dtype=float) * control_scale(params)


def denormalize_control(un: np.ndarray, params: ModelParams) -> np.ndarray:
    return np.asarray(un, dtype=float) / control_scale(params)


def normalized_rhs(xn: np.ndarray, un: np.ndarray, params: ModelParams) -> np.ndarray:
    """d x_normalised / dt (per second) of the normalised state, for the dynamic programming."""
    s = state_scale(params)
    return rhs(np.asarray(xn) / s, denormalize_control(un, params), params) * s


@numba.njit(cache=True)
def _inflow_batch(x, u, p, out):
    for i in range(x.shape[0]):
        uu, ww, omega_r, kappa_fg = induced_velocity_inputs(x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 5], p)
        tau, f_i, it = solve_hover_inflow(uu, ww, u[i, 0], u[i, 1], omega_r, kappa_fg, p)
        vc = -ww / tau if tau != 0.0 else 0.0
        vx = abs(uu) / abs(tau) if tau != 0.0 else 0.0
        f_mom, _ = momentum_inflow_ratio(vc, vx)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = tau, f_i, f_mom, it


def inflow_solution(x: np.ndarray, u: np.ndarray, params: ModelParams) -> np.ndarray:
    """(tau, f_I, f_momentum, iterations) per state: signed nu_h (m/s), blended and momentum inflow ratios.

    The algebraic variables of the direct method's formulation, and a window into the inflow solve.
    """
    xb, ub, shape = _as_batch(x, u)
    out = np.empty((xb.shape[0], 4))
    _inflow_batch(xb, ub, params.vector, out)
    return out.reshape(*shape, 4)

"""Rotor aerodynamics of the 3-DOF model (spec model.md sec. 3, paper eqs 9-17).

Every function here is the single definition of its equation. The functions use only arithmetic and numpy
ufuncs on their arguments, so the same code evaluates

* numpy arrays (vectorised, any broadcastable shapes),
* scalars inside numba-compiled kernels (``register_jitable``), and
* CasADi ``SX`` symbols (numpy ufuncs dispatch to CasADi), for the direct-method baseline.

Branches are taken only on parameters (Python floats), never on state values, so they stay valid for symbols.
Conventions (model.md sec. 1): inflow ``lam = nu/(Omega R) - w/(Omega R)`` positive down through the disc;
``mu = u/(Omega R)``; collective ``theta0`` at 0.75 R; ``theta1s < 0`` is forward cyclic; ``beta1c > 0`` tilts the
disc forward; H positive rearward.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from ._params import Param

__all__ = [
    "blended_inflow_ratio",
    "coning",
    "ground_effect_factor",
    "h_force_induced",
    "h_force_profile",
    "longitudinal_flapping",
    "momentum_residual",
    "momentum_weight",
    "momentum_weight_slope",
    "balance_inflow_ratio",
    "thrust_balance_residual",
    "limited_thrust_coefficient",
    "thrust_limit_holds",
    "thrust_coefficient",
    "torque_coefficient",
    "vrs_inflow_ratio",
    "vrs_inflow_slopes",
    "vrs_metric",
]

# Johnson's empirical vortex-ring fit (NASA TM-73244; model.md eq 10): f_I = vc (k3 vc^2 + kx vx^2 + k1)
VRS_K3 = 0.373
VRS_KX = 0.598
VRS_K1 = -1.991


@register_jitable
def thrust_coefficient(theta0, theta1s, mu, lam, p):
    """C_T of eq 13 (uniform inflow, hub plane, tip loss B); ``theta0`` at 0.75 R."""
    b = p[Param.TIP_LOSS]
    tw = p[Param.TWIST]
    return (
        0.5
        * p[Param.SIGMA]
        * p[Param.LIFT_SLOPE]
        * (
            (theta0 - 0.75 * tw) * (b**3 / 3.0 + mu * mu * b / 2.0)
            + tw * (b**4 / 4.0 + mu * mu * b * b / 4.0)
            - lam * b * b / 2.0
            + mu * theta1s * b * b / 2.0
        )
    )


@register_jitable
def limited_thrust_coefficient(theta0, theta1s, mu, lam, p):
    """C_T of eq 13 held to ``C_T / sigma <= p[BLADE_LOADING_MAX]`` where that entry is set (> 0): the rotor's
    stall (``ModelOptions.blade_loading_max``); eq 13 itself without it."""
    c_t = thrust_coefficient(theta0, theta1s, mu, lam, p)
    cap = p[Param.BLADE_LOADING_MAX]
    if cap > 0.0:
        return np.fmin(c_t, cap * p[Param.SIGMA])
    return c_t


@register_jitable
def thrust_limit_holds(theta0, theta1s, mu, lam, p):
    """Whether :func:`limited_thrust_coefficient` holds C_T at its limit here (eq 13's C_T is beyond it)."""
    cap = p[Param.BLADE_LOADING_MAX]
    return cap > 0.0 and thrust_coefficient(theta0, theta1s, mu, lam, p) > cap * p[Param.SIGMA]


@register_jitable
def coning(theta0, theta1s, mu, lam, omega, p):
    """beta_0 of eq 15 (rad): aerodynamic coning minus the blade-weight term (3/2) g/(Omega^2 R)."""
    b = p[Param.TIP_LOSS]
    tw = p[Param.TWIST]
    return (p[Param.LOCK] / 8.0) * (
        (theta0 - 0.75 * tw) * (1.0 + mu * mu) * b**4
        + 0.8 * tw * (1.0 + 5.0 / 6.0 * mu * mu) * b**5
        - 4.0 / 3.0 * (lam - mu * theta1s) * b**3
    ) - 1.5 * p[Param.GRAVITY] / (omega * omega * p[Param.RADIUS])


@register_jitable
def longitudinal_flapping(theta0, theta1s, mu, lam, q, omega, p):
    """beta_1c of eq 15 (B = 1), plus the optional pitch-rate lag (16/gamma)(q/Omega)/(1 - mu^2/2)."""
    denom = 1.0 - 0.5 * mu * mu
    beta1c = -(8.0 / 3.0) * mu * (theta0 - 0.75 * (lam - mu * theta1s)) / denom - theta1s
    return beta1c + p[Param.PITCH_DAMPING] * (16.0 / p[Param.LOCK]) * (q / omega) / denom


@register_jitable
def h_force_profile(mu, p):
    """C_H0 = (sigma c_d / 8)(3 mu + 1.98 mu^2) (eq 14)."""
    return p[Param.SIGMA] * p[Param.PROFILE_DRAG] / 8.0 * (3.0 * mu + 1.98 * mu * mu)


@register_jitable
def h_force_induced(theta0, theta1s, mu, lam, beta0, beta1c, p):
    """C_Hi of eq 14 with tip loss B (B = 1 reduces to the printed form, without its spurious beta0 beta1c term)."""
    b = p[Param.TIP_LOSS]
    tw = p[Param.TWIST]
    return (
        0.5
        * p[Param.SIGMA]
        * p[Param.LIFT_SLOPE]
        * (
            theta0 * (-(b**3) * beta1c / 3.0 + b * lam * mu / 2.0)
            + tw * (-(b**4) * beta1c / 4.0 + b**3 * beta1c / 4.0 + b * b * lam * mu / 4.0 - 3.0 * b * lam * mu / 8.0)
            + theta1s * (lam - mu * beta1c) * b * b / 4.0
            + 0.75 * b * b * lam * beta1c
            + 0.25 * b * b * mu * (beta0 * beta0 + beta1c * beta1c)
        )
    )


@register_jitable
def torque_coefficient(c_t, c_hi, mu, lam, nu, w, vz, speed, omega_r, p):
    """C_Q of eq 17; positive when the rotor absorbs power.

    The option ``p[TORQUE]`` selects (0) the exact hub-plane torque lam C_T - mu C_Hi + profile, (1) the
    paper's literal formula with the body w, (2) the same with the descent rate ``vz`` and mu = V/(Omega R)
    (both relative to the air).
    """
    profile = p[Param.SIGMA] * p[Param.PROFILE_DRAG] / 8.0
    option = p[Param.TORQUE]
    if option == 0.0:
        return lam * c_t - mu * c_hi + profile * (1.0 + mu * mu)
    fuselage = 0.5 * p[Param.FLAT_PLATE] / p[Param.DISC_AREA]
    if option == 1.0:
        return nu / omega_r * c_t + profile * (1.0 + 4.6 * mu * mu) + fuselage * mu**3 - w / omega_r * c_t
    mu_v = speed / omega_r
    return nu / omega_r * c_t + profile * (1.0 + 4.6 * mu_v * mu_v) + fuselage * mu_v**3 - vz / omega_r * c_t


@register_jitable
def ground_effect_factor(z, p):
    """f_G = 1 - (R/(4h))^2 with h = -z + z0 (eq 12), h clamped at the on-ground hub height z0 (never below it)."""
    h = np.maximum(p[Param.Z0] - z, p[Param.Z0])
    return 1.0 - p[Param.GROUND_EFFECT] * (p[Param.RADIUS] / (4.0 * h)) ** 2


# ---------------------------------------------------------------------------------------------------------
# Induced velocity (eqs 9-10), in the variables of the spec: vc = -w/nu_h (climb positive), vx = u/nu_h and
# f_I = nu_ideal/nu_h. The thrust enters through tau = signed nu_h, tau|tau| = (Omega R)^2 C_T/2, so that negative
# thrust gives upward induced velocity (the mirrored flow: vc = -w/tau), which excludes the spurious
# negative-thrust momentum root.
# ---------------------------------------------------------------------------------------------------------
@register_jitable
def vrs_inflow_ratio(vc, vx):
    """Johnson's empirical vortex-ring fit f_I = vc (0.373 vc^2 + 0.598 vx^2 - 1.991) (eq 10)."""
    return vc * (VRS_K3 * vc * vc + VRS_KX * vx * vx + VRS_K1)


@register_jitable
def vrs_inflow_slopes(vc, vx):
    """(d f_I/d vc, d f_I/d vx) of :func:`vrs_inflow_ratio`."""
    return 3.0 * VRS_K3 * vc * vc + VRS_KX * vx * vx + VRS_K1, 2.0 * VRS_KX * vc * vx


@register_jitable
def vrs_metric(vc, vx):
    """Ellipse metric (2 vc + 3)^2 + vx^2: below 1 inside the vortex-ring region (eq 10)."""
    return (2.0 * vc + 3.0) ** 2 + vx * vx


@register_jitable
def momentum_residual(f, vc, vx):
    """f sqrt(vx^2 + (vc + f)^2) - 1: zero on momentum theory (eq 10, the square root of the quartic)."""
    return f * np.sqrt(vx * vx + (vc + f) ** 2) - 1.0


@register_jitable
def momentum_weight(metric, blend_width):
    """Weight of momentum theory against the VRS fit.

    A C^1 smoothstep that is exactly 0 on and inside the ellipse (metric <= 1) and exactly 1 for
    metric >= 1 + 2 blend_width, so the blend lies wholly outside the vortex-ring region, where the selected
    momentum root exists and is continuous, and the fit is used unchanged inside it. ``blend_width == 0`` is
    the hard switch of eq 10.
    """
    if blend_width > 0.0:
        t = np.minimum(np.maximum((metric - 1.0) / (2.0 * blend_width), 0.0), 1.0)
        return t * t * (3.0 - 2.0 * t)
    return 1.0 * (metric >= 1.0)


@register_jitable
def momentum_weight_slope(metric, blend_width):
    """d/d metric of :func:`momentum_weight` (0 for the hard switch, which is a step)."""
    if blend_width > 0.0:
        t = (metric - 1.0) / (2.0 * blend_width)
        if t <= 0.0 or t >= 1.0:
            return 0.0
        return 6.0 * t * (1.0 - t) / (2.0 * blend_width)
    return 0.0


@register_jitable
def blended_inflow_ratio(f_momentum, vc, vx, blend_width):
    """f_I from the (selected) momentum root and the VRS fit, blended by :func:`momentum_weight`."""
    s = momentum_weight(vrs_metric(vc, vx), blend_width)
    return s * f_momentum + (1.0 - s) * vrs_inflow_ratio(vc, vx)


@register_jitable
def thrust_balance_residual(tau, f_i, u, w, theta0, theta1s, omega_r, kappa_fg, p):
    """2 tau|tau|/(Omega R)^2 - C_T(lam): zero when the thrust implied by nu_h = |tau| is the blade-element one.

    The induced velocity is nu = kappa f_G tau f_I (eq 9) and lam = (nu - w)/(Omega R) (eq 16).
    """
    lam = balance_inflow_ratio(tau, f_i, w, omega_r, kappa_fg)
    return 2.0 * tau * abs(tau) / (omega_r * omega_r) - limited_thrust_coefficient(theta0, theta1s, u / omega_r, lam,
                                                                                   p)  # fmt: skip


@register_jitable
def balance_inflow_ratio(tau, f_i, w, omega_r, kappa_fg):
    """lam of eq 16 at signed nu_h = tau: ``(kappa f_G tau f_I - w) / (Omega R)`` (nu of eq 9)."""
    return (kappa_fg * tau * f_i - w) / omega_r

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
    "coning",
    "ground_effect_factor",
    "h_force_induced",
    "h_force_profile",
    "hover_inflow_squared",
    "inflow_residual",
    "longitudinal_flapping",
    "momentum_induced_velocity",
    "thrust_coefficient",
    "torque_coefficient",
    "vrs_blend_weight",
    "vrs_induced_velocity",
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
    paper's literal formula with the body w, (2) the same with the earth descent rate ``vz`` and mu = V/(Omega R).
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
# Induced velocity (eqs 9-10). Written in dimensional form with tau = signed nu_h, tau|tau| = (Omega R)^2 C_T/2,
# so that negative thrust gives upward induced velocity (the negative-thrust momentum root is excluded).
# With f = nu_m/tau and vc = -w/tau, vx = u/|tau| the momentum relation f = 1/sqrt(vx^2 + (vc + f)^2) becomes
# nu_m = tau|tau| / sqrt(u^2 + (nu_m - w)^2), and Johnson's fit nu_m = tau f_VRS(vc, vx) becomes the expression
# in vrs_induced_velocity. The floor on tau^2 only keeps the formulas finite at zero thrust, where the blend
# weight of the VRS branch is exactly zero.
# ---------------------------------------------------------------------------------------------------------
TAU2_FLOOR = 1e-10  # m^2/s^2


@register_jitable
def hover_inflow_squared(c_t, omega_r):
    """nu_h^2 = (Omega R)^2 |C_T| / 2, floored at TAU2_FLOOR (m^2/s^2)."""
    return np.maximum(0.5 * omega_r * omega_r * abs(c_t), TAU2_FLOOR)


@register_jitable
def momentum_induced_velocity(nu_m, u, w, c_t, omega_r):
    """Momentum-theory ideal induced velocity given the flow: tau|tau| / sqrt(u^2 + (nu_m - w)^2) (m/s)."""
    return 0.5 * omega_r * omega_r * c_t / np.sqrt(u * u + (nu_m - w) ** 2 + TAU2_FLOOR)


@register_jitable
def vrs_induced_velocity(u, w, tau2):
    """Johnson's vortex-ring fit in dimensional form: tau f_VRS(-w/tau, u/|tau|) (m/s); independent of sign(tau)."""
    return -w * (VRS_K3 * w * w / tau2 + VRS_KX * u * u / tau2 + VRS_K1)


@register_jitable
def vrs_metric(u, w, tau, tau2):
    """Ellipse metric (2 vc + 3)^2 + vx^2 with vc = -w/tau, vx = u/|tau|: < 1 inside the vortex-ring region."""
    return ((3.0 * tau - 2.0 * w) ** 2 + u * u) / tau2


@register_jitable
def vrs_blend_weight(metric, blend_width):
    """Weight of momentum theory: 1/2 (1 + tanh((E - 1)/width)); a hard switch at E = 1 when width == 0."""
    if blend_width > 0.0:
        return 0.5 * (1.0 + np.tanh((metric - 1.0) / blend_width))
    return 1.0 * (metric >= 1.0)


@register_jitable
def inflow_residual(nu_m, u, w, theta0, theta1s, omega_r, kappa_fg, p):
    """Residual nu_m - nu_model(nu_m) of the coupled blade-element / inflow system (m/s).

    ``nu_m`` is the ideal (momentum or vortex-ring) induced velocity; the actual one is kappa f_G nu_m (eq 9).
    The two inflow models are blended at the level of this fixed-point map (weight from the ellipse metric at
    the current thrust), which is continuous in the state and equal to either model outside the blend band.
    """
    mu = u / omega_r
    lam = (kappa_fg * nu_m - w) / omega_r
    c_t = thrust_coefficient(theta0, theta1s, mu, lam, p)
    tau2 = hover_inflow_squared(c_t, omega_r)
    tau = np.sqrt(tau2) * np.sign(c_t)
    s = vrs_blend_weight(vrs_metric(u, w, tau, tau2), p[Param.BLEND_WIDTH])
    nu_mom = momentum_induced_velocity(nu_m, u, w, c_t, omega_r)
    nu_vrs = vrs_induced_velocity(u, w, tau2)
    return nu_m - (s * nu_mom + (1.0 - s) * nu_vrs)

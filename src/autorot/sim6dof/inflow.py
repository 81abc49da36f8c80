"""Three-state Pitt-Peters dynamic inflow with the vortex-ring-state correction (spec B.3, B.4).

Induced velocity normal to the disc (positive down through it, i.e. along -z of the shaft frame whose
x points aft, y to starboard, z up)::

    v_i(r, psi) = v0 + vs (r/R) sin(psi) + vc (r/R) cos(psi)          (psi = 0 over the tail)

The states are kept **dimensional** (m/s). With ``lambda = v / (Omega R)`` and ``tau = Omega t`` the
classical non-dimensional form ``M dlambda/dtau + L^-1 lambda = (C_T, C_Ms, C_Mc)`` (Pitt & Peters,
Vertica 5(1), 1981; Peters & HaQuang, JAHS 33(4), 1988) multiplied by ``rho A (Omega R)^2`` becomes::

    rho A R M v_dot + rho A V Lt^-1 v = (T, M_s/R, M_c/R)

which does not involve Omega at all: the apparent mass of the air does not change when the rotor slows
down, so the equations stay valid through a rotor-speed decay. Here ``M = diag(128/(75 pi), 16/(45 pi),
16/(45 pi))``, ``V = diag(V_1, V_m, V_m)`` are mass-flow velocities and ``Lt`` is the velocity-free
part of L (``L = Lt V^-1``)::

    Lt = [[1/2, 0, -k], [0, 4/(1 + cos chi), 0], [k, 0, 4 cos chi/(1 + cos chi)]],  k = (15 pi/64) tan(chi/2)

**Sign of L13.** With the moment convention of the spec (C_Ms > 0: more lift on the advancing side;
C_Mc > 0: more lift aft) and lambda_c > 0 meaning more inflow aft, Pitt & Peters' matrix (written for a
nose-up pitch moment, C_M = -C_Mc) has L13 = -L31. The spec's transcription with L13 = +L31 makes
det(Lt) = 1 - 1.54 tan^2(chi/2), i.e. L singular at chi = 77.7 deg, in ordinary forward flight; with
the published sign det(Lt) = 1 + 0.54 tan^2(chi/2) > 0 for every chi. L31 (which alone sets the
quasi-steady ``lambda_c = (15 pi/32) tan(chi/2) lambda_0``) is the same in both.

**Mass flow and VRS correction (spec B.4).** Momentum theory gives ``V_1 = V_T = sqrt(V_x^2 + V_n^2)``
with ``V_n = V_c + v0`` the total flow through the disc (V_c: climb velocity along the shaft) and
``V_m = (V_x^2 + V_n (V_n + v0)) / V_T``. The correction replaces V_1 by ``V_eff = T / (2 rho A v0*)``
where ``v0* = kappa nu_h f_I(v_c/nu_h, V_x/nu_h)`` is the empirical steady inflow of spec model.md
eqs 9-10 (momentum theory outside the vortex-ring ellipse, Johnson's fit inside, blended): the steady
state then follows the empirical curve, the Pitt-Peters time constants are kept, and since
``V_eff = sqrt(V_x^2 + (V_c + nu)^2) / kappa`` outside the ellipse there is no singularity at
``V_T -> 0``. V_eff replaces V_T in the whole first column of L (it is the mass-flow parameter of the
lambda_0 mode), so the quasi-steady lambda_c / lambda_0 relation holds with the correction too.
Wake skew ``chi = atan(V_x / |V_n|)`` in [0, pi/2] (the wake leaves the disc downwards in the working
states and upwards in the windmill state; the skew is measured from that direction).

**Ground effect (spec B.7, option ``ModelConfig.ground_effect``, default on).** Cheeseman & Bennett (ARC
R&M 3021, 1955) replace the ground by an image rotor; in hover it lowers the induced velocity at the disc, at
the same thrust, by the factor ``f_G = 1 - (R/(4h))^2`` (h: hub height above the ground), i.e. the thrust at
equal power rises by ``1/f_G``. The states above stay the inflow the rotor would have out of ground effect
at the same loads (their dynamics, mass flows and time constants unchanged); the blades see the uniform
component reduced, ``f_G v0`` (:func:`ground_effect_inflow`), the harmonics ``vs, vc`` as they are. The
steady hover inflow is then ``kappa f_G nu_h f_I``, the 3-DOF model's (model.md eqs 9, 12) -- one
definition of ``f_G`` for both (``autorot._ground_effect``), with the same guard: h is held at or above the
on-ground hub height z0 (``f_G >= 0.761`` for the S-58), so the factor is finite and continuous down to and
below touchdown. The hover form is used rather than Cheeseman & Bennett's forward-flight form
``1 - (R/4h)^2 / (1 + (V/v_i)^2)`` so that the simulator and the planning model count on the same cushion;
at a touchdown (``|v_x| <= 3`` m/s against ``v_i ~ 10`` m/s, V/v_i <= 0.3) the two differ by <= 9 % of
the correction.

Examples
--------
>>> round(float(induced_velocity_ratio(0.0, 0.0)), 3)   # hover: nu = nu_h
1.0
>>> round(float(induced_velocity_ratio(-1.5, 0.0)), 3)  # deep in the vortex ring (spec table)
1.728
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._ground_effect import cheeseman_bennett_factor

__all__ = [
    "ground_effect_inflow",
    "PP_MASS",
    "momentum_ratio",
    "vrs_ratio",
    "induced_velocity_ratio",
    "lt_matrix",
    "l_matrix",
    "mass_flow",
    "inflow_derivative",
    "quasi_steady_inflow",
]

PP_MASS = np.array([128.0 / (75.0 * math.pi), 16.0 / (45.0 * math.pi), 16.0 / (45.0 * math.pi)])
_K15 = 15.0 * math.pi / 64.0
# width of the tanh blend between momentum theory and the VRS fit, in the ellipse metric (model.md eq 10)
_BLEND_WIDTH = 0.05


@njit(cache=True)
def _g(f, vc, vx):
    return f * f * ((f + vc) * (f + vc) + vx * vx) - 1.0


@njit(cache=True)
def _bisect(a, b, vc, vx):
    for _ in range(64):
        m = 0.5 * (a + b)
        if _g(m, vc, vx) < 0.0:
            a = m
        else:
            b = m
    return 0.5 * (a + b)


@njit(cache=True)
def momentum_ratio(vc: float, vx: float) -> float:
    """Momentum-theory ``f = nu/nu_h`` for climb ``vc`` and edgewise ``vx`` (both / nu_h), model.md eq 10.

    Solves ``h(f) = f^2 ((f + vc)^2 + vx^2) = 1``; keeps the largest positive root in the normal working
    state (``vc >= -1.5``) and the smallest in the windmill-brake state. The critical points of h,
    ``f = (-3 vc -+ sqrt(vc^2 - 8 vx^2))/4``, split (0, inf) into monotone pieces, so each root is found
    by bisection on a bracket that holds exactly one: deterministic, bounded, no NaN. Inside the
    vortex-ring ellipse the windmill root may not exist; there the local maximum of h (the closest
    approach, continuous with the root at the ellipse) is returned -- it is only ever used with a
    small weight in the blend of :func:`induced_velocity_ratio`.
    """
    hi = (1.0 if -vc < 1.0 else -vc) + 1.0  # g(hi) >= 0 (h(hi) >= 1) by construction
    disc = vc * vc - 8.0 * vx * vx
    if vc >= 0.0 or disc < 0.0:
        return _bisect(0.0, hi, vc, vx)  # h increasing on f > 0: one root
    sq = math.sqrt(disc)
    fa = (-3.0 * vc - sq) / 4.0  # local maximum of h
    fb = (-3.0 * vc + sq) / 4.0  # local minimum of h
    if vc >= -1.5:
        if _g(fb, vc, vx) < 0.0:
            return _bisect(fb, hi, vc, vx)
        return _bisect(0.0, fa, vc, vx)
    if _g(fa, vc, vx) >= 0.0:
        return _bisect(0.0, fa, vc, vx)
    return fa


@njit(cache=True)
def vrs_ratio(vc: float, vx: float) -> float:
    """Johnson's empirical vortex-ring fit ``f = vc (0.373 vc^2 + 0.598 vx^2 - 1.991)`` (model.md eq 10)."""
    return vc * (0.373 * vc * vc + 0.598 * vx * vx - 1.991)


@njit(cache=True)
def _ratio(vc, vx, blend):
    metric = (2.0 * vc + 3.0) ** 2 + vx * vx
    if not blend:
        return momentum_ratio(vc, vx) if metric >= 1.0 else vrs_ratio(vc, vx)
    w = 0.5 * (1.0 + math.tanh((metric - 1.0) / _BLEND_WIDTH))
    if w > 1.0 - 1e-15:
        return momentum_ratio(vc, vx)
    if w < 1e-15:
        return vrs_ratio(vc, vx)
    return w * momentum_ratio(vc, vx) + (1.0 - w) * vrs_ratio(vc, vx)


@njit(cache=True)
def _ratio_array(vc, vx, blend, out):  # pragma: no cover - thin loop
    for i in range(vc.shape[0]):
        out[i] = _ratio(vc[i], vx[i], blend)


def induced_velocity_ratio(vc, vx, blend: bool = True) -> np.ndarray:
    """Empirical ``f_I = nu/nu_h`` (model.md eq 10), vectorised.

    Parameters
    ----------
    vc : array_like
        Climb velocity through the disc over nu_h (``-w/nu_h``; negative in descent), 1.
    vx : array_like
        Edgewise velocity over nu_h, 1.
    blend : bool
        Blend momentum theory and the VRS fit across the ellipse boundary (model.md ``vrs_blend``).
    """
    a, b = np.broadcast_arrays(np.asarray(vc, dtype=np.float64), np.asarray(vx, dtype=np.float64))
    out = np.empty(a.size)
    _ratio_array(np.ascontiguousarray(a).ravel(), np.ascontiguousarray(b).ravel(), blend, out)
    return out.reshape(a.shape)


@njit(cache=True)
def lt_inverse(chi: float) -> np.ndarray:
    """Inverse of the velocity-free matrix Lt(chi) (see the module docstring), closed form."""
    x = math.tan(0.5 * chi)
    k = _K15 * x
    c = math.cos(chi)
    d = 4.0 / (1.0 + c)
    e = 4.0 * c / (1.0 + c)
    det = 0.5 * e + k * k
    out = np.zeros((3, 3))
    out[0, 0] = e / det
    out[0, 2] = k / det
    out[2, 0] = -k / det
    out[2, 2] = 0.5 / det
    out[1, 1] = 1.0 / d
    return out


def lt_matrix(chi: float) -> np.ndarray:
    """Velocity-free Pitt-Peters matrix Lt(chi), with the published sign of L13 (module docstring)."""
    k = _K15 * math.tan(0.5 * chi)
    c = math.cos(chi)
    return np.array([[0.5, 0.0, -k], [0.0, 4.0 / (1.0 + c), 0.0], [k, 0.0, 4.0 * c / (1.0 + c)]])


def l_matrix(chi: float, v1: float, vm: float) -> np.ndarray:
    """Dimensional ``L = Lt V^-1`` with ``V = diag(v1, vm, vm)`` (m/s), so that ``v = L F/(rho A)``."""
    return lt_matrix(chi) / np.array([v1, vm, vm])[None, :]


@njit(cache=True)
def mass_flow(
    v0: float, thrust: float, vx: float, vc: float, rho: float, area: float, kappa: float, vrs: bool, v_floor: float
) -> tuple[float, float, float]:
    """Mass-flow velocities and wake skew ``(V_1, V_m, chi)`` (m/s, m/s, rad).

    Parameters
    ----------
    v0 : float
        Mean induced velocity (state), m/s.
    thrust : float
        Aerodynamic rotor thrust along the shaft, N.
    vx, vc : float
        Hub velocity relative to the air: edgewise speed and climb speed along the shaft, m/s.
    rho, area : float
        Air density (kg/m^3) and disc area (m^2).
    kappa : float
        Induced-power factor applied to the empirical inflow (model.md eq 9); used with ``vrs`` only.
    vrs : bool
        Use the VRS-corrected V_eff (spec B.4) instead of the momentum V_T (pure Pitt-Peters).
    v_floor : float
        Lower bound of the mass-flow velocities, m/s (keeps L finite at zero flow and zero thrust).
    """
    vn = vc + v0
    vt = math.sqrt(vx * vx + vn * vn)
    chi = math.atan2(vx, abs(vn))
    vm = (vx * vx + vn * (vn + v0)) / vt if vt > 1e-12 else 0.0
    if vrs:
        nuh = math.sqrt(abs(thrust) / (2.0 * rho * area))
        if nuh > 1e-6:
            f = _ratio(vc / nuh, vx / nuh, True)
            v1 = nuh / (kappa * f) if f > 1e-12 else 1e12
        else:
            v1 = math.sqrt(vx * vx + vc * vc) / kappa
    else:
        v1 = vt
    if v1 < v_floor:
        v1 = v_floor
    if vm < v1:
        # V_m < V_1 happens only where momentum theory is not valid (vortex ring, turbulent wake);
        # bound it by the lambda_0 mass flow (hover: V_m = 2 V_1; high speed: V_m -> V_1)
        vm = v1
    return v1, vm, chi


@njit(cache=True)
def inflow_derivative(
    v: np.ndarray, forcing: np.ndarray, v1: float, vm: float, chi: float, rho: float, area: float, radius: float
) -> np.ndarray:
    """Time derivative of the induced-velocity states ``(v0, vs, vc)`` (m/s^2).

    ``forcing = (T, M_s/R, M_c/R)`` in N (M_s: aerodynamic moment of the lift about the shaft-frame
    x axis sense "more lift to starboard", M_c: "more lift aft").
    """
    li = lt_inverse(chi)
    out = np.empty(3)
    for i in range(3):
        s = li[i, 0] * v[0] + li[i, 1] * v[1] + li[i, 2] * v[2]
        vv = v1 if i == 0 else vm
        out[i] = (forcing[i] / (rho * area) - vv * s) / (radius * PP_MASS[i])
    return out


@njit(cache=True)
def ground_effect_inflow(v0: float, hub_height: float, radius: float, hub_z0: float, on: float) -> tuple[float, float]:
    """The uniform induced velocity the blades see in ground effect, and the factor: ``(f_G v0, f_G)``.

    Parameters
    ----------
    v0 : float
        Uniform Pitt-Peters state (the out-of-ground-effect inflow at the same loads), m/s.
    hub_height : float
        Height of the rotor hub above the ground, m.
    radius, hub_z0 : float
        Rotor radius and the on-ground hub height (the guard of ``f_G``), m.
    on : float
        1.0 with ground effect, 0.0 without (then ``f_G = 1`` and ``v0`` is returned unchanged).
    """
    f_g = cheeseman_bennett_factor(radius, hub_height, hub_z0, on)
    return f_g * v0, f_g


def quasi_steady_inflow(forcing: np.ndarray, v1: float, vm: float, chi: float, rho: float, area: float) -> np.ndarray:
    """Steady state ``v = L F / (rho A)`` of :func:`inflow_derivative` for fixed mass flows (m/s)."""
    return l_matrix(chi, v1, vm) @ (np.asarray(forcing, dtype=np.float64) / (rho * area))

"""Numeric solution of the induced velocity (eqs 9-10): root selection and the coupled thrust balance.

Numba kernels; the equations they solve are the shared ones of :mod:`autorot.model.rotor`.
"""

from __future__ import annotations

import numba
import numpy as np

from ._params import Param
from .rotor import (
    balance_inflow_ratio,
    blended_inflow_ratio,
    momentum_residual,
    momentum_weight,
    momentum_weight_slope,
    thrust_balance_residual,
    thrust_coefficient,
    thrust_limit_holds,
    vrs_inflow_ratio,
    vrs_inflow_slopes,
    vrs_metric,
)

MAX_ITERATIONS = 100  # both solves stop far earlier; reaching this flags non-convergence
MOMENTUM_TOL = 1e-14  # relative step at which the momentum Newton iteration stops
TAU_TOL = 1e-12  # m/s, bracket width at which the thrust-balance iteration stops
TAU_FLOOR = 1e-9  # m/s: |nu_h| below this is zero thrust (no induced velocity)
NEWTON_TOL = 1e-13  # relative Newton step at which the thrust-balance Newton iteration stops
# the ellipse metric's margin about the blend band [1, 1 + 2 width] where a warm-started root is re-solved cold:
# the roots of the balances with three roots among 1.3 M random box states lie at metrics 0.996 ... 1.155
# (width 0.05: the band is [1, 1.1]), within 0.005 below and 0.055 above it (tests/model/test_inflow_warm.py)
MULTI_ROOT_MARGIN = 0.1


@numba.njit(cache=True)
def momentum_inflow_ratio(vc, vx):
    """Momentum-theory f_I with the spec's root selection; see :func:`momentum_inflow_ratio_from`."""
    return momentum_inflow_ratio_from(vc, vx, -1.0)


@numba.njit(cache=True)
def momentum_root_is_unique(vc, vx):
    """True when h(f) = f sqrt(vx^2 + (vc + f)^2) - 1 increases on f > 0, so its positive root is unique.

    h'(f) > 0 <=> 2 f^2 + 3 vc f + vc^2 + vx^2 > 0, which holds for every f > 0 when vc >= 0 or when that
    quadratic has no real roots, vc^2 < 8 vx^2.
    """
    return vc >= 0.0 or vc * vc < 8.0 * vx * vx


@numba.njit(cache=True)
def momentum_inflow_ratio_from(vc, vx, f_start):
    """Momentum-theory f_I with the spec's root selection (model.md sec. 3).

    Largest positive root of f^4 + 2 vc f^3 + (vc^2 + vx^2) f^2 - 1 = 0 for vc >= -1.5 (normal working state),
    smallest for vc < -1.5 (windmill brake). Safeguarded Newton on h(f) = f sqrt(vx^2 + (vc + f)^2) - 1 started
    from the side of the wanted root: from f0 = max(1, 1 - vc), above every root (h > 0 there) and in the convex
    part of h, for the largest; from 0 (h = -1), in the concave part, for the smallest. The bracket
    [lo, hi] with h(lo) < 0 < h(hi) is kept, and a step leaving it is replaced by bisection, so the iteration
    always converges. ``f_start > 0`` warm-starts the iteration (a solution at a nearby flow) where the root is
    unique, and is ignored elsewhere, so the selected root never depends on it.

    Each iteration evaluates h once at the iterate f (the count returned); without a positive slope h'(f) there
    is no Newton step and it bisects. It stops when the Newton step is at most MOMENTUM_TOL (1 + f), returning
    f minus that step, or when a bisection halves a bracket no wider than MOMENTUM_TOL (1 + f), returning the
    midpoint. Returns (f, iterations); iterations = MAX_ITERATIONS + 1 flags non-convergence.
    """
    lo, hi = 0.0, max(1.0, 1.0 - vc)
    if f_start > 0.0 and momentum_root_is_unique(vc, vx):
        f = min(max(f_start, lo), hi)
    elif _smallest_root_wanted(vc, vx):
        hi = 1.0  # the smallest root lies in (0, 1]: outside the vortex-ring ellipse h(1) >= 0
        f = lo
    else:
        f = hi
    return _momentum_newton(vc, vx, lo, hi, f)


@numba.njit(cache=True)
def _smallest_root_wanted(vc, vx):
    """The windmill brake's rule of :func:`momentum_inflow_ratio_from`: vc < -1.5 and h(1) >= 0."""
    return vc < -1.5 and momentum_residual(1.0, vc, vx) >= 0.0


@numba.njit(cache=True)
def momentum_inflow_ratio_near(vc, vx, f_start):
    """:func:`momentum_inflow_ratio_from` with the warm start ``f_start > 0`` taken where h has turning points too.

    Where h(f) = f sqrt(vx^2 + (vc + f)^2) - 1 is not monotone (vc < 0, vc^2 >= 8 vx^2) it increases on
    (0, f_dn] and [f_up, inf), f_dn, f_up = (-3 vc -+ sqrt(vc^2 - 8 vx^2))/4 (the roots of h' = 0), and
    decreases between. The root the cold iteration selects is confined to one of those pieces
    (:func:`_monotone_piece`), where it is the only root; the iteration starts at ``f_start`` clamped into it.
    So the root never depends on the start. The iteration may stop one step early (``_momentum_newton``'s
    ``early``). Returns (f, iterations).
    """
    if f_start <= 0.0:
        return momentum_inflow_ratio_from(vc, vx, f_start)
    if momentum_root_is_unique(vc, vx):
        lo, hi = 0.0, max(1.0, 1.0 - vc)
    else:
        lo, hi = _monotone_piece(vc, vx)
        if lo < 0.0:
            return momentum_inflow_ratio_from(vc, vx, -1.0)
    return _momentum_newton(vc, vx, lo, hi, min(max(f_start, lo), hi), True)


@numba.njit(cache=True)
def _monotone_piece(vc, vx):
    """(lo, hi) with h(lo) <= 0 <= h(hi) on a piece where h increases, holding the root
    :func:`momentum_inflow_ratio_from` selects, for vc < 0, vc^2 >= 8 vx^2; (-1, -1) if none is found.

    The smallest root in (0, 1] (the windmill brake's rule): on (0, min(f_dn, 1)] if h is positive at its end,
    else on [f_up, 1]. The largest (below max(1, 1 - vc), where h > 0): on [f_up, max(1, 1 - vc)] if
    h(f_up) <= 0, else h > 0 on [f_dn, inf) and it lies in (0, f_dn].
    """
    d = np.sqrt(vc * vc - 8.0 * vx * vx)
    f_dn, f_up = 0.25 * (-3.0 * vc - d), 0.25 * (-3.0 * vc + d)
    if _smallest_root_wanted(vc, vx):
        if f_dn >= 1.0:
            return 0.0, 1.0
        if momentum_residual(f_dn, vc, vx) >= 0.0:
            return 0.0, f_dn
        if f_up <= 1.0:
            return f_up, 1.0
        return -1.0, -1.0
    if momentum_residual(f_up, vc, vx) <= 0.0:
        return f_up, max(1.0, 1.0 - vc)
    return 0.0, f_dn


@numba.njit(cache=True)
def _momentum_newton(vc, vx, lo, hi, f, early=False):
    """The safeguarded Newton iteration of :func:`momentum_inflow_ratio_from` from f in the bracket [lo, hi];
    with ``early`` it also stops one step earlier where the quadratic contraction bounds that step's error
    below MOMENTUM_TOL (1 + f) (:func:`_last_newton_step`)."""
    last = np.inf
    for it in range(MAX_ITERATIONS):
        s = np.sqrt(vx * vx + (vc + f) ** 2)
        h = f * s - 1.0
        if h < 0.0:
            lo = f
        else:
            hi = f
        dh = s + f * (vc + f) / s if s > 0.0 else 0.0
        if dh > 0.0:
            step = h / dh
            if abs(step) <= MOMENTUM_TOL * (1.0 + f):
                return f - step, it + 1
            f_new = f - step
            if early and _last_newton_step(step, last, 1.0 + f, MOMENTUM_TOL) and lo <= f_new <= hi:
                return f_new, it + 1
            last = abs(step)
        else:
            f_new = -1.0  # forces bisection
        if not (lo <= f_new <= hi):
            f_new, last = 0.5 * (lo + hi), np.inf
            if hi - lo <= MOMENTUM_TOL * (1.0 + f):
                return f_new, it + 1
        f = f_new
    return f, MAX_ITERATIONS + 1


@numba.njit(cache=True)
def inflow_ratio(vc, vx, blend_width):
    """f_I(vc, vx): selected momentum root, Johnson's VRS fit inside the ellipse, blended across its edge."""
    f_i, _, it = _inflow_ratio_from(vc, vx, blend_width, -1.0)
    return f_i, it


@numba.njit(cache=True)
def _inflow_ratio_from(vc, vx, blend_width, f_start):
    s = momentum_weight(vrs_metric(vc, vx), blend_width)
    f_mom, it = momentum_inflow_ratio_from(vc, vx, f_start) if s > 0.0 else (-1.0, 0)
    return blended_inflow_ratio(f_mom, vc, vx, blend_width), f_mom, it


@numba.njit(cache=True)
def _balance(tau, u, w, theta0, theta1s, omega_r, kappa_fg, p, f_start=-1.0):
    """Thrust-balance residual at signed nu_h = tau, with f_I evaluated at the mirrored flow vc = -w/tau.

    Returns (residual, f_I, f_momentum); ``f_start`` warm-starts the momentum root where that is safe.
    """
    if abs(tau) < TAU_FLOOR:
        return thrust_balance_residual(0.0, 0.0, u, w, theta0, theta1s, omega_r, kappa_fg, p), 0.0, -1.0
    f_i, f_mom, _ = _inflow_ratio_from(-w / tau, abs(u) / abs(tau), p[Param.BLEND_WIDTH], f_start)
    return thrust_balance_residual(tau, f_i, u, w, theta0, theta1s, omega_r, kappa_fg, p), f_i, f_mom


@numba.njit(cache=True)
def _momentum_root_slopes(f, vc, vx):
    """(d f/d vc, d f/d vx) of a momentum root f of h(f) = f sqrt(vx^2 + (vc + f)^2) - 1 (implicit function)."""
    s = np.sqrt(vx * vx + (vc + f) ** 2)
    if s <= 0.0:
        return 0.0, 0.0
    h_f = s + f * (vc + f) / s
    if h_f == 0.0:
        return 0.0, 0.0
    return -(f * (vc + f) / s) / h_f, -(f * vx / s) / h_f


@numba.njit(cache=True)
def thrust_lam_slope(theta0, theta1s, mu, p):
    """d C_T / d lam of eq 13, a constant of the control and the advance ratio (C_T is linear in lam)."""
    return thrust_coefficient(theta0, theta1s, mu, 1.0, p) - thrust_coefficient(theta0, theta1s, mu, 0.0, p)


@numba.njit(cache=True)
def _balance_slope(tau, u, w, theta0, theta1s, omega_r, kappa_fg, p, f_start):
    """:func:`_balance` at tau != 0 with its derivative: (residual, d residual / d tau, f_I, f_momentum)."""
    ct_lam = thrust_lam_slope(theta0, theta1s, u / omega_r, p)
    r, dr, f_i, f_mom, _, _, _, _, _ = _balance_with_slopes(tau, u, w, theta0, theta1s, omega_r, kappa_fg, p,
                                                            f_start, ct_lam)  # fmt: skip
    return r, dr, f_i, f_mom


@numba.njit(cache=True)
def _balance_with_slopes(tau, u, w, theta0, theta1s, omega_r, kappa_fg, p, f_start, ct_lam, near=False):
    """:func:`_balance_slope` given ``ct_lam`` (:func:`thrust_lam_slope`), with what a next iterate's momentum
    start needs: (residual, d residual / d tau, f_I, f_momentum, d f_I / d tau, vc, vx, d f_mom / d vc,
    d f_mom / d vx); the momentum slopes are 0 where momentum theory has no weight (f_momentum = -1). With
    ``near`` the momentum root is :func:`momentum_inflow_ratio_near`'s (the warm start taken everywhere).

    The chain rule through vc = -w/tau, vx = |u|/|tau|: the VRS fit and the blend weight differentiated in
    closed form, the momentum root by the implicit function theorem, C_T through lam (C_T is linear in lam).
    """
    au, at = abs(u), abs(tau)
    vc, vx = -w / tau, au / at
    dvc, dvx = w / (tau * tau), -au / (tau * at)  # d vc / d tau, d vx / d tau
    bw = p[Param.BLEND_WIDTH]
    metric = vrs_metric(vc, vx)
    s = momentum_weight(metric, bw)
    f_vrs = vrs_inflow_ratio(vc, vx)
    gv_c, gv_x = vrs_inflow_slopes(vc, vx)
    dfi = (1.0 - s) * (gv_c * dvc + gv_x * dvx)
    f_mom, gm_c, gm_x = -1.0, 0.0, 0.0
    if s > 0.0:
        if near:
            f_mom, _ = momentum_inflow_ratio_near(vc, vx, f_start)
        else:
            f_mom, _ = momentum_inflow_ratio_from(vc, vx, f_start)
        gm_c, gm_x = _momentum_root_slopes(f_mom, vc, vx)
        ds = momentum_weight_slope(metric, bw) * (4.0 * (2.0 * vc + 3.0) * dvc + 2.0 * vx * dvx)
        dfi += s * (gm_c * dvc + gm_x * dvx) + ds * (f_mom - f_vrs)
    f_i = blended_inflow_ratio(f_mom, vc, vx, bw)
    r = thrust_balance_residual(tau, f_i, u, w, theta0, theta1s, omega_r, kappa_fg, p)
    dlam = kappa_fg * (f_i + tau * dfi) / omega_r
    if thrust_limit_holds(theta0, theta1s, u / omega_r, balance_inflow_ratio(tau, f_i, w, omega_r, kappa_fg), p):
        ct_lam = 0.0  # C_T held at its blade-loading limit does not change with lam
    return r, 4.0 * at / (omega_r * omega_r) - ct_lam * dlam, f_i, f_mom, dfi, vc, vx, gm_c, gm_x


@numba.njit(cache=True)
def _bracket(u, w, theta0, theta1s, omega_r, kappa_fg, p):
    """The bracket of the thrust-balance root: (status, a, ra, b, rb, d residual/d tau at b, f_I at b,
    f_momentum at b).

    The root has the sign opposite to the residual at tau = 0 (zero induced velocity). Starting from the
    thrust with no induced velocity, tau_1 = sqrt((Omega R)^2 |C_T(lam = -w/Omega R)|/2), the far end is
    doubled until the residual changes sign (more thrust brings more induced velocity and less blade-element
    thrust, so one step usually suffices), at most 30 times. status: 0 a bracket, 1 the root is tau = 0 (the
    residual there is exactly 0), 2 no sign change within the 30 doublings.
    """
    r0, _, _ = _balance(0.0, u, w, theta0, theta1s, omega_r, kappa_fg, p)
    if r0 == 0.0:
        return 1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0
    direction = -1.0 if r0 > 0.0 else 1.0
    b = direction * max(omega_r * np.sqrt(0.5 * abs(r0)), 1e-3)  # |b| >= 1e-3 > TAU_FLOOR: a slope exists
    rb, drb, fb_i, f_mom = _balance_slope(b, u, w, theta0, theta1s, omega_r, kappa_fg, p, -1.0)
    a, ra = 0.0, r0
    grow = 0
    while ra * rb > 0.0 and grow < 30:
        a, ra = b, rb
        b = 2.0 * b
        rb, drb, fb_i, f_mom = _balance_slope(b, u, w, theta0, theta1s, omega_r, kappa_fg, p, f_mom)
        grow += 1
    return (2 if ra * rb > 0.0 else 0), a, ra, b, rb, drb, fb_i, f_mom


@numba.njit(cache=True)
def solve_hover_inflow(u, w, theta0, theta1s, omega_r, kappa_fg, p):
    """Solve the coupled thrust/inflow balance for tau = signed nu_h (m/s).

    The bracket of :func:`solve_hover_inflow_bracketed` (:func:`_bracket`), then safeguarded Newton with the
    analytic derivative (:func:`_balance_slope`) from its regula-falsi point: each iterate narrows the bracket,
    a step leaving it is replaced by bisection; it stops when the Newton step is <= NEWTON_TOL (1 + |tau|) or
    the bracket is narrower than TAU_TOL (1 + |tau|), or returns at once on a residual of exactly 0; an iterate
    with |tau| < TAU_FLOOR, or MAX_ITERATIONS iterations, hand over to the bracketed solve. Where the bracket
    holds one root this is the bracketed solve's root (to its tolerance, ~1e-12 m/s) in ~half its residual
    evaluations. Returns (tau, f_I, iterations): the residual evaluations after the bracket's, MAX_ITERATIONS + 1
    (with NaN) when no bracket is found.
    """
    status, a, ra, b, rb, drb, f_i, f_mom = _bracket(u, w, theta0, theta1s, omega_r, kappa_fg, p)
    if status == 1:
        return 0.0, 0.0, 0
    if status == 2:
        return np.nan, np.nan, MAX_ITERATIONS + 1
    tau = b - rb / drb if drb != 0.0 else np.nan  # the first Newton step, from the far end
    if not (min(a, b) < tau < max(a, b)):
        tau = (a * rb - b * ra) / (rb - ra)
    for it in range(MAX_ITERATIONS):
        if abs(tau) < TAU_FLOOR:  # at zero thrust _balance_slope has no derivative: finish on the bracket
            break
        r, dr, f_i, f_mom = _balance_slope(tau, u, w, theta0, theta1s, omega_r, kappa_fg, p, f_mom)
        if r == 0.0:
            return tau, f_i, it + 1
        if r * ra > 0.0:
            a, ra = tau, r
        else:
            b, rb = tau, r
        step = r / dr if dr != 0.0 else np.nan
        if abs(step) <= NEWTON_TOL * (1.0 + abs(tau)) or abs(b - a) <= TAU_TOL * (1.0 + abs(tau)):
            return tau, f_i, it + 1
        new = tau - step
        if not (min(a, b) < new < max(a, b)):
            new = 0.5 * (a + b)
        tau = new
    return solve_hover_inflow_bracketed(u, w, theta0, theta1s, omega_r, kappa_fg, p)


@numba.njit(cache=True)
def solve_hover_inflow_bracketed(u, w, theta0, theta1s, omega_r, kappa_fg, p):
    """Solve the coupled thrust/inflow balance for tau = signed nu_h (m/s) by a bracket and regula falsi.

    The reference solve (and :func:`solve_hover_inflow`'s fallback): residuals only, no derivative.

    Bracket: the root has the sign opposite to the residual at tau = 0 (zero induced velocity). Starting from
    the thrust with no induced velocity, tau_1 = sqrt((Omega R)^2 |C_T(lam = -w/Omega R)|/2), the bracket is
    doubled until the residual changes sign (more thrust brings more induced velocity and less blade-element
    thrust, so one step usually suffices); then Illinois regula falsi (the residual kept at an end that stays
    twice in a row is halved), which stops on a residual of exactly 0 or when the bracket is no wider than
    TAU_TOL (1 + |c|) at the new point c, returning c. Returns (tau, f_I, iterations); iterations =
    MAX_ITERATIONS + 1 flags non-convergence (with NaN when no bracket is found).
    """
    status, a, ra, b, rb, _, _, f_mom = _bracket(u, w, theta0, theta1s, omega_r, kappa_fg, p)
    if status == 1:
        return 0.0, 0.0, 0
    if status == 2:
        return np.nan, np.nan, MAX_ITERATIONS + 1
    side = 0
    for it in range(MAX_ITERATIONS):
        c = (a * rb - b * ra) / (rb - ra)
        rc, fc_i, f_mom = _balance(c, u, w, theta0, theta1s, omega_r, kappa_fg, p, f_mom)
        if rc == 0.0 or abs(b - a) <= TAU_TOL * (1.0 + abs(c)):
            return c, fc_i, it + 1
        if rc * rb > 0.0:
            b, rb = c, rc
            if side == -1:
                ra *= 0.5
            side = -1
        else:
            a, ra = c, rc
            if side == 1:
                rb *= 0.5
            side = 1
    return c, fc_i, MAX_ITERATIONS + 1


@numba.njit(cache=True)
def _momentum_start(f_mom, gm_c, gm_x, vc, vx, vc_new, vx_new):
    """The momentum root at the flow (vc_new, vx_new) to first order from the root ``f_mom`` at (vc, vx) and its
    slopes (:func:`_momentum_root_slopes`); -1 (no start) where there was no root."""
    if f_mom <= 0.0:
        return -1.0
    return f_mom + gm_c * (vc_new - vc) + gm_x * (vx_new - vx)


@numba.njit(cache=True)
def _last_newton_step(step, last, scale, tol=NEWTON_TOL):
    """Whether the Newton step ``step`` after one of size ``last`` leaves an error below ``tol`` ``scale``.

    In Newton's quadratic regime the error after a step is ~K step^2, with K = |step|/last^2 measured from the
    two steps. The regime is taken to hold when the last step was already small (<= 1e-3 ``scale``) and the
    step contracted at least 100-fold; the estimate is taken 100 times larger, a margin for K varying between
    the iterates (the blend weight is only C^1). ``last`` is inf after a bisection or a doubling (no estimate).
    """
    a = abs(step)
    return last <= 1e-3 * scale and a <= 0.01 * last and 100.0 * a * a * a <= tol * scale * last * last


@numba.njit(cache=True)
def solve_hover_inflow_from(u, w, theta0, theta1s, omega_r, kappa_fg, p, tau_start, f_start):
    """:func:`solve_hover_inflow` warm-started from ``tau_start`` (m/s) and the momentum root ``f_start`` of a
    nearby solution (NaN and -1: none); returns (tau, f_I, f_momentum, iterations), f_momentum -1 where the
    cold solve answered or momentum theory has no weight.

    The root has the sign opposite to the residual r0 at tau = 0. The iteration (:func:`_newton_from`) starts
    at ``tau_start`` if it has that sign (and |tau_start| >= TAU_FLOOR), else at the cold bracket's first end
    sqrt((Omega R)^2 |r0|/2) (:func:`_bracket`). It keeps the bracket [a, b] established by the residuals'
    signs: a, the latest iterate with the residual of r0's sign (from a = 0), and b, one with the other sign
    once there is one. Each iterate takes the Newton step with the analytic derivative
    (:func:`_balance_with_slopes`, ``ct_lam`` computed once per solve); a step leaving (a, b) is replaced by
    bisection and, before there is a b, a step that does not move away from zero by doubling a (at most 30
    times). Each momentum root is warm-started from the previous iterate's, carried to first order along its
    slopes (:func:`_momentum_start`; :func:`momentum_inflow_ratio_near`, which takes the start where h is not
    monotone too). It stops as :func:`solve_hover_inflow` does, or one step earlier where
    the measured quadratic contraction bounds the error of that last step (:func:`_last_newton_step`; then
    tau and f_I are the stepped ones).

    Where the root found lies within MULTI_ROOT_MARGIN of the vortex-ring blend band (:func:`_near_blend_band`,
    about 6 % of random box states), or the iteration reaches |tau| < TAU_FLOOR, 30 doublings or
    MAX_ITERATIONS, the cold :func:`solve_hover_inflow` answers instead, bit for bit. The balance's three-root
    states (~1 in 1e4 random box states) have all their roots in that band, so the root returned never depends
    on the start: elsewhere the root is unique on its side and every bracket holds it, and the result is the
    cold solve's to ~1e-13 (1 + |tau|) (tests/model/test_inflow_warm.py).
    """
    r0 = thrust_balance_residual(0.0, 0.0, u, w, theta0, theta1s, omega_r, kappa_fg, p)  # _balance at tau = 0
    if r0 == 0.0:
        return 0.0, 0.0, -1.0, 0
    direction = -1.0 if r0 > 0.0 else 1.0
    if direction * tau_start >= TAU_FLOOR:  # False for NaN
        tau, f_s = tau_start, f_start
    else:
        tau, f_s = direction * max(omega_r * np.sqrt(0.5 * abs(r0)), 1e-3), -1.0  # _bracket's first end
    tau, f_i, f_mom, it = _newton_from(tau, f_s, r0, u, w, theta0, theta1s, omega_r, kappa_fg, p)
    if it > MAX_ITERATIONS or _near_blend_band(tau, u, w, p[Param.BLEND_WIDTH]):
        return _solve_hover_inflow_fallback(u, w, theta0, theta1s, omega_r, kappa_fg, p)
    return tau, f_i, f_mom, it


@numba.njit(cache=True)
def _near_blend_band(tau, u, w, blend_width):
    """Whether the flow at tau lies within MULTI_ROOT_MARGIN of the blend band, where the balance can have three
    roots (the warm-started solve hands such roots to the cold one)."""
    metric = vrs_metric(-w / tau, abs(u) / abs(tau))
    return 1.0 - MULTI_ROOT_MARGIN <= metric <= 1.0 + 2.0 * blend_width + MULTI_ROOT_MARGIN


@numba.njit(cache=True)
def _solve_hover_inflow_fallback(u, w, theta0, theta1s, omega_r, kappa_fg, p):
    """:func:`solve_hover_inflow` in :func:`solve_hover_inflow_from`'s return layout (no momentum root)."""
    tau, f_i, it = solve_hover_inflow(u, w, theta0, theta1s, omega_r, kappa_fg, p)
    return tau, f_i, -1.0, it


@numba.njit(cache=True)
def _newton_from(tau, f_s, r0, u, w, theta0, theta1s, omega_r, kappa_fg, p):
    """The iteration of :func:`solve_hover_inflow_from` from ``tau`` (the sign of the root) and the momentum
    start ``f_s``; ``r0`` the residual at tau = 0. Iterations MAX_ITERATIONS + 1: it gave up."""
    direction = -1.0 if r0 > 0.0 else 1.0
    ct_lam = thrust_lam_slope(theta0, theta1s, u / omega_r, p)
    a, ra, b, bounded, grow, last = 0.0, r0, 0.0, False, 0, np.inf
    for it in range(MAX_ITERATIONS):
        r, dr, f_i, f_mom, dfi, vc, vx, gm_c, gm_x = _balance_with_slopes(tau, u, w, theta0, theta1s, omega_r,
                                                                         kappa_fg, p, f_s, ct_lam, True)  # fmt: skip
        if r == 0.0:
            return tau, f_i, f_mom, it + 1
        if r * ra > 0.0:
            a = tau
        else:
            b, bounded = tau, True
        step = r / dr if dr != 0.0 else np.nan
        scale = 1.0 + abs(tau)
        if abs(step) <= NEWTON_TOL * scale or (bounded and abs(b - a) <= TAU_TOL * scale):
            return tau, f_i, f_mom, it + 1
        new = tau - step
        if _last_newton_step(step, last, scale) and (not bounded or min(a, b) < new < max(a, b)):
            return new, f_i - dfi * step, f_mom, it + 1
        last = abs(step)
        if bounded:
            if not (min(a, b) < new < max(a, b)):
                new, last = 0.5 * (a + b), np.inf
        elif not (direction * (new - a) > 0.0):
            new, grow, last = 2.0 * a, grow + 1, np.inf
            if grow > 30:
                break
        if abs(new) < TAU_FLOOR:
            break
        f_s = _momentum_start(f_mom, gm_c, gm_x, vc, vx, -w / new, abs(u) / abs(new))
        tau = new
    return np.nan, np.nan, -1.0, MAX_ITERATIONS + 1

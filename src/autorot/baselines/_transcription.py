"""Multiple-shooting transcription of the autorotation landing for CasADi (planner.md §1, §6, §8).

The decision vector, in normalised units (eq 18 for states and controls; ``tau`` in units of 10 m/s; the
final time in units of 10 s), is laid out as::

    w = [ T/10 | X_1 .. X_N (6 each) | U_0 .. U_{N-1} (2 each) | Z_{k,s} (2 each, 4 RK stages per interval) ]

The NLP parameter is the initial state ``X_0`` (with ``environment=True`` followed by the model's mass and steady
wind, :data:`autorot.baselines._casadi_model.ENVIRONMENT`), so one built solver serves every initial state (and
then every mass and wind). Each
interval ``[t_k, t_k + h]``, ``h = T/N``, is one classical RK4 step of the model with ``U_k`` held (the
zero-order hold of :class:`autorot.planning.Trajectory`); the RK4 stage states carry their own inflow
algebraic variables ``Z = (tau, f_mom)`` whose residual equations are constraints, so the implicit inflow of
model.md eq 9-10 is solved by the optimiser, not inside the dynamics. The model is
:func:`autorot.baselines._casadi_model.casadi_dynamics` (the shared equations evaluated on symbols) and the
stage cost is :func:`autorot.dp.problem.stage_cost_form` (the problem's own eq 19), integrated with the
problem's discount by the same RK4 quadrature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..dp.problem import Problem, stage_cost_form
from ..model import State
from ..model.longitudinal import control_scale, induced_velocity_inputs, state_scale
from ..model.rotor import momentum_weight, vrs_metric
from ._casadi_model import ENVIRONMENT, casadi_dynamics, symbolic_parameters

__all__ = ["Layout", "TranscriptionLimits", "build_nlp", "interval_function"]

N_STAGES = 4  # classical RK4
TAU_SCALE = 10.0  # m/s per unit of the tau variable (hover nu_h ~ 8.9 m/s)
TIME_SCALE = 10.0  # s per unit of the final-time variable
THRUST_RESIDUAL_SCALE = 100.0  # the thrust balance is in C_T units (C_T ~ 0.005); O(1) like the momentum one
COST_SCALE = 1e-3  # the objective is O(1e3) (W2 x2^2 ~ 1100 /s at 20 m/s): O(1) for the optimiser
FMOM_PIN_WIDTH = 0.1  # the momentum residual fades out over VRS metric 0.8 -> 1.0, inside the ellipse
FMOM_ANCHOR = 1.0  # f_mom deep inside the vortex-ring ellipse (unused there), the hover value


@dataclass(frozen=True, kw_only=True)
class TranscriptionLimits:
    """Bounds of the transcription, SI units (validated by :class:`autorot.baselines.direct.DirectOptions`)."""

    intervals: int
    final_time: tuple[float, float]  # s
    state_lower: np.ndarray  # (6,) path bounds on X_1..X_{N-1}
    state_upper: np.ndarray
    touchdown_lower: np.ndarray  # (6,) bounds on X_N (z = 0 and the margined landing limits)
    touchdown_upper: np.ndarray
    control_lower: np.ndarray  # (2,) rad
    control_upper: np.ndarray
    control_rate: float  # rad/s on both controls
    corridor_rate: float  # m/s: height >= corridor_rate * (time remaining) at X_1..X_{N-1}
    tau_range: tuple[float, float]  # m/s, signed nu_h
    f_mom_range: tuple[float, float]
    tau_per_omega_max: float | None = None  # m/s per rad/s: tau <= this x Omega (a blade-loading limit), or None


@dataclass(frozen=True)
class Layout:
    """Where each block of the decision vector lives (``n`` intervals)."""

    n: int

    @property
    def n_x(self) -> int:
        return 1 + (6 + 2 + 6 * (N_STAGES - 1) + 2 * N_STAGES) * self.n

    def split(self, w: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Normalised (T/10, X_1..X_N (n, 6), U (n, 2), S (n, 3, 6), Z (n, 4, 2)) from a decision vector."""
        w = np.asarray(w, dtype=float).ravel()
        n = self.n
        sizes = (6 * n, 2 * n, 6 * (N_STAGES - 1) * n, 2 * N_STAGES * n)
        edges = np.cumsum((1, *sizes))
        x, u, st, z = (w[a:b] for a, b in zip(edges[:-1], edges[1:], strict=True))
        return float(w[0]), x.reshape(n, 6), u.reshape(n, 2), st.reshape(n, N_STAGES - 1, 6), z.reshape(n, N_STAGES, 2)

    def join(self, t_scaled: float, x: np.ndarray, u: np.ndarray, st: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`split`."""
        return np.concatenate([[t_scaled], np.ravel(x), np.ravel(u), np.ravel(st), np.ravel(z)])


def _face_penalty_form(problem: Problem):
    """The stage-cost term of the box faces as a function of a normalised SX state (0 unless soft faces).

    With ``faces="soft"`` the problem's stage cost is eq 19 plus ``face_cost * sum_k depth_k^2``, depth_k in
    [0, 1] the normalised penetration into the layer of thickness ``face_layer`` x width inside each non-ground
    face (:meth:`autorot.dp.problem.Problem.face_penalty`, whose numpy form this mirrors term by term; a test
    pins them equal). Absorbing or clamped faces add nothing to the stage cost.
    """
    if getattr(problem, "faces", None) != "soft":
        return lambda yn: 0.0
    lo, hi = np.asarray(problem.lower, dtype=float), np.asarray(problem.upper, dtype=float)
    width = problem.face_layer * (hi - lo)

    def penalty(yn: ca.SX) -> ca.SX:
        total = 0.0
        for k in range(6):
            if k == State.Z:  # the ground (upper z face) is no face: only the ceiling counts
                depth = (lo[k] + width[k] - yn[k]) / width[k]
            else:
                depth = ca.fmax((yn[k] - (hi[k] - width[k])) / width[k], ((lo[k] + width[k]) - yn[k]) / width[k])
            total = total + ca.fmin(ca.fmax(depth, 0.0), 1.0) ** 2
        return problem.face_cost * total

    return penalty


def interval_function(problem: Problem, *, environment: bool = False) -> ca.Function:
    """``F(x0n[6], sn[18], un[2], zs[8], h, t0[, env[3]]) -> (defect[24], residual[8], cost)``: one lifted RK4
    interval.

    ``x0n`` is the normalised (eq 18) state at the start of the interval, ``sn`` the normalised RK4 stage
    states 2..4 (stage 1 is ``x0n``), ``un`` the normalised control held over the interval, ``zs`` the scaled
    algebraic variables of the four stages ``(tau/10, f_mom)``, ``h`` the step (s) and ``t0`` its start
    time (s, for the discount), ``env`` (with ``environment=True``) the model's mass (kg) and steady wind (m/s,
    :data:`ENVIRONMENT`) in place of the problem's model's. With ``k_i = f(s_i)``:

    - ``defect[0:18]`` = ``s_2 - (x0 + h/2 k_1)``, ``s_3 - (x0 + h/2 k_2)``, ``s_4 - (x0 + h k_3)``;
    - ``defect[18:24]`` = ``x0 + h/6 (k_1 + 2 k_2 + 2 k_3 + k_4)``, the RK4 end state (the caller subtracts
      the next node);
    - ``residual`` = the inflow residuals at the four stage states (scaled, zero on the model);
    - ``cost`` = the RK4 quadrature of ``int e^{-beta t} g dt`` over the interval (g the problem's stage cost:
      eq 19, plus the face term of ``faces="soft"``; unscaled).

    Lifting the stages (rather than composing four model evaluations in one expression) keeps every
    constraint a single model evaluation deep: the exact Hessian is a few times cheaper and Newton's method
    sees a less nonlinear problem; the end state is the same classical RK4 step.
    """
    f = casadi_dynamics(problem.model, environment=environment)
    sx = state_scale(problem.model).tolist()
    su = control_scale(problem.model).tolist()
    xn = ca.SX.sym("xn", 6)
    sn = ca.SX.sym("sn", 6 * (N_STAGES - 1))
    un = ca.SX.sym("un", 2)
    zs = ca.SX.sym("zs", 2 * N_STAGES)
    h = ca.SX.sym("h")
    t0 = ca.SX.sym("t0")
    env = ca.SX.sym("env", len(ENVIRONMENT)) if environment else None
    u_si = ca.vertcat(*[un[i] / su[i] for i in range(2)])

    par = symbolic_parameters(problem.model, env)
    face_penalty = _face_penalty_form(problem)

    def stage(yn: ca.SX, s: int) -> tuple[ca.SX, ca.SX, ca.SX]:
        y_si = ca.vertcat(*[yn[i] / sx[i] for i in range(6)])
        tau, f_mom = zs[2 * s] * TAU_SCALE, zs[2 * s + 1]
        xdot, res = f(y_si, u_si, ca.vertcat(tau, f_mom), *([] if env is None else [env]))
        dyn = ca.vertcat(*[xdot[i] * sx[i] for i in range(6)])
        # Inside the vortex-ring ellipse the blend gives momentum theory zero weight (model.md eq 10), so f_mom
        # does not enter the dynamics there, but its residual would still hold it on a momentum root, and the
        # roots fold inside the ellipse (measured: the optima sat on folds at metric 0.66-0.72, dr/df = 0, and
        # IPOPT regularised the KKT by up to 1e10). Deep inside, pin f_mom to FMOM_ANCHOR instead; the
        # homotopy weight is 1 wherever the blend weight is positive, so the transcription is exact wherever
        # f_mom matters.
        uu, ww, _, _ = induced_velocity_inputs(y_si[0], y_si[1], y_si[2], y_si[3], y_si[5], par)
        metric = vrs_metric(-ww / tau, ca.fabs(uu) / ca.fabs(tau))
        keep = momentum_weight(metric + 2.0 * FMOM_PIN_WIDTH, FMOM_PIN_WIDTH)  # 1 for metric >= 1
        r = ca.vertcat(res[0] * THRUST_RESIDUAL_SCALE, keep * res[1] + (1.0 - keep) * (f_mom - FMOM_ANCHOR))
        g = stage_cost_form(ca.vertsplit(yn), ca.vertsplit(un), problem.stage_weights)  # eq 19, per second
        return dyn, r, g + face_penalty(yn)

    s2, s3, s4 = sn[0:6], sn[6:12], sn[12:18]
    k1, r1, g1 = stage(xn, 0)
    k2, r2, g2 = stage(s2, 1)
    k3, r3, g3 = stage(s3, 2)
    k4, r4, g4 = stage(s4, 3)
    x1 = xn + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    defect = ca.vertcat(s2 - (xn + 0.5 * h * k1), s3 - (xn + 0.5 * h * k2), s4 - (xn + h * k3), x1)
    # RK4 on the augmented state c' = e^{-beta t} g: the quadrature of the discounted stage cost
    beta = problem.discount
    d0, dm, d1 = ca.exp(-beta * t0), ca.exp(-beta * (t0 + 0.5 * h)), ca.exp(-beta * (t0 + h))
    cost = h / 6.0 * (d0 * g1 + 2.0 * dm * (g2 + g3) + d1 * g4)
    inputs, names = [xn, sn, un, zs, h, t0], ["x0", "s", "u", "z", "h", "t0"]
    if env is not None:
        inputs, names = [*inputs, env], [*names, "env"]
    return ca.Function("rk4_interval", inputs, [defect, ca.vertcat(r1, r2, r3, r4), cost], names,
                       ["defect", "residual", "cost"])  # fmt: skip


def build_nlp(problem: Problem, limits: TranscriptionLimits, *, environment: bool = False
              ) -> tuple[dict, dict, Layout]:  # fmt: skip
    """The NLP ``{x, p, f, g}``, its bounds ``{lbx, ubx, lbg, ubg}`` (numpy) and the layout.

    ``p`` is the normalised initial state (6), with ``environment=True`` followed by the :data:`ENVIRONMENT`
    values (3, SI), which then replace the problem's model's.

    Constraint blocks, in order: RK4 stage and shooting defects (24N, = 0); inflow residuals (8N, = 0);
    control rate limits ``|U_{k+1} - U_k| <= r h`` as two linear rows each (4(N-1), <= 0); the descent
    corridor ``-z_k - c (T - t_k) >= 0`` for k = 1..N-1 (planner.md §8 pitfall 1: the first ground contact is
    the touchdown at X_N; with only "height >= 0" the optimiser skims the ground for seconds); with
    ``limits.tau_per_omega_max``, the blade-loading limit ``tau_{k,s} <= c Omega_{k,s}`` at every RK4 stage (4N,
    <= 0; C_T = 2 tau^2 / (Omega R)^2, so C_T / sigma <= L is tau <= Omega R sqrt(sigma L / 2), linear).
    """
    n = limits.intervals
    lay = Layout(n)
    sx = state_scale(problem.model)
    su = control_scale(problem.model)
    ns = 6 * (N_STAGES - 1)
    w = ca.MX.sym("w", lay.n_x)
    p = ca.MX.sym("p", 6 + (len(ENVIRONMENT) if environment else 0))
    x0n = p[:6]
    t_final = w[0] * TIME_SCALE
    sizes = (6 * n, 2 * n, ns * n, 2 * N_STAGES * n)
    edges = np.cumsum((1, *sizes)).tolist()
    x_free = ca.reshape(w[edges[0] : edges[1]], 6, n)
    u_all = ca.reshape(w[edges[1] : edges[2]], 2, n)
    s_all = ca.reshape(w[edges[2] : edges[3]], ns, n)
    z_all = ca.reshape(w[edges[3] : edges[4]], 2 * N_STAGES, n)
    x_start = ca.horzcat(x0n, x_free[:, : n - 1])
    h = t_final / n
    t0 = ca.DM(np.arange(n)).T * h  # (1, n) interval start times, s
    fmap = interval_function(problem, environment=environment).map(n)
    env = [ca.repmat(p[6:], 1, n)] if environment else []
    defect, residual, cost = fmap(x_start, s_all, u_all, z_all, ca.repmat(h, 1, n), t0, *env)
    defect = ca.vertcat(defect[:ns, :], x_free - defect[ns:, :])
    du = u_all[:, 1:] - u_all[:, : n - 1]  # normalised
    rate = ca.DM(su) * (limits.control_rate * h)  # (2, 1) normalised change allowed per interval
    rate_hi = ca.reshape(du - ca.repmat(rate, 1, n - 1), 2 * (n - 1), 1)
    rate_lo = ca.reshape(-du - ca.repmat(rate, 1, n - 1), 2 * (n - 1), 1)
    remaining = t_final * (1.0 - ca.DM(np.arange(1, n)).T / n)  # (1, n - 1), s
    corridor = (-x_free[State.Z, : n - 1] / float(sx[State.Z]) - limits.corridor_rate * remaining).T
    blocks = [ca.vec(defect), ca.vec(residual), rate_hi, rate_lo, corridor]
    n_loading = 0
    if limits.tau_per_omega_max is not None:
        omega_n = [x_start[State.OMEGA, :]] + [s_all[6 * j + State.OMEGA, :] for j in range(N_STAGES - 1)]
        c = limits.tau_per_omega_max / (TAU_SCALE * float(sx[State.OMEGA]))  # tau/10 per normalised Omega
        loading = [z_all[2 * j, :] - c * omega_n[j] for j in range(N_STAGES)]
        blocks.append(ca.vec(ca.vertcat(*loading)))
        n_loading = N_STAGES * n
    g = ca.vertcat(*blocks)
    nlp = {"x": w, "p": p, "f": COST_SCALE * ca.sum2(cost), "g": g}

    # bounds (normalised); X_N is the touchdown; the stage states get the path box widened by a quarter of
    # its width (they are RK4 intermediates, not trajectory points, so they only need to stay physical)
    x_lo = np.tile(np.asarray(limits.state_lower) * sx, (n, 1))
    x_hi = np.tile(np.asarray(limits.state_upper) * sx, (n, 1))
    x_lo[-1] = np.asarray(limits.touchdown_lower) * sx
    x_hi[-1] = np.asarray(limits.touchdown_upper) * sx
    width = (np.asarray(limits.state_upper) - np.asarray(limits.state_lower)) * sx
    s_lo = np.tile(np.asarray(limits.state_lower) * sx - 0.25 * width, (n, N_STAGES - 1, 1))
    s_hi = np.tile(np.asarray(limits.state_upper) * sx + 0.25 * width, (n, N_STAGES - 1, 1))
    u_lo = np.tile(np.asarray(limits.control_lower) * su, (n, 1))
    u_hi = np.tile(np.asarray(limits.control_upper) * su, (n, 1))
    z_lo = np.tile([limits.tau_range[0] / TAU_SCALE, limits.f_mom_range[0]], (n, N_STAGES, 1))
    z_hi = np.tile([limits.tau_range[1] / TAU_SCALE, limits.f_mom_range[1]], (n, N_STAGES, 1))
    t_lo, t_hi = (v / TIME_SCALE for v in limits.final_time)
    n_eq = (ns + 6) * n + 2 * N_STAGES * n
    n_ineq = 4 * (n - 1)
    bounds = {
        "lbx": lay.join(t_lo, x_lo, u_lo, s_lo, z_lo),
        "ubx": lay.join(t_hi, x_hi, u_hi, s_hi, z_hi),
        "lbg": np.concatenate(
            [np.zeros(n_eq), np.full(n_ineq, -math.inf), np.zeros(n - 1), np.full(n_loading, -math.inf)]
        ),
        "ubg": np.concatenate([np.zeros(n_eq), np.zeros(n_ineq), np.full(n - 1, math.inf), np.zeros(n_loading)]),
    }
    return nlp, bounds, lay

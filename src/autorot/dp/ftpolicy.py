"""Approximate policy iteration in the function-train format, each iterate one fit (FT-API).

FT-DP's value and modified policy iteration build each iterate by a cross of the operator's image of the
previous one, so every sweep adds one approximation error and the DP carries it along the 20-40 steps to the
ground (docs/dp.md). Here an iterate is one fit instead: the greedy policy of the current train is frozen at
M sampled states, and its value is fitted in one go to the fixed-policy Bellman equation of the
semi-Lagrangian scheme,

    v(x_i) = c_i + g_i v(x_i')      (x_i' the end of the step under the frozen control u_i)
    v(x_i) = c_i + g_i psi_i        (the step ends on the ground or an exit face: a known number)

The train is linear in each core (its hat basis), so with the other cores fixed the equations are linear in
one core's ``r_{k-1} N_k r_k`` entries, and the fit alternates over the cores, left to right and back
(alternating least squares, Holtz, Rohwedder & Schneider, SISC 34, 2012), with no minimum inside. Each core
solves one of two systems (``objective``):

* ``"galerkin"``: the residual made orthogonal to the core's basis at the sampled states, the projected
  Bellman equation that LSTD solves (Bradtke & Barto 1996; Lagoudakis & Parr, JMLR 4, 2003, LSPI);
* ``"residual"``: least squares of the Bellman residual at the samples (Bellman-residual minimisation;
  Bertsekas & Tsitsiklis, *Neuro-Dynamic Programming*, 1996, ch. 6; the scheme's steps are deterministic,
  so the squared residual at a sample is unbiased). It minimises something (each update cannot increase the
  linearised residual), but its solution's error is the residual's times the conditioning of ``I - g P``,
  which grows with the steps to the ground; measured on the landing grids it ends farther from the exact
  value than the projected equation (docs/dp.md).

The policy is then improved at the same samples by the control search of the exact DP
(:func:`autorot.dp.semilag.sl_bellman`, the previous control the incumbent) and evaluated again. Policy
iteration whose evaluations have a bounded error ends within a multiple of that error of the optimum
(Bertsekas & Tsitsiklis 1996, ch. 6, the approximate policy iteration bound), not of a sum of per-sweep
errors. The same family in TT: policy iteration with each linearised Bellman equation solved in the format
by Monte Carlo regression or a minimal residual method (Oster, Sallandt & Schneider, J. Comput. Math. 42,
2024; Sallandt's doctoral thesis, TU Berlin, exit-time problems among them), or by a Newton-like iteration on
a polynomial TT (Dolgov, Kalise & Kunisch, SISC 43, 2021).

What is fitted (``fit_space``): the stored function ``w = transform(v)`` (:mod:`autorot.dp.transform`), with
each core update one Gauss-Newton step of the residual relative to the value,
``(v_i - g_i v_i' - c_i) / (scale + v_i)``: with ``v = scale * expm1(w)`` its linearisation in w is
``dw_i - gamma_i dw_i'`` with ``gamma_i = g_i (scale + v_i') / (scale + v_i)``, a linear row in the new core;
or v itself, the equation (linear in v) weighted by ``1 / (scale + v)`` at the current iterate. A small
proximal (Tikhonov) term towards the current core keeps the steps short where the samples say little.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numba
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..ft import FunctionTrain, Grid
from .bellman import ControlSearch
from .problem import ControlProblem
from .semilag import CONTINUE, PointValues, SemiLagrangian, sl_bellman, sl_transition
from .transform import TransformedValue, ValueTransform

__all__ = ["APIIteration", "APIResult", "APISettings", "APIStatus", "PolicyTransitions", "fit_policy_value",
           "policy_transitions", "sample_nodes", "solve_api"]  # fmt: skip

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class APIStatus(enum.Enum):
    """How an FT-API solve ended; the message says what to do."""

    POLICY_STABLE = "the greedy policy did not change at any sample: the policy iteration has converged"
    MAX_ITERATIONS = "stopped at max iterations: raise APISettings.iterations"
    NOT_FINITE = "the value became non-finite: raise APISettings.ridge or lower the rank"
    INTERRUPTED = "interrupted: the last complete iterate is kept"


@dataclass(frozen=True, kw_only=True)
class APISettings:
    """Settings of FT approximate policy iteration.

    Parameters
    ----------
    r_max : int
        Ranks of the train (fixed: the start train is padded to them where the grid allows).
    samples : int
        Sampled states (distinct random grid nodes, seeded), fixed for the solve.
    iterations : int
        Policy iterations (evaluate, then improve).
    als_sweeps : int
        Left-to-right-and-back sweeps of the least-squares fit per evaluation.
    ridge : float
        Proximal weight towards the current core, relative to the mean diagonal of the core's normal matrix.
    objective : {"galerkin", "residual"}
        The equations of each core's fit (:func:`fit_policy_value`): the projected Bellman equation (LSTD's,
        Lagoudakis & Parr 2003) or least squares of the Bellman residual.
    residual_sweeps : int
        With ``"galerkin"``: sweeps of residual least squares first in each fit (a safer start).
    fit_space : {"stored", "value"}
        ``"stored"``: the train holds ``transform(v)`` and each core update is a Gauss-Newton step (the module
        docstring); ``"value"``: the train holds v itself and the equation, linear in it, is weighted by
        ``1 / (transform.scale + v)`` at the current iterate (the same relative residual, reweighted per update).
    core_solver : {"dense", "krylov"}
        How each core's linear system is solved (:func:`fit_policy_value`): assembled and factored, or
        matrix-free by GMRES / conjugate gradients started at the current core (``krylov_rtol`` relative
        residual), whose products cost ``O(M r^2)`` instead of the dense system's ``O(M r^4 + (N_k r^2)^3)``.
    krylov_rtol : float
        Relative residual at which a ``"krylov"`` core solve stops.
    scheme, search, transform
        The semi-Lagrangian scheme, the control search and what the train stores (as FT-DP's settings).
    seed : int
        Seed of the samples.
    """

    r_max: int = 20
    samples: int = 20_000
    iterations: int = 6
    als_sweeps: int = 3
    ridge: float = 1e-6
    objective: Literal["residual", "galerkin"] = "galerkin"
    residual_sweeps: int = 0
    fit_space: Literal["stored", "value"] = "stored"
    core_solver: Literal["dense", "krylov"] = "dense"
    krylov_rtol: float = 1e-6
    scheme: SemiLagrangian = field(default_factory=SemiLagrangian)
    search: ControlSearch = field(default_factory=ControlSearch)
    transform: ValueTransform = field(default_factory=ValueTransform)
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("r_max", "samples", "iterations", "als_sweeps"):
            v = getattr(self, name)
            if not isinstance(v, int | np.integer) or isinstance(v, bool) or v < 1:
                raise ValueError(f"APISettings.{name} = {v!r}: must be an integer >= 1")
        if not isinstance(self.residual_sweeps, int | np.integer) or self.residual_sweeps < 0:
            raise ValueError(f"APISettings.residual_sweeps = {self.residual_sweeps!r}: must be an integer >= 0")
        if self.fit_space not in ("stored", "value"):
            raise ValueError(f"APISettings.fit_space = {self.fit_space!r}: expected 'stored' or 'value'")
        if self.objective not in ("residual", "galerkin"):
            raise ValueError(f"APISettings.objective = {self.objective!r}: expected 'residual' or 'galerkin'")
        if not (np.isfinite(self.ridge) and self.ridge >= 0):
            raise ValueError(f"APISettings.ridge = {self.ridge}: must be finite and >= 0")
        if self.core_solver not in ("dense", "krylov"):
            raise ValueError(f"APISettings.core_solver = {self.core_solver!r}: expected 'dense' or 'krylov'")
        if not (np.isfinite(self.krylov_rtol) and 0 < self.krylov_rtol < 1):
            raise ValueError(f"APISettings.krylov_rtol = {self.krylov_rtol}: must be in (0, 1)")


@dataclass(frozen=True, kw_only=True, eq=False)
class PolicyTransitions:
    """The fixed-policy Bellman equation at M sampled states: ``v(points) = cost + decay * v(successor)`` where
    ``continues``, ``v(points) = known`` elsewhere (the step ends on the ground or a face, or the state is
    absorbing)."""

    points: FloatArray  # (M, d)
    controls: FloatArray  # (M, m), NaN at absorbing states
    successor: FloatArray  # (M, d): the step's end (the state itself where it does not continue)
    cost: FloatArray  # (M,): running cost of the step (0 at absorbing states)
    decay: FloatArray  # (M,): e^{-beta duration} where the step continues, 0 elsewhere
    known: FloatArray  # (M,): the value where the step does not continue (NaN where it does)
    continues: NDArray[np.bool_]  # (M,)


def policy_transitions(problem: ControlProblem, points: FloatArray, controls: FloatArray,
                       scheme: SemiLagrangian) -> PolicyTransitions:  # fmt: skip
    """The semi-Lagrangian step of the frozen controls (M, m) at the states (M, d), as the exact DP takes it."""
    x = np.atleast_2d(np.asarray(points, dtype=float))
    u = np.asarray(controls, dtype=float)
    n = x.shape[0]
    known = np.asarray(problem.terminal_cost(x), dtype=float).copy()
    successor, cost, decay = x.copy(), np.zeros(n), np.zeros(n)
    continues = np.zeros(n, dtype=bool)
    active = np.flatnonzero(~np.asarray(problem.absorbing(x)))
    if active.size:
        tr = sl_transition(problem, x[active], u[active][:, None, :], scheme)
        cont = tr.step.event[:, 0] == CONTINUE
        successor[active] = tr.step.end[:, 0]
        cost[active] = tr.cost[:, 0]
        decay[active] = np.where(cont, tr.decay[:, 0], 0.0)
        known[active] = np.where(cont, np.nan, tr.cost[:, 0] + tr.decay[:, 0] * np.nan_to_num(tr.end_value[:, 0]))
        continues[active] = cont
    return PolicyTransitions(points=x, controls=u, successor=successor, cost=cost, decay=decay, known=known,
                             continues=continues)  # fmt: skip


# ----------------------------------------------------------------------------------------------------------
# alternating least squares of rows  a_i W(p_i) - b_i W(q_i) = y_i  in one core of the train W
# ----------------------------------------------------------------------------------------------------------
class _Points:
    """Cells and local coordinates of a fixed point set, per dimension, grouped by cell (for the GEMMs)."""

    def __init__(self, grid: Grid, points: FloatArray) -> None:
        self.cell, self.t = grid.locate(points)
        self.n = points.shape[0]
        self.groups = [[np.flatnonzero(self.cell[:, k] == j) for j in range(grid.shape[k] - 1)]
                       for k in range(grid.ndim)]  # fmt: skip


def _apply_core_left(pts: _Points, k: int, core: FloatArray, left: FloatArray) -> FloatArray:
    """``left (B, r1) @ S_k(x) (r1, r2)`` per point, S_k the hat blend of the core's two slices of the cell."""
    out = np.empty((pts.n, core.shape[2]))
    t = pts.t[:, k]
    for j, rows in enumerate(pts.groups[k]):
        if rows.size:
            lr = left[rows]
            out[rows] = (1.0 - t[rows, None]) * (lr @ core[:, j, :]) + t[rows, None] * (lr @ core[:, j + 1, :])
    return out


def _apply_core_right(pts: _Points, k: int, core: FloatArray, right: FloatArray) -> FloatArray:
    """``S_k(x) (r1, r2) @ right (B, r2)`` per point: :func:`_apply_core_left` of the transposed core."""
    return _apply_core_left(pts, k, core.transpose(2, 1, 0), right)


def _interfaces(cores: list[FloatArray], pts: _Points) -> tuple[list[FloatArray], list[FloatArray]]:
    """Left (B, r_{k-1}) and right (B, r_k) interface vectors of every core at every point."""
    d = len(cores)
    left = [np.ones((pts.n, 1))] + [None] * (d - 1)
    for k in range(d - 1):
        left[k + 1] = _apply_core_left(pts, k, cores[k], left[k])
    right = [None] * (d - 1) + [np.ones((pts.n, 1))]
    for k in range(d - 1, 0, -1):
        right[k - 1] = _apply_core_right(pts, k, cores[k], right[k])
    return left, right  # type: ignore[return-value]


def _core_terms(pts: _Points, k: int, left: FloatArray, right: FloatArray, coef: FloatArray):
    """The two hat terms of each row: (node, coefficient) pairs and the row's ``left x right`` vector."""
    u = (left[:, :, None] * right[:, None, :]).reshape(pts.n, -1)
    c, t = pts.cell[:, k], pts.t[:, k]
    return [(c, coef * (1.0 - t)), (c + 1, coef * t)], u


def _normal_equations(n_nodes: int, test: list[tuple[IntArray, FloatArray, FloatArray]],
                      trial: list[tuple[IntArray, FloatArray, FloatArray]], y: FloatArray,
                      size: int) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """``B^T A`` and ``B^T y`` for the rows ``A = sum_trial coef * e_node (x) u`` and the test rows ``B`` (the
    same for least squares; unknowns ordered node-major).

    Each row touches at most 4 nodes of the core, so the matrix is accumulated block by block: for each pair of
    terms and each pair of nodes, one GEMM of the rows that have them."""
    gram = np.zeros((n_nodes, size, n_nodes, size))
    rhs = np.zeros((n_nodes, size))
    symmetric = test is trial
    live_test = [(node, coef, u, np.flatnonzero(coef != 0.0)) for node, coef, u in test]
    for a, (node_a, coef_a, u_a, rows_a) in enumerate(live_test):
        for j in range(n_nodes):
            sel = rows_a[node_a[rows_a] == j]
            if sel.size:
                rhs[j] += u_a[sel].T @ (coef_a[sel] * y[sel])
        for b in range(a if symmetric else 0, len(trial)):
            node_b, coef_b, u_b = trial[b]
            rows = rows_a[coef_b[rows_a] != 0.0]
            if rows.size == 0:
                continue
            key = node_a[rows] * n_nodes + node_b[rows]
            order = np.argsort(key, kind="stable")
            rows, key = rows[order], key[order]
            starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
            for s, e in zip(starts, np.r_[starts[1:], rows.size], strict=True):
                r = rows[s:e]
                p, q = divmod(int(key[s]), n_nodes)
                blk = (u_a[r] * (coef_a[r] * coef_b[r])[:, None]).T @ u_b[r]
                gram[p, :, q, :] += blk
                if symmetric and b != a:
                    gram[q, :, p, :] += blk.T
    return gram.reshape(n_nodes * size, n_nodes * size), rhs.reshape(-1)


def _solve_core(pts_p: _Points, pts_q: _Points, k: int, shape: tuple[int, int, int], lp, rp, lq, rq,
                a: FloatArray, b: FloatArray, y: FloatArray, current: FloatArray, ridge: float,
                objective: str) -> FloatArray:  # fmt: skip
    """The core k minimising ``sum_i (a_i W(p_i) - b_i W(q_i) - y_i)^2 + lambda ||core - current||^2``
    (``objective="residual"``), or making that residual orthogonal to the core's basis at the states p_i
    (``"galerkin"``, the projected equation of LSTD), with the same proximal term."""
    r1, n, r2 = shape
    tp, up = _core_terms(pts_p, k, lp, rp, a)
    tq, uq = _core_terms(pts_q, k, lq, rq, -b)
    trial = [(node, coef, up) for node, coef in tp] + [(node, coef, uq) for node, coef in tq]
    test = trial if objective == "residual" else trial[:2]
    gram, rhs = _normal_equations(n, test, trial, y, r1 * r2)
    cur = np.ascontiguousarray(current.transpose(1, 0, 2)).reshape(-1)  # node-major, as the unknowns
    lam = ridge * max(float(np.mean(np.abs(np.diag(gram)))), 1e-300)
    gram[np.diag_indices_from(gram)] += lam
    rhs += lam * cur
    try:
        if objective == "residual":
            sol = scipy.linalg.cho_solve(scipy.linalg.cho_factor(gram, lower=False, check_finite=False), rhs,
                                         check_finite=False)  # fmt: skip
        else:
            sol = scipy.linalg.solve(gram, rhs, check_finite=False)
    except (np.linalg.LinAlgError, scipy.linalg.LinAlgError):
        sol = np.linalg.lstsq(gram, rhs, rcond=None)[0]
    return sol.reshape(n, r1, r2).transpose(1, 0, 2)


def _values_adjoint(pts: _Points, k: int, shape: tuple[int, int, int], left: FloatArray, right: FloatArray,
                    s: FloatArray, power: int = 1) -> FloatArray:  # fmt: skip
    """The adjoint of :func:`_values` in the core: ``sum_i s_i d(W(x_i))/d core`` (shape ``(r1, n, r2)``). With
    ``power=2`` the same sum of squared terms, ``sum_i s_i (hat_j(x_i) left_i[a] right_i[b])^2``: the diagonal
    of the Gram matrix of :func:`_values` when ``s = 1`` (``s`` are then weights squared by the caller)."""
    out = np.zeros(shape)
    _adjoint_kernel(np.ascontiguousarray(pts.cell[:, k]), np.ascontiguousarray(pts.t[:, k]),
                    np.ascontiguousarray(left), np.ascontiguousarray(right), np.ascontiguousarray(s, dtype=float),
                    power, out)  # fmt: skip
    return out


@numba.njit(cache=True)
def _values_kernel(cell, t, left, core, right, out):  # pragma: no cover - compiled
    """``out[i] = left_i ((1 - t_i) core[:, c_i, :] + t_i core[:, c_i + 1, :]) right_i``: :func:`_values`."""
    r1, r2 = core.shape[0], core.shape[2]
    for i in range(cell.shape[0]):
        c, w = cell[i], t[i]
        acc = 0.0
        for a in range(r1):
            la = left[i, a]
            if la == 0.0:
                continue
            s0 = 0.0
            s1 = 0.0
            for b in range(r2):
                s0 += core[a, c, b] * right[i, b]
                s1 += core[a, c + 1, b] * right[i, b]
            acc += la * ((1.0 - w) * s0 + w * s1)
        out[i] = acc


@numba.njit(cache=True)
def _adjoint_kernel(cell, t, left, right, s, power, out):  # pragma: no cover - compiled
    """``out[:, c_i, :] += s_i hat (left_i right_i^T)^power`` over the samples: :func:`_values_adjoint`."""
    r1, r2 = left.shape[1], right.shape[1]
    for i in range(cell.shape[0]):
        c, w = cell[i], t[i]
        lo, hi = (1.0 - w) * s[i], w * s[i]
        if power == 2:
            lo, hi = (1.0 - w) ** 2 * s[i], w**2 * s[i]
        for a in range(r1):
            la = left[i, a] if power == 1 else left[i, a] ** 2
            if la == 0.0:
                continue
            for b in range(r2):
                rb = right[i, b] if power == 1 else right[i, b] ** 2
                out[a, c, b] += lo * la * rb
                out[a, c + 1, b] += hi * la * rb


def _values_fast(pts: _Points, k: int, core: FloatArray, left: FloatArray, right: FloatArray) -> FloatArray:
    """:func:`_values` by the compiled loop (the Krylov solve's product; the same sums in another order)."""
    out = np.empty(pts.n)
    _values_kernel(np.ascontiguousarray(pts.cell[:, k]), np.ascontiguousarray(pts.t[:, k]), left,
                   np.ascontiguousarray(core), right, out)  # fmt: skip
    return out


def _solve_core_iterative(pts_p: _Points, pts_q: _Points, k: int, shape: tuple[int, int, int], lp, rp, lq, rq,
                          a: FloatArray, b: FloatArray, y: FloatArray, current: FloatArray, ridge: float,
                          objective: str, rtol: float) -> FloatArray:  # fmt: skip
    """:func:`_solve_core`'s system solved matrix-free by a Krylov method started at the current core: GMRES
    for the projected (Galerkin) equation ``B^T (A G - y) + lambda (G - current) = 0``, conjugate gradients for
    the normal equations of the residual (``A^T A``). Each product costs two passes over the samples,
    ``O(M r1 r2)``, where the dense system costs ``O(M (r1 r2)^2)`` to assemble and ``O((n r1 r2)^3)`` to solve;
    Jacobi-preconditioned by the diagonal of ``B^T B`` (the test functions' Gram matrix), which also scales
    ``lambda`` (the dense solve scales it by the mean diagonal of its own matrix)."""
    import scipy.sparse.linalg as spla

    size = int(np.prod(shape))

    lp, rp, lq, rq = (np.ascontiguousarray(m) for m in (lp, rp, lq, rq))

    def residual_part(g: FloatArray) -> FloatArray:
        core = g.reshape(shape)
        return a * _values_fast(pts_p, k, core, lp, rp) - b * _values_fast(pts_q, k, core, lq, rq)

    def test_adjoint(r: FloatArray) -> FloatArray:  # B^T r, B the rows' terms at p (coefficient a)
        return _values_adjoint(pts_p, k, shape, lp, rp, a * r).reshape(-1)

    def full_adjoint(r: FloatArray) -> FloatArray:  # A^T r
        return test_adjoint(r) - _values_adjoint(pts_q, k, shape, lq, rq, b * r).reshape(-1)

    diag = _values_adjoint(pts_p, k, shape, lp, rp, a**2, power=2).reshape(-1)
    if objective == "residual":
        diag = diag + _values_adjoint(pts_q, k, shape, lq, rq, b**2, power=2).reshape(-1)
    lam = ridge * max(float(np.mean(diag)), 1e-300)
    adjoint = full_adjoint if objective == "residual" else test_adjoint
    op = spla.LinearOperator((size, size), matvec=lambda g: adjoint(residual_part(g)) + lam * g, dtype=float)
    prec_d = 1.0 / np.maximum(diag + lam, 1e-300)
    prec = spla.LinearOperator((size, size), matvec=lambda g: prec_d * g, dtype=float)
    cur = current.reshape(-1)
    rhs = adjoint(y) + lam * cur
    if objective == "residual":
        sol, _info = spla.cg(op, rhs, x0=cur, rtol=rtol, maxiter=20 * 50, M=prec)
    else:
        sol, _info = spla.gmres(op, rhs, x0=cur, rtol=rtol, restart=50, maxiter=20, M=prec)
    return sol.reshape(shape)


def _values(pts: _Points, k: int, core: FloatArray, left: FloatArray, right: FloatArray) -> FloatArray:
    return np.einsum("bj,bj->b", _apply_core_left(pts, k, core, left), right)


def _padded(train: FunctionTrain, r_max: int) -> list[FloatArray]:
    """The cores with every interior rank ``min(r_max, the unfolding's full rank)``: rounded down (TT-SVD) or
    raised by zeros."""
    if train.max_rank > r_max:
        train = train.round(0.0, r_max)
    shape = train.grid.shape
    d = len(shape)
    caps = [1] + [min(r_max, int(np.prod(shape[: k + 1])), int(np.prod(shape[k + 1 :]))) for k in range(d - 1)] + [1]
    out = []
    for k, c in enumerate(train.cores):
        r1, r2 = max(caps[k], c.shape[0]), max(caps[k + 1], c.shape[2])
        p = np.zeros((r1, c.shape[1], r2))
        p[: c.shape[0], :, : c.shape[2]] = c
        out.append(p)
    return out


def _rows(tr: PolicyTransitions, wp: FloatArray, wq: FloatArray, transform: ValueTransform,
          relative: float | None = None):  # fmt: skip
    """The linearised rows ``a W(p) - b W(q) = y`` of the relative Bellman residual at the current w (see the
    module docstring), and that residual. With the identity transform and ``relative`` (the train holds v), the
    rows are the equation in v divided by ``relative + v(p)`` at the current iterate (no weight: None)."""
    cont = tr.continues
    m = wp.size
    a, b, y = np.ones(m), np.zeros(m), np.empty(m)
    y[~cont] = transform.forward(tr.known[~cont])
    if transform.kind == "identity":
        b[cont] = tr.decay[cont]
        y[cont] = tr.cost[cont]
        if relative is not None:
            scale = relative + np.where(cont, np.maximum(wp, 0.0), np.maximum(y, 0.0))
            a, b, y = a / scale, b / scale, y / scale
        return a, b, y, a * wp - b * wq - y
    res = np.empty(m)
    res[~cont] = wp[~cont] - y[~cont]
    s = transform.scale
    vp, vq = transform.inverse(wp[cont]), transform.inverse(wq[cont])
    # log transform: v = s expm1(w), dv/dw = s + v; the residual relative to the value, linearised in w
    rel = (vp - tr.decay[cont] * vq - tr.cost[cont]) / (s + vp)
    gamma = tr.decay[cont] * (s + vq) / (s + vp)
    b[cont] = gamma
    y[cont] = wp[cont] - gamma * wq[cont] - rel
    res[cont] = rel
    return a, b, y, res


def fit_policy_value(train: FunctionTrain, tr: PolicyTransitions, *, transform: ValueTransform, r_max: int,
                     sweeps: int = 3, ridge: float = 1e-6, objective: str = "residual", residual_sweeps: int = 0,
                     relative: float | None = None, core_solver: str = "dense",
                     krylov_rtol: float = 1e-6) -> tuple[FunctionTrain, list[float]]:  # fmt: skip
    """The train (stored function ``transform(v)``, ranks ``r_max``) that fits the fixed-policy Bellman equation
    ``tr`` by alternating least squares, started at ``train``.

    ``objective``: ``"residual"`` minimises the squared Bellman residual at the samples; ``"galerkin"`` makes it
    orthogonal to the updated core's basis (the projected equation), after ``residual_sweeps`` sweeps of the
    former (a Galerkin step minimises nothing: from a start far off, e.g. zero under the log transform, its
    first Gauss-Newton step can overshoot, where the least-squares one cannot increase its linearised residual).
    ``relative`` (identity ``transform`` only: the train holds v): weigh each row by ``1 / (relative + v)``.
    ``core_solver``: ``"dense"`` assembles and factors each core's system; ``"krylov"`` solves it matrix-free
    (:func:`_solve_core_iterative`, to ``krylov_rtol``), the route at ranks 30-40.
    Returns the fitted train and the RMS residual (relative to the value) at the samples after each core update.
    """
    grid = train.grid
    d = grid.ndim
    cores = _padded(train, r_max)
    # right-orthogonal cores 1..d-1, so the first update solves for core 0 in a well-scaled gauge
    for k in range(d - 1, 0, -1):
        r1, n, r2 = cores[k].shape
        q, r = np.linalg.qr(cores[k].reshape(r1, n * r2).T)
        cores[k] = q.T.reshape(-1, n, r2)
        cores[k - 1] = np.einsum("anb,cb->anc", cores[k - 1], r)
    pp, pq = _Points(grid, tr.points), _Points(grid, tr.successor)
    lp, rp = _interfaces(cores, pp)
    lq, rq = _interfaces(cores, pq)
    order = list(range(d - 1)) + list(range(d - 1, 0, -1))
    history: list[float] = []
    for sweep in range(sweeps):
        kind = "residual" if sweep < residual_sweeps else objective
        for step, k in enumerate(order):
            wp = _values(pp, k, cores[k], lp[k], rp[k])
            wq = _values(pq, k, cores[k], lq[k], rq[k])
            a, b, y, _res = _rows(tr, wp, wq, transform, relative)
            if core_solver == "krylov":
                core = _solve_core_iterative(pp, pq, k, cores[k].shape, lp[k], rp[k], lq[k], rq[k], a, b, y,
                                             cores[k], ridge, kind, krylov_rtol)  # fmt: skip
            else:
                core = _solve_core(pp, pq, k, cores[k].shape, lp[k], rp[k], lq[k], rq[k], a, b, y, cores[k],
                                   ridge, kind)  # fmt: skip
            forward = step < d - 1  # left to right: orthogonalise the core and pass its R on
            if forward:
                r1, n, r2 = core.shape
                q, r = np.linalg.qr(core.reshape(r1 * n, r2))
                cores[k] = q.reshape(r1, n, -1)
                cores[k + 1] = np.einsum("ab,bnc->anc", r, cores[k + 1])
                lp[k + 1] = _apply_core_left(pp, k, cores[k], lp[k])
                lq[k + 1] = _apply_core_left(pq, k, cores[k], lq[k])
            else:
                r1, n, r2 = core.shape
                q, r = np.linalg.qr(core.reshape(r1, n * r2).T)
                cores[k] = q.T.reshape(-1, n, r2)
                cores[k - 1] = np.einsum("anb,cb->anc", cores[k - 1], r)
                rp[k - 1] = _apply_core_right(pp, k, cores[k], rp[k])
                rq[k - 1] = _apply_core_right(pq, k, cores[k], rq[k])
            nxt = k + 1 if forward else k - 1
            wp = _values(pp, nxt, cores[nxt], lp[nxt], rp[nxt])
            wq = _values(pq, nxt, cores[nxt], lq[nxt], rq[nxt])
            res = _rows(tr, wp, wq, transform, relative)[3]
            history.append(float(np.sqrt(np.mean(res**2))))
            if not np.all(np.isfinite(cores[nxt])):
                return FunctionTrain(grid=grid, cores=tuple(np.nan_to_num(c) for c in cores)), history + [np.inf]
    return FunctionTrain(grid=grid, cores=tuple(cores)), history


# ----------------------------------------------------------------------------------------------------------
# the policy iteration
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class APIIteration:
    """One policy iteration: the evaluation's fit and the improvement that followed it."""

    iteration: int
    fit_residuals: tuple[float, ...]  # RMS relative Bellman residual of the frozen policy after each core update
    bellman_residual: float  # ||transform(T v) - w|| / ||w|| at the samples after the fit (T: greedy, the search)
    policy_changed: float  # share of the non-absorbing samples whose greedy control changed
    ranks: tuple[int, ...]
    drift_evaluations: int
    wall_time_s: float


@dataclass(frozen=True, kw_only=True)
class APIResult:
    """The fitted train (read through ``transform``), how the solve ended and each iteration's record."""

    status: APIStatus
    value: FunctionTrain
    transform: ValueTransform
    history: tuple[APIIteration, ...]
    samples: int
    wall_time_s: float


def sample_nodes(grid: Grid, samples: int, seed: int) -> IntArray:
    """Distinct random grid nodes (at most ``samples``; seeded), drawn per dimension (no array of the grid's size)."""
    rng = np.random.default_rng([seed, 0xA91])
    want = min(samples, grid.size)
    idx = np.empty((0, grid.ndim), dtype=np.int64)
    while idx.shape[0] < want:
        more = np.stack([rng.integers(0, n, 2 * want) for n in grid.shape], axis=1)
        idx = np.unique(np.concatenate([idx, more]), axis=0)
    return idx[rng.permutation(idx.shape[0])[:want]]


def solve_api(problem: ControlProblem, grid: Grid, *, initial: FunctionTrain, start_value: PointValues | None = None,
              settings: APISettings = APISettings(),  # noqa: B008 (frozen)
              callback: Callable[[APIIteration, FunctionTrain], None] | None = None) -> APIResult:  # fmt: skip
    """FT approximate policy iteration (see the module docstring).

    Parameters
    ----------
    initial : FunctionTrain
        The start of the first fit (what the train holds, on ``grid``: the stored function, or v with
        ``fit_space="value"``; e.g. a coarse exact value rounded).
    start_value : callable, optional
        ``v(points)`` whose greedy policy is the first one evaluated (default: ``initial`` read through the
        transform), e.g. the coarse exact value itself.
    callback : callable, optional
        ``callback(record, value)`` after each iteration.
    """
    if initial.grid != grid:
        raise ValueError("initial is on another grid than the solve's: prolong it first")
    t_start = time.perf_counter()
    points = grid.points(sample_nodes(grid, settings.samples, settings.seed))
    # what the train holds: the stored transform, or v itself (fit_space "value")
    held = settings.transform if settings.fit_space == "stored" else ValueTransform(kind="identity")
    relative = settings.transform.scale if settings.fit_space == "value" else None
    reader = start_value if start_value is not None else TransformedValue(initial, held).evaluate
    _, controls, drifts = sl_bellman(problem, points, reader, scheme=settings.scheme, search=settings.search)
    active = ~np.asarray(problem.absorbing(points))
    train = initial
    history: list[APIIteration] = []
    status = APIStatus.MAX_ITERATIONS
    try:
        for it in range(settings.iterations):
            t0 = time.perf_counter()
            tr = policy_transitions(problem, points, controls, settings.scheme)
            drifts += int(active.sum()) * settings.scheme.drift_evaluations()
            train, fit = fit_policy_value(train, tr, transform=held, r_max=settings.r_max, relative=relative,
                                          sweeps=settings.als_sweeps, ridge=settings.ridge,
                                          objective=settings.objective,
                                          residual_sweeps=settings.residual_sweeps,
                                          core_solver=settings.core_solver,
                                          krylov_rtol=settings.krylov_rtol)  # fmt: skip
            if not all(np.isfinite(fit)):
                status = APIStatus.NOT_FINITE
                break
            value = TransformedValue(train, held)
            tv, new_controls, calls = sl_bellman(problem, points, value.evaluate, scheme=settings.scheme,
                                                 search=settings.search, incumbent=controls)  # fmt: skip
            drifts += calls
            w = settings.transform.forward(value.evaluate(points))
            bres = float(np.linalg.norm(settings.transform.forward(tv) - w) / max(np.linalg.norm(w), 1e-300))
            changed = np.any(new_controls[active] != controls[active], axis=1)
            rec = APIIteration(iteration=it + 1, fit_residuals=tuple(fit), bellman_residual=bres,
                               policy_changed=float(np.mean(changed)) if changed.size else 0.0, ranks=train.ranks,
                               drift_evaluations=drifts, wall_time_s=time.perf_counter() - t0)  # fmt: skip
            history.append(rec)
            drifts = 0
            controls = new_controls
            if callback is not None:
                callback(rec, train)
            if rec.policy_changed == 0.0:
                status = APIStatus.POLICY_STABLE
                break
    except KeyboardInterrupt:
        status = APIStatus.INTERRUPTED
    return APIResult(status=status, value=train, transform=held, history=tuple(history),
                     samples=points.shape[0], wall_time_s=time.perf_counter() - t_start)  # fmt: skip

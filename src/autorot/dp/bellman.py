"""The Bellman operator of the Markov chain approximation, its fixed-policy form and greedy policy extraction.

``(T v)(x) = min_u [ g(x, u) dt + e^{-beta dt} sum_j p_j(x, u) v(x_j) ]`` (paper eq 3, planner.md §2) at a batch
of grid nodes. The values at the neighbour nodes come from a callback ``values_at(indices) -> values`` so that the
same code serves a full value tensor and, later, a function train. The neighbours of a node do not depend on the
control, so ``values_at`` is called once per batch with all the slots of all its nodes; only the probabilities
change with u.

Control search (deterministic, vectorised over nodes and candidates): a tensor grid of ``coarse`` points per
control dimension spanning the control box, then ``zooms`` times a grid of ``zoom`` points per dimension on the
window ``best +- spacing of the previous level`` (clipped to the box), each centred on the best candidate so far.
The defaults 7 x 7 then two 5 x 5 zooms cost 99 drift evaluations per node and resolve the control to 1/24 of
the box per dimension. Why a grid and not a Newton step: the objective is only piecewise smooth in u (the upwind
``max(+-b, 0)`` switches; next to a face with a large exit cost the minimum is often the kink where a drift
component crosses zero) and may have several local minima; a grid first finds the basin, the zooms then refine
it. With ``starts > 1`` the zooms run from that many distinct local minima of the coarse grid. The best
candidate of a level is the centre of the next level's grid, so the search never gets worse; ties go to the
first candidate (row-major order), so it is deterministic. A zoom candidate that is a point of the previous
level's grid (to ``REUSE_TOL`` of that grid's spacing; unclipped, 9 of each 5 x 5 zoom) has that point's
objective (``reuse``, the default): the compiled searches do not integrate it again, 81 instead of 99 drift
evaluations per node. Measured against a 201 x 201 brute-force search
(tests/dp/test_bellman.py): equal at most nodes, 1.3e-3 relative worst on a converged N = 6 value function
(7e-4 with ``starts=2``, 149 evaluations), 6e-3 worst at face nodes of the start cost.

Incumbent: the previous greedy control of a node (policy iteration keeps it) can be offered to the search. It is
the first start, so it wins ties and is only left for a strictly better control. Without it the value-dependent
zoom windows let the greedy policy flip between near-equal minima and the residual stalls at the search's
resolution (measured: MPI at N = 6 stuck at a relative change ~9e-5 in a 6-cycle).

What MDP this is: with ``zooms=0`` the minimum is over a fixed control grid, a finite MDP whose fixed point value
and policy iteration both reach (tested: 1.0e-6 apart at N = 6, tol = 1e-7). With zooms the candidate set
depends on the values and, through the incumbent, on the iteration's history, so different solvers may stop at
slightly different fixed points, within the search's accuracy (VI vs MPI: 2.9e-4 relative at N = 4).

Examples
--------
>>> ControlSearch().evaluations(2)
99
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .grid import GridLike
from .mca import DEFAULT_MAX_DT, NodeGeometry, holding_time, node_geometry, rates, stay_probability
from .problem import ControlProblem

__all__ = [
    "BellmanBatch",
    "ControlSearch",
    "DriftFunction",
    "PolicyBatch",
    "ValuesAt",
    "apply_policy",
    "bellman",
    "greedy_controls",
    "minimise_over_controls",
    "policy_for",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
ValuesAt = Callable[[IntArray], FloatArray]
# (level, controls (n, k, m)) -> drift (n, k, d) at the batch's nodes; level 0 is the coarse grid
DriftFunction = Callable[[int, FloatArray], FloatArray]

DEFAULT_CHUNK = 4096  # nodes per vectorised block: ~100 candidates x 6 dims x 8 B x a few temporaries ~ 100 MB


@dataclass(frozen=True, kw_only=True)
class ControlSearch:
    """Coarse-grid-then-zoom minimisation over the control box (see the module docstring).

    Parameters
    ----------
    coarse : int
        Points per control dimension of the first grid (>= 2; the box corners included).
    zoom : int
        Points per control dimension of each zoom grid (odd, >= 3, so that the centre is a grid point).
    zooms : int
        Number of zoom levels (>= 0; 0 is a plain grid search, a fixed finite control set).
    starts : int
        Number of zoomed starts (>= 1): the best distinct local minima of the coarse grid (and the incumbent,
        if one is given). 1 zooms the coarse minimum only.
    reuse : bool
        A zoom candidate that is a point of the previous level's grid (the coarse grid for the first zoom, the
        same start's previous zoom after it) takes that point's objective instead of its own
        (:func:`coincident_index`): the same control to ``REUSE_TOL`` of the grid's spacing, so the same
        objective to round-off, and the compiled searches skip its integration. False evaluates every candidate.
    """

    coarse: int = 7
    zoom: int = 5
    zooms: int = 2
    starts: int = 1
    reuse: bool = True

    def __post_init__(self) -> None:
        for name, lo in (("coarse", 2), ("zoom", 3), ("zooms", 0), ("starts", 1)):
            v = getattr(self, name)
            if not isinstance(v, int | np.integer) or isinstance(v, bool) or v < lo:
                raise ValueError(f"ControlSearch.{name} = {v!r}: must be an integer >= {lo}")
        if self.zoom % 2 == 0:
            raise ValueError(f"ControlSearch.zoom = {self.zoom}: must be odd (the best point is the centre)")
        if not isinstance(self.reuse, bool | np.bool_):
            raise ValueError(f"ControlSearch.reuse = {self.reuse!r}: must be True or False")

    def evaluations(self, ncontrol: int) -> int:
        """Drift evaluations per node (at most): ``coarse^m + starts * zooms * zoom^m``."""
        return self.coarse**ncontrol + self.starts * self.zooms * self.zoom**ncontrol

    def coarse_controls(self, lower: FloatArray, upper: FloatArray) -> FloatArray:
        """The level-0 candidates, (coarse^m, m), row-major over the control dimensions."""
        axes = [np.linspace(lo, hi, self.coarse) for lo, hi in zip(lower, upper, strict=True)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))

    @staticmethod
    def zoom_window(centre: FloatArray, half_width: FloatArray, lower: FloatArray, upper: FloatArray
                    ) -> tuple[FloatArray, FloatArray]:  # fmt: skip
        """The window (lo, hi) of a zoom level: ``centre +- half_width`` clipped to the control box."""
        return np.maximum(centre - half_width, lower), np.minimum(centre + half_width, upper)

    def zoom_controls(self, centre: FloatArray, half_width: FloatArray, lower: FloatArray, upper: FloatArray
                      ) -> tuple[FloatArray, FloatArray]:  # fmt: skip
        """Candidates (n, zoom^m, m) of a zoom level around ``centre`` (n, m), and the level's spacing (n, m)."""
        lo, hi = self.zoom_window(centre, half_width, lower, upper)
        t = np.linspace(0.0, 1.0, self.zoom)
        axes = lo[:, :, None] + (hi - lo)[:, :, None] * t  # (n, m, zoom)
        n, m = centre.shape
        grids = np.meshgrid(*[np.arange(self.zoom)] * m, indexing="ij")
        sel = np.stack([g.reshape(-1) for g in grids], axis=-1)  # (zoom^m, m) indices into each axis
        cand = np.stack([axes[:, j, sel[:, j]] for j in range(m)], axis=-1)
        return cand, (hi - lo) / (self.zoom - 1)


@dataclass(frozen=True, kw_only=True, eq=False)
class PolicyBatch:
    """A frozen policy at n nodes, cached for the linear operator ``T_pi v = cost + decay * sum_j p_j v(x_j)``.

    Attributes
    ----------
    indices : int64 (n, d)
        The nodes.
    controls : float (n, m)
        The policy's controls (DP units; NaN at absorbing nodes).
    dt : float (n,)
        Interpolation interval, s (0 at absorbing nodes).
    neighbours : int64 (n, 2d+1, d)
        Slot multi-indices.
    probabilities : float (n, 2d+1)
        Slot probabilities with the exit slots zeroed (their value is folded into ``cost``).
    cost : float (n,)
        ``g dt + e^{-beta dt} sum_{exit slots} p_j exit_cost``; the terminal cost at absorbing nodes.
    decay : float (n,)
        ``e^{-beta dt}`` (0 at absorbing nodes).
    """

    indices: IntArray
    controls: FloatArray
    dt: FloatArray
    neighbours: IntArray
    probabilities: FloatArray
    cost: FloatArray
    decay: FloatArray

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.indices, self.controls, self.dt, self.neighbours, self.probabilities,
                                      self.cost, self.decay))  # fmt: skip


@dataclass(frozen=True, kw_only=True, eq=False)
class BellmanBatch:
    """Result of :func:`bellman` at n nodes.

    Attributes
    ----------
    values : float (n,)
        ``(T v)`` at the nodes (the terminal cost at absorbing nodes).
    controls : float (n, m)
        The minimising controls (DP units; NaN at absorbing nodes, which have none).
    policy : PolicyBatch or None
        The chain at the minimising controls, if requested.
    drift_evaluations : int
        Number of (node, control) drift evaluations spent.
    """

    values: FloatArray
    controls: FloatArray
    policy: PolicyBatch | None
    drift_evaluations: int


# ----------------------------------------------------------------------------------------------------------
# the vectorised core, shared with the full-grid solver (which supplies cached geometry and drifts)
# ----------------------------------------------------------------------------------------------------------
def slot_values(geo: NodeGeometry, values: FloatArray, exit_values: FloatArray) -> FloatArray:
    """Values (n, 2d+1) of the slots: ``values`` read at the neighbours, the exit cost on exit slots."""
    return np.where(geo.exits, exit_values[:, None], values)


@numba.njit(cache=True)
def _q_kernel(b, g, v, s2, hf, hb, beta, max_dt, out):  # pragma: no cover - compiled
    n, k, d = b.shape
    for i in range(n):
        v_self = v[i, 2 * d]
        for j in range(k):
            q = 0.0
            flow = 0.0
            for m in range(d):
                bm = b[i, j, m]
                diff = s2[i, m] / (hf[i, m] + hb[i, m])
                a_f = (max(bm, 0.0) + diff) / hf[i, m]
                a_b = (max(-bm, 0.0) + diff) / hb[i, m]
                q += a_f + a_b
                flow += a_f * v[i, 2 * m] + a_b * v[i, 2 * m + 1]
            dt = 1.0 / max(q, 1.0 / max_dt)
            stay = 0.0 if q * max_dt >= 1.0 else max(1.0 - q * dt, 0.0)
            out[i, j] = g[i, j] * dt + np.exp(-beta * dt) * (dt * flow + stay * v_self)


def q_values(
    b: FloatArray, g: FloatArray, v: FloatArray, sigma: FloatArray, geo: NodeGeometry, beta: float, max_dt: float
) -> FloatArray:
    """Bellman objective ``g dt + e^{-beta dt} sum_j p_j v_j`` (n, k) for drifts ``b`` (n, k, d), costs g (n, k).

    ``v`` (n, 2d+1) are the slot values; ``sum_j p_j v_j = dt sum_i (a+_i v+_i + a-_i v-_i) + p_stay v_self``
    with the rates of :func:`autorot.dp.mca.rates`. A fused numba loop: the numpy form spends ~150 ns per
    (node, control) pair on temporaries, which dominates a sweep once the drifts are cached.
    """
    n, k, d = b.shape
    s2 = np.ascontiguousarray(np.broadcast_to(np.asarray(sigma, dtype=float) ** 2, (n, d)))
    out = np.empty((n, k))
    _q_kernel(np.ascontiguousarray(b, dtype=float), np.ascontiguousarray(np.broadcast_to(g, (n, k)), dtype=float),
              np.ascontiguousarray(v, dtype=float), s2, np.ascontiguousarray(geo.h_forward),
              np.ascontiguousarray(geo.h_backward), float(beta), float(max_dt), out)  # fmt: skip
    return out


REUSE_TOL = 1e-9  # a zoom point within this many grid spacings of a previous level's point is that point


@numba.njit(cache=True)
def coincident_index(p, a, c, npts):  # pragma: no cover - compiled
    """The index m of the point ``p`` among the ``npts`` evenly spaced points ``a + (c - a) m / (npts - 1)`` of
    [a, c], if it is one to ``REUSE_TOL`` spacings, else -1 (the compiled searches and :func:`_search` share it)."""
    if not c > a:
        return -1
    r = (p - a) / (c - a) * (npts - 1)
    m = np.floor(r + 0.5)
    if abs(r - m) <= REUSE_TOL and 0.0 <= m <= npts - 1:
        return int(m)
    return -1


@numba.njit(cache=True)
def coincident_candidate(u0, u1, a0, c0, a1, c1, npts):  # pragma: no cover - compiled
    """The row-major index of the two-control candidate (u0, u1) on the previous level's grid [a0, c0] x [a1, c1]
    (``npts`` points a dimension), or -1 (:func:`coincident_index` per dimension): the compiled searches'."""
    m0 = coincident_index(u0, a0, c0, npts)
    if m0 < 0:
        return -1
    m1 = coincident_index(u1, a1, c1, npts)
    if m1 < 0:
        return -1
    return m0 * npts + m1


@numba.guvectorize(["void(float64[:], float64[:], float64[:], int64, int64[:])"], "(m),(m),(m),()->()", cache=True)
def _coincident_candidates(u, a, c, npts, out):  # pragma: no cover - compiled
    """The row-major index of the candidate ``u`` (m,) on the previous level's grid [a, c] (npts per dimension),
    or -1 (:func:`coincident_index` per dimension)."""
    k = 0
    for j in range(u.shape[0]):
        mj = coincident_index(u[j], a[j], c[j], npts)
        if mj < 0:
            out[0] = -1
            return
        k = k * npts + mj
    out[0] = k


def _reuse_previous(cand, q, aux, lo, hi, prev_lo, prev_hi, prev_n, prev_q, prev_aux):
    """``q`` (w, k) and ``aux`` (w, k, a) with the candidates ``cand`` (w, k, m) that are points of the previous
    level's grid (window ``prev_lo``..``prev_hi`` (w, m), ``prev_n`` points a dimension, objectives ``prev_q``
    (w, kp), aux ``prev_aux`` (w, kp, a)) given those points' values."""
    idx = _coincident_candidates(cand, prev_lo[:, None, :], prev_hi[:, None, :], prev_n)
    hit = idx >= 0
    if not hit.any():
        return q, aux
    safe = np.where(hit, idx, 0)
    q = np.where(hit, np.take_along_axis(prev_q, safe, axis=1), q)
    aux = np.where(hit[..., None], np.take_along_axis(prev_aux, safe[..., None], axis=1), aux)
    return q, aux


def search_controls(
    problem: ControlProblem,
    geo: NodeGeometry,
    v: FloatArray,
    search: ControlSearch,
    max_dt: float,
    drift: DriftFunction,
    incumbent: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Minimise the MCA Bellman objective over the control box at the n nodes of ``geo`` (none absorbing).

    Parameters
    ----------
    problem : ControlProblem
    geo : NodeGeometry
        The nodes (no absorbing ones).
    v : float (n, 2d+1)
        Slot values (:func:`slot_values`).
    search : ControlSearch
    max_dt : float
        Holding-time cap, s.
    drift : DriftFunction
        ``drift(level, controls (n, k, m)) -> (n, k, d)`` at these nodes (level 0 is the coarse grid).
    incumbent : (controls (n, m), drift (n, d)), optional
        The previous policy and its drift (rows with non-finite entries: none). It is the first start of the
        zooms, so it wins ties and is only left for a strictly better control.

    Returns
    -------
    controls (n, m), minimum (n,), drift at the minimising controls (n, d).
    """
    sigma = problem.diffusion(geo.points)
    beta = float(problem.discount)
    x = geo.points[:, None, :]

    def evaluate(level: int, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        b = drift(level, u)
        return q_values(b, problem.stage_cost(x, u), v, sigma, geo, beta, max_dt), b

    lower = np.asarray(problem.control_lower, dtype=float)
    pair = None
    if incumbent is not None:
        valid = np.all(np.isfinite(incumbent[0]), axis=1) & np.all(np.isfinite(incumbent[1]), axis=1)
        u_inc = np.where(valid[:, None], incumbent[0], lower)  # rows without one: a dummy that never wins
        b_inc = np.where(valid[:, None], incumbent[1], 0.0)
        q_inc = q_values(b_inc[:, None, :], problem.stage_cost(geo.points, u_inc)[:, None], v, sigma, geo, beta,
                         max_dt)[:, 0]  # fmt: skip
        pair = (u_inc, np.where(valid, q_inc, np.inf), b_inc)
    return _search(evaluate, geo.n, lower, np.asarray(problem.control_upper, dtype=float), search, pair)


def minimise_over_controls(
    evaluate: Callable[[int, FloatArray], FloatArray],
    n: int,
    lower: FloatArray,
    upper: FloatArray,
    search: ControlSearch,
    incumbent: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The search of :class:`ControlSearch` for any batched objective ``evaluate(level, u (n, k, m)) -> (n, k)``.

    ``incumbent`` (n, m) controls (NaN rows: none) are evaluated first and win ties. Returns the minimising
    controls (n, m) and the minimum (n,).
    """

    def with_aux(level: int, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        return evaluate(level, u), np.zeros(u.shape[:2] + (0,))

    pair = None
    if incumbent is not None:
        inc = np.asarray(incumbent, dtype=float)
        valid = np.all(np.isfinite(inc), axis=1)
        u_inc = np.where(valid[:, None], inc, lower)
        q_inc = np.full(n, np.inf)
        rows = np.flatnonzero(valid)
        if rows.size:
            q_all = evaluate(0, u_inc[:, None, :])[:, 0]
            q_inc[rows] = q_all[rows]
        pair = (u_inc, q_inc, np.zeros((n, 0)))
    u, q, _ = _search(with_aux, n, lower, upper, search, pair)
    return u, q


def _search(
    evaluate: Callable[[int, FloatArray], tuple[FloatArray, FloatArray]],
    n: int,
    lower: FloatArray,
    upper: FloatArray,
    search: ControlSearch,
    incumbent: tuple[FloatArray, FloatArray, FloatArray] | None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Coarse grid, then zooms around the best starts; ``evaluate`` returns (objective, per-candidate aux)."""
    m = lower.size
    rows = np.arange(n)[:, None]
    u0 = np.broadcast_to(search.coarse_controls(lower, upper), (n, search.coarse**m, m))
    q0, b0 = evaluate(0, u0)
    # starts: the coarse grid's local minima (distinct basins, not neighbouring grid points), best first; with
    # one start that is just the coarse minimum
    if search.starts == 1:
        key = q0
    else:
        key = np.where(_coarse_local_minima(q0, search.coarse, m), q0, np.inf)
    pool_u, pool_q, pool_b = u0, q0, b0
    if incumbent is not None:
        u_inc, q_inc, b_inc = incumbent
        # first in the pool, so that the stable sort puts it before an equal coarse candidate: ties keep it
        key = np.concatenate([q_inc[:, None], key], axis=1)
        pool_u = np.concatenate([u_inc[:, None], u0], axis=1)
        pool_q = np.concatenate([q_inc[:, None], q0], axis=1)
        pool_b = np.concatenate([b_inc[:, None], b0], axis=1)
    if search.starts == 1:
        start = np.argmin(key, axis=1)[:, None]  # the first of equal minima, as the stable sort would take
    else:
        start = np.argsort(key, axis=1, kind="stable")[:, : search.starts]
    best_u, best_q, best_b = pool_u[rows, start], pool_q[rows, start], pool_b[rows, start]
    s = best_q.shape[1]
    width = np.broadcast_to((upper - lower) / (search.coarse - 1), (n, s, m))
    # the previous level of each start's zoom (n * s rows): its window, points per dimension, objectives and aux
    prev_lo, prev_hi = np.broadcast_to(lower, (n * s, m)), np.broadcast_to(upper, (n * s, m))
    prev_n = search.coarse
    prev_q = np.repeat(q0, s, axis=0)
    prev_aux = np.repeat(b0, s, axis=0)
    for level in range(1, search.zooms + 1):
        centre, half = best_u.reshape(n * s, m), width.reshape(n * s, m)
        cand, spacing = search.zoom_controls(centre, half, lower, upper)
        kz = cand.shape[1]
        qv, b = evaluate(level, cand.reshape(n, s * kz, m))
        qv, b = qv.reshape(n * s, kz), b.reshape(n * s, kz, b.shape[-1])
        if search.reuse:
            lo_w, hi_w = search.zoom_window(centre, half, lower, upper)
            qv, b = _reuse_previous(cand, qv, b, lo_w, hi_w, prev_lo, prev_hi, prev_n, prev_q, prev_aux)
            prev_lo, prev_hi, prev_n, prev_q, prev_aux = lo_w, hi_w, search.zoom, qv, b
        qv = qv.reshape(n, s, kz)
        k = np.argmin(qv, axis=2)
        qk = np.take_along_axis(qv, k[..., None], axis=2)[..., 0]
        # the start is the centre of its window, so this only decides exact ties (keep the start)
        better = qk < best_q
        cand = cand.reshape(n, s, kz, m)
        b = b.reshape(n, s, kz, b.shape[-1])
        pick_u = np.take_along_axis(cand, k[..., None, None], axis=2)[:, :, 0]
        pick_b = np.take_along_axis(b, k[..., None, None], axis=2)[:, :, 0]
        best_u = np.where(better[..., None], pick_u, best_u)
        best_b = np.where(better[..., None], pick_b, best_b)
        best_q = np.where(better, qk, best_q)
        width = spacing.reshape(n, s, m)
    k = np.argmin(best_q, axis=1)  # ties -> the earlier start (the incumbent, then the better coarse minimum)
    r = np.arange(n)
    return best_u[r, k], best_q[r, k], best_b[r, k]


def _coarse_local_minima(q: FloatArray, c: int, m: int) -> NDArray[np.bool_]:
    """Which coarse candidates (n, c^m) are <= all their 3^m - 1 grid neighbours (ties count as minima)."""
    n = q.shape[0]
    grid = q.reshape(n, *([c] * m))
    padded = np.pad(grid, [(0, 0)] + [(1, 1)] * m, constant_values=np.inf)
    ok = np.ones_like(grid, dtype=bool)
    for shift in np.ndindex(*([3] * m)):
        if all(s == 1 for s in shift):
            continue
        view = padded[(slice(None), *[slice(s, s + c) for s in shift])]
        ok &= grid <= view
    return ok.reshape(n, -1)


class CountingDrift:
    """``problem.drift`` at a batch of nodes as a :data:`DriftFunction`, counting evaluations."""

    def __init__(self, problem: ControlProblem, points: FloatArray) -> None:
        self.problem, self.x, self.evaluations = problem, points[:, None, :], 0

    def __call__(self, level: int, u: FloatArray) -> FloatArray:
        del level
        n, k, _ = u.shape
        self.evaluations += n * k
        return np.asarray(self.problem.drift(self.x, u), dtype=float).reshape(n, k, self.x.shape[-1])


def policy_arrays(
    problem: ControlProblem, geo: NodeGeometry, u: FloatArray, b: FloatArray, exit_values: FloatArray,
    max_dt: float,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:  # fmt: skip
    """The chain at controls ``u`` (n, m) with drifts ``b`` (n, d) at non-absorbing nodes.

    Returns ``(dt (n,), p (n, 2d+1) with the exit slots zeroed, cost (n,), decay (n,))`` where
    ``cost = g dt + e^{-beta dt} sum_{exit slots} p_j exit_cost`` folds the exits into a constant.
    """
    d = geo.ndim
    a_f, a_b = rates(b[:, None, :], problem.diffusion(geo.points), geo)
    dt, q = holding_time(a_f, a_b, max_dt)
    dt, q, a_f, a_b = dt[:, 0], q[:, 0], a_f[:, 0], a_b[:, 0]
    p = np.empty((geo.n, 2 * d + 1))
    p[:, 0 : 2 * d : 2] = a_f * dt[:, None]
    p[:, 1 : 2 * d : 2] = a_b * dt[:, None]
    p[:, 2 * d] = stay_probability(q, dt, max_dt)
    decay = np.exp(-float(problem.discount) * dt)
    exit_p = np.where(geo.exits, p, 0.0).sum(axis=1)
    cost = problem.stage_cost(geo.points, u) * dt + decay * exit_p * exit_values
    return dt, np.where(geo.exits, 0.0, p), cost, decay


def policy_from_drift(
    problem: ControlProblem, geo: NodeGeometry, u: FloatArray, b: FloatArray, exit_values: FloatArray,
    terminal: FloatArray, max_dt: float,
) -> PolicyBatch:  # fmt: skip
    """Cache the chain at controls ``u`` (n, m) with drifts ``b`` (n, d); absorbing nodes keep their psi."""
    if geo.neighbours is None:
        raise ValueError("the geometry has no neighbour multi-indices")
    ab = geo.absorbing
    u = np.array(u, dtype=float)
    u[ab] = 0.5 * (np.asarray(problem.control_lower) + np.asarray(problem.control_upper))  # any finite value
    dt, p, cost, decay = policy_arrays(problem, geo, u, b, exit_values, max_dt)
    u[ab] = np.nan
    dt[ab], decay[ab], cost[ab], p[ab] = 0.0, 0.0, terminal[ab], 0.0
    return PolicyBatch(indices=geo.indices, controls=u, dt=dt, neighbours=geo.neighbours, probabilities=p,
                       cost=cost, decay=decay)  # fmt: skip


def subset(geo: NodeGeometry, rows: IntArray) -> NodeGeometry:
    """The geometry of the nodes ``rows`` of ``geo``."""
    nbr = None if geo.neighbours is None else geo.neighbours[rows]
    return NodeGeometry(indices=geo.indices[rows], points=geo.points[rows], neighbours=nbr,
                        exits=geo.exits[rows], h_forward=geo.h_forward[rows], h_backward=geo.h_backward[rows],
                        absorbing=geo.absorbing[rows])  # fmt: skip


# ----------------------------------------------------------------------------------------------------------
# public batch functions
# ----------------------------------------------------------------------------------------------------------
def _read_slots(geo: NodeGeometry, values_at: ValuesAt) -> FloatArray:
    assert geo.neighbours is not None
    n, slots, d = geo.neighbours.shape
    vals = np.asarray(values_at(geo.neighbours.reshape(-1, d)), dtype=float)
    if vals.shape != (n * slots,):
        raise ValueError(f"values_at returned shape {vals.shape} for {n * slots} indices")
    return vals.reshape(n, slots)


def bellman(
    problem: ControlProblem,
    grid: GridLike,
    indices: ArrayLike,
    values_at: ValuesAt,
    *,
    search: ControlSearch = ControlSearch(),  # noqa: B008 (frozen, immutable)
    max_dt: float = DEFAULT_MAX_DT,
    chunk: int = DEFAULT_CHUNK,
    policy: bool = False,
    incumbent: ArrayLike | None = None,
) -> BellmanBatch:
    """Apply the Bellman operator at a batch of grid nodes.

    Parameters
    ----------
    problem : ControlProblem
    grid : GridLike
        The MCA grid (DP coordinates), uniform or not.
    indices : int array (n, d)
        Node multi-indices.
    values_at : callable
        ``values_at(indices (K, d) int64) -> (K,) float``: the current value function at grid nodes. Called
        once, with the 2d+1 slots of every node (duplicates included; absorbing nodes' slots too).
    search : ControlSearch
        The control minimisation.
    max_dt : float
        Holding-time cap of the MCA, s.
    chunk : int
        Nodes per vectorised block (bounds memory to ~``chunk x evaluations x d x 8 B`` per temporary).
    policy : bool
        Also return the chain at the minimising controls (:class:`PolicyBatch`) for policy iteration.
    incumbent : float array (n, m), optional
        The previous controls at these nodes (NaN rows: none). Each is a candidate that wins ties and is left
        only for a strictly better control, which makes policy iteration with the value-dependent zoom
        candidates monotone (one more drift evaluation per node).

    Returns
    -------
    BellmanBatch
    """
    if chunk < 1:
        raise ValueError(f"chunk = {chunk}: must be >= 1")
    if not (np.isfinite(max_dt) and max_dt > 0):
        raise ValueError(f"max_dt = {max_dt} s: must be finite and > 0")
    geo = node_geometry(problem, grid, indices)
    values = _read_slots(geo, values_at)
    exit_values = np.asarray(problem.exit_cost(geo.points), dtype=float)
    terminal = np.asarray(problem.terminal_cost(geo.points), dtype=float)
    m = np.asarray(problem.control_lower).size
    out_v = terminal.copy()
    out_u = np.full((geo.n, m), np.nan)
    out_b = np.zeros((geo.n, geo.ndim))
    active = np.flatnonzero(~geo.absorbing)
    evaluations = 0
    inc = None
    if incumbent is not None:
        inc = np.array(incumbent, dtype=float)
        if inc.shape != (geo.n, m):
            raise ValueError(f"incumbent must have shape ({geo.n}, {m}), got {inc.shape}")
    for s in range(0, active.size, chunk):
        rows = active[s : s + chunk]
        sub = subset(geo, rows)
        counter = CountingDrift(problem, sub.points)
        v = slot_values(sub, values[rows], exit_values[rows])
        pair = None
        if inc is not None:
            u_inc = inc[rows]
            ok = np.flatnonzero(np.all(np.isfinite(u_inc), axis=1))
            b_inc = np.full((rows.size, geo.ndim), np.nan)
            if ok.size:
                counter.evaluations += ok.size
                b_inc[ok] = np.asarray(problem.drift(sub.points[ok], u_inc[ok]), dtype=float)
            pair = (u_inc, b_inc)
        out_u[rows], out_v[rows], out_b[rows] = search_controls(problem, sub, v, search, max_dt, counter, pair)
        evaluations += counter.evaluations
    pol = policy_from_drift(problem, geo, out_u, out_b, exit_values, terminal, max_dt) if policy else None
    return BellmanBatch(values=out_v, controls=out_u, policy=pol, drift_evaluations=evaluations)


def greedy_controls(
    problem: ControlProblem,
    grid: GridLike,
    indices: ArrayLike,
    values_at: ValuesAt,
    *,
    search: ControlSearch = ControlSearch(),  # noqa: B008
    max_dt: float = DEFAULT_MAX_DT,
) -> FloatArray:
    """The minimising controls (n, m) of the Bellman operator at grid nodes (NaN at absorbing nodes)."""
    return bellman(problem, grid, indices, values_at, search=search, max_dt=max_dt).controls


def policy_for(
    problem: ControlProblem, grid: GridLike, indices: ArrayLike, controls: ArrayLike, *,
    max_dt: float = DEFAULT_MAX_DT,
) -> PolicyBatch:  # fmt: skip
    """Cache the chain of a given policy: controls (n, m) at nodes (n, d) (ignored at absorbing nodes)."""
    u = np.asarray(controls, dtype=float)
    geo = node_geometry(problem, grid, indices)
    if u.shape != (geo.n, np.asarray(problem.control_lower).size):
        raise ValueError(f"controls must have shape ({geo.n}, m), got {u.shape}")
    u = np.where(np.isnan(u), np.asarray(problem.control_lower, dtype=float), u)
    b = np.asarray(problem.drift(geo.points, u), dtype=float).reshape(geo.n, geo.ndim)
    return policy_from_drift(problem, geo, u, b, np.asarray(problem.exit_cost(geo.points), dtype=float),
                             np.asarray(problem.terminal_cost(geo.points), dtype=float), max_dt)  # fmt: skip


def apply_policy(policy: PolicyBatch, values_at: ValuesAt) -> FloatArray:
    """The fixed-policy operator ``T_pi v = cost + decay * sum_j p_j v(x_j)`` at the policy's nodes, (n,)."""
    n, slots, d = policy.neighbours.shape
    vals = np.asarray(values_at(policy.neighbours.reshape(-1, d)), dtype=float).reshape(n, slots)
    return policy.cost + policy.decay * np.einsum("nj,nj->n", policy.probabilities, vals)

"""Full-grid reference: the MCA Markov decision process solved on the whole tensor grid (planner.md §4).

Plain value iteration ``V_{k+1} = T V_k`` and modified policy iteration (as in c3sc: a Bellman sweep that
freezes the greedy policy, then up to ``policy_sweeps`` sweeps of the linear operator ``T_pi``; repeat) on all
``prod(N_i)`` nodes, vectorised in chunks of nodes to bound memory. It is the oracle for the function-train
solvers (same MDP, same Bellman code: :mod:`autorot.dp.bellman`) and the baseline for their speed and memory.

The drift does not change between sweeps, so it is cached per node and control candidate where the memory
budget allows: the coarse candidates of the control search are the same at every sweep (cached once); the zoom
candidates depend on the current value, so each zoom level keeps the last candidates and their drifts and
re-evaluates the model only at nodes whose candidates changed. Cached and uncached runs give identical results
(the drift of a state does not depend on the batch it is computed in).

Convergence is judged on the relative change of a Bellman sweep, ``||T V - V||_F / ||T V||_F <= tol`` (Frobenius
norms over all nodes, what a function train can compute exactly); the history records every sweep. The change is
not the error: the chain of this problem runs for hundreds of steps of ~0.05 s before it is absorbed, so a sweep
contracts the error only by rho ~ 0.9-0.99 and the distance to the fixed point is ~ change * rho / (1 - rho)
(:attr:`Result.error_estimate` estimates it from the last two Bellman sweeps).

The semi-Lagrangian scheme (:mod:`autorot.dp.semilag`, FT-DP's default) is solved on the full grid by
:func:`solve_sl_policy_iteration`: the same operators FT-DP applies at the nodes
(:func:`~autorot.dp.semilag.sl_bellman`, :func:`~autorot.dp.semilag.sl_fixed_policy`), with the value at the
off-grid end of each step read by :func:`interpolate`, the multilinear interpolation of the nodal array, which
is the function :meth:`autorot.ft.FunctionTrain.evaluate` represents for the same nodal values. So FT-DP value
iteration at full rank *is* this iteration (up to round-off and the cross's tolerance), and FT-DP at a capped
rank differs from this solve only by the tensor-train approximation (and, in policy iteration, by when its
controls are frozen).

Examples
--------
>>> from autorot.dp.toys import MinimumTime1D
>>> from autorot.dp.grid import TensorGrid
>>> toy = MinimumTime1D(length=1.0)
>>> grid = TensorGrid.uniform(lower=[0.0], upper=[1.0], shape=[11])
>>> res = solve_value_iteration(toy, grid, tol=1e-12)
>>> res.status.name, bool(abs(res.values - grid.nodes[0]).max() < 1e-12)
('CONVERGED', True)
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._engine import DEFAULT_ENGINE_CACHE_BYTES, CompiledSLGrid, engine_supported
from .bellman import DEFAULT_CHUNK, ControlSearch, policy_arrays, search_controls, slot_values
from .grid import GridLike, TensorGrid
from .mca import DEFAULT_MAX_DT, NodeGeometry, node_geometry
from .problem import ControlProblem
from .semilag import SemiLagrangian, sl_bellman, sl_fixed_policy
from .transform import ValueTransform

__all__ = [
    "IterationRecord",
    "MemoryUse",
    "Result",
    "Status",
    "interpolate",
    "solve_policy_iteration",
    "solve_sl_policy_iteration",
    "solve_value_iteration",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
DEFAULT_CACHE_BYTES = 4 * 2**30  # drift cache budget: all levels of the default search for <= 7.7e5 nodes in 6-D
POLICY_EARLY_STOP = 1e-2  # fraction of tol below which a T_pi sweep ends the policy evaluation early


class Status(enum.Enum):
    """Why a full-grid solve stopped; :attr:`message` says what to do about it."""

    CONVERGED = "converged"
    MAX_ITERATIONS = "max_iterations"
    NOT_FINITE = "not_finite"
    INTERRUPTED = "interrupted"

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    Status.CONVERGED: "converged: the relative change of the last Bellman sweep is <= tol",
    Status.MAX_ITERATIONS: (
        "not converged within max_iterations Bellman sweeps: increase max_iterations, use policy iteration "
        "(or more policy_sweeps), or pass the returned values as initial= to continue"
    ),
    Status.NOT_FINITE: (
        "the value became non-finite: check the problem's costs and discount (with beta = 0 a chain that can "
        "stay put forever at positive cost has an infinite value) or lower max_dt"
    ),
    Status.INTERRUPTED: "interrupted (KeyboardInterrupt): pass the returned values as initial= to resume",
}


@dataclass(frozen=True, kw_only=True)
class IterationRecord:
    """One sweep of a full-grid solve.

    Attributes
    ----------
    iteration : int
        Sweep number, from 1, over both kinds.
    kind : {"bellman", "policy"}
        A Bellman sweep (minimisation over u) or a fixed-policy sweep ``T_pi``.
    abs_residual : float
        ``||V_new - V_old||_F`` over all nodes.
    rel_residual : float
        ``abs_residual / ||V_new||_F``.
    wall_time_s : float
        Wall time of the sweep, s.
    node_evaluations : int
        Nodes at which the operator was evaluated (the non-absorbing ones).
    drift_evaluations : int
        Model drift evaluations (node x control) made in the sweep; cache hits are not counted.
    """

    iteration: int
    kind: Literal["bellman", "policy"]
    abs_residual: float
    rel_residual: float
    wall_time_s: float
    node_evaluations: int
    drift_evaluations: int


@dataclass(frozen=True, kw_only=True)
class MemoryUse:
    """Bytes held by a full-grid solve (numpy arrays; the transient per-chunk temporaries are not included).

    ``cached_levels`` lists the control-search levels whose drifts were cached (0 = coarse grid).
    """

    values_bytes: int
    geometry_bytes: int
    drift_cache_bytes: int
    policy_bytes: int
    cached_levels: tuple[int, ...]

    @property
    def total_bytes(self) -> int:
        return self.values_bytes + self.geometry_bytes + self.drift_cache_bytes + self.policy_bytes


@dataclass(frozen=True, kw_only=True, eq=False)
class Result:
    """The outcome of a full-grid solve.

    Attributes
    ----------
    status : Status
        Why it stopped (:attr:`message` says what to do).
    method : {"value_iteration", "policy_iteration"}
    values : float array, shape ``grid.shape``
        The value function at the nodes.
    controls : float array, shape ``grid.shape + (m,)``
        The greedy controls of the last Bellman sweep (DP units; NaN at absorbing nodes).
    history : tuple of IterationRecord
        Every sweep.
    grid : GridLike
    tol : float
        The relative-change threshold.
    wall_time_s : float
        Total wall time including the set-up, s.
    memory : MemoryUse
    problem_digest : str or None
        ``problem.digest`` when the problem has one.
    scheme : SemiLagrangian or None
        None: the Markov chain approximation; else the semi-Lagrangian scheme solved
        (:func:`solve_sl_policy_iteration`).
    transform : ValueTransform or None
        The transform the semi-Lagrangian iteration interpolated (None: v itself); :attr:`stored` is that
        function at the nodes, what the history's residuals measure.
    """

    status: Status
    method: Literal["value_iteration", "policy_iteration"]
    values: FloatArray
    controls: FloatArray
    history: tuple[IterationRecord, ...]
    grid: GridLike
    tol: float
    wall_time_s: float
    memory: MemoryUse
    problem_digest: str | None = field(default=None)
    scheme: SemiLagrangian | None = field(default=None)
    transform: ValueTransform | None = field(default=None)

    @property
    def message(self) -> str:
        return self.status.message

    @property
    def stored(self) -> FloatArray:
        """The function the iteration worked on at the nodes: ``transform.forward(values)`` (v without one)."""
        return self.values if self.transform is None else self.transform.forward(self.values)

    @property
    def converged(self) -> bool:
        return self.status is Status.CONVERGED

    @property
    def bellman_sweeps(self) -> int:
        return sum(r.kind == "bellman" for r in self.history)

    @property
    def policy_sweeps(self) -> int:
        return sum(r.kind == "policy" for r in self.history)

    @property
    def residual(self) -> float:
        """Relative change of the last Bellman sweep (nan if none)."""
        rel = [r.rel_residual for r in self.history if r.kind == "bellman"]
        return rel[-1] if rel else math.nan

    @property
    def error_estimate(self) -> float:
        """Estimated relative distance to the fixed point, ``rho / (1 - rho) * last change``, with the contraction
        rho per Bellman sweep taken from the last two Bellman changes (nan if fewer than two, or rho >= 1)."""
        bell = [r for r in self.history if r.kind == "bellman"]
        if len(bell) < 2 or not bell[-2].abs_residual > 0:
            return math.nan
        rho = bell[-1].abs_residual / bell[-2].abs_residual
        return bell[-1].rel_residual * rho / (1.0 - rho) if rho < 1.0 else math.nan

    @property
    def drift_evaluations(self) -> int:
        return sum(r.drift_evaluations for r in self.history)

    @property
    def node_evaluations(self) -> int:
        return sum(r.node_evaluations for r in self.history if r.kind == "bellman")


# ----------------------------------------------------------------------------------------------------------
# the MDP on the grid: per-chunk geometry and drift caches
# ----------------------------------------------------------------------------------------------------------
class _DriftCache:
    """A :data:`~autorot.dp.bellman.DriftFunction` for one chunk that remembers the drifts per search level."""

    def __init__(self, problem: ControlProblem, points: FloatArray, levels: frozenset[int]) -> None:
        self.problem, self.x, self.levels = problem, points[:, None, :], levels
        self.store: dict[int, tuple[FloatArray | None, FloatArray]] = {}
        self.evaluations = 0

    def _eval(self, u: FloatArray) -> FloatArray:
        n, k, _ = u.shape
        self.evaluations += n * k
        return np.asarray(self.problem.drift(self.x, u), dtype=float).reshape(n, k, self.x.shape[-1])

    def __call__(self, level: int, u: FloatArray) -> FloatArray:
        if level not in self.levels:
            return self._eval(u)
        if level not in self.store:
            b = self._eval(u)
            # the coarse candidates are the same at every sweep: no need to keep them
            self.store[level] = (None if level == 0 else np.array(u), b)
            return b
        u_old, b = self.store[level]
        if u_old is None:
            return b
        miss = np.flatnonzero(~np.all(u == u_old, axis=(1, 2)))
        if miss.size:
            n, k, _ = u.shape
            self.evaluations += miss.size * k
            b[miss] = np.asarray(self.problem.drift(self.x[miss], u[miss]), dtype=float).reshape(
                miss.size, k, self.x.shape[-1]
            )
            u_old[miss] = u[miss]
        return b

    @property
    def nbytes(self) -> int:
        return sum(b.nbytes + (0 if u is None else u.nbytes) for u, b in self.store.values())


@dataclass(eq=False)
class _Chunk:
    geo: NodeGeometry  # active nodes only, neighbours dropped (slots holds them flat)
    rows: IntArray  # flat node numbers
    slots: IntArray  # (n, 2d+1) flat node numbers of the slots
    exit_values: FloatArray
    drift: _DriftCache
    incumbent: tuple[FloatArray, FloatArray] | None = None  # last greedy controls and their drifts

    @property
    def nbytes(self) -> int:
        g = self.geo
        return sum(a.nbytes for a in (g.indices, g.points, g.exits, g.h_forward, g.h_backward, g.absorbing,
                                      self.rows, self.slots, self.exit_values))  # fmt: skip


class _GridMDP:
    def __init__(self, problem: ControlProblem, grid: GridLike, search: ControlSearch, chunk: int,
                 cache_bytes: int, keep_incumbent: bool) -> None:  # fmt: skip
        if chunk < 1:
            raise ValueError(f"chunk = {chunk}: must be >= 1")
        if cache_bytes < 0:
            raise ValueError(f"cache_bytes = {cache_bytes}: must be >= 0")
        self.problem, self.grid, self.search, self.keep_incumbent = problem, grid, search, keep_incumbent
        self.shape = tuple(int(n) for n in grid.shape)
        d, m = len(self.shape), np.asarray(problem.control_lower).size
        if np.asarray(problem.lower).size != d:
            raise ValueError(f"the grid has {d} dimensions, the problem {np.asarray(problem.lower).size}")
        self.size = math.prod(self.shape)
        all_idx = np.stack(np.unravel_index(np.arange(self.size), self.shape), axis=1).astype(np.int64)
        points = np.stack([np.asarray(a)[all_idx[:, i]] for i, a in enumerate(grid.nodes)], axis=1)
        absorbing = np.asarray(problem.absorbing(points), dtype=bool)
        self.active = np.flatnonzero(~absorbing)
        self.absorbing_rows = np.flatnonzero(absorbing)
        self.terminal = np.asarray(problem.terminal_cost(points[absorbing]), dtype=float)
        self.initial = np.asarray(problem.initial_value(points), dtype=float)
        self.initial[absorbing] = self.terminal
        del points
        n_act = self.active.size
        per_level = [search.coarse**m] + [search.zoom**m] * search.zooms
        level_bytes = [n_act * k * d * 8 + (0 if lv == 0 else n_act * k * m * 8) for lv, k in enumerate(per_level)]
        cached, budget = [], cache_bytes
        for lv, nb in enumerate(level_bytes):  # coarse level first: it is reused exactly at every sweep
            if nb <= budget:
                cached.append(lv)
                budget -= nb
        self.cached_levels = tuple(cached)
        levels = frozenset(cached)
        self.chunks: list[_Chunk] = []
        for s in range(0, n_act, chunk):
            rows = self.active[s : s + chunk]
            geo = node_geometry(problem, grid, all_idx[rows])
            assert geo.neighbours is not None
            slots = np.ravel_multi_index(tuple(geo.neighbours.reshape(-1, d).T), self.shape).reshape(rows.size, -1)
            exit_values = np.asarray(problem.exit_cost(geo.points), dtype=float)
            geo = NodeGeometry(indices=geo.indices, points=geo.points, neighbours=None, exits=geo.exits,
                               h_forward=geo.h_forward, h_backward=geo.h_backward, absorbing=geo.absorbing)  # fmt: skip
            self.chunks.append(_Chunk(geo=geo, rows=rows, slots=slots.astype(np.int64), exit_values=exit_values,
                                      drift=_DriftCache(problem, geo.points, levels)))  # fmt: skip
        self.m = m

    def geometry_bytes(self) -> int:
        return sum(c.nbytes for c in self.chunks) + self.active.nbytes + self.absorbing_rows.nbytes

    def cache_bytes(self) -> int:
        return sum(c.drift.nbytes for c in self.chunks)

    def incumbent_bytes(self) -> int:
        return sum(c.incumbent[0].nbytes + c.incumbent[1].nbytes for c in self.chunks if c.incumbent is not None)


@dataclass(eq=False)
class _Policy:
    """The frozen greedy policy of the active nodes, flat per chunk: T_pi v = cost + decay * p . v[slots]."""

    p: list[FloatArray]
    cost: list[FloatArray]
    decay: list[FloatArray]

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (*self.p, *self.cost, *self.decay))


def _bellman_sweep(
    mdp: _GridMDP, v: FloatArray, controls: FloatArray, max_dt: float, want_policy: bool,
    progress: Callable[[int, int], None] | None,
) -> tuple[FloatArray, _Policy | None, int]:  # fmt: skip
    new = v.copy()  # absorbing nodes keep their terminal values
    pol = _Policy([], [], []) if want_policy else None
    evaluations = 0
    done = 0
    for c in mdp.chunks:
        before = c.drift.evaluations
        vs = slot_values(c.geo, v[c.slots], c.exit_values)
        u, q, b = search_controls(mdp.problem, c.geo, vs, mdp.search, max_dt, c.drift,
                                  c.incumbent if mdp.keep_incumbent else None)  # fmt: skip
        c.incumbent = (u, b)
        new[c.rows] = q
        controls[c.rows] = u
        evaluations += c.drift.evaluations - before
        if pol is not None:
            _, p, cost, decay = policy_arrays(mdp.problem, c.geo, u, b, c.exit_values, max_dt)
            pol.p.append(p)
            pol.cost.append(cost)
            pol.decay.append(decay)
        done += c.rows.size
        if progress is not None:
            progress(done, mdp.active.size)
    return new, pol, evaluations


def _policy_sweep(mdp: _GridMDP, v: FloatArray, pol: _Policy) -> FloatArray:
    new = v.copy()
    for c, p, cost, decay in zip(mdp.chunks, pol.p, pol.cost, pol.decay, strict=True):
        new[c.rows] = cost + decay * np.einsum("nj,nj->n", p, v[c.slots])
    return new


def _norm(x: FloatArray) -> float:
    # einsum, not BLAS: a multi-threaded BLAS dot was measured 1000x slower on a loaded 2-core machine
    return math.sqrt(float(np.einsum("i,i->", x, x)))


def _residual(new: FloatArray, old: FloatArray) -> tuple[float, float]:
    with np.errstate(invalid="ignore", over="ignore"):  # a non-finite value is reported, not raised
        a = _norm(new - old)
        nrm = _norm(new)
    if not (math.isfinite(a) and math.isfinite(nrm)):
        return a, math.nan
    return a, (a / nrm if nrm > 0 else (0.0 if a == 0 else math.inf))


def _start(mdp: _GridMDP, initial: ArrayLike | None) -> FloatArray:
    if initial is None:
        return mdp.initial.copy()
    v = np.array(initial, dtype=float).reshape(-1)
    if v.size != mdp.size:
        raise ValueError(f"initial has {v.size} values, the grid {mdp.size} nodes")
    v[mdp.absorbing_rows] = mdp.terminal
    return v


class _Recorder:
    """Appends one :class:`IterationRecord` per sweep to ``history`` (and hands it to ``callback``)."""

    def __init__(self, active_nodes: int, callback: Callable[[IterationRecord], None] | None) -> None:
        self.active_nodes, self.callback = active_nodes, callback
        self.history: list[IterationRecord] = []

    def __call__(self, kind: Literal["bellman", "policy"], new: FloatArray, old: FloatArray, t0: float,
                 evaluations: int) -> IterationRecord:  # fmt: skip
        a, r = _residual(new, old)
        rec = IterationRecord(iteration=len(self.history) + 1, kind=kind, abs_residual=a, rel_residual=r,
                              wall_time_s=time.perf_counter() - t0, node_evaluations=self.active_nodes,
                              drift_evaluations=evaluations)  # fmt: skip
        self.history.append(rec)
        if self.callback is not None:
            self.callback(rec)
        return rec


def _modified_policy_iteration(
    v: FloatArray,
    bellman: Callable[[FloatArray], tuple[FloatArray, int, object]],
    policy: Callable[[FloatArray, object], tuple[FloatArray, int]],
    record: _Recorder,
    tol: float,
    max_iterations: int,
    policy_sweeps: int,
    on_iterate: Callable[[FloatArray], None] | None = None,
) -> tuple[FloatArray, Status]:
    """Bellman sweeps, each followed by up to ``policy_sweeps`` sweeps of its frozen policy, until the Bellman
    change is <= tol: ``bellman(v) -> (T v, drift evaluations, policy or None)``, ``policy(v, pol) -> (T_pi v,
    drift evaluations)``. ``on_iterate(v)`` sees the iterate after each outer iteration (and the last one).
    Returns the last complete iterate and how the iteration ended."""
    v, status = _iterate(v, bellman, policy, record, tol, max_iterations, policy_sweeps, on_iterate)
    if on_iterate is not None and status is not Status.NOT_FINITE:
        on_iterate(v)
    return v, status


def _iterate(v: FloatArray, bellman, policy, record: _Recorder, tol: float, max_iterations: int,
             policy_sweeps: int, on_iterate: Callable[[FloatArray], None] | None) -> tuple[FloatArray, Status]:
    """The loop of :func:`_modified_policy_iteration`; ``on_iterate`` sees each finished outer iteration but the
    last, which the caller hands it on any exit."""
    try:
        for outer in range(max_iterations):
            if outer and on_iterate is not None:
                on_iterate(v)
            t0 = time.perf_counter()
            new, ev, pol = bellman(v)
            rec = record("bellman", new, v, t0, ev)
            v = new
            if not np.all(np.isfinite(v)):
                return v, Status.NOT_FINITE
            if rec.rel_residual <= tol:
                return v, Status.CONVERGED
            if pol is None:
                continue
            for _ in range(policy_sweeps):
                t0 = time.perf_counter()
                new, ev = policy(v, pol)
                rec = record("policy", new, v, t0, ev)
                v = new
                # stop early only once the frozen policy is evaluated far below the target: stopping at tol
                # itself left one T_pi sweep per outer iteration near the end, i.e. value iteration
                if rec.rel_residual <= POLICY_EARLY_STOP * tol or not np.isfinite(rec.rel_residual):
                    break
            if not np.all(np.isfinite(v)):
                return v, Status.NOT_FINITE
    except KeyboardInterrupt:
        return v, Status.INTERRUPTED
    return v, Status.MAX_ITERATIONS


def _check_common(tol: float, max_iterations: int, max_dt: float) -> None:
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol = {tol}: must be finite and > 0")
    if max_iterations < 1:
        raise ValueError(f"max_iterations = {max_iterations}: must be >= 1")
    if not (math.isfinite(max_dt) and max_dt > 0):
        raise ValueError(f"max_dt = {max_dt} s: must be finite and > 0")


def _solve(
    method: Literal["value_iteration", "policy_iteration"],
    problem: ControlProblem,
    grid: GridLike,
    *,
    tol: float,
    max_iterations: int,
    policy_sweeps: int,
    search: ControlSearch,
    max_dt: float,
    initial: ArrayLike | None,
    chunk: int,
    cache_bytes: int,
    incumbent: bool,
    callback: Callable[[IterationRecord], None] | None,
    progress: Callable[[int, int], None] | None,
) -> Result:
    _check_common(tol, max_iterations, max_dt)
    t_start = time.perf_counter()
    mdp = _GridMDP(problem, grid, search, chunk, cache_bytes, incumbent)
    v = _start(mdp, initial)
    controls = np.full((mdp.size, mdp.m), np.nan)
    policy_bytes = 0
    record = _Recorder(int(mdp.active.size), callback)
    history = record.history
    want = method == "policy_iteration"

    def bellman(v: FloatArray) -> tuple[FloatArray, int, object]:
        nonlocal policy_bytes
        new, pol, ev = _bellman_sweep(mdp, v, controls, max_dt, want, progress)
        if pol is not None:
            policy_bytes = max(policy_bytes, pol.nbytes)
        return new, ev, pol

    v, status = _modified_policy_iteration(v, bellman, lambda v, pol: (_policy_sweep(mdp, v, pol), 0), record,
                                           tol, max_iterations, policy_sweeps)  # fmt: skip
    memory = MemoryUse(values_bytes=v.nbytes + controls.nbytes + mdp.initial.nbytes,
                       geometry_bytes=mdp.geometry_bytes(), drift_cache_bytes=mdp.cache_bytes(),
                       policy_bytes=policy_bytes + mdp.incumbent_bytes(), cached_levels=mdp.cached_levels)  # fmt: skip
    return Result(status=status, method=method, values=v.reshape(mdp.shape),
                  controls=controls.reshape(*mdp.shape, mdp.m), history=tuple(history), grid=grid, tol=tol,
                  wall_time_s=time.perf_counter() - t_start, memory=memory,
                  problem_digest=getattr(problem, "digest", None))  # fmt: skip


def solve_value_iteration(
    problem: ControlProblem,
    grid: GridLike,
    *,
    tol: float = 1e-5,
    max_iterations: int = 10_000,
    search: ControlSearch = ControlSearch(),  # noqa: B008 (frozen, immutable)
    max_dt: float = DEFAULT_MAX_DT,
    initial: ArrayLike | None = None,
    chunk: int = DEFAULT_CHUNK,
    cache_bytes: int = DEFAULT_CACHE_BYTES,
    incumbent: bool = True,
    callback: Callable[[IterationRecord], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Result:
    """Plain value iteration ``V_{k+1} = T V_k`` on the full grid (Jacobi sweeps, like the FT solver).

    Parameters
    ----------
    problem : ControlProblem
    grid : GridLike
        Tensor grid in the problem's DP coordinates (uniform or not), covering its box.
    tol : float
        Stop when the relative change of a sweep is <= tol.
    max_iterations : int
        Maximum number of Bellman sweeps.
    search : ControlSearch
        Control minimisation of the Bellman operator.
    max_dt : float
        Holding-time cap of the MCA, s.
    initial : array_like, optional
        Starting values (grid shape or flat); default ``problem.initial_value``. Absorbing nodes are reset to
        their terminal cost.
    chunk : int
        Nodes per vectorised block.
    cache_bytes : int
        Memory budget for cached drifts (whole search levels are cached, coarse level first).
    incumbent : bool
        Offer each node's previous greedy control to the search as a candidate that wins ties (see
        :func:`autorot.dp.bellman.search_controls`): without it, the value-dependent zoom windows can make the
        greedy policy cycle between near-equal minima and stall the residual at the search's resolution.
    callback : callable, optional
        Called with each :class:`IterationRecord` as it is made.
    progress : callable, optional
        ``progress(done_nodes, total_nodes)`` after each chunk of a Bellman sweep.

    Returns
    -------
    Result
    """
    return _solve("value_iteration", problem, grid, tol=tol, max_iterations=max_iterations, policy_sweeps=0,
                  search=search, max_dt=max_dt, initial=initial, chunk=chunk, cache_bytes=cache_bytes,
                  incumbent=incumbent, callback=callback, progress=progress)  # fmt: skip


def solve_policy_iteration(
    problem: ControlProblem,
    grid: GridLike,
    *,
    tol: float = 1e-5,
    max_iterations: int = 200,
    policy_sweeps: int = 10,
    search: ControlSearch = ControlSearch(),  # noqa: B008
    max_dt: float = DEFAULT_MAX_DT,
    initial: ArrayLike | None = None,
    chunk: int = DEFAULT_CHUNK,
    cache_bytes: int = DEFAULT_CACHE_BYTES,
    incumbent: bool = True,
    callback: Callable[[IterationRecord], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Result:
    """Modified policy iteration on the full grid (planner.md §4, as in c3sc).

    Each outer iteration is one Bellman sweep, which freezes the greedy policy (its probabilities, dt and cost
    per node), then up to ``policy_sweeps`` sweeps of ``T_pi`` (stopping early once a sweep changes the
    values by <= tol / 100 relative). Convergence is judged on the Bellman sweeps only. Parameters as in
    :func:`solve_value_iteration`; ``max_iterations`` counts Bellman sweeps.
    """
    if policy_sweeps < 1:
        raise ValueError(f"policy_sweeps = {policy_sweeps}: must be >= 1 (0 is value iteration)")
    return _solve("policy_iteration", problem, grid, tol=tol, max_iterations=max_iterations,
                  policy_sweeps=policy_sweeps, search=search, max_dt=max_dt, initial=initial, chunk=chunk,
                  cache_bytes=cache_bytes, incumbent=incumbent, callback=callback, progress=progress)  # fmt: skip


# ----------------------------------------------------------------------------------------------------------
# the semi-Lagrangian scheme on the full grid
# ----------------------------------------------------------------------------------------------------------
INTERP_CHUNK = 32768  # points per gather block of interpolate: 2**d corner values each (16 MB in 6-D)


def _tensor_grid(grid: GridLike) -> TensorGrid:
    return grid if isinstance(grid, TensorGrid) else TensorGrid(nodes=grid.nodes)


def interpolate(grid: GridLike, table: ArrayLike, points: ArrayLike) -> FloatArray:
    """Multilinear interpolation of nodal values ``table`` (``grid.shape``) at ``points`` (K, d), clamped to the box.

    The hat-basis function of :meth:`autorot.ft.FunctionTrain.evaluate` for a train with these nodal values:
    the same cells and local coordinates (:meth:`autorot.ft.Grid.locate`, each coordinate clipped to the box),
    the 2**d corner values blended one dimension at a time.

    Examples
    --------
    >>> g = TensorGrid(nodes=([0.0, 1.0, 3.0], [0.0, 1.0]))
    >>> table = np.array([[0.0, 1.0], [2.0, 3.0], [6.0, 7.0]])  # 2 x + y
    >>> interpolate(g, table, np.array([[2.0, 0.5], [9.0, -1.0]])).tolist()
    [4.5, 6.0]
    """
    g = _tensor_grid(grid)
    flat = np.ascontiguousarray(table, dtype=float).reshape(-1)
    if flat.size != g.size:
        raise ValueError(f"table has {flat.size} values, the grid {g.size} nodes")
    cell, t = g.locate(points)
    d = g.ndim
    strides = np.array([math.prod(g.shape[i + 1 :]) for i in range(d)], dtype=np.int64)
    bits = (np.arange(2**d)[:, None] >> np.arange(d - 1, -1, -1)[None, :]) & 1  # corner c: dimension 0 slowest
    offsets = bits @ strides
    out = np.empty(cell.shape[0])
    for s in range(0, cell.shape[0], INTERP_CHUNK):
        tb = t[s : s + INTERP_CHUNK]
        vals = flat[(cell[s : s + INTERP_CHUNK] @ strides)[:, None] + offsets[None, :]]
        vals = vals.reshape((tb.shape[0],) + (2,) * d)
        for i in range(d):  # blend dimension i (now the leading corner axis)
            ti = tb[:, i].reshape((-1,) + (1,) * (d - 1 - i))
            vals = (1.0 - ti) * vals[:, 0] + ti * vals[:, 1]
        out[s : s + INTERP_CHUNK] = vals
    return out


@dataclass(eq=False)
class _SLGrid:
    """The nodes of a full-grid semi-Lagrangian solve and the reading of the value between them."""

    problem: ControlProblem
    grid: TensorGrid
    scheme: SemiLagrangian
    search: ControlSearch
    transform: ValueTransform | None
    points: FloatArray  # (nodes, d), C order
    chunk: int

    def reader(self, stored: FloatArray) -> Callable[[FloatArray], FloatArray]:
        """``v`` at points: the stored function interpolated, then read through the transform (as FT-DP does)."""
        table = stored.reshape(self.grid.shape)
        if self.transform is None:
            return lambda x: interpolate(self.grid, table, x)
        inverse = self.transform.inverse
        return lambda x: inverse(interpolate(self.grid, table, x))

    def store(self, v: FloatArray) -> FloatArray:
        return v if self.transform is None else self.transform.forward(v)


def _sl_grid(problem: ControlProblem, grid: GridLike, scheme: SemiLagrangian, search: ControlSearch,
             transform: ValueTransform | None, chunk: int) -> _SLGrid:  # fmt: skip
    if chunk < 1:
        raise ValueError(f"chunk = {chunk}: must be >= 1")
    g = _tensor_grid(grid)
    d = np.asarray(problem.lower).size
    if g.ndim != d:
        raise ValueError(f"the grid has {g.ndim} dimensions, the problem {d}")
    idx = np.stack(np.unravel_index(np.arange(g.size), g.shape), axis=1).astype(np.int64)
    return _SLGrid(problem=problem, grid=g, scheme=scheme, search=search, transform=transform,
                   points=g.points(idx), chunk=chunk)  # fmt: skip


def _sl_bellman_sweep(sg: _SLGrid, stored: FloatArray, controls: FloatArray, incumbent: bool,
                      progress: Callable[[int, int], None] | None) -> tuple[FloatArray, int]:  # fmt: skip
    """The stored function of ``T v`` at every node; ``controls`` (with ``incumbent`` offered to the search as
    the incumbents, NaN: none) become the greedy controls of this sweep (NaN on the ground). Returns the new
    stored values and the drift evaluations."""
    read = sg.reader(stored)
    new = np.empty_like(stored)
    drifts = 0
    n = stored.size
    for s in range(0, n, sg.chunk):
        rows = slice(s, min(s + sg.chunk, n))
        v, u, dr = sl_bellman(sg.problem, sg.points[rows], read, scheme=sg.scheme, search=sg.search,
                              incumbent=controls[rows] if incumbent else None)  # fmt: skip
        new[rows] = sg.store(v)
        controls[rows] = u
        drifts += dr
        if progress is not None:
            progress(rows.stop, n)
    return new, drifts


def _sl_policy_sweep(sg: _SLGrid, stored: FloatArray, controls: FloatArray) -> tuple[FloatArray, int]:
    """The stored function of ``T_pi v`` at every node for the frozen ``controls``, and the drift evaluations."""
    read = sg.reader(stored)
    new = np.empty_like(stored)
    n = stored.size
    for s in range(0, n, sg.chunk):
        rows = slice(s, min(s + sg.chunk, n))
        new[rows] = sg.store(sl_fixed_policy(sg.problem, sg.points[rows], controls[rows], read, scheme=sg.scheme))
    active = int(np.count_nonzero(np.all(np.isfinite(controls), axis=1)))
    return new, active * sg.scheme.drift_evaluations()


def solve_sl_policy_iteration(
    problem: ControlProblem,
    grid: GridLike,
    scheme: SemiLagrangian = SemiLagrangian(),  # noqa: B008 (frozen)
    *,
    search: ControlSearch = ControlSearch(),  # noqa: B008 (frozen)
    transform: ValueTransform | None = None,
    tol: float = 1e-5,
    max_iterations: int = 200,
    policy_sweeps: int = 10,
    initial: ArrayLike | None = None,
    chunk: int = DEFAULT_CHUNK,
    incumbent: bool = True,
    callback: Callable[[IterationRecord], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    on_iterate: Callable[[FloatArray], None] | None = None,
    engine: Literal["auto", "compiled", "numpy"] = "auto",
    cache_bytes: int = DEFAULT_ENGINE_CACHE_BYTES,
    precision: str = "auto",
) -> Result:
    """Modified policy iteration of the semi-Lagrangian scheme on every node of the grid (FT-DP's operators).

    Each outer iteration is a Bellman sweep, :func:`~autorot.dp.semilag.sl_bellman` at all nodes with each
    node's previous greedy control as the incumbent (as FT-DP's policy iteration offers its cached control;
    FT-DP's value iteration offers none: ``incumbent=False``), which freezes the greedy controls, then up to
    ``policy_sweeps`` sweeps of :func:`~autorot.dp.semilag.sl_fixed_policy` (0: value iteration; they stop
    early below ``tol / 100`` as in :func:`solve_policy_iteration`). The value off the grid is
    :func:`interpolate` of the current nodal array. FT-DP's policy iteration freezes a node's control when its
    cross first touches the node, so its iterates are not these; its fixed point is (tests/dp/test_fullgrid.py).

    With a ``transform`` the iteration works, like FT-DP with that transform, on the stored function
    ``w = transform.forward(v)``: the value at a point is ``inverse(interpolate(w))`` (interpolating w is not
    interpolating v, so this is the scheme FT-DP with the transform discretises) and the residuals of the history
    (and ``tol``) are of w; :attr:`Result.values` is v at the nodes, :attr:`Result.stored` is w.

    Parameters
    ----------
    problem : ControlProblem
    grid : GridLike
        Tensor grid in the problem's DP coordinates covering its box.
    scheme : SemiLagrangian
    search : ControlSearch
    transform : ValueTransform, optional
    tol : float
        Stop when the relative change of a Bellman sweep (of the stored function) is <= tol.
    max_iterations : int
        Maximum number of Bellman sweeps.
    policy_sweeps : int
        Fixed-policy sweeps after each Bellman sweep.
    initial : array_like, optional
        Starting values of v (grid shape or flat); default ``problem.initial_value`` at every node, as FT-DP
        (the ground nodes get their terminal cost in the first sweep).
    chunk : int
        Nodes per call of the operators.
    incumbent : bool
        Offer each node's last greedy control to the search (it wins ties).
    callback, progress
        As in :func:`solve_value_iteration`.
    on_iterate : callable, optional
        ``on_iterate(w)`` with the flat stored array after each outer iteration (a Bellman sweep and its
        fixed-policy sweeps) and at the end: the place for a checkpoint.
    engine : {"auto", "compiled", "numpy"}
        "compiled": :class:`autorot.dp._engine.CompiledSLGrid` (the steps of the coarse candidates, of each
        node's last zoom windows and of the frozen policy computed once and kept, the nodes on numba's threads;
        the fixed-policy sweeps make no drift evaluations); "numpy": the operators of :mod:`autorot.dp.semilag`
        in blocks of ``chunk`` nodes (the reference); "auto": compiled where
        :func:`~autorot.dp._engine.engine_supported`, else numpy.
    cache_bytes, precision
        The compiled engine's budget for kept steps and their precision (:class:`~autorot.dp._engine.CompiledSLGrid`).

    Returns
    -------
    Result
        ``controls`` are the greedy controls of the last Bellman sweep; ``memory.drift_cache_bytes`` holds the
        compiled engine's kept steps (0 for numpy, which keeps none).
    """
    _check_common(tol, max_iterations, scheme.dt)
    if policy_sweeps < 0:
        raise ValueError(f"policy_sweeps = {policy_sweeps}: must be >= 0")
    if engine not in ("auto", "compiled", "numpy"):
        raise ValueError(f"engine = {engine!r}: expected 'auto', 'compiled' or 'numpy'")
    t_start = time.perf_counter()
    sg = _sl_grid(problem, grid, scheme, search, transform, chunk)
    n, m = sg.points.shape[0], np.asarray(problem.control_lower).size
    v0 = problem.initial_value(sg.points) if initial is None else np.array(initial, dtype=float).reshape(-1)
    if np.size(v0) != n:
        raise ValueError(f"initial has {np.size(v0)} values, the grid {n} nodes")
    w = sg.store(np.asarray(v0, dtype=float))
    controls = np.full((n, m), np.nan)
    record = _Recorder(int(np.count_nonzero(~np.asarray(problem.absorbing(sg.points), dtype=bool))), callback)
    history = record.history
    compiled = engine == "compiled" or (engine == "auto" and engine_supported(problem, sg.grid, search))
    eng = None
    if compiled:
        eng = CompiledSLGrid(problem, sg.grid, scheme, search, transform, cache_bytes=cache_bytes,
                             precision=precision, points=sg.points)  # fmt: skip

        def bellman(w: FloatArray) -> tuple[FloatArray, int, object]:
            new, greedy, ev = eng.bellman(w, incumbent, progress)
            controls[:] = greedy
            return new, ev, controls

        def policy(w: FloatArray, _pol: object) -> tuple[FloatArray, int]:
            return eng.policy(w), 0
    else:

        def bellman(w: FloatArray) -> tuple[FloatArray, int, object]:
            new, ev = _sl_bellman_sweep(sg, w, controls, incumbent, progress)
            return new, ev, controls

        def policy(w: FloatArray, pol: object) -> tuple[FloatArray, int]:
            return _sl_policy_sweep(sg, w, pol)

    w, status = _modified_policy_iteration(w, bellman, policy, record, tol, max_iterations, policy_sweeps,
                                           on_iterate)  # fmt: skip
    values = w if transform is None else transform.inverse(w)
    memory = MemoryUse(values_bytes=w.nbytes + controls.nbytes + (0 if transform is None else values.nbytes),
                       geometry_bytes=sg.points.nbytes, drift_cache_bytes=0 if eng is None else eng.nbytes,
                       policy_bytes=0, cached_levels=() if eng is None else eng.kept_levels)  # fmt: skip
    method: Literal["value_iteration", "policy_iteration"] = "policy_iteration" if policy_sweeps else "value_iteration"
    return Result(status=status, method=method, values=values.reshape(sg.grid.shape),
                  controls=controls.reshape(*sg.grid.shape, m), history=tuple(history), grid=grid, tol=tol,
                  wall_time_s=time.perf_counter() - t_start, memory=memory,
                  problem_digest=getattr(problem, "digest", None), scheme=scheme, transform=transform)  # fmt: skip

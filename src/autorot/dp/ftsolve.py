"""Functional tensor-train dynamic programming: value iteration, policy iteration, one-way multigrid
(planner.md sec. 3-4, paper sec. 2).

Each sweep builds the new value function by rank-capped cross approximation (:func:`autorot.ft.cross`) of a
black box that applies an operator at the grid nodes the cross asks for:

* value iteration: the Bellman operator ``T`` of :func:`autorot.dp.bellman.bellman` (a control search per node);
* policy iteration (modified, as in c3sc): the greedy control of a node is frozen the first time the node is
  touched and kept in a cache keyed by the flat node index; ``policy_sweeps`` sweeps of the linear operator
  ``T_pi`` (one drift evaluation per node, no search) follow each full Bellman sweep. In the Bellman sweeps the
  cached control is offered to the search as the incumbent, so the policy only changes for a strictly better one.

The cross of a sweep is warm-started from the previous sweep's pivots. The value at neighbour nodes is read
from the previous function train (multilinear hat basis, so these are exact element reads).
Solvers never print; progress goes to an optional callback. One result type, :class:`FTResult`.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..ft import CrossPivots, CrossResult, FunctionTrain, Grid, cross
from .bellman import ControlSearch, apply_policy, bellman, policy_for
from .mca import DEFAULT_MAX_DT
from .problem import ControlProblem
from .semilag import SemiLagrangian, sl_fixed_policy
from .softmin import sl_mellow_bellman
from .transform import TransformedValue, ValueTransform

__all__ = ["FTIteration", "FTResult", "FTSettings", "FTStatus", "PolicyCache", "solve_ft", "solve_multilevel"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class FTStatus(enum.Enum):
    """How an FT solve ended; the message says what to do."""

    CONVERGED = "converged: the relative change fell below the tolerance"
    MAX_ITERATIONS = "stopped at max_iterations: raise it, or loosen tol"
    NOT_FINITE = "the value function became non-finite: check the problem's costs and box"
    INTERRUPTED = "interrupted: the last complete iteration is kept (resume from it)"


_BASE_MEMBERS = ("grid", "evaluate", "evaluate_indices", "to_train")  # FTSettings.base's (ftresidual.TableBase)


@dataclass(frozen=True, kw_only=True)
class FTSettings:
    """Numerical settings of the FT solvers.

    Parameters
    ----------
    r_max : int
        Rank cap of every value function (paper: 15).
    cross_tol : float
        Relative accuracy asked of each cross approximation (and its rounding).
    cross_sweeps : int
        At most this many cross sweeps per DP iteration (warm-started, so 1-3 usually suffice).
    policy_sweeps : int
        Fixed-policy sweeps after each Bellman sweep in policy iteration (c3sc: ~10).
    search : ControlSearch
        The control minimisation of the Bellman operator.
    max_dt : float
        Holding-time cap of the Markov chain, s.
    seed : int
        Seed of the cross's random choices (same seed, same result bit for bit).
    scheme : SemiLagrangian or None
        The discretisation of the dynamics: None is the Markov chain approximation of planner.md §2 (the
        paper's); a :class:`~autorot.dp.semilag.SemiLagrangian` takes one step of the flow per sweep and reads
        the value off the grid (fewer, longer steps: see :mod:`autorot.dp.semilag`).
    transform : ValueTransform
        What the trains hold: v itself (default) or ``log(1 + v / scale)`` (:mod:`autorot.dp.transform`). The
        residuals of the history are of the stored function.
    incremental : bool
        Approximate the *update* ``D = T v - v`` by the cross and round ``v + D`` to ``r_max`` (TT-SVD), instead
        of crossing ``T v`` afresh. A cross's error is relative to the norm of what it approximates, so a fresh
        cross of ``T v`` adds an error ~ tol_cross x ||v|| every sweep, which never dies out and is amplified
        by the many sweeps of a DP (measured: a 4 % relative change per sweep that stays at 4 %); the update
        shrinks as the iteration converges and with it the error the cross adds. The rounding is deterministic
        and quasi-optimal.
    holdout : int
        Random grid nodes (seeded, fixed for the solve, with a policy cache of their own so that they do not
        change the solve) at which every sweep also applies its operator and compares the new train with it:
        :attr:`FTIteration.holdout_residual`. The change between sweeps (``rel_residual``) compares two trains
        and cannot see what the cross never sampled; this can (benchmarks/ft_fixed_point.py measured 9.9 %
        at random nodes for a solve whose last change was 1.8 %). 0 switches it off.
    cross_rank : int or None
        Rank cap of each sweep's cross, if higher than ``r_max`` (None: ``r_max``); the result is then rounded
        (TT-SVD, quasi-optimal) to ``r_max``. An interpolation at its pivots is not the best approximation of
        its rank; rounding a richer one is closer to it.
    estimator : {"single", "double"}
        ``"single"``: the Bellman operator chooses the control and reads its value on the same train. The
        minimum over controls then picks the train's downward errors, and a DP compounds them step by step:
        measured at N = 8 against the full-grid oracle, the solve's value in cruise-like states was 0.26-0.36
        of the exact one, falling with height. ``"double"`` (van Hasselt's double estimator, as in double
        Q-learning; semi-Lagrangian scheme only): two trains A and B, crossed from different pivots so that
        their errors differ; A's update chooses the control on A and reads its value on B, B's the other way,
        and the result is their mean (rounded to ``r_max``). Twice the work per sweep. Measured at N = 8
        (benchmarks/ft_bias.py): with value iteration 5.2 % from the oracle instead of 12.7 %, and that ratio
        0.71 instead of 0.26. With policy iteration it overshoots (ratio 1.445): a policy chosen on A and
        evaluated for several sweeps on B is not B's greedy policy, so it is priced high.
    base : TableBase or None
        The residual route: a fixed stored function on the solve's grid, the exact solution of a coarse grid
        read by interpolation (:class:`autorot.dp.ftresidual.TableBase`, from
        :func:`~autorot.dp.ftresidual.coarse_base`; any object with its ``grid``, ``evaluate``,
        ``evaluate_indices`` and ``to_train``); the iteration's train then holds
        only the correction ``R`` to it, the value being ``base + R`` (through ``transform``). The cross
        approximates ``transform(T v) - base`` (or its update), and the rank cap and the rounding act on ``R``
        alone. The result's ``value`` is the sum (ranks of the base plus ``r_max``). Not with the double
        estimator. Measured on the landing grid (benchmarks/ft_landing.py, docs/dp.md): the correction is about as
        hard to hold at a binding rank as the value, and the iteration's error still compounds.
    softmin : tuple of float
        Temperatures (cost units) of the mellowmax Bellman operator (:mod:`autorot.dp.softmin`;
        semi-Lagrangian only), one per Bellman sweep in turn, the last kept for the rest; ``()`` is the hard
        minimum. The mellowmax of the candidates' objectives does not select the single candidate whose value
        is most in error downwards; it exceeds the minimum by at most ``lambda log K`` and tends to it as the
        temperatures fall (anneal them, e.g. ``(30, 10, 3, 1, 0)``). Fixed-policy sweeps evaluate the greedy
        (hard) policy. Measured (benchmarks/ft_landing.py): nearer the exact value than the hard minimum, still an
        order of magnitude beyond the best train of its rank.
    """

    r_max: int = 15
    cross_tol: float = 1e-6
    cross_sweeps: int = 3
    policy_sweeps: int = 10
    search: ControlSearch = field(default_factory=ControlSearch)
    max_dt: float = DEFAULT_MAX_DT
    seed: int = 0
    scheme: SemiLagrangian | None = None
    transform: ValueTransform = field(default_factory=ValueTransform)
    incremental: bool = False
    holdout: int = 512
    cross_rank: int | None = None
    estimator: str = "single"
    base: object | None = None
    softmin: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.base is not None and not all(hasattr(self.base, a) for a in _BASE_MEMBERS):
            raise TypeError(f"base = {type(self.base).__name__}: expected None or a TableBase (members "
                            f"{', '.join(_BASE_MEMBERS)})")  # fmt: skip
        if self.base is not None and self.estimator == "double":
            raise ValueError("base (the residual route) does not combine with estimator = 'double'")
        temps = self.softmin
        if not isinstance(temps, tuple) or not all(isinstance(t, int | float) and math.isfinite(t) and t >= 0
                                                   for t in temps):  # fmt: skip
            raise ValueError(f"softmin = {temps!r}: expected a tuple of finite temperatures >= 0 (cost units)")
        if any(t > 0 for t in temps) and self.scheme is None:
            raise ValueError("softmin needs the semi-Lagrangian scheme (scheme=SemiLagrangian(...))")
        if self.estimator not in ("single", "double"):
            raise ValueError(f"estimator = {self.estimator!r}: expected 'single' or 'double'")
        if self.estimator == "double" and self.scheme is None:
            raise ValueError("estimator = 'double' needs the semi-Lagrangian scheme (scheme=SemiLagrangian(...))")
        if not (isinstance(self.r_max, int) and self.r_max >= 1):
            raise ValueError(f"r_max = {self.r_max}: must be an integer >= 1")
        if not (0.0 < self.cross_tol < 1.0):
            raise ValueError(f"cross_tol = {self.cross_tol}: must be in (0, 1)")
        if not (isinstance(self.cross_sweeps, int) and self.cross_sweeps >= 1):
            raise ValueError(f"cross_sweeps = {self.cross_sweeps}: must be an integer >= 1")
        if self.cross_rank is not None and not (isinstance(self.cross_rank, int) and self.cross_rank >= self.r_max):
            raise ValueError(f"cross_rank = {self.cross_rank}: must be None or an integer >= r_max = {self.r_max}")
        if not (isinstance(self.holdout, int) and self.holdout >= 0):
            raise ValueError(f"holdout = {self.holdout}: must be an integer >= 0")
        if not (isinstance(self.policy_sweeps, int) and self.policy_sweeps >= 0):
            raise ValueError(f"policy_sweeps = {self.policy_sweeps}: must be an integer >= 0")
        if not isinstance(self.transform, ValueTransform):
            raise TypeError(f"transform = {self.transform!r}: expected a ValueTransform")
        if self.scheme is not None and not isinstance(self.scheme, SemiLagrangian):
            raise TypeError(f"scheme = {self.scheme!r}: expected None (MCA) or a SemiLagrangian")


@dataclass(frozen=True, kw_only=True)
class FTIteration:
    """One DP iteration (a Bellman or a fixed-policy sweep)."""

    iteration: int
    level: int  # index of the multigrid level (0 for a single-level solve)
    kind: str  # "bellman" or "policy"
    abs_residual: float  # RMS over the grid nodes of V_k+1 - V_k (Frobenius norm / sqrt(nodes): level-independent)
    rel_residual: float  # abs_residual / value_norm
    value_norm: float  # RMS of V_k+1 over the grid nodes
    ranks: tuple[int, ...]
    node_evaluations: int  # distinct grid nodes at which the operator (T or T_pi) was applied
    bellman_nodes: int  # of which with a control search (the Bellman operator proper)
    drift_evaluations: int  # (node, control) model right-hand sides spent
    wall_time_s: float
    # relative RMS misfit ||V_k+1 - T V_k|| / ||T V_k|| of the stored function at FTSettings.holdout random nodes
    # the cross did not choose (NaN when off, and in files written before it existed); not counted above
    holdout_residual: float = float("nan")


@dataclass(frozen=True, kw_only=True)
class FTResult:
    """The value function and how it was obtained."""

    status: FTStatus
    value: FunctionTrain
    history: tuple[FTIteration, ...]
    problem_digest: str | None
    wall_time_s: float

    @property
    def message(self) -> str:
        return self.status.value

    @property
    def bellman_evaluations(self) -> int:
        return sum(h.bellman_nodes for h in self.history)


class PolicyCache:
    """Greedy controls frozen per grid node (flat index), for modified policy iteration."""

    def __init__(self, grid: Grid, n_controls: int) -> None:
        self._shape = grid.shape
        self._m = n_controls
        self._rows: dict[int, int] = {}
        self._controls = np.empty((1024, n_controls))

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def nbytes(self) -> int:
        return self._controls.nbytes + 100 * len(self._rows)  # dict entry ~100 B

    def _flat(self, indices: IntArray) -> IntArray:
        return np.ravel_multi_index(tuple(indices.T), self._shape).astype(np.int64)

    def lookup(self, indices: IntArray) -> FloatArray:
        """Cached controls (n, m), NaN rows where the node has none."""
        out = np.full((len(indices), self._m), np.nan)
        for k, f in enumerate(self._flat(indices).tolist()):
            r = self._rows.get(f)
            if r is not None:
                out[k] = self._controls[r]
        return out

    def store(self, indices: IntArray, controls: FloatArray) -> None:
        for f, u in zip(self._flat(indices).tolist(), controls, strict=True):
            r = self._rows.get(f)
            if r is None:
                r = len(self._rows)
                if r >= len(self._controls):
                    self._controls = np.concatenate([self._controls, np.empty_like(self._controls)])
                self._rows[f] = r
            self._controls[r] = u


@dataclass
class _Counters:
    nodes: int = 0
    bellman_nodes: int = 0
    drifts: int = 0


def _bellman_box(problem, grid, values, settings, cache, counters, judge=None,
                 temperature: float = 0.0) -> Callable[[IntArray], FloatArray]:  # fmt: skip
    """T v at the requested nodes; with ``judge`` (double estimator) the controls are chosen on ``values`` and
    their value read on ``judge``; with ``temperature`` > 0 the mellowmax of the candidates (soft Bellman)."""

    def fn(indices: IntArray) -> FloatArray:
        idx = np.asarray(indices, dtype=np.int64)
        incumbent = cache.lookup(idx) if cache is not None else None
        if settings.scheme is not None:
            points = grid.points(idx)
            # temperature 0: sl_bellman itself (the hard minimum)
            v, u, drifts = sl_mellow_bellman(problem, points, values.evaluate, temperature=temperature,
                                             scheme=settings.scheme, search=settings.search,
                                             incumbent=incumbent)  # fmt: skip
            if judge is not None:
                v = sl_fixed_policy(problem, points, u, judge.evaluate, scheme=settings.scheme)
                drifts += len(idx) * settings.scheme.drift_evaluations()
        else:
            out = bellman(problem, grid, idx, values.evaluate_indices, search=settings.search,
                          max_dt=settings.max_dt, incumbent=incumbent)  # fmt: skip
            v, u, drifts = out.values, out.controls, out.drift_evaluations
        if cache is not None:
            cache.store(idx, u)
        counters.nodes += len(idx)
        counters.bellman_nodes += len(idx)
        counters.drifts += drifts
        return v

    return fn


def _policy_box(problem, grid, values, settings, cache, counters, judge=None) -> Callable[[IntArray], FloatArray]:
    """T_pi at the requested nodes (read on ``judge`` if given); nodes without a cached control get a Bellman
    evaluation (and are cached)."""
    reader = values if judge is None else judge

    def fn(indices: IntArray) -> FloatArray:
        idx = np.asarray(indices, dtype=np.int64)
        u = cache.lookup(idx)
        known = np.all(np.isfinite(u), axis=1)
        out = np.empty(len(idx))
        fresh = np.flatnonzero(~known)
        if fresh.size:
            out[fresh] = _bellman_box(problem, grid, values, settings, cache, counters, judge)(idx[fresh])
        rows = np.flatnonzero(known)
        if rows.size == 0:
            return out
        if settings.scheme is not None:
            out[rows] = sl_fixed_policy(problem, grid.points(idx[rows]), u[rows], reader.evaluate,
                                        scheme=settings.scheme)  # fmt: skip
            counters.drifts += rows.size * settings.scheme.drift_evaluations()
        else:
            pol = policy_for(problem, grid, idx[rows], u[rows], max_dt=settings.max_dt)
            out[rows] = apply_policy(pol, reader.evaluate_indices)
            counters.drifts += rows.size
        counters.nodes += rows.size
        return out

    return fn


@dataclass(frozen=True)
class _Stored:
    """The stored function of an iterate, ``base + train`` (the residual route) or the train alone, and the value
    function it stands for (read through ``transform``: ``evaluate`` and ``evaluate_indices`` give v)."""

    train: FunctionTrain
    base: object | None  # FTSettings.base
    transform: ValueTransform

    @property
    def grid(self) -> Grid:
        return self.train.grid

    def stored_at(self, indices: IntArray) -> FloatArray:
        w = self.train.evaluate_indices(indices)
        return w if self.base is None else w + self.base.evaluate_indices(indices)

    def evaluate_indices(self, indices: IntArray) -> FloatArray:
        return self.transform.inverse(self.stored_at(indices))

    def evaluate(self, points: FloatArray) -> FloatArray:
        w = self.train.evaluate(points)
        return self.transform.inverse(w if self.base is None else w + self.base.evaluate(points))

    def total(self) -> FunctionTrain:
        """The stored function as one train (the base's ranks plus the train's)."""
        return self.train if self.base is None else self.base.to_train() + self.train


@dataclass
class _Estimate:
    """One train of the iteration with its cross pivots and policy cache (two of them: the double estimator)."""

    train: FunctionTrain
    pivots: CrossPivots | FunctionTrain | None
    cache: PolicyCache | None
    seed: int


class _Holdout:
    """The sweep's operator at fixed random nodes (own policy cache and counters) against the new train."""

    def __init__(self, problem: ControlProblem, grid: Grid, settings: FTSettings, n_controls: int | None) -> None:
        self.problem, self.grid, self.settings = problem, grid, settings
        rng = np.random.default_rng([settings.seed, 0x401D])
        n = min(settings.holdout, grid.size)
        self.nodes = np.stack([rng.integers(0, s, size=n) for s in grid.shape], axis=1).astype(np.int64)
        self.cache = PolicyCache(grid, n_controls) if n_controls is not None else None  # as the solve's

    def misfit(self, kind: str, current: _Stored, new: _Stored, temperature: float = 0.0) -> float:
        if len(self.nodes) == 0:
            return float("nan")
        if kind == "policy":
            raw = _policy_box(self.problem, self.grid, current, self.settings, self.cache, _Counters())(self.nodes)
        else:
            raw = _bellman_box(self.problem, self.grid, current, self.settings, self.cache, _Counters(),
                               temperature=temperature)(self.nodes)  # fmt: skip
        target = self.settings.transform.forward(raw)
        den = float(np.linalg.norm(target))
        return float(np.linalg.norm(new.stored_at(self.nodes) - target)) / den if den > 0 else float("nan")


def _initial_value(problem: ControlProblem, grid: Grid, settings: FTSettings) -> CrossResult:
    fwd = settings.transform.forward
    return cross(lambda idx: fwd(np.asarray(problem.initial_value(grid.points(idx)), dtype=float)), grid,
                 r_max=settings.r_max, tol=settings.cross_tol, max_sweeps=settings.cross_sweeps + 2,
                 rng=settings.seed)  # fmt: skip


def _sweep(problem, grid, settings, kind, est, judge, counters, k,
           temperature: float = 0.0) -> tuple[FunctionTrain, CrossPivots]:  # fmt: skip
    """One DP sweep of one estimate: the operator's image (or its update) by cross, rounded to r_max. With a
    base (the residual route) the train is the correction: the cross approximates ``T v - base`` (or the
    update ``T v - v``, the same for both routes)."""
    current = _Stored(est.train, settings.base, settings.transform)
    if kind == "policy":
        raw = _policy_box(problem, grid, current, settings, est.cache, counters, judge)
    else:
        raw = _bellman_box(problem, grid, current, settings, est.cache, counters, judge, temperature)
    v, base = est.train, settings.base

    def box(idx: IntArray) -> FloatArray:
        w = settings.transform.forward(raw(idx))
        if settings.incremental:
            return w - current.stored_at(idx)
        return w if base is None else w - base.evaluate_indices(idx)

    res = cross(box, grid, r_max=settings.cross_rank or settings.r_max, tol=settings.cross_tol,
                max_sweeps=settings.cross_sweeps, start=est.pivots, rng=est.seed + k)  # fmt: skip
    new = (v + res.train) if settings.incremental else res.train
    if settings.incremental or settings.cross_rank is not None:
        new = new.round(settings.cross_tol, settings.r_max)
    return new, res.pivots


def solve_ft(
    problem: ControlProblem,
    grid: Grid,
    *,
    method: str = "policy_iteration",
    tol: float = 1e-5,
    max_iterations: int = 100,
    settings: FTSettings = FTSettings(),  # noqa: B008 (frozen)
    initial: FunctionTrain | None = None,
    level: int = 0,
    first_iteration: int = 1,
    callback: Callable[[FTIteration, FunctionTrain], None] | None = None,
) -> FTResult:
    """FT value iteration (``method="value_iteration"``) or modified policy iteration on one grid.

    Parameters
    ----------
    problem : ControlProblem
        The MDP (drift, costs, box, absorbing set) in DP coordinates.
    grid : autorot.ft.Grid
        The MCA grid (uniform or not) covering the problem's box.
    tol : float
        Stop when the relative change of a *Bellman* sweep is ``<= tol``.
    max_iterations : int
        Cap on the number of sweeps (Bellman and fixed-policy together).
    initial : FunctionTrain, optional
        Start value (e.g. prolongated from a coarser grid); default: the problem's start cost.
    callback : callable, optional
        ``callback(record, value)`` after every sweep (progress, checkpoints).
    """
    if method not in ("value_iteration", "policy_iteration"):
        raise ValueError(f"method = {method!r}: expected 'value_iteration' or 'policy_iteration'")
    if not (0.0 < tol < 1.0):
        raise ValueError(f"tol = {tol}: must be in (0, 1)")
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise ValueError(f"max_iterations = {max_iterations}: must be an integer >= 1")
    t_start = time.perf_counter()
    base = settings.base
    if base is not None and base.grid != grid:
        raise ValueError("FTSettings.base is on another grid than the solve's: prolong it to this grid first")
    if base is None:
        v = initial if initial is not None else _initial_value(problem, grid, settings).train
    else:  # the residual route: the train is the correction to the base, from zero (the base itself) or initial
        v = (FunctionTrain.constant(grid, 0.0) if initial is None
             else (initial - base.to_train()).round(settings.cross_tol, settings.r_max))  # fmt: skip
    m = np.asarray(problem.control_lower).size
    caching = method == "policy_iteration"
    # the double estimator's second train starts as the first, from cold random pivots: its cross errors differ;
    # a correction starting at zero gives no pivots, so the residual route's first cross starts cold
    estimates = [_Estimate(v, v if base is None else None, PolicyCache(grid, m) if caching else None, settings.seed)]
    if settings.estimator == "double":
        estimates.append(_Estimate(v, None, PolicyCache(grid, m) if caching else None, settings.seed + 1_000_003))
    history: list[FTIteration] = []
    status = FTStatus.MAX_ITERATIONS
    policy_left = 0
    bellman_done = 0
    holdout = _Holdout(problem, grid, settings, m if caching else None)
    try:
        for k in range(max_iterations):
            t0 = time.perf_counter()
            counters = _Counters()
            kind = "policy" if policy_left > 0 else "bellman"
            temps = settings.softmin
            temperature = float(temps[min(bellman_done, len(temps) - 1)]) if temps and kind == "bellman" else 0.0
            current = _Stored(v, base, settings.transform)
            judges = [TransformedValue(e.train, settings.transform) for e in reversed(estimates)]
            for est, judge in zip(estimates, judges, strict=True):
                est.train, est.pivots = _sweep(problem, grid, settings, kind, est, judge if len(estimates) > 1
                                               else None, counters, k, temperature)  # fmt: skip
            new = estimates[0].train
            if len(estimates) > 1:
                new = ((estimates[0].train + estimates[1].train) * 0.5).round(settings.cross_tol, settings.r_max)
            new_stored = _Stored(new, base, settings.transform)
            misfit = holdout.misfit(kind, current, new_stored, temperature)
            rms = 1.0 / np.sqrt(float(grid.size))
            norm = new_stored.total().norm() * rms
            diff = (new - v).norm() * rms
            rec = FTIteration(iteration=first_iteration + k, level=level, kind=kind, abs_residual=diff,
                              rel_residual=diff / norm if norm > 0 else float("inf"), value_norm=norm,
                              ranks=new.ranks, node_evaluations=counters.nodes, bellman_nodes=counters.bellman_nodes,
                              drift_evaluations=counters.drifts, wall_time_s=time.perf_counter() - t0,
                              holdout_residual=misfit)  # fmt: skip
            history.append(rec)
            v = new
            bellman_done += kind == "bellman"
            if callback is not None:
                callback(rec, new_stored.total())
            if not np.isfinite(norm):
                status = FTStatus.NOT_FINITE
                break
            if kind == "bellman" and rec.rel_residual <= tol and temperature == 0.0:
                status = FTStatus.CONVERGED
                break
            policy_left = settings.policy_sweeps if (caching and kind == "bellman") else policy_left - 1
    except KeyboardInterrupt:
        status = FTStatus.INTERRUPTED
    value = _Stored(v, base, settings.transform).total()
    return FTResult(status=status, value=value, history=tuple(history), problem_digest=getattr(problem, "digest", None),
                    wall_time_s=time.perf_counter() - t_start)  # fmt: skip


def solve_multilevel(
    problem: ControlProblem,
    grids: Sequence[Grid],
    *,
    method: str = "policy_iteration",
    tol: float = 1e-5,
    iterations_per_level: int | Sequence[int] = 100,
    settings: FTSettings = FTSettings(),  # noqa: B008 (frozen)
    initial: FunctionTrain | None = None,
    callback: Callable[[FTIteration, FunctionTrain], None] | None = None,
) -> FTResult:
    """One-way multigrid: solve on each grid in turn, prolongating the value function (ranks kept) to the next.

    The paper: N = 20 then 40, r_max = 15, 100 policy-iteration steps per level.
    """
    if not grids:
        raise ValueError("grids must hold at least one grid")
    caps = [iterations_per_level] * len(grids) if isinstance(iterations_per_level, int) else list(iterations_per_level)
    if len(caps) != len(grids):
        raise ValueError(f"iterations_per_level has {len(caps)} entries for {len(grids)} grids")
    t_start = time.perf_counter()
    history: list[FTIteration] = []
    v = initial
    result = None
    for level, (grid, cap) in enumerate(zip(grids, caps, strict=True)):
        start = v.prolong(grid) if v is not None and v.grid != grid else v
        result = solve_ft(problem, grid, method=method, tol=tol, max_iterations=cap, settings=settings,
                          initial=start, level=level, first_iteration=len(history) + 1, callback=callback)  # fmt: skip
        history.extend(result.history)
        v = result.value
        if result.status in (FTStatus.NOT_FINITE, FTStatus.INTERRUPTED):
            break
    assert result is not None
    return FTResult(status=result.status, value=result.value, history=tuple(history),
                    problem_digest=result.problem_digest, wall_time_s=time.perf_counter() - t_start)  # fmt: skip

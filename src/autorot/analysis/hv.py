"""Height-velocity (H-V, "dead man's curve") diagram from the FT-DP planner.

For each forward speed and height: power-on level-flight trim of the 3-DOF model
(:func:`autorot.model.trim.trim_level`), engine failure, a delay with the controls frozen at trim (integrated
with the model's RK4,
:func:`autorot.model.integrate.rk4_step`), then the FT-DP plan from the resulting state; the point is safe when
the planner lands it safely (:attr:`autorot.planning.planner.PlanResult.landed_safely`). A point whose state
(at the failure or after the delay) lies outside the value function's box is reported as such, never clamped.

The boundary is found per speed on a coarse height grid and refined by bisection in height between neighbours
of different verdicts (:func:`hv_boundary`, which takes any classifier, so it is tested on one with a known
boundary). The avoid region at a speed is the band from the lowest safe->unsafe transition (``low``) to the
highest unsafe->safe transition above it (``high``); the knee speed is where the band closes.

Examples
--------
A synthetic classifier whose avoid band is 5 m < h < 40 - 2 v, closing at v = 17.5 m/s:

>>> def band(h, v):
...     return Verdict.UNSAFE if 5.0 < h < 40.0 - 2.0 * v else Verdict.SAFE
>>> r = hv_boundary(pointwise(band), speeds=[0.0, 10.0, 20.0], heights=np.linspace(1.0, 60.0, 12), tol_m=0.01)
>>> [round(float(x), 1) for x in r.low_m[:2]], [round(float(x), 1) for x in r.high_m[:2]], r.knee_speed_mps
([5.0, 5.0], [40.0, 20.0], 15.0)
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..dp.problem import Problem
from ..ft import FunctionTrain
from ..model import State
from ..model.integrate import rk4_step
from ..model.trim import TrimResult, trim_level
from ..planning.repair import NearMissSearch, RolloutRepair, SearchCount

__all__ = [
    "DirectClassifier",
    "FTDPClassifier",
    "HVResult",
    "PLANNERS",
    "Verdict",
    "check_hv_inputs",
    "hv_boundary",
    "hv_diagram",
    "pointwise",
]


PLANNERS = {"ftdp": "FT-DP plan", "direct": "IPOPT plan"}  # hv_diagram's methods, as named in figures


class Verdict(enum.Enum):
    """The outcome at one (height, speed)."""

    SAFE = "safe"
    UNSAFE = "unsafe"
    OUTSIDE = "outside_box"  # the state left the value function's box: not classified


BatchClassifier = Callable[[np.ndarray, np.ndarray], Sequence[Verdict]]  # (heights m, speeds m/s) -> verdicts


@dataclass(frozen=True, kw_only=True)
class HVResult:
    """An H-V diagram: per speed the avoid band [low, high] (NaN where there is none), the grid verdicts.

    Attributes
    ----------
    speeds_mps : (n_v,) forward speeds, m/s.   heights_m : (n_h,) the coarse height grid, m.
    low_m, high_m : (n_v,) lower and upper boundary of the avoid band, m (NaN: no band at that speed; ``high``
        NaN with ``low`` finite: the band is still open at the top of the grid).
    low_open, high_open : (n_v,) bool: the band reaches the bottom (top) of the grid, so that boundary is the
        grid's end, not a transition.
    knee_speed_mps : float or None
        Midpoint between the last speed with a band and the first speed from which on there is none (None: the
        band never closes on the speed grid, or there is no band at all).
    verdicts : (n_v, n_h) :class:`Verdict` values of the coarse grid.
    bands : (n_v,) number of separate unsafe bands on the coarse grid (1 for the classic shape).
    outside : list of (speed, height, message) points outside the value function's box.
    evaluations : classifier calls (coarse grid plus bisection).   delay_s, tol_m : settings.
    compute_time_s : wall time, s.
    searched : what the near-miss search did (:class:`FTDPClassifier` ``search``), else None.
    """

    speeds_mps: np.ndarray
    heights_m: np.ndarray
    low_m: np.ndarray
    high_m: np.ndarray
    low_open: np.ndarray
    high_open: np.ndarray
    knee_speed_mps: float | None
    verdicts: np.ndarray
    bands: np.ndarray
    outside: list[tuple[float, float, str]]
    evaluations: int
    delay_s: float
    tol_m: float
    compute_time_s: float
    searched: SearchCount | None = None

    def to_dict(self) -> dict[str, Any]:
        """The ``autorot hv --json`` object (design.md), NaN as null, plus diagnostics."""

        def listed(a: np.ndarray) -> list[float | None]:
            return [float(x) if math.isfinite(x) else None for x in a]

        return {
            "speeds_mps": [float(v) for v in self.speeds_mps],
            "low_boundary_m": listed(self.low_m),
            "high_boundary_m": listed(self.high_m),
            "knee_speed_mps": self.knee_speed_mps,
            "delay_s": self.delay_s,
            "compute_time_s": self.compute_time_s,
            "heights_m": [float(h) for h in self.heights_m],
            "verdicts": [[v.value for v in row] for row in self.verdicts],
            "outside_box_points": len(self.outside),
            "evaluations": self.evaluations,
            **({} if self.searched is None else {"near_miss_search": dataclasses.asdict(self.searched)}),
        }


def pointwise(classify: Callable[[float, float], Verdict]) -> BatchClassifier:
    """A batch classifier from a scalar one ``classify(height_m, speed_mps) -> Verdict``."""

    def batch(heights: np.ndarray, speeds: np.ndarray) -> list[Verdict]:
        return [classify(float(h), float(v)) for h, v in zip(heights, speeds, strict=True)]

    return batch


def hv_boundary(
    classify: BatchClassifier,
    *,
    speeds: Sequence[float],
    heights: Sequence[float],
    tol_m: float = 0.5,
    delay_s: float = math.nan,
    messages: Callable[[float, float], str] | None = None,
) -> HVResult:
    """The avoid band of ``classify`` at each speed: coarse grid in height, then bisection of the transitions.

    All points of the coarse grid go to the classifier in one batch, then the midpoints of every open bracket
    in one batch per bisection step (a batch classifier amortises its per-call work over them).

    Parameters
    ----------
    classify : callable
        ``classify(heights_m, speeds_m/s) -> [Verdict, ...]`` on equal-length arrays (:func:`pointwise` makes
        one from a scalar classifier).
    speeds, heights : sequence of float
        Forward speeds (m/s, increasing) and the coarse height grid (m, increasing, > 0).
    tol_m : float
        Bisection tolerance in height, m: each boundary is within ``tol_m / 2`` of a transition of the
        classifier (unless an unclassified point stops the bisection early).
    delay_s : float
        Recorded in the result only.
    messages : callable, optional
        ``messages(height, speed)`` says why a point was outside the box (for the report).
    """
    speeds_a = np.asarray(speeds, dtype=float)
    heights_a = np.asarray(heights, dtype=float)
    if speeds_a.ndim != 1 or speeds_a.size < 1 or not np.all(np.isfinite(speeds_a)):
        raise ValueError(f"speeds = {list(speeds)!r}: need at least one finite speed in m/s")
    if np.any(np.diff(speeds_a) <= 0.0):
        raise ValueError(f"speeds = {[float(s) for s in speeds_a]} m/s: must increase")
    if heights_a.ndim != 1 or heights_a.size < 2 or not np.all(np.isfinite(heights_a)) or heights_a[0] <= 0.0:
        raise ValueError(f"heights = {list(heights)!r}: need at least two finite positive heights in m")
    if np.any(np.diff(heights_a) <= 0.0):
        raise ValueError(f"heights = {[float(h) for h in heights_a]} m: must increase")
    if not (math.isfinite(tol_m) and tol_m > 0.0):
        raise ValueError(f"tol_m = {tol_m!r} m: must be a positive number")
    t0 = time.perf_counter()
    nv, nh = speeds_a.size, heights_a.size
    hh, vv = np.meshgrid(heights_a, speeds_a)  # (nv, nh)
    flat = list(classify(hh.ravel(), vv.ravel()))
    if len(flat) != nv * nh or not all(isinstance(r, Verdict) for r in flat):
        raise TypeError("the classifier must return one Verdict per point")
    evaluations = nv * nh
    verdicts = np.empty((nv, nh), dtype=object)
    for k, r in enumerate(flat):
        verdicts.flat[k] = r
    low = np.full(nv, np.nan)
    high = np.full(nv, np.nan)
    low_open = np.zeros(nv, dtype=bool)
    high_open = np.zeros(nv, dtype=bool)
    bands = np.zeros(nv, dtype=np.int64)
    outside = [(float(vv.flat[k]), float(hh.flat[k]), messages(float(hh.flat[k]), float(vv.flat[k])) if messages
                else "") for k, r in enumerate(flat) if r is Verdict.OUTSIDE]  # fmt: skip
    # brackets [lo, hi] with the verdict at lo: (speed row, which boundary, lo, verdict at lo, hi)
    brackets: list[list[Any]] = []
    for i in range(nv):
        known = [(float(h), r) for h, r in zip(heights_a, verdicts[i], strict=True) if r is not Verdict.OUTSIDE]
        unsafe = [k for k, (_, r) in enumerate(known) if r is Verdict.UNSAFE]
        if not unsafe:
            continue
        bands[i] = sum(1 for k in unsafe if k == 0 or known[k - 1][1] is not Verdict.UNSAFE)
        first, last = unsafe[0], unsafe[-1]
        if first == 0:
            low[i], low_open[i] = known[0][0], True
        else:
            brackets.append([i, "low", known[first - 1][0], Verdict.SAFE, known[first][0]])
        if last == len(known) - 1:
            high_open[i] = True  # unsafe up to the top of the grid (or of the box)
        else:
            brackets.append([i, "high", known[last][0], Verdict.UNSAFE, known[last + 1][0]])
    active = [b for b in brackets if b[4] - b[2] > tol_m]
    while active:
        mids = np.array([0.5 * (b[2] + b[4]) for b in active])
        res = list(classify(mids, np.array([speeds_a[b[0]] for b in active])))
        evaluations += len(active)
        still = []
        for b, m, r in zip(active, mids, res, strict=True):
            if r is Verdict.OUTSIDE:  # cannot refine through an unclassified point: keep this bracket
                continue
            if r is b[3]:
                b[2] = float(m)
            else:
                b[4] = float(m)
            if b[4] - b[2] > tol_m:
                still.append(b)
        active = still
    for i, which, lo_h, _, hi_h in brackets:
        (low if which == "low" else high)[i] = 0.5 * (lo_h + hi_h)
    has_band = np.isfinite(low)
    knee = None
    if has_band.any() and not has_band[-1]:
        last_band = int(np.flatnonzero(has_band)[-1])
        knee = 0.5 * float(speeds_a[last_band] + speeds_a[last_band + 1])
    return HVResult(speeds_mps=speeds_a, heights_m=heights_a, low_m=low, high_m=high, low_open=low_open,
                    high_open=high_open, knee_speed_mps=knee, verdicts=verdicts, bands=bands, outside=outside,
                    evaluations=evaluations, delay_s=float(delay_s), tol_m=float(tol_m),
                    compute_time_s=time.perf_counter() - t0)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class _EntryClassifier:
    """Power-on level-flight trim, engine failure, a frozen-control delay; then the subclass's verdict.

    Subclasses give :meth:`_check` (the entry state is one their planner accepts, else one ``ValueError``
    line) and :meth:`outcomes` (safe or not from each entry state).
    """

    problem: Problem
    delay_s: float = 1.0
    dt: float = 0.05
    _trims: dict[float, TrimResult] = field(default_factory=dict, repr=False, compare=False)
    _why: dict[tuple[float, float], str] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.delay_s, int | float) and math.isfinite(self.delay_s) and 0.0 <= self.delay_s <= 10.0):
            raise ValueError(f"delay = {self.delay_s!r} s: must be in [0, 10] s")
        if not (math.isfinite(self.dt) and 0.0 < self.dt <= 0.1):
            raise ValueError(f"dt = {self.dt!r} s: must be in (0, 0.1] s")

    def _trim(self, speed: float) -> TrimResult:
        if speed not in self._trims:
            self._trims[speed] = trim_level(speed, self.problem.model)
        return self._trims[speed]

    def entry_states(self, heights: np.ndarray, speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (n, 6) after the failure and the delay, and whether each reached the ground during it.

        A point that reaches the ground during the delay is stopped at the crossing (linear within the step).
        """
        heights = np.atleast_1d(np.asarray(heights, dtype=float))
        speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
        trims = [self._trim(float(v)) for v in speeds]
        x = np.array([t.state for t in trims]).reshape(-1, 6)
        x[:, State.Z] = -heights
        u = np.array([t.control for t in trims]).reshape(-1, 2)
        landed = np.zeros(len(x), dtype=bool)
        for _ in range(int(round(self.delay_s / self.dt))):
            air = ~landed
            if not air.any():
                break
            x_new = rk4_step(x[air], u[air], self.dt, self.problem.model)
            hit = x_new[:, State.Z] >= 0.0
            idx = np.flatnonzero(air)
            s = -x[idx[hit], State.Z] / (x_new[hit, State.Z] - x[idx[hit], State.Z])
            x_hit = x[idx[hit]] + s[:, None] * (x_new[hit] - x[idx[hit]])
            x_hit[:, State.Z] = 0.0
            x[idx[hit]] = x_hit
            landed[idx[hit]] = True
            x[idx[~hit]] = x_new[~hit]
        return x, landed

    def why(self, height: float, speed: float) -> str:
        """The box message of an :attr:`Verdict.OUTSIDE` point."""
        return self._why.get((height, speed), "")

    def _check(self, x: np.ndarray) -> None:
        from ..planning.planner import check_initial_state

        check_initial_state(x, self.problem)

    def outcomes(self, x0: np.ndarray) -> np.ndarray:
        """Whether the planner lands each entry state of ``x0`` (n, 6) safely (n,)."""
        raise NotImplementedError

    def __call__(self, heights: np.ndarray, speeds: np.ndarray) -> list[Verdict]:
        heights = np.atleast_1d(np.asarray(heights, dtype=float))
        speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
        lo, hi = self.problem.state_lower, self.problem.state_upper
        out: list[Verdict | None] = [None] * len(heights)
        inside = (
            (lo[State.Z] <= -heights) & (-heights <= hi[State.Z]) & (lo[State.VX] <= speeds) & (speeds <= hi[State.VX])
        )
        for k in np.flatnonzero(~inside):
            h, v = float(heights[k]), float(speeds[k])
            self._why[(h, v)] = (f"entry (height {h:g} m, speed {v:g} m/s) is outside the box (height <= "
                                 f"{-lo[State.Z]:g} m, speed in [{lo[State.VX]:g}, {hi[State.VX]:g}] m/s)")  # fmt: skip
            out[k] = Verdict.OUTSIDE
        idx = np.flatnonzero(inside)
        x, landed = self.entry_states(heights[idx], speeds[idx])
        to_plan = []
        for j, k in enumerate(idx):
            if landed[j]:
                out[k] = Verdict.SAFE if bool(self.problem.is_safe_landing(x[j])) else Verdict.UNSAFE
                continue
            try:
                self._check(x[j])
            except ValueError as exc:
                self._why[(float(heights[k]), float(speeds[k]))] = f"after the {self.delay_s:g} s delay: {exc}"
                out[k] = Verdict.OUTSIDE
                continue
            to_plan.append(j)
        if to_plan:
            safe = self.outcomes(x[to_plan])
            for j, ok in zip(to_plan, safe, strict=True):
                out[idx[j]] = Verdict.SAFE if ok else Verdict.UNSAFE
        return [v for v in out if v is not None]


@dataclass(frozen=True, kw_only=True)
class FTDPClassifier(_EntryClassifier):
    """Safe or unsafe after power-on level flight, engine failure and a frozen-control delay, by the FT-DP plan.

    A batch classifier (:func:`hv_boundary`). With ``batch=True`` the greedy rollouts of all points advance
    in lock step, one call of the (vectorised) policy per time step for all airborne points; each point follows
    exactly the steps of :func:`autorot.planning.rollout` (same policy, RK4, touchdown location, box and time
    limit), and the verdict is the planner's ``landed_safely``. ``batch=False`` calls
    :func:`autorot.planning.planner.plan` point by point (the reference the batch path is tested against).

    Parameters
    ----------
    problem : Problem
        Its model is trimmed and integrated; its box bounds what can be classified.
    value : FunctionTrain
        The value function the plan follows.
    delay_s : float
        Frozen-control delay after the failure, s (>= 0).
    dt, t_max : float
        The planner's step and time limit, s (also the delay's RK4 step).
    batch : bool
        Lock-step batch rollouts (default) or one :func:`plan` per point.
    repair : RolloutRepair, optional
        The planner's rollout repair of greedy plans that do not land (:mod:`autorot.planning.repair`; what
        ``autorot plan`` does), one point at a time; None (the default): the greedy plans alone (README, H-V
        diagram: both measured).
    search : NearMissSearch, optional
        Instead of ``repair``: safe when the greedy plan lands safely or is a near miss for which the cut-down
        search finds a landing continuation (:func:`autorot.planning.repair.near_miss_landings`, batched over
        the points). Never safe where ``repair=search.base`` is unsafe; the classic shape at a fraction of the
        full repair's cost (README, H-V diagram: both measured).
    """

    value: FunctionTrain
    t_max: float = 40.0
    batch: bool = True
    repair: RolloutRepair | None = None
    search: NearMissSearch | None = None
    searched: SearchCount = field(default_factory=SearchCount, compare=False)  # what ``search`` did so far

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.repair is not None and self.search is not None:
            raise ValueError("FTDPClassifier: give repair (the planner's repair) or search (the near-miss search), "
                             "not both")  # fmt: skip

    def outcomes(self, x0: np.ndarray) -> np.ndarray:
        return self.plan_outcomes(x0)[0]

    def _searched(self, runs: list, policy: Any) -> list:
        """``runs``, each near miss with a landing found replaced by its landing run."""
        from ..planning.repair import near_miss_landings

        found = near_miss_landings(runs, policy, self.problem, self.search, dt=self.dt, t_max=self.t_max,
                                   count=self.searched)  # fmt: skip
        return [r if f is None else f for r, f in zip(runs, found, strict=True)]

    def plan_outcomes(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The planner's ``landed_safely`` (n,) and the last state (n, 6) of the plan from each state of ``x0``."""
        from ..planning.planner import plan, repaired
        from ..planning.policy import ValuePolicy
        from ..planning.rollout import Termination, rollout, rollout_batch

        policy = self.value if isinstance(self.value, ValuePolicy) else ValuePolicy(self.problem, self.value)
        box = self.problem.flight_box()
        if not self.batch and self.search is not None:  # point by point: each greedy plan, then its search alone
            runs = [self._searched([rollout(x, policy, self.problem.model, dt=self.dt, t_max=self.t_max, box=box)],
                                   policy)[0] for x in x0]  # fmt: skip
        elif not self.batch:
            plans = [plan(x, self.problem, policy, dt=self.dt, t_max=self.t_max, repair_with=self.repair)
                     for x in x0]  # fmt: skip
            return np.array([r.landed_safely for r in plans], dtype=bool), np.array([r.trajectory.x[-1] for r in plans])
        else:
            runs = rollout_batch(np.asarray(x0, dtype=float), policy, self.problem.model, dt=self.dt,
                                 t_max=self.t_max, box=box)  # fmt: skip
            if self.search is not None:
                runs = self._searched(runs, policy)
            else:  # as plan(): a greedy run that does not land is repaired (if asked), one by one
                runs = [repaired(r, policy, self.problem, self.repair, dt=self.dt, t_max=self.t_max)[0] for r in runs]
        safe = np.array([r.termination is Termination.TOUCHDOWN and bool(self.problem.is_safe_landing(r.x[-1]))
                         for r in runs], dtype=bool)  # fmt: skip
        return safe, np.array([r.x[-1] for r in runs])


@dataclass(frozen=True, kw_only=True)
class DirectClassifier(_EntryClassifier):
    """Safe or unsafe by the direct method (CasADi + IPOPT, :class:`autorot.baselines.direct.DirectSolver`).

    The same entry (trim, failure, frozen-control delay) as :class:`FTDPClassifier`; a point is safe when one
    of the solver's guesses (``options.max_guesses``: a local method, so several starts) gives a solution
    whose certificate, the numpy model re-flown with the solution's controls, lands safely. "Unsafe" is then
    "no certified landing found from any guess", not a proof that none exists.

    ``options`` default to :meth:`hv_options`: the planner's box as the path constraints, not the paper's
    comparison limits (its 70 % rotor floor and v_z <= 19 m/s would turn hover entries above ~100 m
    unsafe; a steady autorotation from hover descends at 17 m/s in this model).
    """

    options: Any = None
    workers: int = 1
    _solver: Any = field(default=None, repr=False, compare=False)
    _pool: Any = field(default=None, repr=False, compare=False)

    @staticmethod
    def hv_options(problem: Problem, **changes: Any) -> Any:
        """DirectOptions with the value function's box as path limits (rotor floor, descent rate), a shorter
        shortest flight (0.5 s: low entries land within 2 s) and 400 iterations per guess (a failing point
        otherwise costs ~55 s for its 4 guesses; the paper cases' cold solves took a median 193,
        benchmarks/results/compare-paper-warm.json)."""
        from ..baselines.direct import DirectOptions

        base: dict[str, Any] = {"rotor_speed_min": float(problem.rotor_speed_range[0]),
                                "descent_rate_max": float(problem.vz_range[1]),
                                "final_time_range": (0.5, 60.0), "max_guesses": 4, "max_iterations": 400}  # fmt: skip
        return DirectOptions(**{**base, **changes})

    def _options(self) -> Any:
        return self.options if self.options is not None else self.hv_options(self.problem)

    def solver(self) -> Any:
        """The direct solver (built on first use: seconds of graph set-up)."""
        if self._solver is None:
            from ..baselines.direct import DirectSolver

            object.__setattr__(self, "_solver", DirectSolver(self.problem, self._options()))  # built once, lazily
        return self._solver

    def _check(self, x: np.ndarray) -> None:
        from ..baselines.direct import check_initial_state  # the transcription's bounds; no solver is built

        check_initial_state(x, self.problem, self._options().limits(self.problem))

    def outcomes(self, x0: np.ndarray) -> np.ndarray:
        from tqdm import tqdm

        bar = {"total": len(x0), "desc": "direct solves", "unit": "point", "leave": False, "disable": None}
        if self.workers <= 1 or len(x0) < 2:
            solver = self.solver()
            return np.array([solver.solve(x).landed_safely for x in tqdm(x0, **bar)], dtype=bool)
        if self._pool is None:  # one solver per worker process, built once
            from concurrent.futures import ProcessPoolExecutor

            from .montecarlo import worker_context

            pool = ProcessPoolExecutor(self.workers, mp_context=worker_context(), initializer=_direct_worker_init,
                                       initargs=(self.problem, self._options()))  # fmt: skip
            object.__setattr__(self, "_pool", pool)
        return np.array(list(tqdm(self._pool.map(_direct_worker_solve, list(x0)), **bar)), dtype=bool)

    def close(self) -> None:
        """Shut the worker processes down (if any)."""
        if self._pool is not None:
            self._pool.shutdown()
            object.__setattr__(self, "_pool", None)


_WORKER_SOLVER: Any = None


def _direct_worker_init(problem: Problem, options: Any) -> None:
    global _WORKER_SOLVER
    from ..baselines.direct import DirectSolver

    _WORKER_SOLVER = DirectSolver(problem, options)


def _direct_worker_solve(x: np.ndarray) -> bool:
    return bool(_WORKER_SOLVER.solve(x).landed_safely)


def hv_diagram(
    problem: Problem,
    value: FunctionTrain | None,
    *,
    speeds: Sequence[float] | None = None,
    heights: Sequence[float] | None = None,
    delay_s: float = 1.0,
    tol_m: float = 0.5,
    method: str = "ftdp",
    workers: int = 1,
    repair: RolloutRepair | None = None,
    search: NearMissSearch | None = None,
) -> HVResult:
    """The H-V diagram by the FT-DP plan (:class:`FTDPClassifier`, ``method="ftdp"``; ``repair`` its
    rollout repair, or ``search`` the near-miss search instead, both off by default) or by the direct method
    (:class:`DirectClassifier`, ``"direct"``; ``value`` unused, ``workers`` solver processes) on
    :func:`hv_boundary`.

    Defaults: 30 speeds from 0 to the top of the value function's v_x box and 30 heights from 1 m to the
    top of its z box.
    """
    if method not in PLANNERS:
        raise ValueError(f"method = {method!r}: expected 'ftdp' or 'direct'")
    if not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers = {workers!r}: must be an integer >= 1")
    speeds, heights = check_hv_inputs(problem, speeds=speeds, heights=heights, delay_s=delay_s, tol_m=tol_m)
    if method == "direct" and (repair is not None or search is not None):
        raise ValueError("repair and search are the FT-DP planner's (method 'ftdp'), not the direct method's")
    if method == "direct":
        clf: _EntryClassifier = DirectClassifier(problem=problem, delay_s=delay_s, workers=workers)
    elif value is None:
        raise ValueError("method 'ftdp' needs a value function")
    else:
        clf = FTDPClassifier(problem=problem, value=value, delay_s=delay_s, repair=repair, search=search)
    try:
        result = hv_boundary(clf, speeds=speeds, heights=heights, tol_m=tol_m, delay_s=delay_s, messages=clf.why)
        return dataclasses.replace(result, searched=clf.searched) if search is not None else result
    finally:
        if isinstance(clf, DirectClassifier):
            clf.close()


def check_hv_inputs(
    problem: Problem,
    *,
    speeds: Sequence[float] | None = None,
    heights: Sequence[float] | None = None,
    delay_s: float = 1.0,
    tol_m: float = 0.5,
) -> tuple[np.ndarray, np.ndarray]:
    """The speed and height grids (defaults filled in), or one ``ValueError`` line naming the bad value.

    Cheap: call it before loading or solving a value function.
    """
    if speeds is None:
        speeds = np.linspace(0.0, float(problem.state_upper[State.VX]), 30)
    if heights is None:
        heights = np.linspace(1.0, -float(problem.state_lower[State.Z]), 30)
    sp = np.asarray(speeds, dtype=float)
    hs = np.asarray(heights, dtype=float)
    for v in sp:
        if not (math.isfinite(v) and 0.0 <= v <= 60.0):
            raise ValueError(f"speed {v:g} m/s: must be in [0, 60] m/s (the trim range)")
    if sp.size < 1 or np.any(np.diff(sp) <= 0.0):
        raise ValueError(f"speeds {[float(v) for v in sp]} m/s: need at least one, increasing")
    for h in hs:
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f"height {h:g} m: must be a positive number of metres")
    if hs.size < 2 or np.any(np.diff(hs) <= 0.0):
        raise ValueError(f"heights {[float(h) for h in hs]} m: need at least two, increasing")
    if not (isinstance(delay_s, int | float) and math.isfinite(delay_s) and 0.0 <= delay_s <= 10.0):
        raise ValueError(f"delay = {delay_s!r} s: must be in [0, 10] s")
    if not (isinstance(tol_m, int | float) and math.isfinite(tol_m) and tol_m > 0.0):
        raise ValueError(f"tol = {tol_m!r} m: must be a positive number of metres")
    return sp, hs

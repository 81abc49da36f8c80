"""Rollout repair of a greedy plan that does not land: Bertsekas' rollout algorithm, safety first.

The greedy policy of a value function lands where the value function is accurate enough. Where it is not (the
packaged value's grid is 13 heights by 7 rotor speeds; README, "The packaged value function and its plans"),
the greedy plan can miss the safe-landing set by centimetres per second or leave the rotor-speed floor a few
centimetres above the ground, although a landing exists nearby. The rollout algorithm (D. P. Bertsekas,
*Dynamic Programming and Optimal Control*, vol. I, 4th ed., sec. 6.4; Bertsekas, Tsitsiklis & Wu,
J. Heuristics 3, 1997) improves a base policy by trying alternative first moves, each followed by the base
policy to the end, and keeping the best; its cost is never worse than the base policy's. Here the order is
safety first: a continuation that lands beats one that does not, whatever their costs (the greedy plan's J is
reported beside the repaired one's).

Here the base policy is the greedy value policy, and the search is restricted to what a failed plan needs:

* only a plan that does not land is repaired (a safe greedy plan is returned as it is, at no extra cost);
* branch points are taken backwards from the end of the failed plan every ``branch_spacing_s``, up to
  ``window_s`` before it, so the repaired plan is the greedy plan up to the latest point from which a
  landing is found;
* at a branch point each of ``controls_per_axis``^2 controls (a grid over the control box, corners included)
  is held for ``hold_s`` and the greedy policy flies on to the end;
* a continuation counts if it lands: a touchdown that is safe by eqs 21/28 with every state (the touchdown
  state included) inside the value function's box, so the rotor speed never goes below the box floor;
* of those at the first branch point that has any, the one of least cost J (planner.md sec. 1) is taken.

It is deterministic (fixed grids, fixed order, ties to the first). If no branch point has a landing
continuation, the greedy plan is returned unchanged and the report says so. Its price is measured by
benchmarks/plan.py (README, planner speed): nothing for plans that land, hundreds of milliseconds to a few
seconds for those that are repaired.

For classification (the H-V diagram: does a landing exist, not which is the cheapest) :class:`NearMissSearch`
is a cut-down search, :func:`near_miss_landings` runs it for many failed plans at once: only a greedy plan that
misses a landing narrowly is searched (:meth:`NearMissSearch.is_near_miss`), over a subset of the repair's
branch points and first moves, and the first landing continuation found is kept. Every continuation it flies
is one :func:`repair` with the same ``RolloutRepair`` would fly, so a plan it lands, the repair lands too.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..dp.problem import Problem
from ..model import State
from .rollout import Rollout, Termination, rollout_batch, steps_for

__all__ = ["NearMissSearch", "RepairReport", "RolloutRepair", "SearchCount", "failure_reason", "lands",
           "near_miss_landings", "repair"]


@dataclass(frozen=True, kw_only=True)
class RolloutRepair:
    """Settings of the rollout repair (module docstring). The defaults are the best of seven settings measured
    on 103 greedy failures (docs/studies.md, "The rollout repair's settings"): 64 repaired, against 57 with
    0.25 s holds and branch points in the last 3 s.

    Parameters
    ----------
    controls_per_axis : int
        Grid points per control (collective, cyclic) of the first moves tried at a branch point (>= 2).
    hold_s : float
        How long the first move is held before the greedy policy takes over, s (> 0).
    branch_spacing_s : float
        Spacing of the branch points, backwards from the end of the failed plan, s (> 0).
    window_s : float
        How far back from the end branch points are taken, s (>= branch_spacing_s).
    """

    controls_per_axis: int = 5
    hold_s: float = 0.5
    branch_spacing_s: float = 0.5
    window_s: float = 6.0

    def __post_init__(self) -> None:
        n = self.controls_per_axis
        if not isinstance(n, int | np.integer) or isinstance(n, bool) or n < 2:
            raise ValueError(f"RolloutRepair.controls_per_axis = {n!r}: must be an integer >= 2")
        for name in ("hold_s", "branch_spacing_s", "window_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"RolloutRepair.{name} = {v!r}: must be a finite number > 0 (seconds)")
        if self.window_s < self.branch_spacing_s:
            raise ValueError(f"RolloutRepair.window_s = {self.window_s} s: must be >= branch_spacing_s = "
                             f"{self.branch_spacing_s} s")  # fmt: skip

    def first_moves(self, problem: Problem) -> np.ndarray:
        """The SI controls (k, 2) tried at a branch point, row-major (collective, then cyclic)."""
        lo, hi = np.asarray(problem.control_lower), np.asarray(problem.control_upper)
        axes = [np.linspace(a, b, self.controls_per_axis) for a, b in zip(lo, hi, strict=True)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
        return problem.denormalize_control(grid)


@dataclass(frozen=True, kw_only=True)
class RepairReport:
    """What the repair did: why the greedy plan was not taken, and where (if anywhere) it was repaired."""

    greedy_message: str  # the greedy plan's end ("touchdown at ...", "left the state box ...")
    greedy_reason: str  # why it does not land (:func:`failure_reason`)
    greedy_cost: float  # J of the greedy plan
    branch_t_s: float | None  # plan time of the branch point taken; None: no landing continuation found
    held_control: tuple[float, float] | None  # SI (collective, cyclic) held from the branch point, rad
    hold_s: float  # for how long, s
    continuations: int  # continuations flown

    def to_dict(self) -> dict:
        return {"greedy_message": self.greedy_message, "greedy_reason": self.greedy_reason,
                "greedy_cost": self.greedy_cost,
                "branch_t_s": self.branch_t_s, "hold_s": self.hold_s, "continuations": self.continuations,
                "held_control_deg": None if self.held_control is None else [math.degrees(c) for c in
                                                                            self.held_control]}  # fmt: skip


def failure_reason(run: Rollout, problem: Problem) -> str | None:
    """None if ``run`` lands (:func:`lands`), else why not: the run's termination if it is no touchdown
    (``"left_box"``, ``"time_limit"``), the first limit of eq 28 exceeded at touchdown in the order ``"v_z"``,
    ``"v_x"``, ``"theta"``, ``"q"``, or ``"box"`` for a touchdown state outside the flight box
    (:meth:`~autorot.dp.problem.Problem.flight_box`: below the verdict's rotor-speed floor, in practice)."""
    if run.termination is not Termination.TOUCHDOWN:
        return run.termination.value
    x = run.x[-1]
    if not bool(problem.is_safe_landing(x)):
        if x[State.VZ] > problem.landing_vz_max:
            return "v_z"
        if abs(x[State.VX]) > problem.landing_vx_max:
            return "v_x"
        if abs(x[State.THETA]) > problem.landing_theta_max:
            return "theta"
        return "q"
    lo, hi = problem.flight_box()
    inner = np.delete(run.x, State.Z, axis=1)  # the height's face z = 0 is the ground
    inside = np.all(inner >= np.delete(lo, State.Z)) and np.all(inner <= np.delete(hi, State.Z))
    return None if inside else "box"


def lands(run: Rollout, problem: Problem) -> bool:
    """A touchdown safe by eqs 21/28 whose every state, the touchdown included, is inside the problem's flight box
    (its state box, the rotor speed down to the verdict's 60 %: :meth:`~autorot.dp.problem.Problem.flight_box`)."""
    return failure_reason(run, problem) is None


def _greedy_message(run: Rollout, problem: Problem) -> str:
    why = failure_reason(run, problem)
    if run.termination is not Termination.TOUCHDOWN:
        return run.message
    return f"{run.message}, {'outside the state box' if why == 'box' else why + ' beyond its limit'}"


def _continued(base: Rollout, k: int, tail: Rollout) -> Rollout:
    """The base run up to its point k, then ``tail`` (which starts at base.x[k])."""
    t0 = base.t[k]
    return Rollout(t=np.concatenate([base.t[:k], t0 + tail.t]), x=np.concatenate([base.x[:k], tail.x]),
                   u=np.concatenate([base.u[:k], tail.u]), termination=tail.termination,
                   message=_shift_message(tail, t0))  # fmt: skip


def _shift_message(tail: Rollout, t0: float) -> str:
    """The tail's message with its times on the whole plan's clock."""
    end = t0 + float(tail.t[-1])
    if tail.termination is Termination.TOUCHDOWN:
        return f"touchdown at t = {end:.3f} s"
    head = tail.message.split(" at t = ")[0]
    return f"{head} at t = {end:.2f} s"


def repair(
    base: Rollout,
    policy: Callable[[np.ndarray], np.ndarray],
    problem: Problem,
    cost: Callable[[Rollout], float],
    settings: RolloutRepair,
    *,
    dt: float,
    t_max: float,
) -> tuple[Rollout, RepairReport]:
    """The repaired run of ``base`` (the greedy ``policy``'s run at step ``dt``), or ``base`` if none lands.

    ``policy`` maps states (k, 6) to controls (k, 2) (batched, as ``ValuePolicy``): the continuations of a
    branch point fly in lock step (:func:`~autorot.planning.rollout.rollout_batch`).
    """
    hold = max(1, round(settings.hold_s / dt))
    common = {"greedy_message": _greedy_message(base, problem),
              "greedy_reason": failure_reason(base, problem) or "none",
              "greedy_cost": cost(base), "hold_s": hold * dt}  # fmt: skip
    box = problem.flight_box()
    moves = settings.first_moves(problem)
    spacing = max(1, round(settings.branch_spacing_s / dt))
    last = len(base.t) - 1
    flown = 0
    for back in range(spacing, round(settings.window_s / dt) + 1, spacing):
        k = last - back
        if k < 0:
            break
        tails = rollout_batch(np.repeat(base.x[k][None, :], len(moves), axis=0), policy, problem.model, dt=dt,
                              t_max=max(dt, t_max - float(base.t[k])), box=box, first=moves, first_steps=hold)
        flown += len(moves)
        best: tuple[float, Rollout, np.ndarray] | None = None
        for u, tail in zip(moves, tails, strict=True):
            if lands(tail, problem):  # the base run is inside the box before its end, so this is the whole run's
                run = _continued(base, k, tail)
                j = cost(run)
                if best is None or j < best[0]:
                    best = (j, run, u)
        if best is not None:
            return best[1], RepairReport(**common, branch_t_s=float(base.t[k]),
                                         held_control=(float(best[2][0]), float(best[2][1])), continuations=flown)
    return base, RepairReport(**common, branch_t_s=None, held_control=None, continuations=flown)


@dataclass(frozen=True, kw_only=True)
class NearMissSearch:
    """Settings of the classification search (module docstring): which failed greedy plans are searched, and
    over which of ``base``'s branch points and first moves, in which order.

    The defaults were chosen on the 544 greedy failures of the 30 x 30 H-V grid (``benchmarks/hv.py --margins``;
    README, H-V diagram): the 115 that the full repair lands all miss narrowly (touchdown v_z at most 0.19 m/s,
    v_x at most 2.3 m/s, theta 0.07 deg over the limits of eq 28, or the rotor floor reached under 5 cm above
    the ground), and their landing continuations branch 0.5-4 s before the end, most often 2.5-3.5 s, mostly
    with aft cyclic. The defaults search 111 of the 115 and 57 of the 429 the repair does not land, over 4 of
    its 25 first moves and 8 of its 12 branch points (their costs: README).

    Parameters
    ----------
    base : RolloutRepair
        The repair whose grids (first moves, hold, branch spacing) are searched: every continuation tried is
        one of its continuations.
    branch_s : tuple of float
        The branch points tried, s before the end of the failed plan, in this order: each a multiple of
        ``base.branch_spacing_s`` up to ``base.window_s`` (one of the repair's branch points).
    collective_steps, cyclic_steps : tuple of int
        Indices into ``base``'s grid of collective (cyclic) values of the first moves tried (0 = lowest).
    vz_excess_mps, vx_excess_mps, theta_excess_deg, q_excess_degps : float
        A touchdown is a near miss when it exceeds every limit of eq 28 by at most these (>= 0).
    floor_height_m : float
        A plan that left the box through the rotor-speed floor is a near miss below this height, m (>= 0).
    """

    base: RolloutRepair = field(default_factory=RolloutRepair)
    branch_s: tuple[float, ...] = (3.0, 2.5, 3.5, 4.0, 2.0, 1.5, 1.0, 0.5)
    collective_steps: tuple[int, ...] = (1, 2)
    cyclic_steps: tuple[int, ...] = (3, 4)
    vz_excess_mps: float = 0.25
    vx_excess_mps: float = 0.75
    theta_excess_deg: float = 1.0
    q_excess_degps: float = 1.0
    floor_height_m: float = 1.0

    def __post_init__(self) -> None:
        n = self.base.controls_per_axis
        for name in ("collective_steps", "cyclic_steps"):
            steps = getattr(self, name)
            if not (isinstance(steps, tuple) and steps and all(isinstance(i, int) and not isinstance(i, bool)
                                                               and 0 <= i < n for i in steps)):  # fmt: skip
                raise ValueError(f"NearMissSearch.{name} = {steps!r}: must be a non-empty tuple of grid indices "
                                 f"in 0..{n - 1} (base.controls_per_axis = {n})")  # fmt: skip
        spacing, window = self.base.branch_spacing_s, self.base.window_s
        if not (isinstance(self.branch_s, tuple) and self.branch_s and all(
                isinstance(b, int | float) and math.isfinite(b) and 0 < b <= window + 1e-9
                and abs(b / spacing - round(b / spacing)) < 1e-9 for b in self.branch_s)):  # fmt: skip
            raise ValueError(f"NearMissSearch.branch_s = {self.branch_s!r}: must be a non-empty tuple of multiples "
                             f"of base.branch_spacing_s = {spacing} s up to base.window_s = {window} s")  # fmt: skip
        for name in ("vz_excess_mps", "vx_excess_mps", "theta_excess_deg", "q_excess_degps", "floor_height_m"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"NearMissSearch.{name} = {v!r}: must be a finite number >= 0")

    def first_moves(self, problem: Problem) -> np.ndarray:
        """The SI controls (k, 2) tried: rows of ``base.first_moves`` (same order), so the same floats."""
        n = self.base.controls_per_axis
        rows = [i * n + j for i in self.collective_steps for j in self.cyclic_steps]
        return self.base.first_moves(problem)[rows]

    def branch_backs(self, dt: float) -> list[int]:
        """Steps back from the end of a failed plan of the branch points tried, in order (:func:`repair`'s)."""
        spacing = max(1, round(self.base.branch_spacing_s / dt))
        return [round(b / self.base.branch_spacing_s) * spacing for b in self.branch_s]

    def is_near_miss(self, run: Rollout, problem: Problem) -> bool:
        """A greedy run that does not land safely by eq 28 but nearly does (its touchdown within the excess
        limits, or the rotor floor reached below ``floor_height_m``)."""
        x = run.x[-1]
        if run.termination is Termination.TOUCHDOWN:
            over = (x[State.VZ] - problem.landing_vz_max, abs(x[State.VX]) - problem.landing_vx_max,
                    math.degrees(abs(x[State.THETA]) - problem.landing_theta_max),
                    math.degrees(abs(x[State.Q]) - problem.landing_q_max))  # fmt: skip
            caps = (self.vz_excess_mps, self.vx_excess_mps, self.theta_excess_deg, self.q_excess_degps)
            return not bool(problem.is_safe_landing(x)) and all(o <= c for o, c in zip(over, caps, strict=True))
        return bool(run.termination is Termination.LEFT_BOX and x[State.OMEGA] < problem.flight_box()[0][State.OMEGA]
                    and -x[State.Z] <= self.floor_height_m)  # fmt: skip


@dataclass
class SearchCount:
    """What :func:`near_miss_landings` did: plans searched, continuations flown (and their time steps), landings
    found, wall time spent, s."""

    searched: int = 0
    continuations: int = 0
    steps: int = 0
    found: int = 0
    seconds: float = 0.0


def near_miss_landings(
    bases: Sequence[Rollout],
    policy: Callable[[np.ndarray], np.ndarray],
    problem: Problem,
    search: NearMissSearch,
    *,
    dt: float,
    t_max: float,
    count: SearchCount | None = None,
) -> list[Rollout | None]:
    """For each greedy run of ``bases``: the first landing continuation found (joined to the run up to its
    branch point), or None (not a near miss, or no continuation tried lands).

    Branch points go in ``search.branch_s`` order; at each, the first moves of all near misses still without a
    landing fly in one lock-step batch (:func:`~autorot.planning.rollout.rollout_batch`), each row the run
    :func:`repair` flies from there with the same move (its own time limit ``t_max`` minus the branch time, in
    steps).
    """
    count = count if count is not None else SearchCount()
    t0 = time.perf_counter()
    moves = search.first_moves(problem)
    hold = max(1, round(search.base.hold_s / dt))
    box = problem.flight_box()
    found: list[Rollout | None] = [None] * len(bases)
    pending = [i for i, b in enumerate(bases) if search.is_near_miss(b, problem)]
    count.searched += len(pending)
    for back in search.branch_backs(dt):
        at = [(i, len(bases[i].t) - 1 - back) for i in pending if len(bases[i].t) - 1 - back >= 0]
        if not at:
            continue
        limits = [max(dt, t_max - float(bases[i].t[k])) for i, k in at]
        x0 = np.concatenate([np.repeat(bases[i].x[k][None, :], len(moves), axis=0) for i, k in at])
        tails = rollout_batch(x0, policy, problem.model, dt=dt, t_max=max(limits), box=box,
                              first=np.tile(moves, (len(at), 1)), first_steps=hold)  # fmt: skip
        count.continuations += len(tails)
        count.steps += sum(len(tail.u) for tail in tails)
        for n, ((i, k), limit) in enumerate(zip(at, limits, strict=True)):
            steps = steps_for(dt, limit)  # the repair's own run from there would stop after these steps
            for tail in tails[n * len(moves):(n + 1) * len(moves)]:
                if len(tail.u) <= steps and lands(tail, problem):
                    found[i] = _continued(bases[i], k, tail)
                    break
        pending = [i for i in pending if found[i] is None]
        if not pending:
            break
    count.found += sum(f is not None for f in found)
    count.seconds += time.perf_counter() - t0
    return found

"""Rollout repair of a greedy plan that does not land: Bertsekas' rollout algorithm, safety first.

The greedy policy of a value function lands where the value function is accurate enough. Where it is not (the
packaged value's grid is 13 heights by 7 rotor speeds; README, "Dynamic programming: the first safe landings"),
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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..dp.problem import Problem
from ..model import State
from .rollout import Rollout, Termination, rollout_batch

__all__ = ["RepairReport", "RolloutRepair", "failure_reason", "lands", "repair"]


@dataclass(frozen=True, kw_only=True)
class RolloutRepair:
    """Settings of the rollout repair (module docstring). The defaults are the best of seven settings measured
    on 103 greedy failures (README, "the rollout repair"): 64 repaired, against 57 with 0.25 s holds and
    branch points in the last 3 s.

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
    ``"v_x"``, ``"theta"``, ``"q"``, or ``"box"`` for a touchdown state outside the box (below the rotor-speed
    floor, in practice)."""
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
    lo, hi = np.asarray(problem.state_lower), np.asarray(problem.state_upper)
    inner = np.delete(run.x, State.Z, axis=1)  # the height's face z = 0 is the ground
    inside = np.all(inner >= np.delete(lo, State.Z)) and np.all(inner <= np.delete(hi, State.Z))
    return None if inside else "box"


def lands(run: Rollout, problem: Problem) -> bool:
    """A touchdown safe by eqs 21/28 whose every state, the touchdown included, is inside the problem's box."""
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
    box = (np.asarray(problem.state_lower), np.asarray(problem.state_upper))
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

"""Landing trajectories from a value function: greedy rollout, smoothing, verdict and cost (planner.md sec. 5)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..dp.problem import Problem
from ..dp.semilag import SemiLagrangian
from ..dp.transform import TransformedValue
from ..ft import FunctionTrain
from ..model import State
from .policy import ValuePolicy
from .repair import RepairReport, RolloutRepair, lands, repair
from .rollout import Rollout, Termination
from .trajectory import Trajectory, trajectory_from_rollout

__all__ = ["PlanResult", "as_policy", "check_initial_state", "plan", "repaired", "trajectory_cost"]

_NAMES = ("z", "v_x", "v_z", "theta", "q", "Omega")
_UNITS = ("m", "m/s", "m/s", "deg", "deg/s", "rpm")
_TO_EDGE = (1.0, 1.0, 1.0, 180 / math.pi, 180 / math.pi, 30 / math.pi)


def check_initial_state(x0: np.ndarray, problem: Problem) -> np.ndarray:
    """The SI state as a float array, or one ``ValueError`` line naming the value outside the box (or NaN)."""
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (6,):
        raise ValueError(f"the initial state needs 6 values (z, v_x, v_z, theta, q, rotor speed), got {x0.size}")
    lo, hi = problem.state_lower, problem.state_upper
    for i in range(6):
        v, a, b, f = x0[i], lo[i], hi[i], _TO_EDGE[i]
        if not math.isfinite(v):
            raise ValueError(f"{_NAMES[i]} = {v}: not a finite number")
        if not (a - 1e-12 <= v <= b + 1e-12):
            raise ValueError(
                f"{_NAMES[i]} = {v * f:.4g} {_UNITS[i]} is outside the value function's box "
                f"[{a * f:.4g}, {b * f:.4g}] {_UNITS[i]}"
            )
    return x0


def trajectory_cost(traj: Trajectory | Rollout, problem: Problem) -> float:
    """J of planner.md sec. 1 along a trajectory: trapezoid integral of e^{-beta t} g, plus e^{-beta tau} psi."""
    xn = problem.normalize(traj.x)
    un = problem.normalize_control(traj.u)
    g = np.asarray(problem.stage_cost(xn[:-1], un), dtype=float) * np.exp(-problem.discount * traj.t[:-1])
    g_end = np.asarray(problem.stage_cost(xn[1:], un), dtype=float) * np.exp(-problem.discount * traj.t[1:])
    running = float(np.sum(0.5 * (g + g_end) * np.diff(traj.t)))
    end = (
        float(problem.terminal_cost(xn[-1]))
        if traj.termination is Termination.TOUCHDOWN
        else float(problem.exit_cost(xn[-1]))
    )
    return running + math.exp(-problem.discount * traj.t[-1]) * end


def repaired(
    run: Rollout, policy: ValuePolicy, problem: Problem, settings: RolloutRepair | None, *, dt: float, t_max: float
) -> tuple[Rollout, RepairReport | None]:
    """``run`` (the greedy ``policy``'s) if it lands or ``settings`` is None, else its rollout repair, costed by
    :func:`trajectory_cost`; the report is None when no repair was tried."""
    if settings is None or lands(run, problem):
        return run, None
    return repair(run, policy, problem, lambda r: trajectory_cost(r, problem), settings, dt=dt, t_max=t_max)


@dataclass(frozen=True, kw_only=True)
class PlanResult:
    """A planned landing with its verdict (safe landing by eqs 21, 28) and cost.

    ``cost`` is J along the planned trajectory; ``predicted_cost`` is the value function at the initial state,
    the J it promises for its greedy policy. The two agree for an exact value function (up to the planner's
    finer step); a prediction far below the cost says the value function is optimistic there, and its plan is
    not to be trusted (measured on the packaged value: docs/studies.md, "FT dynamic programming").
    """

    trajectory: Trajectory
    landed_safely: bool
    cost: float
    plan_time_s: float
    rotor_speed_nominal: float
    predicted_cost: float = math.nan
    repair: RepairReport | None = None  # set when the greedy plan did not land and a repair was tried
    kernel_load_s: float = 0.0  # one-time compile/load of the policy's kernels this plan paid for (not in plan_time_s)

    @property
    def min_rotor_pct(self) -> float:
        return 100.0 * float(np.min(self.trajectory.x[:, State.OMEGA])) / self.rotor_speed_nominal

    def touchdown(self) -> dict | None:
        x = self.trajectory.touchdown
        if x is None:
            return None
        return {"t_s": float(self.trajectory.t[-1]), "vx_mps": float(x[State.VX]), "vz_mps": float(x[State.VZ]),
                "theta_deg": math.degrees(x[State.THETA]), "q_degps": math.degrees(x[State.Q]),
                "rotor_pct": 100.0 * float(x[State.OMEGA]) / self.rotor_speed_nominal}  # fmt: skip

    def to_dict(self) -> dict:
        """The ``autorot plan --json`` object (design.md)."""
        x0 = self.trajectory.x[0]
        return {
            "initial_state": {
                "z_m": float(x0[0]),
                "vx_mps": float(x0[1]),
                "vz_mps": float(x0[2]),
                "theta_deg": math.degrees(x0[3]),
                "q_degps": math.degrees(x0[4]),
                "rotor_rpm": float(x0[5]) * 30 / math.pi,
            },  # fmt: skip
            "touchdown": self.touchdown(),
            "landed_safely": self.landed_safely,
            "min_rotor_pct": self.min_rotor_pct,
            "cost": self.cost,
            "predicted_cost": self.predicted_cost if math.isfinite(self.predicted_cost) else None,
            "plan_time_s": self.plan_time_s,
            "kernel_load_s": self.kernel_load_s,
            "trajectory_points": int(len(self.trajectory.t)),
            "termination": self.trajectory.termination.value,
            "message": self.trajectory.message,
            "repair": None if self.repair is None else self.repair.to_dict(),
        }


def as_policy(value: ValuePolicy | TransformedValue, problem: Problem, *, scheme: SemiLagrangian | None = None,
              what: str = "plan") -> ValuePolicy:
    """The greedy policy of ``value``: a :class:`ValuePolicy` as it is, a :class:`TransformedValue` wrapped.

    A bare :class:`~autorot.ft.FunctionTrain` is refused with one ``TypeError``: a train from a value file
    holds the file's transform of v (``ValueFile.value``; the packaged one ``log(1 + v / 100)``), and read as v
    it gives a plan that is wrong without any sign of it.
    """
    if isinstance(value, ValuePolicy):
        return value
    if isinstance(value, TransformedValue):
        return ValuePolicy(problem, value, scheme=scheme)
    if isinstance(value, FunctionTrain):
        raise TypeError(f"{what}: value is a bare FunctionTrain, which does not say how it holds v (a file's train "
                        "is its transform of v); pass ValueFile.policy(problem), ValueFile.values(), a "
                        "TransformedValue(train, transform), or ValuePolicy(problem, train) for a train of v itself")
    raise TypeError(f"{what}: value = {type(value).__name__}: expected a ValuePolicy (ValueFile.policy(problem)) "
                    "or a TransformedValue (ValueFile.values())")


def plan(
    x0: np.ndarray,
    problem: Problem,
    value: ValuePolicy | TransformedValue,
    *,
    dt: float = 0.05,
    t_max: float = 40.0,
    n_points: int = 20,
    scheme: SemiLagrangian | None = None,
    repair_with: RolloutRepair | None = RolloutRepair(),  # noqa: B008 (frozen)
) -> PlanResult:
    """Greedy landing trajectory from the SI state ``x0`` under ``value``'s implicit policy (planner.md sec. 5).

    A greedy plan that does not land (:func:`~autorot.planning.repair.lands`: safe by eqs 21/28 and inside the
    flight box throughout, :meth:`~autorot.dp.problem.Problem.flight_box`) is repaired by the rollout algorithm
    (:mod:`autorot.planning.repair`) unless ``repair_with`` is None; ``PlanResult.repair`` says what was done,
    and ``plan_time_s`` includes it.

    ``value`` is a :class:`ValuePolicy` (``ValueFile.policy(problem)``) or a :class:`TransformedValue`
    (``ValueFile.values()``; its policy uses ``scheme``); a bare FunctionTrain raises ``TypeError``
    (:func:`as_policy`). ``plan_time_s`` excludes the one-time compile or load of the policy's kernels, which is
    ``kernel_load_s`` (reported by the first plan of a policy, 0 after).
    """
    x0 = check_initial_state(x0, problem)
    policy = as_policy(value, problem, scheme=scheme)
    load = policy.claim_kernel_load_s()
    t0 = time.perf_counter()
    r = policy.rollout(x0, dt=dt, t_max=t_max, box=problem.flight_box())
    r, report = repaired(r, policy, problem, repair_with, dt=dt, t_max=t_max)
    traj = trajectory_from_rollout(r, n_points, height=problem.model.options.touchdown)
    elapsed = time.perf_counter() - t0
    safe = r.termination is Termination.TOUCHDOWN and bool(problem.is_safe_landing(r.x[-1]))
    predicted = float(policy.value.evaluate(problem.normalize(x0)[None, :])[0])
    return PlanResult(trajectory=traj, landed_safely=safe, cost=trajectory_cost(traj, problem), plan_time_s=elapsed,
                      rotor_speed_nominal=problem.model.vehicle.rotor_speed_nominal, predicted_cost=predicted,
                      repair=report, kernel_load_s=load)  # fmt: skip

"""Plan, then fly: a landing reference from FT-DP or the direct method, tracked on the 6-DOF model (``autorot track``).

The paper's pipeline (sec. 5.2, Fig. 7) plans a landing with the FT-DP value function and proves it flyable by
tracking it with the ADRC controller on the 6-DOF blade-element simulator, power-on trim at the initial state and
engine failure at t = 0. This module is the glue: it chooses the reference source and hands the trajectory to
:func:`autorot.tracking.tracker.track`, which accepts any :class:`~autorot.planning.Trajectory`.

Reference sources (``reference=``):

* ``"ftdp"`` -- the greedy FT-DP plan (:func:`autorot.planning.planner.plan`) from a value function;
* ``"direct"`` -- the CasADi/IPOPT direct method (:class:`autorot.baselines.direct.DirectSolver`), whose solution is
  certified on the 3-DOF model (its controls re-flown open loop land within the true limits). CasADi is imported
  only when this source is used (the ``[direct]`` extra).

Both plan on the same :class:`~autorot.dp.Problem` (the same 3-DOF model, with its ground effect; the 6-DOF model
has none, spec B.7) so that the two references are comparable.

Examples
--------
>>> from autorot.analysis.fly import REFERENCES
>>> REFERENCES
('ftdp', 'direct')
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..dp import Problem
from ..ft import FunctionTrain
from ..planning import Trajectory
from ..planning.planner import check_initial_state, plan
from ..sim6dof import HelicopterModel, TrimResult, initial_state, trim_level_flight
from ..tracking.replan import Replanner
from ..tracking.tracker import SafeLandingLimits, TrackerGains, TrackResult, track

__all__ = ["REFERENCES", "FlyError", "FlyResult", "entry_in_wind", "plan_and_track", "plan_reference"]

#: Reference sources of :func:`plan_and_track`, the default first (the paper's pipeline).
REFERENCES: tuple[str, str] = ("ftdp", "direct")


class FlyError(ValueError):
    """Bad input to the plan-then-track glue (one line naming the value and what is allowed)."""


@dataclass(frozen=True, kw_only=True)
class FlyResult:
    """A planned reference and its closed-loop flight on the 6-DOF model.

    Attributes
    ----------
    reference : str
        ``"ftdp"`` or ``"direct"``.
    initial_state : ndarray, shape (6,)
        The 3-DOF initial state (SI).
    reference_landed_safely : bool
        The planner's own verdict on the 3-DOF model (FT-DP: the rollout's touchdown; direct: the certificate).
    plan_time_s : float
        Wall time to produce the reference, s (FT-DP: the plan; direct: the solve, set-up excluded).
    tracked : TrackResult
        The 6-DOF closed-loop flight (touchdown, tracking errors, histories for Fig. 7).
    """

    reference: str
    initial_state: np.ndarray = field(repr=False)
    reference_landed_safely: bool
    plan_time_s: float
    tracked: TrackResult

    @property
    def trajectory(self) -> Trajectory:
        """The reference that was flown."""
        return self.tracked.trajectory

    def to_dict(self) -> dict:
        """The ``autorot track --json`` object: design.md's keys plus the reference's source and verdict."""
        out = self.tracked.to_dict()
        out["reference"] = self.reference
        out["reference_landed_safely"] = bool(self.reference_landed_safely)
        out["plan_time_s"] = float(self.plan_time_s)
        return out


def _check_reference(reference: object) -> str:
    if reference not in REFERENCES:
        raise FlyError(f"reference = {reference!r}: expected one of {', '.join(REFERENCES)}")
    return str(reference)


def plan_reference(
    x0: np.ndarray,
    problem: Problem,
    *,
    reference: str = "ftdp",
    value: FunctionTrain | None = None,
    direct_solver: object | None = None,
) -> tuple[Trajectory, bool, float]:
    """A landing reference from the 3-DOF state ``x0`` (SI): ``(trajectory, safe on the 3-DOF model, time s)``.

    Parameters
    ----------
    x0 : ndarray, shape (6,)
        z (m), v_x (m/s), v_z (m/s), theta (rad), q (rad/s), Omega (rad/s); must lie in ``problem``'s box.
    problem : Problem
    reference : {"ftdp", "direct"}
    value : FunctionTrain, optional
        The value function (required for ``"ftdp"``).
    direct_solver : DirectSolver, optional
        A built solver for ``problem`` to reuse (``"direct"``); built here when omitted (a few seconds).

    Raises
    ------
    FlyError
        Unknown reference, missing value function, or CasADi not installed for ``"direct"``.
    ValueError
        ``x0`` outside the box (one line, from the planner's check).
    """
    reference = _check_reference(reference)
    if not isinstance(problem, Problem):
        raise FlyError(f"problem must be an autorot.dp.Problem, got {type(problem).__name__}")
    x0 = check_initial_state(x0, problem)
    if reference == "ftdp":
        if value is None:
            raise FlyError("reference 'ftdp' needs a value function (value=...); or use reference='direct'")
        result = plan(x0, problem, value)
        return result.trajectory, bool(result.landed_safely), float(result.plan_time_s)
    try:
        from ..baselines.direct import DirectSolver
    except ModuleNotFoundError as exc:
        if exc.name != "casadi":
            raise
        raise FlyError("reference 'direct' needs CasADi: pip install 'autorot[direct]'") from None
    solver = DirectSolver(problem) if direct_solver is None else direct_solver
    if not isinstance(solver, DirectSolver):
        raise FlyError(f"direct_solver must be an autorot.baselines.direct.DirectSolver, got {type(solver).__name__}")
    t0 = time.perf_counter()
    result = solver.solve(x0)
    return result.trajectory, bool(result.landed_safely), time.perf_counter() - t0


def entry_in_wind(model: HelicopterModel, x0: np.ndarray, wind_x: float, rotor_speed_nominal: float):
    """The 6-DOF entry of the 3-DOF state ``x0`` (ground-relative) in a steady along-track wind ``wind_x`` (m/s,
    tailwind positive; the flight is northwards): ``(trim, x, wind)``, the power-on level trim at the air speed
    ``v_x - wind_x``, the 6-DOF state with its lowest wheel at the height and its rotor at ``x0``'s speed, moving
    over the ground at the air velocity plus the wind, and the wind as ``wind(t) -> (north, east, down)``.

    A trim that does not converge raises :class:`FlyError` (one line)."""
    air = float(x0[1]) - float(wind_x)
    trim = trim_level_flight(model, air)
    if not trim.converged:
        raise FlyError(f"6-DOF trim at {air:g} m/s through the air (ground speed {float(x0[1]):g} m/s, wind "
                       f"{wind_x:+g} m/s) did not converge ({trim.status.value})")  # fmt: skip
    steady = np.array([float(wind_x), 0.0, 0.0])
    x = initial_state(model, trim, -float(x0[0]), float(x0[5]) / rotor_speed_nominal, earth_velocity=steady)

    def wind(_t: float) -> np.ndarray:
        return steady.copy()

    return trim, x, wind


def plan_and_track(
    x0: np.ndarray,
    problem: Problem | None = None,
    *,
    reference: str = "ftdp",
    value: FunctionTrain | None = None,
    direct_solver: object | None = None,
    gains: TrackerGains | None = None,
    model: HelicopterModel | None = None,
    trim: TrimResult | None = None,
    replan_rate_hz: float | None = None,
    safe: SafeLandingLimits | None = None,
) -> FlyResult:
    """Plan a landing from ``x0`` and fly it with the ADRC tracker on the 6-DOF model (``autorot track``).

    The 6-DOF model starts from its power-on level trim at the initial forward speed, lowest wheel at the initial
    height, and the engine fails at t = 0 (:func:`autorot.tracking.tracker.track`).

    Parameters
    ----------
    x0 : ndarray, shape (6,)
        3-DOF initial state, SI.
    problem : Problem, optional
        Default ``Problem()`` (the S-58 and the default weights). Its model's vehicle (mass) is the 6-DOF
        model's, and its steady along-track wind ``model.wind_x`` blows in the 6-DOF flight too
        (:func:`entry_in_wind`: trimmed relative to the air at the entry).
    reference, value, direct_solver
        See :func:`plan_reference`.
    gains : TrackerGains, optional
        Default: the packaged tuned set.
    model : HelicopterModel, optional
        Built from the problem's vehicle when omitted.
    trim : TrimResult, optional
        A converged power-on trim of ``model`` at the initial speed (skips the trim, ~2 s); still air only.
    replan_rate_hz : float, optional
        Replan from the current 6-DOF state at this rate while tracking (:mod:`autorot.tracking.replan`;
        ``"ftdp"`` only: a direct solve takes ~1 s, ten 10 Hz cycles). ``None``: fly the open-loop plan.
    safe : SafeLandingLimits, optional
        The verdict's criteria (default: the tracker's, eq 28, |φ| ≤ 10°, rotor ≥ 60 %).

    Returns
    -------
    FlyResult
    """
    problem = Problem() if problem is None else problem
    if replan_rate_hz is not None and reference != "ftdp":
        raise FlyError(f"replanning is for the 'ftdp' reference (reference = {reference!r}): a direct solve takes "
                       "~1 s, ten 10 Hz cycles")  # fmt: skip
    windy_air = problem.model.wind_x != 0.0
    if windy_air and trim is not None:
        raise FlyError(f"trim is for still air: in the problem's {problem.model.wind_x:+g} m/s wind the entry is "
                       "trimmed through the air (entry_in_wind); leave trim None")  # fmt: skip
    trajectory, safe3, t_plan = plan_reference(x0, problem, reference=reference, value=value,
                                               direct_solver=direct_solver)  # fmt: skip
    model = HelicopterModel.from_vehicle(problem.model.vehicle) if model is None else model
    replanner = None
    if replan_rate_hz is not None:
        from .montecarlo import FTDPPlanner

        replanner = Replanner(FTDPPlanner(problem=problem, value=value).greedy(), model, replan_rate_hz,
                              height=problem.model.options.touchdown)
    windy = {}
    if windy_air:  # the 6-DOF flies in the wind the plan was made for
        trim, x6, wind = entry_in_wind(model, trajectory.x[0], problem.model.wind_x,
                                       problem.model.vehicle.rotor_speed_nominal)  # fmt: skip
        windy = {"x0": x6, "wind": wind}
    tracked = track(trajectory, problem.model.vehicle, gains=gains, model=model, trim=trim, replanner=replanner,
                    safe=safe, **windy)
    return FlyResult(reference=reference, initial_state=np.asarray(trajectory.x[0], dtype=float),
                     reference_landed_safely=safe3, plan_time_s=t_plan, tracked=tracked)  # fmt: skip

"""The top-level Python API: one function per ``autorot`` command, each a thin call of the library function the
command calls (design.md rule 13: anything the CLI can do, the Python API can do).

No numerics live here. Heavy and optional dependencies (CasADi, matplotlib, Dask, xarray) and the planning
layers are imported inside the functions, so ``import autorot`` stays light and works without the extras.

States are SI (z m, positive down, so a height of 55 m is z = -55; v_x, v_z m/s; theta rad; q rad/s; Omega
rad/s), or the name of one of the paper's initial states (:data:`autorot.planning.cases.CASES`: "1", "2", "3",
"4", "6a", "6b", "6c", "6dof").
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the result types, for the annotations only (imported lazily at run time)
    from .analysis.compare import Comparison
    from .analysis.fly import FlyResult
    from .analysis.hv import HVResult
    from .analysis.montecarlo import SweepConfig, SweepResult
    from .baselines.direct import DirectOptions
    from .dp import Problem
    from .dp.ftsolve import FTIteration
    from .io import SolveSpec, ValueFile
    from .planning.planner import PlanResult
    from .planning.policy import ValuePolicy
    from .sim6dof import SimResult
    from .tracking.feedback import FeedbackOptions, FeedbackResult
    from .tracking.tracker import TrackerGains

__all__ = ["compare", "hv_diagram", "load_value", "plan", "simulate", "solve", "sweep", "track"]

HV_SEARCHES = ("near-miss", "full", "none")


def _problem(problem: Problem | None) -> Problem:
    from .dp import Problem

    if problem is None:
        return Problem()
    if not isinstance(problem, Problem):
        raise TypeError(f"problem = {problem!r}: expected an autorot.dp.Problem")
    return problem


def _state(x0: str | Sequence[float] | np.ndarray, problem: Problem) -> np.ndarray:
    """The SI initial state of a case name or a sequence of 6 SI numbers (not yet checked against the box)."""
    from .planning.cases import case_state

    if isinstance(x0, str):
        return case_state(x0, problem.model.vehicle)
    x = np.asarray(x0, dtype=float)
    if x.shape != (6,):
        raise ValueError(f"x0 has shape {x.shape}: need a case name or 6 SI numbers (z, v_x, v_z, theta, q, Omega)")
    return x


def _policy(value: ValueFile | ValuePolicy | str | os.PathLike | None, problem: Problem) -> ValuePolicy:
    """The greedy policy of ``value`` (None: the default value function, as ``autorot plan`` finds it)."""
    from .io import ValueFile
    from .planning.policy import ValuePolicy

    if isinstance(value, ValuePolicy):
        return value
    if not isinstance(value, ValueFile):
        value = load_value(value, problem=problem)
    return value.policy(problem)


def load_value(
    path: str | os.PathLike | None = None,
    *,
    problem: Problem | None = None,
    progress: Callable[[str], None] | None = None,
) -> ValueFile:
    """Read a value-function file, or find the default one.

    Parameters
    ----------
    path : path-like, optional
        A file written by :func:`solve` or ``autorot solve``. Default: the user's cached value function of
        ``problem``, else the one shipped with the package (``autorot/data/value-s58.npz``: the exact
        semi-Lagrangian DP on the landing grid, compressed to a function train), else a fresh solve into the
        cache (tens of minutes, with ``progress`` messages).
    problem : Problem, optional
        The problem the value function must belong to (default ``Problem()``: the S-58 and the default costs); a
        file solved for another problem is refused (``ValueFileError``, naming both digests).
    progress : callable, optional
        Receives one-line messages (which file is used, a solve's iterations).

    Returns
    -------
    ValueFile
        The train, the problem digest, the solve spec (``spec.solver``: "exact" or "ft"), status and history.

    Examples
    --------
    >>> import autorot
    >>> autorot.load_value().spec.solver
    'exact'
    """
    from .io import default_value
    from .io import load_value as _load

    problem = _problem(problem)
    if path is None:
        return default_value(problem, progress=progress)
    return _load(path, problem)


def solve(
    out: str | os.PathLike | None = None,
    *,
    problem: Problem | None = None,
    solver: str = "exact",
    spec: SolveSpec | None = None,
    progress: Callable[[FTIteration], None] | None = None,
) -> ValueFile:
    """Compute the value function and write it atomically to ``out`` (``autorot solve``).

    Parameters
    ----------
    out : path-like, optional
        Value-function file (default: the user cache, where :func:`load_value` looks first). A checkpoint
        ``<out>.partial.npz`` is written after every iteration; calling again with the same arguments resumes.
    problem : Problem, optional
        Default ``Problem()``.
    solver : {"exact", "ft"}
        "exact": the full-grid semi-Lagrangian iteration on the landing grid, compressed to a function train at
        the end (``autorot.io.EXACT_SPEC``, the packaged value function's recipe; ~25 min on one core); "ft":
        functional tensor-train DP, the paper's method (``SolveSpec()``). Ignored when ``spec`` is given.
    spec : SolveSpec, optional
        Every setting of the solve (levels, rank cap, iterations, scheme, grid).
    progress : callable, optional
        Called with each iteration's record (``FTIteration``: residuals, ranks, wall time).

    Returns
    -------
    ValueFile
        The value function as written.
    """
    from .io import EXACT_SPEC, SolveSpec, default_cache_dir, solve_to_file

    problem = _problem(problem)
    if spec is None:
        if solver not in ("exact", "ft"):
            raise ValueError(f"solver = {solver!r}: expected 'exact' or 'ft'")
        spec = EXACT_SPEC if solver == "exact" else SolveSpec()
    out = default_cache_dir() / f"value-{problem.digest[:16]}.npz" if out is None else out
    return solve_to_file(problem, out, spec, progress=progress)


def plan(
    x0: str | Sequence[float] | np.ndarray,
    value: ValueFile | ValuePolicy | str | os.PathLike | None = None,
    *,
    problem: Problem | None = None,
    repair: bool = True,
) -> PlanResult:
    """A landing trajectory from one initial state (``autorot plan``).

    The greedy policy of the value function flown on the 3-DOF model (RK4, 0.05 s steps) to the ground,
    smoothed into a Hermite reference; a greedy plan that does not land is repaired by the rollout algorithm
    unless ``repair`` is False (:func:`autorot.planning.planner.plan`).

    Parameters
    ----------
    x0 : str or array_like (6,)
        A paper case ("1", "2", "3", "4", "6a", "6b", "6c", "6dof") or an SI state inside the value function's
        box.
    value : ValueFile, ValuePolicy or path-like, optional
        The value function (default: :func:`load_value`'s). Pass the result of :func:`load_value` to plan many
        states without reading the file again.
    problem : Problem, optional
        Default ``Problem()``.
    repair : bool
        Repair a greedy plan that does not land (default True, as ``autorot plan``; False: the paper's planner).

    Returns
    -------
    PlanResult
        ``trajectory``, ``landed_safely``, ``cost``, ``plan_time_s``, ``touchdown()``, ``to_dict()`` (the JSON
        object of ``autorot plan --json``).

    Examples
    --------
    >>> import autorot
    >>> result = autorot.plan("1", autorot.load_value())
    >>> float(result.trajectory.t[0]), result.trajectory.x.shape[1]
    (0.0, 6)
    """
    from .planning.planner import plan as _plan
    from .planning.repair import RolloutRepair

    problem = _problem(problem)
    return _plan(_state(x0, problem), problem, _policy(value, problem), repair_with=RolloutRepair() if repair else None)


def compare(
    x0: str | Sequence[float] | np.ndarray,
    value: ValueFile | ValuePolicy | str | os.PathLike | None = None,
    *,
    problem: Problem | None = None,
    options: DirectOptions | None = None,
    warm_start: bool = False,
) -> Comparison:
    """Plan one landing from the value function and by the direct method, same model, same cost J
    (``autorot compare``; needs the ``[direct]`` extra, CasADi).

    Parameters
    ----------
    x0 : str or array_like (6,)
        A paper case or an SI state (inside the value function's box and the direct method's path bounds).
    value : ValueFile, ValuePolicy or path-like, optional
        Default: :func:`load_value`'s.
    problem : Problem, optional
        Default ``Problem()``.
    options : DirectOptions, optional
        Direct-method options (default: IPOPT, 40 shooting intervals, cold guesses).
    warm_start : bool
        Warm-start the direct method from the plan.

    Returns
    -------
    Comparison
        ``ftdp`` (the value function's plan, a ``PlanResult``), ``direct`` (a ``DirectResult``), ``speedup``,
        the costs, ``to_dict()`` (the JSON object of ``autorot compare --json``).
    """
    if importlib.util.find_spec("casadi") is None:
        raise ImportError("autorot.compare needs CasADi (the direct method): pip install 'autorot[direct]'")
    from .analysis.compare import check_state
    from .analysis.compare import compare as _compare

    problem = _problem(problem)
    x = check_state(_state(x0, problem), problem, options)  # before any slow work
    return _compare(x, problem, _policy(value, problem), options=options, warm_start=warm_start)


def track(
    x0: str | Sequence[float] | np.ndarray,
    value: ValueFile | ValuePolicy | str | os.PathLike | None = None,
    *,
    problem: Problem | None = None,
    feedback: bool = False,
    reference: str = "ftdp",
    replan_rate_hz: float | None = None,
    direct_options: DirectOptions | None = None,
    gains: TrackerGains | None = None,
    rotor_floor: float = 0.60,
    ground_effect: bool = True,
    feedback_options: FeedbackOptions | None = None,
) -> FlyResult | FeedbackResult:
    """Fly a landing on the 6-DOF blade-element model from a power-on level trim, engine failure at t = 0
    (``autorot track``).

    Parameters
    ----------
    x0 : str or array_like (6,)
        A paper case or an SI 3-DOF state: its height, forward speed and rotor speed set the 6-DOF entry.
    value : ValueFile, ValuePolicy or path-like, optional
        Default: :func:`load_value`'s (unused with ``reference="direct"``).
    problem : Problem, optional
        Default ``Problem()``.
    feedback : bool
        False (default): plan, then track the plan with the ADRC tracker
        (:func:`autorot.analysis.fly.plan_and_track`). True: fly the value function's greedy policy as feedback
        (:func:`autorot.tracking.feedback.fly_feedback`).
    reference : {"ftdp", "direct"}
        Tracker only: the value function's plan or the direct method's (needs CasADi).
    replan_rate_hz : float, optional
        Tracker only, ``reference="ftdp"``: replan from the current 6-DOF state at this rate, Hz.
    direct_options : DirectOptions, optional
        ``reference="direct"``: the direct method's options (default ``DirectOptions()``, the problem as
        specified; ``DirectOptions.for_6dof()`` is ``autorot track --preset 6dof``).
    gains : TrackerGains, optional
        Tracker gains (default: the packaged set, ``autorot/tracking/gains.toml``).
    rotor_floor : float
        Rotor-speed floor of the safe-landing verdict, fraction of the nominal speed (default 0.60, planner.md
        §1's; the default problem's box ends at 0.62, a reserve; the paper's SQP used 0.70).
    ground_effect : bool
        Ground effect on the 6-DOF rotor inflow (default True, Cheeseman-Bennett as in the 3-DOF planning
        model; False is the paper's 6-DOF model; ``autorot track --no-ground-effect``).
    feedback_options : FeedbackOptions, optional
        ``feedback=True``: the feedback law's settings (default ``FeedbackOptions()``).

    Returns
    -------
    FlyResult or FeedbackResult
        ``FlyResult`` for the tracker (``tracked``: the 6-DOF flight), ``FeedbackResult`` with ``feedback=True``;
        both have ``landed_safely`` and ``to_dict()`` (the JSON object of ``autorot track --json``).
    """
    from .planning.planner import check_initial_state
    from .sim6dof import HelicopterModel, ModelConfig
    from .tracking.tracker import SafeLandingLimits

    problem = _problem(problem)
    x = check_initial_state(_state(x0, problem), problem)
    limits = SafeLandingLimits(rotor=rotor_floor)
    model = HelicopterModel.from_vehicle(problem.model.vehicle, ModelConfig(ground_effect=ground_effect))
    if feedback:
        if reference != "ftdp" or replan_rate_hz is not None or direct_options is not None:
            raise ValueError("feedback=True flies the value function itself: reference, replan_rate_hz and "
                             "direct_options do not apply")  # fmt: skip
        from .tracking.feedback import fly_feedback

        vehicle = problem.model.vehicle
        return fly_feedback(_policy(value, problem), vehicle, speed=float(x[1]), height=-float(x[0]), gains=gains,
                            safe=limits, rotor_fraction=float(x[5]) / vehicle.rotor_speed_nominal,
                            model=model, options=feedback_options)  # fmt: skip
    from .analysis.fly import plan_and_track

    if feedback_options is not None:
        raise ValueError("feedback_options are for feedback=True")
    if direct_options is not None and reference != "direct":
        raise ValueError("direct_options are for reference='direct'")
    solver = None
    if direct_options is not None:
        from .baselines.direct import DirectSolver

        solver = DirectSolver(problem, direct_options)
    policy = _policy(value, problem) if reference == "ftdp" else None
    return plan_and_track(x, problem, reference=reference, value=policy, direct_solver=solver, gains=gains,
                          model=model, replan_rate_hz=replan_rate_hz, safe=limits)  # fmt: skip


def simulate(
    speed_mps: float,
    duration_s: float = 10.0,
    *,
    vehicle: str = "s58",
    height_m: float = 1000.0,
    controls: object = "frozen",
    ground_effect: bool = True,
) -> SimResult:
    """Open-loop 6-DOF flight after an engine failure: power-on level trim at ``speed_mps``, engine cut at t = 0
    (``autorot sim``; :func:`autorot.sim6dof.run_open_loop`).

    Parameters
    ----------
    speed_mps : float
        Trim speed, m/s.
    duration_s : float
        Length of the run, s (it ends earlier at touchdown).
    vehicle : str
        Vehicle name or TOML file (default "s58").
    height_m : float
        Initial height of the lowest wheel, m.
    controls : "frozen", ControlSchedule or callable
        Hold the trim controls, follow a schedule, or a controller ``f(t, x, u_prev) -> u`` (rad).
    ground_effect : bool
        Ground effect on the rotor inflow (default True; False: the paper's 6-DOF model, ``--no-ground-effect``).

    Returns
    -------
    SimResult
        ``history`` (the time history), ``to_dict()`` (the JSON object of ``autorot sim --json``),
        ``to_csv(path)``.
    """
    from .sim6dof import ModelConfig, run_open_loop
    from .vehicle import load_vehicle

    return run_open_loop(load_vehicle(vehicle), speed_mps, duration_s, controls, height_m=height_m,
                         model_config=ModelConfig(ground_effect=ground_effect))  # fmt: skip


def hv_diagram(
    value: ValueFile | ValuePolicy | str | os.PathLike | None = None,
    *,
    problem: Problem | None = None,
    method: str = "ftdp",
    search: str = "near-miss",
    speeds: Sequence[float] | None = None,
    heights: Sequence[float] | None = None,
    delay_s: float = 1.0,
    tol_m: float = 0.5,
    workers: int = 1,
) -> HVResult:
    """The height-velocity (avoid) diagram by bisection in height (``autorot hv``;
    :func:`autorot.analysis.hv.hv_diagram`).

    Each entry: power-on level trim of the 3-DOF model, engine failure, ``delay_s`` with frozen controls, then a
    planned landing; the point is safe when it lands.

    Parameters
    ----------
    value : ValueFile, ValuePolicy or path-like, optional
        ``method="ftdp"``: the value function (default: :func:`load_value`'s); unused by the direct method.
    problem : Problem, optional
        Default ``Problem()``.
    method : {"ftdp", "direct"}
        Who plans each landing: the value function's planner or the direct method (IPOPT; needs CasADi).
    search : {"near-miss", "full", "none"}
        ``method="ftdp"``: greedy plans that miss narrowly searched for a landing (default, as ``autorot hv``),
        every failed greedy plan repaired as :func:`plan` does ("full", slower), or the greedy plans alone.
    speeds, heights : sequence of float, optional
        Forward speeds, m/s, and the coarse height grid, m (default 30 of each across the value function's box).
    delay_s, tol_m : float
        Frozen-control delay after the failure, s; bisection tolerance in height, m.
    workers : int
        ``method="direct"``: solver processes.

    Returns
    -------
    HVResult
        Boundaries per speed, the knee speed, the grid's verdicts, ``to_dict()`` (``autorot hv --json``).
    """
    from .analysis.hv import hv_diagram as _hv
    from .planning.repair import NearMissSearch, RolloutRepair

    if search not in HV_SEARCHES:
        raise ValueError(f"search = {search!r}: expected one of {', '.join(HV_SEARCHES)}")
    problem = _problem(problem)
    ftdp = method == "ftdp"
    policy = _policy(value, problem) if ftdp else None
    return _hv(problem, policy, speeds=speeds, heights=heights, delay_s=delay_s, tol_m=tol_m, method=method,
               workers=workers, repair=RolloutRepair() if ftdp and search == "full" else None,
               search=NearMissSearch() if ftdp and search == "near-miss" else None)  # fmt: skip


def sweep(
    runs: int = 200,
    value: ValueFile | ValuePolicy | str | os.PathLike | None = None,
    *,
    seed: int = 0,
    config: SweepConfig | None = None,
    problem: Problem | None = None,
    feedback: bool = False,
    replan_rate_hz: float | None = None,
    scheduled: bool = False,
    gains: TrackerGains | None = None,
    rotor_floor: float = 0.60,
    workers: int | None = None,
    scheduler: str | None = None,
    landability: bool = False,
    wind_aware: bool = False,
    out: str | os.PathLike | None = None,
    progress: bool = False,
) -> SweepResult:
    """Seeded Monte-Carlo sweep of landings on the 6-DOF model (``autorot sweep``;
    :func:`autorot.analysis.montecarlo.run_sweep`).

    Each run draws an entry (height, speed, descent, pitch rate, rotor speed), wind and gust, mass and an entry
    delay with frozen controls, then flies the plan with the ADRC tracker, replanning, or under the value
    function's feedback.

    Parameters
    ----------
    runs : int
        Number of runs (ignored when ``config`` is given).
    value : ValueFile, ValuePolicy or path-like, optional
        Default: :func:`load_value`'s (unused with ``scheduled=True``).
    seed : int
        Run i depends only on the seed and i (ignored when ``config`` is given).
    config : SweepConfig, optional
        Every distribution of the sweep (default ``SweepConfig(runs=runs, seed=seed)``).
    problem : Problem, optional
        Default ``Problem()``.
    feedback : bool
        Fly the value function's greedy policy as feedback instead of tracking a plan.
    replan_rate_hz : float, optional
        Replan from the current 6-DOF state at this rate while tracking, Hz.
    scheduled : bool
        Plan with the hand-scheduled 3-DOF law instead of the value function (a baseline).
    gains : TrackerGains, optional
        Tracker gains (default: the packaged set).
    rotor_floor : float
        Rotor-speed floor of the verdict, fraction of nominal (default 0.60).
    workers : int, optional
        Local process-pool size (default: the CPU count; 0: this process).
    scheduler : str, optional
        A dask.distributed scheduler address (needs the ``[dist]`` extra).
    landability : bool
        Also check every run's landability: whether the direct method (CasADi + IPOPT, the ``[direct]`` extra)
        lands the 3-DOF model from the run's entry state with its mass and steady wind
        (:class:`~autorot.analysis.montecarlo.LandabilityCheck`); ``summary()`` then reports ``landable`` and
        ``safe / landable``.
    wind_aware : bool
        Tell the planner each run's steady along-track wind: plan with the packaged value-function family
        (:meth:`autorot.io.ValueFamily.packaged`) blended at it (``value`` must then be None).
    out : path-like, optional
        Write the runs as netCDF (needs xarray, the ``[dist]`` extra).
    progress : bool
        A progress bar on stderr.

    Returns
    -------
    SweepResult
        The draws and outcomes; ``summary()`` (safe rate, Wilson interval, failure causes), ``write(path)``.
    """
    from .analysis import montecarlo as mc
    from .tracking.feedback import FeedbackOptions
    from .tracking.tracker import SafeLandingLimits

    config = mc.SweepConfig(runs=runs, seed=seed) if config is None else config
    if feedback and (replan_rate_hz is not None or scheduled):
        raise ValueError("feedback=True flies the value function itself: no replan_rate_hz, no scheduled planner")
    if landability and importlib.util.find_spec("casadi") is None:  # before any slow work
        raise ImportError("landability=True needs the direct method's CasADi: pip install 'autorot[direct]'")
    limits = SafeLandingLimits(rotor=rotor_floor)
    problem = _problem(problem)
    if wind_aware and (scheduled or value is not None):
        raise ValueError("wind_aware=True plans with the packaged value-function family: no value, not scheduled")
    if wind_aware:
        from .io import ValueFamily

        planner = mc.FTDPPlanner.from_family(ValueFamily.packaged(problem))
    else:
        planner = mc.ScheduledPlanner() if scheduled else mc.FTDPPlanner(problem=problem,
                                                                         value=_policy(value, problem))
    check = mc.LandabilityCheck(problem=problem, rotor_floor=limits.rotor) if landability else None
    flight = mc.ClosedLoopFlight(planner=planner, vehicle=config.vehicle, replan_rate_hz=replan_rate_hz, gains=gains,
                                 limits=limits, feedback=FeedbackOptions() if feedback else None)  # fmt: skip
    with mc.sweep_executor(scheduler, workers) as executor:
        result = mc.run_sweep(config, flight, executor=executor, landability=check, progress=progress)
    if out is not None:
        result.write(out)
    return result

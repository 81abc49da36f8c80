"""Monte-Carlo robustness of the closed loop (plan, then 6-DOF + ADRC tracker) on any ``concurrent.futures`` executor.

One sweep is a :class:`SweepConfig` (the distributions, frozen and hashed) and a *flight*: a picklable callable
``flight(run: RunConfig) -> RunOutcome``. Run ``i`` draws its :class:`RunConfig` from its own generator,
``numpy.random.default_rng([seed, i])``, so it is the same whatever the executor, the number of workers or the
order in which runs finish. The default flight, :class:`ClosedLoopFlight`, does for each run:

1. the 6-DOF S-58 with the run's mass, trimmed in power-on level flight at the run's forward speed *relative to
   the air* and placed at the run's height (lowest wheel), then the scatter: a vertical velocity, a pitch rate
   and a rotor-speed offset;
2. engine failure at t = 0; the controls stay frozen at trim for the entry delay (pilot or automation reaction);
3. the 6-DOF state at the end of the delay mapped to the 3-DOF planning state (:func:`three_dof_state`) and
   handed to the planner (default: the FT-DP greedy plan, :class:`FTDPPlanner`);
4. that trajectory flown by :func:`autorot.tracking.tracker.track` from the same 6-DOF state, to touchdown;
5. the verdict by the tracker's :class:`~autorot.tracking.tracker.SafeLandingLimits` (paper eq 28, roll and
   rotor floor) and the first failed criterion as the cause.

The air moves with a steady horizontal wind and, in some runs, one discrete 1-cosine gust (any direction), both
uniform in space (:class:`WindField`, fed to :meth:`autorot.sim6dof.Simulator.run`). The planner knows nothing of
the wind or the mass change: both are model mismatch for it, disturbances for the tracker.

Results come back as a :class:`SweepResult`: :meth:`~SweepResult.summary` (safe rate with its 95 % Wilson
interval, failure causes counted) and :meth:`~SweepResult.to_dataset` / :meth:`~SweepResult.write` (an xarray
Dataset on the ``run`` dimension, written to netCDF atomically, with the configuration and its hash in the
attributes). xarray and Dask are imported only when used (the ``[dist]`` extra).

Examples
--------
>>> cfg = SweepConfig(runs=3, seed=7)
>>> draw_run(cfg, 2) == draw_run(cfg, 2), draw_run(cfg, 1) == draw_run(cfg, 2)
(True, False)
>>> lo, hi = wilson_interval(8, 10)
>>> round(lo, 4), round(hi, 4)
(0.4902, 0.9433)
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import hashlib
import json
import math
import multiprocessing
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Protocol

import numba
import numpy as np

from .._files import atomic_path
from ..dp.problem import VERDICT_ROTOR_FLOOR, Problem
from ..ft import FunctionTrain
from ..planning import Trajectory
from ..planning.policy import ValuePolicy
from ..planning.repair import RolloutRepair
from ..sim6dof import FrozenControls, HelicopterModel, Mode, Simulator, State, initial_state, trim_level_flight
from ..tracking.feedback import FeedbackOptions, fly_feedback
from ..tracking.replan import Replanner, three_dof_state
from ..tracking.tracker import SafeLandingLimits, TrackerError, TrackerGains, load_gains, track
from ..vehicle import Vehicle, load_vehicle

__all__ = [
    "SWEEP_FORMAT",
    "CAUSES",
    "ClosedLoopFlight",
    "FTDPPlanner",
    "LANDABILITY_STATUS",
    "Landability",
    "LandabilityCheck",
    "LandabilitySummary",
    "RunConfig",
    "RunOutcome",
    "ScheduledPlanner",
    "SerialExecutor",
    "SweepConfig",
    "SweepResult",
    "SweepSummary",
    "WindField",
    "draw_run",
    "gains_digest",
    "load_sweep",
    "run_sweep",
    "sweep_executor",
    "three_dof_state",
    "wilson_interval",
]

SWEEP_FORMAT = "autorot-sweep/1"
Z95 = 1.959963984540054  # two-sided 95 % standard-normal quantile, Phi^-1(0.975)

#: Failure causes, in the order they are checked (the first that applies is the run's cause).
CAUSES = (
    "safe",
    "trim",  # the 6-DOF power-on trim did not converge at the run's speed and mass
    "plan_error",  # the planner refused the state (e.g. outside the value function's box)
    "track_error",  # the tracker refused the trajectory (e.g. initial speed outside its range)
    "nonfinite",  # the simulation blew up
    "no_touchdown",  # still airborne at the end of the run
    "rotor",  # rotor speed fell below the floor during the flight
    "vz",  # touchdown descent rate above the limit
    "vx",  # touchdown forward speed above the limit
    "theta",  # touchdown pitch attitude beyond the limit
    "phi",  # touchdown roll attitude beyond the limit
)


def _check(name: str, value: float, lo: float, hi: float, unit: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not (math.isfinite(value) and lo <= value <= hi)
    ):
        raise ValueError(f"{name} = {value!r} {unit}: must be a number in [{lo:g}, {hi:g}] {unit}")
    return float(value)


def _check_range(name: str, value: tuple[float, float], lo: float, hi: float, unit: str) -> tuple[float, float]:
    if not (isinstance(value, tuple | list) and len(value) == 2):
        raise ValueError(f"{name} = {value!r}: need (low, high) in {unit}")
    a, b = (_check(f"{name}[{i}]", v, lo, hi, unit) for i, v in enumerate(value))
    if a > b:
        raise ValueError(f"{name} = ({a:g}, {b:g}) {unit}: the low end must not exceed the high end")
    return a, b


# ------------------------------------------------------------------------------------------------ configuration
@dataclass(frozen=True, kw_only=True)
class SweepConfig:
    """The distributions of a Monte-Carlo sweep (edge units, each named with its unit).

    Entry: power-on level flight at ``speed_mps`` (normal, s.d. ``speed_sd_mps``, relative to the air) and
    ``height_m`` (normal, s.d. ``height_sd_m``; lowest wheel), plus a vertical velocity (normal, s.d.
    ``vz_sd_mps``, down positive), a pitch rate (normal, s.d. ``q_sd_degps``) and a rotor-speed offset (normal,
    s.d. ``rotor_sd_pct`` of Omega_0). Wind: horizontal, speed uniform in [0, ``wind_max_mps``], direction
    uniform. Gust: with probability ``gust_probability`` one 1-cosine gust, direction uniform on the sphere, peak
    uniform in [0, ``gust_max_mps``], start uniform in ``gust_start_s`` (time after the engine failure) and
    duration uniform in ``gust_duration_s``. Mass: uniform within +-``mass_pct`` % of the vehicle's. Entry delay
    with frozen controls: uniform in ``delay_s``. The defaults centre on the paper's 6-DOF case (eq 30: 55 m,
    20 m/s).
    """

    runs: int = 200
    seed: int = 0
    vehicle: str = "s58"
    height_m: float = 55.0
    height_sd_m: float = 5.0
    speed_mps: float = 20.0
    speed_sd_mps: float = 2.0
    vz_sd_mps: float = 0.5
    q_sd_degps: float = 1.0
    rotor_sd_pct: float = 1.0
    wind_max_mps: float = 5.0
    gust_probability: float = 0.5
    gust_max_mps: float = 5.0
    gust_start_s: tuple[float, float] = (0.0, 8.0)
    gust_duration_s: tuple[float, float] = (1.0, 4.0)
    mass_pct: float = 10.0
    delay_s: tuple[float, float] = (0.0, 1.5)
    extra_time_s: float = 5.0

    def __post_init__(self) -> None:
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or not 1 <= self.runs <= 1_000_000:
            raise ValueError(f"runs = {self.runs!r}: must be an integer in [1, 1000000]")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**63:
            raise ValueError(f"seed = {self.seed!r}: must be an integer in [0, 2**63)")
        if not isinstance(self.vehicle, str) or not self.vehicle:
            raise ValueError(f"vehicle = {self.vehicle!r}: need a vehicle name or TOML file")
        put = object.__setattr__
        for name, lo, hi, unit in (("height_m", 2.0, 1000.0, "m"), ("height_sd_m", 0.0, 100.0, "m"),
                                   ("speed_mps", 0.0, 60.0, "m/s"), ("speed_sd_mps", 0.0, 20.0, "m/s"),
                                   ("vz_sd_mps", 0.0, 10.0, "m/s"), ("q_sd_degps", 0.0, 30.0, "deg/s"),
                                   ("rotor_sd_pct", 0.0, 10.0, "%"), ("wind_max_mps", 0.0, 30.0, "m/s"),
                                   ("gust_probability", 0.0, 1.0, ""), ("gust_max_mps", 0.0, 30.0, "m/s"),
                                   ("mass_pct", 0.0, 50.0, "%"), ("extra_time_s", 0.0, 30.0, "s")):  # fmt: skip
            put(self, name, _check(name, getattr(self, name), lo, hi, unit))
        put(self, "gust_start_s", _check_range("gust_start_s", self.gust_start_s, 0.0, 600.0, "s"))
        put(self, "gust_duration_s", _check_range("gust_duration_s", self.gust_duration_s, 1e-3, 600.0, "s"))
        put(self, "delay_s", _check_range("delay_s", self.delay_s, 0.0, 10.0, "s"))

    def to_dict(self) -> dict[str, Any]:
        return {f.name: list(v) if isinstance(v := getattr(self, f.name), tuple) else v for f in fields(self)}

    @property
    def digest(self) -> str:
        """SHA-256 of the format tag and every field (floats as exact hex): run i's draw depends on nothing else."""
        items = {"format": SWEEP_FORMAT}
        for k, v in self.to_dict().items():
            items[k] = [x.hex() for x in v] if isinstance(v, list) else v.hex() if isinstance(v, float) else v
        return hashlib.sha256(json.dumps(items, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True, kw_only=True)
class WindField:
    """Uniform wind in earth axes (north, east, down), m/s: steady part plus one 1-cosine gust.

    ``w(t) = steady + gust (1 - cos(2 pi (t - gust_start) / gust_duration)) / 2`` for
    ``gust_start <= t <= gust_start + gust_duration`` (t: s after the engine failure), ``steady`` otherwise;
    ``gust`` is the peak increment.

    Examples
    --------
    >>> w = WindField(steady=(2.0, 0.0, 0.0), gust=(0.0, 0.0, -4.0), gust_start=1.0, gust_duration=2.0)
    >>> [float(v) for v in w(2.0)], [float(v) for v in w(0.5)]
    ([2.0, 0.0, -4.0], [2.0, 0.0, 0.0])
    """

    steady: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_start: float = 0.0
    gust_duration: float = 1.0
    time_offset: float = 0.0  # s: w is evaluated at t + time_offset (a run that starts after the failure)

    def __post_init__(self) -> None:
        for name in ("steady", "gust"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} = {getattr(self, name)!r}: need 3 finite velocities (north, east, down) m/s")
        if not (math.isfinite(self.gust_duration) and self.gust_duration > 0.0):
            raise ValueError(f"gust_duration = {self.gust_duration!r} s: must be positive")

    def shifted(self, dt: float) -> WindField:
        """The same field seen by a run that starts ``dt`` s later."""
        return dataclasses.replace(self, time_offset=self.time_offset + dt)

    def __call__(self, t: float) -> np.ndarray:
        s = (t + self.time_offset - self.gust_start) / self.gust_duration
        shape = 0.5 * (1.0 - math.cos(2.0 * math.pi * s)) if 0.0 <= s <= 1.0 else 0.0
        return np.asarray(self.steady, dtype=float) + shape * np.asarray(self.gust, dtype=float)


@dataclass(frozen=True, kw_only=True)
class RunConfig:
    """One run's draw (SI units, rad): the entry state, the air, the mass factor and the entry delay."""

    index: int
    height: float  # m, lowest wheel above the ground at the engine failure
    speed: float  # m/s, trim airspeed (forward)
    vz: float  # m/s, added earth vertical velocity (down positive)
    q: float  # rad/s, added pitch rate
    rotor_fraction: float  # Omega / Omega_0 at the failure
    wind: WindField
    mass_factor: float  # m / m_vehicle
    delay: float  # s, frozen controls after the failure

    def columns(self) -> dict[str, float]:
        """Edge-unit scalars for the results table (the names carry the units)."""
        return {
            "height_m": self.height, "speed_mps": self.speed, "vz0_mps": self.vz, "q0_degps": math.degrees(self.q),
            "rotor0_pct": 100.0 * self.rotor_fraction, "wind_north_mps": self.wind.steady[0],
            "wind_east_mps": self.wind.steady[1], "gust_north_mps": self.wind.gust[0],
            "gust_east_mps": self.wind.gust[1], "gust_down_mps": self.wind.gust[2],
            "gust_start_s": self.wind.gust_start, "gust_duration_s": self.wind.gust_duration,
            "mass_pct": 100.0 * (self.mass_factor - 1.0), "delay_s": self.delay,
        }  # fmt: skip


def draw_run(config: SweepConfig, index: int) -> RunConfig:
    """Run ``index``'s configuration, from its own generator ``default_rng([config.seed, index])``.

    The draws are taken in a fixed order from a generator seeded by (seed, index) alone, so run ``index`` is the
    same in any executor, with any number of workers, and whether or not the other runs are made.
    """
    if isinstance(index, bool) or not isinstance(index, int | np.integer) or not 0 <= index < config.runs:
        raise ValueError(f"run index {index!r}: must be an integer in [0, {config.runs})")
    rng = np.random.default_rng([config.seed, int(index)])
    height = config.height_m + config.height_sd_m * rng.standard_normal()
    speed = config.speed_mps + config.speed_sd_mps * rng.standard_normal()
    vz = config.vz_sd_mps * rng.standard_normal()
    q = math.radians(config.q_sd_degps) * rng.standard_normal()
    rotor = 1.0 + 0.01 * config.rotor_sd_pct * rng.standard_normal()
    wind_speed = config.wind_max_mps * rng.random()
    wind_dir = 2.0 * math.pi * rng.random()
    has_gust = rng.random() < config.gust_probability
    gust_dir = rng.standard_normal(3)
    gust_dir /= max(float(np.linalg.norm(gust_dir)), 1e-300)
    gust_peak = config.gust_max_mps * rng.random()  # always drawn: the draw order never depends on values
    gust_peak = gust_peak if has_gust else 0.0
    gust_start = rng.uniform(*config.gust_start_s)
    gust_duration = rng.uniform(*config.gust_duration_s)
    mass = 1.0 + 0.01 * config.mass_pct * rng.uniform(-1.0, 1.0)
    delay = rng.uniform(*config.delay_s)
    wind = WindField(steady=(wind_speed * math.cos(wind_dir), wind_speed * math.sin(wind_dir), 0.0),
                     gust=tuple(float(g) for g in gust_peak * gust_dir), gust_start=float(gust_start),
                     gust_duration=float(gust_duration))  # fmt: skip
    return RunConfig(index=int(index), height=max(float(height), 1.0), speed=min(max(float(speed), 0.0), 60.0),
                     vz=float(vz), q=float(q), rotor_fraction=float(rotor), wind=wind, mass_factor=float(mass),
                     delay=float(delay))  # fmt: skip


# ------------------------------------------------------------------------------------------------ outcome
@dataclass(frozen=True, kw_only=True)
class RunOutcome:
    """What one closed-loop run gave (SI, rad). Touchdown fields are NaN when there was none."""

    index: int
    landed_safely: bool
    cause: str  # one of CAUSES
    message: str = ""
    touchdown_t: float = math.nan  # s after the engine failure
    vxb: float = math.nan  # m/s, body forward velocity (ground-relative)
    vyb: float = math.nan  # m/s
    vz: float = math.nan  # m/s, descent rate (down positive)
    phi: float = math.nan  # rad
    theta: float = math.nan  # rad
    rotor_fraction: float = math.nan  # Omega / Omega_0 at touchdown
    min_rotor_fraction: float = math.nan  # over the whole flight
    plan_termination: str = ""  # the planned trajectory's termination ("touchdown", "left_box", ...)
    plan_time: float = math.nan  # s, wall time of the planner
    rms_height_error: float = math.nan  # m, tracking RMS before the slow-landing reset
    replans: int = 0  # plans adopted in flight (ClosedLoopFlight.replan_rate_hz)
    # the 3-DOF state handed to the planner at the end of the entry delay (z m, v_x m/s, v_z m/s, theta rad,
    # q rad/s, Omega rad/s; ground-relative, x along the track); empty when the flight ended before it
    entry_state: tuple[float, ...] = ()
    wall_time: float = math.nan  # s, wall time of the whole run (not reproducible; everything else is)

    def __post_init__(self) -> None:
        if self.cause not in CAUSES:
            raise ValueError(f"cause = {self.cause!r}: expected one of {', '.join(CAUSES)}")
        if len(self.entry_state) not in (0, 6):
            raise ValueError(f"entry_state has {len(self.entry_state)} entries: expected 6 (or none)")

    def columns(self) -> dict[str, Any]:
        return {**self._flight_columns(), **entry_columns(self.entry_state)}

    def _flight_columns(self) -> dict[str, Any]:
        return {
            "landed_safely": bool(self.landed_safely), "cause": self.cause, "message": self.message,
            "touchdown_t_s": self.touchdown_t, "touchdown_vxb_mps": self.vxb, "touchdown_vyb_mps": self.vyb,
            "touchdown_vz_mps": self.vz, "touchdown_phi_deg": math.degrees(self.phi),
            "touchdown_theta_deg": math.degrees(self.theta), "touchdown_rotor_pct": 100.0 * self.rotor_fraction,
            "min_rotor_pct": 100.0 * self.min_rotor_fraction, "plan_termination": self.plan_termination,
            "plan_time_s": self.plan_time, "rms_height_error_m": self.rms_height_error, "replans": self.replans,
            "wall_time_s": self.wall_time,
        }  # fmt: skip


def entry_columns(x: tuple[float, ...]) -> dict[str, float]:
    """The entry state's table columns in edge units (NaN when there is none)."""
    x = tuple(x) if len(x) == 6 else (math.nan,) * 6
    return {"entry_height_m": -x[0], "entry_vx_mps": x[1], "entry_vz_mps": x[2], "entry_theta_deg": math.degrees(x[3]),
            "entry_q_degps": math.degrees(x[4]), "entry_rotor_rpm": x[5] * 30.0 / math.pi}  # fmt: skip


def classify(limits: SafeLandingLimits, td, min_rotor: float) -> str:
    """The first failed criterion of ``limits`` for touchdown ``td`` (or "safe"), in the order of :data:`CAUSES`."""
    if td is None:
        return "no_touchdown"
    for cause, failed in (("rotor", min_rotor < limits.rotor), ("vz", td.vz > limits.vz),
                          ("vx", abs(td.vxb) > limits.vx), ("theta", abs(td.theta) > limits.theta),
                          ("phi", abs(td.phi) > limits.phi)):  # fmt: skip
        if failed:
            return cause
    return "safe"


def gains_digest(gains: TrackerGains | None) -> str:
    """SHA-256 (hex) of a tracker gain set's values (None: the packaged set's), for the results' attributes."""
    values = asdict(load_gains() if gains is None else gains)
    return hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()


# ------------------------------------------------------------------------------------------------ planners
class Planner(Protocol):
    """``planner(x) -> Trajectory`` from a 3-DOF SI state (z, v_x, v_z, theta, q, Omega); picklable."""

    def __call__(self, x: np.ndarray) -> Trajectory: ...


class ValueFamilyLike(Protocol):
    """What :class:`FTDPPlanner` reads of a value family (:class:`autorot.io.ValueFamily`, one layer up)."""

    winds: tuple[float, ...]
    mass_factors: tuple[float, ...]
    members: dict

    def problem(self, wind_x: float = 0.0, mass_factor: float = 1.0) -> Problem: ...

    def policy(self, wind_x: float = 0.0, mass_factor: float = 1.0) -> ValuePolicy: ...


@dataclass(frozen=True, kw_only=True)
class FTDPPlanner:
    """The FT-DP plan (:func:`autorot.planning.planner.plan`) from ``value`` on ``problem``, with the
    planner's rollout repair of a greedy plan that does not land (``repair``; None: the greedy plan alone).

    With a ``family`` (:class:`autorot.io.ValueFamily`) each run is planned with the family's value and problem
    at the run's steady along-track wind (``wind.steady[0]``, the flight is northwards) and, when the family
    holds more than one mass, its mass (:meth:`for_run`): what the planner is told of the air and the load (the
    gust it is not). A run outside the family's winds or masses is a plan error naming them.
    """

    problem: Problem
    value: FunctionTrain | ValuePolicy
    repair: RolloutRepair | None = RolloutRepair()  # noqa: RUF009 (frozen)
    family: ValueFamilyLike | None = None

    @classmethod
    def from_family(cls, family: ValueFamilyLike, repair: RolloutRepair | None = RolloutRepair()) -> FTDPPlanner:  # noqa: B008
        """The planner of ``family``: each run at its own wind (and mass); its own problem and value are the
        family's at still air and the first mass (what :meth:`describe` and a run without a family use)."""
        mass = family.mass_factors[0]
        return cls(problem=family.problem(0.0, mass), value=family.policy(0.0, mass), repair=repair, family=family)

    def for_run(self, run: RunConfig) -> FTDPPlanner:
        """This planner for ``run``: itself, or with a family the family's at the run's wind (and mass)."""
        if self.family is None:
            return self
        wind = float(run.wind.steady[0])
        mass = float(run.mass_factor) if len(self.family.mass_factors) > 1 else self.family.mass_factors[0]
        return replace(self, problem=self.family.problem(wind, mass), value=self.family.policy(wind, mass),
                       family=None)  # fmt: skip

    def __call__(self, x: np.ndarray) -> Trajectory:
        from ..planning.planner import plan

        return plan(x, self.problem, self.value, repair_with=self.repair).trajectory

    @property
    def height(self) -> str:
        """What the planned z is the height of: the problem model's ``touchdown`` ("reference" or "wheel")."""
        return self.problem.model.options.touchdown

    def greedy(self) -> FTDPPlanner:
        """This planner without the repair: the in-flight replanner's (a repair takes ~0.6 s, a greedy plan
        ~60 ms, README planner speed; a 10 Hz loop has 100 ms)."""
        return replace(self, repair=None)

    def describe(self) -> dict[str, Any]:
        h = hashlib.sha256()
        v = self.value.value if isinstance(self.value, ValuePolicy) else self.value
        trains = [getattr(v, "train", v)]  # a TransformedValue holds its train
        if self.family is not None:
            trains = [self.family.members[k].value for k in sorted(self.family.members)]
        for train in trains:
            for a in train.to_arrays().values():
                h.update(np.ascontiguousarray(a).tobytes())
        family = None if self.family is None else {"winds_mps": list(self.family.winds),
                                                   "mass_factors": list(self.family.mass_factors)}  # fmt: skip
        return {
            "planner": "ftdp",
            "problem_digest": self.problem.digest,
            "value_sha256": h.hexdigest(),
            "repair": None if self.repair is None else asdict(self.repair),
            **({} if family is None else {"value_family": json.dumps(family)}),
        }


@dataclass(frozen=True, kw_only=True)
class ScheduledPlanner:
    """The hand-scheduled 3-DOF autorotation law (:func:`autorot.tracking.scheduled_autorotation`): a baseline."""

    def __call__(self, x: np.ndarray) -> Trajectory:
        from ..tracking.tracker import scheduled_autorotation

        return scheduled_autorotation(np.asarray(x, dtype=float))

    height = "reference"  # the scheduled law plans the reference point's height

    def describe(self) -> dict[str, Any]:
        return {"planner": "scheduled"}


# ------------------------------------------------------------------------------------------------ the flight
@dataclass(frozen=True, kw_only=True)
class ClosedLoopFlight:
    """Plan-then-track flight of one :class:`RunConfig` on the 6-DOF model (module docstring, steps 1-5).

    Parameters
    ----------
    planner : callable
        ``planner(x3) -> Trajectory`` (picklable: it travels to the workers).
    vehicle : str
        Vehicle name or TOML file.
    extra_time_s : float
        Flight allowed past the trajectory's end, s.
    limits : SafeLandingLimits
        Touchdown criteria (shared with the tracker).
    replan_rate_hz : float or None
        Replan with ``planner`` from the current 6-DOF state at this rate while tracking
        (:mod:`autorot.tracking.replan`); None flies the first plan open loop.
    gains : TrackerGains or None
        The tracker's gain set (None: the packaged one); its digest goes into the results' attributes.
    feedback : FeedbackOptions or None
        Fly the planner's value function as feedback instead of tracking a plan (:mod:`autorot.tracking.feedback`:
        replanning every 0.05 s, the first step of each plan flown); needs an :class:`FTDPPlanner`, excludes
        ``replan_rate_hz``. None: plan, then track.
    """

    planner: Callable[[np.ndarray], Trajectory]
    vehicle: str = "s58"
    extra_time_s: float = 5.0
    limits: SafeLandingLimits = field(default_factory=SafeLandingLimits)
    replan_rate_hz: float | None = None
    gains: TrackerGains | None = None
    feedback: FeedbackOptions | None = None

    def __post_init__(self) -> None:
        if self.feedback is not None:
            if not isinstance(self.feedback, FeedbackOptions):
                raise ValueError(f"feedback must be a FeedbackOptions or None, got {type(self.feedback).__name__}")
            if not isinstance(self.planner, FTDPPlanner):
                raise ValueError("feedback flight needs an FTDPPlanner (a value function), got "
                                 f"{type(self.planner).__name__}")  # fmt: skip
            if self.replan_rate_hz is not None:
                raise ValueError("feedback flight replans every policy period; leave replan_rate_hz None")
            if not isinstance(self.planner.value, ValuePolicy):  # a bare train would be read without its scheme
                raise ValueError("feedback flight needs the planner's value as a ValuePolicy (ValueFile.policy("
                                 "problem) carries the scheme it was solved with), got "
                                 f"{type(self.planner.value).__name__}")  # fmt: skip

    def describe(self) -> dict[str, Any]:
        d = getattr(self.planner, "describe", None)
        kind = "closed_loop_6dof_adrc" if self.feedback is None else "closed_loop_6dof_policy_feedback"
        extra = {} if self.feedback is None else {"feedback_" + k: v for k, v in asdict(self.feedback).items()}
        return {"flight": kind, "vehicle": self.vehicle, "extra_time_s": self.extra_time_s,
                "replan_rate_hz": self.replan_rate_hz, "tracker_gains": gains_digest(self.gains), **extra,
                **(d() if callable(d) else {"planner": repr(self.planner)})}  # fmt: skip

    def __call__(self, run: RunConfig) -> RunOutcome:
        if isinstance(self.planner, FTDPPlanner) and self.planner.family is not None:
            try:
                flight = replace(self, planner=self.planner.for_run(run))
            except ValueError as exc:  # the run's wind or mass is outside the family
                return RunOutcome(index=run.index, landed_safely=False, cause="plan_error",
                                  message=str(exc).split("\n")[0], wall_time=0.0)  # fmt: skip
            return flight._fly(run)
        return self._fly(run)

    def _fly(self, run: RunConfig) -> RunOutcome:
        from ..model.trim import TrimError

        t_start = time.perf_counter()
        base = load_vehicle(self.vehicle)
        vehicle: Vehicle = dataclasses.replace(base, mass=base.mass * run.mass_factor)
        model = HelicopterModel.from_vehicle(vehicle)
        trim = trim_level_flight(model, run.speed)
        if not trim.converged:
            return RunOutcome(index=run.index, landed_safely=False, cause="trim", message=trim.status.value,
                              wall_time=time.perf_counter() - t_start)  # fmt: skip
        # trimmed relative to the air: the inertial velocity is the air-relative one plus the wind at t = 0
        x = initial_state(model, trim, run.height, run.rotor_fraction,
                          earth_velocity=run.wind(0.0) + np.array([0.0, 0.0, run.vz]))  # fmt: skip
        x[State.Q] += run.q
        min_rotor = math.inf
        if run.delay > 0.0:
            sim = Simulator(model)
            hist = sim.run(x, FrozenControls(u=tuple(float(v) for v in trim.controls)), run.delay,
                           u0=trim.controls, mode=Mode.ENGINE_OFF, wind=run.wind)  # fmt: skip
            min_rotor = float(np.min(hist.rotor_fraction))
            if hist.touchdown is not None or not np.all(np.isfinite(hist.x[-1])):
                td = hist.touchdown
                cause = classify(self.limits, td, min_rotor) if td is not None else "nonfinite"
                return self._outcome(run, cause, td, min_rotor, "during the entry delay", t_start, 0.0)
            x = hist.x[-1].copy()
        if self.feedback is not None:
            return self._fly_feedback(run, vehicle, model, trim, x, min_rotor, t_start)
        x3 = three_dof_state(x, model, self.planner.height)
        entry = tuple(float(v) for v in x3)
        t_plan = time.perf_counter()
        try:
            trajectory = self.planner(x3)
        except (ValueError, TrimError) as exc:
            return RunOutcome(index=run.index, landed_safely=False, cause="plan_error", message=str(exc).split("\n")[0],
                              min_rotor_fraction=min_rotor, entry_state=entry,
                              wall_time=time.perf_counter() - t_start)  # fmt: skip
        plan_time = time.perf_counter() - t_plan
        replanner = None
        if self.replan_rate_hz is not None:
            greedy = self.planner.greedy() if isinstance(self.planner, FTDPPlanner) else self.planner
            replanner = Replanner(greedy, model, self.replan_rate_hz, height=self.planner.height)
        try:
            res = track(trajectory, vehicle, gains=self.gains, model=model, trim=trim, x0=x,
                        wind=run.wind.shifted(run.delay), extra_time_s=self.extra_time_s, safe=self.limits,
                        replanner=replanner)  # fmt: skip
        except TrackerError as exc:
            return RunOutcome(index=run.index, landed_safely=False, cause="track_error", message=str(exc),
                              min_rotor_fraction=min_rotor, entry_state=entry,
                              plan_termination=trajectory.termination.value,
                              plan_time=plan_time, wall_time=time.perf_counter() - t_start)  # fmt: skip
        min_rotor, cause = self._verdict(res.history, min_rotor)
        return self._outcome(run, cause, res.touchdown, min_rotor, res.history.status.value, t_start, run.delay,
                             entry_state=entry,
                             plan_termination=trajectory.termination.value, plan_time=plan_time,
                             rms_height_error=res.rms_tracking_error["height_m"],
                             replans=0 if res.replan is None else len(res.replan.adopted_t))  # fmt: skip

    def _fly_feedback(self, run: RunConfig, vehicle: Vehicle, model: HelicopterModel, trim, x: np.ndarray,
                      min_rotor: float, t_start: float) -> RunOutcome:  # fmt: skip
        """Step 3-4 with the value function as feedback (:func:`autorot.tracking.feedback.fly_feedback`)."""
        planner = self.planner
        assert isinstance(planner, FTDPPlanner)  # __post_init__
        policy = planner.value  # a ValuePolicy (__post_init__)
        # as long as the plan-then-track flight may fly: the planner's 40 s limit and the extra time
        res = fly_feedback(
            policy,
            vehicle,
            gains=self.gains,
            options=self.feedback,
            safe=self.limits,
            model=model,
            trim=trim,
            x0=x,
            wind=run.wind.shifted(run.delay),
            duration_s=40.0 + self.extra_time_s,
        )
        min_rotor, cause = self._verdict(res.history, min_rotor)
        return self._outcome(
            run,
            cause,
            res.touchdown,
            min_rotor,
            res.history.status.value,
            t_start,
            run.delay,
            entry_state=tuple(float(v) for v in three_dof_state(x, model, self.planner.height)),
            plan_time=res.policy_time_s / max(res.policy_calls, 1),
            replans=res.policy_calls,
        )

    def _verdict(self, history, min_rotor: float) -> tuple[float, str]:
        """The flight's lowest rotor speed (with the entry delay's ``min_rotor``) and its cause (:func:`classify`)."""
        min_rotor = min(min_rotor, float(np.min(history.rotor_fraction)))
        if history.touchdown is None and history.status.name == "NONFINITE":
            return min_rotor, "nonfinite"
        return min_rotor, classify(self.limits, history.touchdown, min_rotor)

    @staticmethod
    def _outcome(run: RunConfig, cause: str, td, min_rotor: float, message: str, t_start: float, t_offset: float,
                 **extra: Any) -> RunOutcome:  # fmt: skip
        kw: dict[str, Any] = {}
        if td is not None:
            kw = {"touchdown_t": td.t + t_offset, "vxb": td.vxb, "vyb": td.vyb, "vz": td.vz, "phi": td.phi,
                  "theta": td.theta, "rotor_fraction": td.rotor_fraction}  # fmt: skip
        wall = time.perf_counter() - t_start
        return RunOutcome(index=run.index, landed_safely=cause == "safe", cause=cause, message=message,
                          min_rotor_fraction=min_rotor, wall_time=wall, **kw, **extra)  # fmt: skip


# ------------------------------------------------------------------------------------------------ landability
#: Outcomes of a landability check: a certified landing, or why there is none.
LANDABILITY_STATUS = (
    "landable",  # the direct method's landing, re-simulated on the 3-DOF model, is safe with the rotor floor kept
    "unsafe",  # the optimiser converged, but the re-simulated landing breaks a limit or the rotor floor
    "not_converged",  # no initial guess converged
    "outside",  # the entry state (or the draw's wind) is outside what the direct method accepts
    "no_entry",  # the flight ended before the planner took over (trim failed, touched down or blew up)
)


@dataclass(frozen=True, kw_only=True)
class Landability:
    """Whether a safe landing exists from one run's entry state (:class:`LandabilityCheck`); SI, rad.

    Touchdown fields are those of the certificate's re-simulation on the 3-DOF model (NaN when there is none).
    """

    index: int
    landable: bool
    status: str  # one of LANDABILITY_STATUS
    message: str = ""
    entry_state: tuple[float, ...] = ()  # the 3-DOF state it was judged from (RunOutcome.entry_state)
    wind_along: float = math.nan  # m/s, steady wind along the track the 3-DOF model flew in (tailwind positive)
    mass: float = math.nan  # kg
    touchdown_t: float = math.nan  # s after the entry
    vx: float = math.nan  # m/s, ground-relative
    vz: float = math.nan  # m/s, down positive
    theta: float = math.nan  # rad
    q: float = math.nan  # rad/s
    min_rotor_fraction: float = math.nan  # over the re-simulated landing
    guesses: int = 0  # initial guesses tried
    solve_time: float = math.nan  # s, wall time of the direct solve (not reproducible)

    def __post_init__(self) -> None:
        if self.status not in LANDABILITY_STATUS:
            raise ValueError(f"status = {self.status!r}: expected one of {', '.join(LANDABILITY_STATUS)}")
        if self.landable != (self.status == "landable"):
            raise ValueError(f"landable = {self.landable} with status {self.status!r}")

    def columns(self) -> dict[str, Any]:
        return {
            "landable": bool(self.landable), "landability_status": self.status, "landability_message": self.message,
            "landability_wind_along_mps": self.wind_along, "landability_mass_kg": self.mass,
            "landable_touchdown_t_s": self.touchdown_t, "landable_touchdown_vx_mps": self.vx,
            "landable_touchdown_vz_mps": self.vz, "landable_touchdown_theta_deg": math.degrees(self.theta),
            "landable_touchdown_q_degps": math.degrees(self.q),
            "landable_min_rotor_pct": 100.0 * self.min_rotor_fraction, "landability_guesses": self.guesses,
            "landability_solve_time_s": self.solve_time,
        }  # fmt: skip


# one built direct solver per process and setting (building one takes seconds; a solve ~1-5 s)
_DIRECT_SOLVERS: dict[tuple, Any] = {}


@dataclass(frozen=True, kw_only=True)
class LandabilityCheck:
    """Whether a safe landing exists from a run's entry state: a bound on what any planner can land.

    For the 3-DOF state the planner was handed (:attr:`RunOutcome.entry_state`, at the end of the entry delay),
    the direct method (:class:`autorot.baselines.direct.DirectSolver`, CasADi + IPOPT) plans a landing on the
    3-DOF model with the run's mass and the run's steady wind projected on the track (``wind.steady[0]``: the
    flight is northwards, tailwind positive); its controls are re-simulated open loop on that model and the
    touchdown is judged ground-relative against the problem's limits (eqs 21, 28: v_z <= 2 m/s, |v_x| <= 3
    m/s, |theta| <= 12 deg, |q| <= 10 deg/s) with the rotor never below ``rotor_floor``. The direct method's
    path bounds are its defaults (|theta| <= 30 deg, |q| <= 0.5 rad/s, 20 deg/s control rates) except the
    descent rate, bounded by the problem's box only (an entry may be climbing), and the rotor speed, kept above
    ``rotor_floor + rotor_margin``. One solver is built per process and reused: the mass and the wind are its
    parameters.

    What the 3-DOF model does not see: the cross wind (``wind.steady[1]``), the gust, the roll and yaw axes
    and the 6-DOF rotor's blade stall. The entry delay is in the state (the 6-DOF flew it). "Landable" is
    a lower bound on what can be landed (the optimiser is local: "not_converged" proves nothing), and
    it is the 3-DOF model's word, not the 6-DOF's.

    Parameters
    ----------
    problem : Problem
        The planning problem (its model's vehicle, limits and box; the mass and wind are the run's).
    rotor_floor : float
        Lowest rotor speed allowed over the landing, fraction of Omega_0 (the sweep verdict's).
    rotor_margin : float
        The direct method's path bound is ``rotor_floor + rotor_margin`` (its nodes keep the bound; the
        re-simulation between them may dip by up to ~1 %).
    intervals, max_iterations, max_guesses : int
        The direct method's shooting intervals, IPOPT iteration limit per guess and guesses tried.
    """

    problem: Problem = field(default_factory=Problem)
    rotor_floor: float = VERDICT_ROTOR_FLOOR
    rotor_margin: float = 0.01
    intervals: int = 40
    max_iterations: int = 1000
    max_guesses: int = 4

    def __post_init__(self) -> None:
        if not isinstance(self.problem, Problem):
            raise ValueError(f"problem = {self.problem!r}: expected an autorot.dp.Problem")
        put = object.__setattr__
        put(self, "rotor_floor", _check("rotor_floor", self.rotor_floor, 1e-3, 1.0, "x Omega0"))
        put(self, "rotor_margin", _check("rotor_margin", self.rotor_margin, 0.0, 0.2, "x Omega0"))
        for name, lo, hi in (("intervals", 4, 2000), ("max_iterations", 1, 100000), ("max_guesses", 1, 5)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ValueError(f"{name} = {v!r}: must be an integer in [{lo}, {hi}]")

    def describe(self) -> dict[str, Any]:
        return {"method": "direct (CasADi/IPOPT) on the 3-DOF model, certified by re-simulation",
                "problem_digest": self.problem.digest, "rotor_floor": self.rotor_floor,
                "rotor_margin": self.rotor_margin, "intervals": self.intervals,
                "max_iterations": self.max_iterations, "max_guesses": self.max_guesses}  # fmt: skip

    def solver(self):
        """This process's :class:`~autorot.baselines.direct.DirectSolver` for the setting (built on first use)."""
        from ..baselines.direct import DirectOptions, DirectSolver

        key = (self.problem.digest, self.rotor_floor, self.rotor_margin, self.intervals, self.max_iterations,
               self.max_guesses)  # fmt: skip
        if key not in _DIRECT_SOLVERS:
            # the descent rate bounded only by the problem's box: an entry may climb (v_z < 0) after the scatter
            vz_lo, vz_hi = self.problem.vz_range
            options = DirectOptions(intervals=self.intervals, max_iterations=self.max_iterations,
                                    max_guesses=self.max_guesses, descent_rate_min=vz_lo, descent_rate_max=vz_hi,
                                    rotor_speed_min=min(self.rotor_floor + self.rotor_margin, 1.0))  # fmt: skip
            # the physics' floor, not the planning box's reserve above it (Problem.flight_box)
            lo, hi = self.problem.rotor_speed_range
            problem = replace(self.problem, rotor_speed_range=(min(lo, self.rotor_floor), hi))
            _DIRECT_SOLVERS[key] = DirectSolver(problem, options, mass_and_wind=True)
        return _DIRECT_SOLVERS[key]

    def model_for(self, run: RunConfig):
        """The 3-DOF model of ``run``: the problem's, with the run's mass and along-track steady wind."""
        from ..model import ModelParams

        m = self.problem.model
        return ModelParams(vehicle=replace(m.vehicle, mass=m.vehicle.mass * run.mass_factor), options=m.options,
                           wind_x=float(run.wind.steady[0]))  # fmt: skip

    def __call__(self, run: RunConfig, outcome: RunOutcome) -> Landability:
        """The landability of ``run`` from the entry state its flight recorded in ``outcome``."""
        entry = tuple(outcome.entry_state)
        mass = self.problem.model.vehicle.mass * run.mass_factor
        base = {"index": run.index, "entry_state": entry, "wind_along": float(run.wind.steady[0]), "mass": mass}
        if len(entry) != 6:
            return Landability(landable=False, status="no_entry", message=f"the flight ended before the planner "
                               f"took over ({outcome.cause}: {outcome.message})", **base)  # fmt: skip
        t0 = time.perf_counter()
        try:
            model = self.model_for(run)
            solver = self.solver()
            x0 = solver.check_initial_state(np.array(entry))
        except ValueError as exc:
            return Landability(landable=False, status="outside", message=str(exc).split("\n")[0], **base)
        res = solver.solve(x0, model=model)
        cert = res.certificate
        floor_kept = cert.min_rotor_speed >= self.rotor_floor
        if res.landed_safely and floor_kept:
            status = "landable"
        elif res.status.value == "not_converged":
            status = "not_converged"
        else:
            status = "unsafe"
        message = res.status.message
        if res.landed_safely and not floor_kept:
            message = (f"the re-simulated touchdown is inside the limits, but the rotor fell to "
                       f"{100 * cert.min_rotor_speed:.1f} % (floor {100 * self.rotor_floor:g} %)")  # fmt: skip
        td = cert.touchdown
        kw: dict[str, Any] = {}
        if td is not None:
            kw = {"touchdown_t": float(cert.trajectory.t[-1]), "vx": float(td[1]), "vz": float(td[2]),
                  "theta": float(td[3]), "q": float(td[4])}  # fmt: skip
        return Landability(landable=status == "landable", status=status, message=message,
                           min_rotor_fraction=cert.min_rotor_speed, guesses=res.guesses_needed,
                           solve_time=time.perf_counter() - t0, **base, **kw)  # fmt: skip


# ------------------------------------------------------------------------------------------------ executors
class SerialExecutor(cf.Executor):
    """A ``concurrent.futures.Executor`` that runs each call in this process as it is submitted."""

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:  # type: ignore[override]
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the caller through the future, as a pool would
            fut.set_exception(exc)
        return fut


@contextlib.contextmanager
def sweep_executor(scheduler: str | None = None, workers: int | None = None) -> Iterator[cf.Executor]:
    """The executor of a sweep: a Dask cluster at ``scheduler``, else a local process pool of ``workers``.

    ``scheduler``: a dask.distributed scheduler address (``tcp://host:8786``); the executor is
    ``distributed.Client(scheduler).get_executor()`` and the client is closed on exit. ``workers``: process-pool
    size (default: the CPU count); ``0`` runs in this process (:class:`SerialExecutor`).
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise ValueError(f"workers = {workers!r}: must be an integer >= 0 (0: run in this process)")
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover - depends on the installation
            raise ImportError("a Dask scheduler needs dask.distributed: pip install 'autorot[dist]'") from None
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(f"scheduler {scheduler!r}: cannot connect ({type(exc).__name__}: {exc})") from None
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    if workers == 0:
        yield SerialExecutor()
        return
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=worker_context()) as pool:
        yield pool


def worker_context() -> multiprocessing.context.BaseContext:
    """The start method of the project's process pools: "spawn". A forked child of a process that has run one
    of numba's threaded kernels (the planner's batched greedy step) dies in its first threaded call (numba's
    workqueue threading layer is not fork-safe), so workers start fresh and load numba's disk cache instead."""
    return multiprocessing.get_context("spawn")


def _fly(flight: Callable[[RunConfig], RunOutcome], config: SweepConfig, index: int, one_thread: bool = False,
         landability: LandabilityCheck | None = None) -> tuple[RunOutcome, Landability | None]:  # fmt: skip
    """Run ``index`` of the sweep, and its landability check from the run's entry state when one is given.

    ``one_thread``: numba on one thread for the run (in a pool or on a cluster, whose workers already keep every
    core busy, a single state's greedy search would otherwise share its candidates among more threads than there
    are cores); the thread's setting is restored afterwards."""
    threads = numba.get_num_threads()
    numba.set_num_threads(1 if one_thread else threads)
    run = draw_run(config, index)
    try:
        out = flight(run)
    finally:
        numba.set_num_threads(threads)
    if not isinstance(out, RunOutcome) or out.index != index:
        raise TypeError(f"flight returned {out!r} for run {index}: need a RunOutcome with index {index}")
    return out, None if landability is None else landability(run, out)


# ------------------------------------------------------------------------------------------------ results
def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson 1927, JASA 22: 209-212), default 95 %."""
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"successes = {successes}, n = {n}: need 0 <= successes <= n and n >= 1")
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True, kw_only=True)
class LandabilitySummary:
    """How many runs could be landed at all (:class:`LandabilityCheck`), and how many of those were.

    ``safe_of_landable`` counts the runs that are both landable and safe; its rate is over the landable runs.
    ``landable_but_lost`` lists the landable runs that did not land safely (by index), ``safe_not_landable``
    counts safe runs the bound did not find landable (the 3-DOF model or the local optimiser missed them).
    """

    landable: int
    landable_rate: float
    landable_ci95: tuple[float, float]
    safe_of_landable: int
    safe_of_landable_rate: float | None  # None when no run is landable
    safe_of_landable_ci95: tuple[float, float] | None
    landable_but_lost: tuple[int, ...]
    safe_not_landable: int
    statuses: dict[str, int]

    @classmethod
    def of(cls, index: Sequence[int], safe: Sequence[bool], landability: Sequence[Landability]) -> LandabilitySummary:
        """The summary of runs ``index`` with their verdicts ``safe`` and landability checks, in the same order."""
        n = len(landability)
        pairs = list(zip(index, safe, landability, strict=True))
        landable = sum(la.landable for _, _, la in pairs)
        both = sum(la.landable and ok for _, ok, la in pairs)
        counts = Counter(la.status for la in landability)
        return cls(
            landable=landable, landable_rate=landable / n, landable_ci95=wilson_interval(landable, n),
            safe_of_landable=both, safe_of_landable_rate=both / landable if landable else None,
            safe_of_landable_ci95=wilson_interval(both, landable) if landable else None,
            landable_but_lost=tuple(int(i) for i, ok, la in pairs if la.landable and not ok),
            safe_not_landable=sum(ok and not la.landable for _, ok, la in pairs),
            statuses={k: counts[k] for k in LANDABILITY_STATUS if counts[k]},
        )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        return {"landable": self.landable, "landable_rate": self.landable_rate,
                "landable_ci95": list(self.landable_ci95), "safe_of_landable": self.safe_of_landable,
                "safe_of_landable_rate": self.safe_of_landable_rate,
                "safe_of_landable_ci95": None if (ci := self.safe_of_landable_ci95) is None else list(ci),
                "landable_but_lost": list(self.landable_but_lost), "safe_not_landable": self.safe_not_landable,
                "landability_statuses": dict(self.statuses)}  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class SweepSummary:
    """Safe-landing rate with its 95 % Wilson interval, the failure causes counted and, when the sweep checked
    it, the landability bound (:class:`LandabilitySummary`)."""

    runs: int
    safe: int
    safe_rate: float
    ci95: tuple[float, float]
    failures: dict[str, int]
    landability: LandabilitySummary | None = None

    def table(self) -> str:
        lines = [f"{self.safe} of {self.runs} runs landed safely: {100 * self.safe_rate:.1f} % "
                 f"(95 % Wilson interval {100 * self.ci95[0]:.1f} - {100 * self.ci95[1]:.1f} %)"]  # fmt: skip
        if self.failures:
            lines.append("  failure cause      runs")
            lines += [f"  {k:<16s} {v:6d}" for k, v in self.failures.items()]
        if (la := self.landability) is not None:
            lines.append(f"{la.landable} of {self.runs} runs landable (direct method, 3-DOF): "
                         f"{100 * la.landable_rate:.1f} % ({100 * la.landable_ci95[0]:.1f} - "
                         f"{100 * la.landable_ci95[1]:.1f} %)")  # fmt: skip
            if la.safe_of_landable_ci95 is not None:
                lo, hi = la.safe_of_landable_ci95
                lines.append(f"safe / landable: {la.safe_of_landable} of {la.landable} = "
                             f"{100 * la.safe_of_landable_rate:.1f} % ({100 * lo:.1f} - {100 * hi:.1f} %)")  # fmt: skip
            lost = ", ".join(str(i) for i in la.landable_but_lost) or "none"
            lines.append(f"landable but lost: {lost}")
            lines.append(f"safe but not found landable: {la.safe_not_landable}")
        return "\n".join(lines)


@dataclass(frozen=True, kw_only=True)
class SweepResult:
    """A finished sweep: the configuration, each run's draw and outcome (ordered by index), the flight and, when
    it was checked, each run's landability (:class:`LandabilityCheck`) with the check's description."""

    config: SweepConfig
    runs: tuple[RunConfig, ...]
    outcomes: tuple[RunOutcome, ...]
    flight: dict[str, Any]
    wall_time_s: float
    landability: tuple[Landability, ...] | None = None
    landability_check: dict[str, Any] | None = None

    def summary(self) -> SweepSummary:
        n = len(self.outcomes)
        safe = sum(o.landed_safely for o in self.outcomes)
        counts = Counter(o.cause for o in self.outcomes if not o.landed_safely)
        failures = {c: counts[c] for c in CAUSES if counts[c]}
        return SweepSummary(runs=n, safe=safe, safe_rate=safe / n, ci95=wilson_interval(safe, n), failures=failures,
                            landability=self._landability_summary())  # fmt: skip

    def _landability_summary(self) -> LandabilitySummary | None:
        if self.landability is None:
            return None
        return LandabilitySummary.of([o.index for o in self.outcomes], [o.landed_safely for o in self.outcomes],
                                     self.landability)  # fmt: skip

    def with_landability(self, other: SweepResult) -> SweepResult:
        """This sweep with the landability ``other`` checked on the same draws (another flight of the same
        configuration: the entry, flown with frozen controls, is the same); ValueError if an entry differs."""
        if other.landability is None:
            raise ValueError("the other sweep has no landability to lend")
        if other.config.digest != self.config.digest:
            raise ValueError("the other sweep was drawn from another configuration")
        for o, la in zip(self.outcomes, other.landability, strict=True):
            if tuple(o.entry_state) != tuple(la.entry_state):
                raise ValueError(f"run {o.index}: its entry state differs from the one its landability was judged "
                                 "from")  # fmt: skip
        return replace(self, landability=other.landability, landability_check=other.landability_check)

    def to_dataset(self):
        """The runs as an ``xarray.Dataset`` on dimension ``run``; configuration, hash and summary in the attrs."""
        import xarray as xr

        cols: dict[str, list] = {}
        lands = self.landability if self.landability is not None else (None,) * len(self.runs)
        for r, o, la in zip(self.runs, self.outcomes, lands, strict=True):
            for k, v in {**r.columns(), **o.columns(), **({} if la is None else la.columns())}.items():
                cols.setdefault(k, []).append(v)
        data = {k: ("run", np.asarray(v, dtype=str if isinstance(v[0], str) else None)) for k, v in cols.items()}
        s = self.summary()
        attrs = {
            "format": SWEEP_FORMAT,
            "config": json.dumps(self.config.to_dict(), sort_keys=True),
            "config_hash": self.config.digest,
            "flight": json.dumps(self.flight, sort_keys=True),
            "causes": ",".join(CAUSES),
            "safe_rate": s.safe_rate,
            "ci95_low": s.ci95[0],
            "ci95_high": s.ci95[1],
            "wall_time_s": self.wall_time_s,
        }
        if (la := s.landability) is not None:
            attrs["landability_check"] = json.dumps(self.landability_check, sort_keys=True)
            attrs["landability_summary"] = json.dumps(la.to_dict(), sort_keys=True)
            attrs["landable_rate"] = la.landable_rate
        return xr.Dataset(data, coords={"run": np.array([r.index for r in self.runs], dtype=np.int32)}, attrs=attrs)

    def write(self, path: str | os.PathLike) -> Path:
        """Write :meth:`to_dataset` as netCDF (scipy engine: netCDF3 64-bit offset) atomically (temp + rename)."""
        path = Path(path)
        ds = self.to_dataset()
        with atomic_path(path) as tmp:
            ds.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT")
        return path


def load_sweep(path: str | os.PathLike):
    """Read a sweep file back as an ``xarray.Dataset`` (loaded into memory); ``ValueError`` if it is not one."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"sweep file {str(path)!r} does not exist")
    try:
        with xr.open_dataset(path, engine="scipy") as ds:
            ds = ds.load()
    except (OSError, ValueError, TypeError) as exc:
        raise ValueError(f"{path}: not a readable netCDF sweep file ({exc})") from None
    if ds.attrs.get("format") != SWEEP_FORMAT:
        raise ValueError(f"{path}: format {ds.attrs.get('format')!r}, expected {SWEEP_FORMAT!r}")
    cfg = SweepConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in json.loads(ds.attrs["config"]).items()})
    if cfg.digest != ds.attrs.get("config_hash"):
        raise ValueError(f"{path}: the configuration does not match its hash (file edited or corrupt)")
    return ds


def run_sweep(
    config: SweepConfig,
    flight: Callable[[RunConfig], RunOutcome],
    *,
    executor: cf.Executor | None = None,
    landability: LandabilityCheck | None = None,
    progress: bool = False,
    progress_file=None,
) -> SweepResult:
    """Run ``config.runs`` flights on ``executor`` (default: in this process) and gather them in index order.

    Parameters
    ----------
    config : SweepConfig
    flight : callable
        ``flight(RunConfig) -> RunOutcome``, picklable for a process pool or a Dask cluster
        (e.g. :class:`ClosedLoopFlight`).
    executor : concurrent.futures.Executor, optional
        Where the runs go (:func:`sweep_executor`); ``None``: :class:`SerialExecutor`.
    landability : LandabilityCheck, optional
        Also check, after each flight and in the same worker, whether a safe landing exists from the run's entry
        state (the direct method: ~1-6 s a run, needs the ``[direct]`` extra).
    progress : bool
        A tqdm bar on ``progress_file`` (default stderr).
    """
    from tqdm import tqdm

    executor = SerialExecutor() if executor is None else executor
    t0 = time.perf_counter()
    outcomes: dict[int, RunOutcome] = {}
    lands: dict[int, Landability | None] = {}
    bar = tqdm(total=config.runs, unit="run", desc="sweep", file=progress_file or sys.stderr, disable=not progress)
    try:
        one_thread = not isinstance(executor, SerialExecutor)
        futures = {executor.submit(_fly, flight, config, i, one_thread, landability): i for i in range(config.runs)}
        for fut in cf.as_completed(futures):
            i = futures[fut]
            outcomes[i], lands[i] = fut.result()
            bar.update(1)
            post = {"safe": sum(o.landed_safely for o in outcomes.values())}
            if landability is not None:
                post["landable"] = sum(bool(la and la.landable) for la in lands.values())
            bar.set_postfix(post)
    finally:
        bar.close()
    describe = getattr(flight, "describe", None)
    return SweepResult(
        config=config,
        runs=tuple(draw_run(config, i) for i in range(config.runs)),
        outcomes=tuple(outcomes[i] for i in range(config.runs)),
        flight=describe() if callable(describe) else {"flight": repr(flight)},
        wall_time_s=time.perf_counter() - t0,
        landability=None if landability is None else tuple(lands[i] for i in range(config.runs)),  # type: ignore[misc]
        landability_check=None if landability is None else landability.describe(),
    )

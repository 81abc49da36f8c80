"""Open-loop runs from trim: ``autorot sim`` (engine failure at t = 0, frozen or scheduled controls).

Examples
--------
>>> from autorot import load_vehicle
>>> res = run_open_loop(load_vehicle("s58"), speed_mps=20.0, duration_s=0.05)
>>> sorted(res.to_dict())
['duration_s', 'final_state', 'min_rotor_pct', 'sim_time_s', 'speed_mps', 'touchdown', 'wall_time_s']
>>> 90.0 < res.min_rotor_pct < 100.0 and res.touchdown is None
True
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..vehicle import Vehicle
from .helicopter import HelicopterModel, ModelConfig
from .rigid_body import quat_to_dcm
from .simulator import (
    Controller,
    ControlSchedule,
    FrozenControls,
    SimConfig,
    Simulator,
    TimeHistory,
    lowest_wheel_height,
    wall_clock,
)
from .state import Mode, State
from .trim import TrimConfig, TrimResult, trim_level_flight

__all__ = ["SimResult", "run_open_loop", "initial_state", "SPEED_RANGE_MPS", "DURATION_RANGE_S"]

SPEED_RANGE_MPS = (0.0, 60.0)
DURATION_RANGE_S = (0.0, 600.0)


@dataclass(frozen=True, kw_only=True)
class SimResult:
    """Result of :func:`run_open_loop`.

    Attributes
    ----------
    speed_mps, duration_s : float
        Requested trim speed and duration.
    trim : TrimResult
        The power-on trim the run started from.
    history : TimeHistory
        The recorded run (engine off from t = 0).
    sim_time_s : float
        Simulated time actually flown (shorter than ``duration_s`` at touchdown).
    wall_time_s : float
        Wall time of the simulation after trim, s.
    trim_time_s : float
        Wall time of the trim, s.
    """

    speed_mps: float
    duration_s: float
    trim: TrimResult
    history: TimeHistory
    sim_time_s: float
    wall_time_s: float
    trim_time_s: float

    @property
    def final_state(self) -> dict:
        """Edge-unit description of the last state."""
        return self.history.state_dict(-1)

    @property
    def touchdown(self) -> dict | None:
        """Touchdown state (``autorot track`` keys) or None if the run ended in the air."""
        td = self.history.touchdown
        return None if td is None else td.to_dict()

    @property
    def min_rotor_pct(self) -> float:
        """Lowest rotor speed of the run, percent of Omega_0."""
        return float(100.0 * np.min(self.history.rotor_fraction))

    def to_dict(self) -> dict:
        """The ``autorot sim --json`` object (design.md contract)."""
        return {
            "speed_mps": self.speed_mps,
            "duration_s": self.duration_s,
            "final_state": self.final_state,
            "touchdown": self.touchdown,
            "min_rotor_pct": self.min_rotor_pct,
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
        }

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the time history as CSV (see :meth:`TimeHistory.to_csv`)."""
        return self.history.to_csv(path)


def initial_state(model: HelicopterModel, trim: TrimResult, height_m: float, rotor_fraction: float = 1.0,
                  earth_velocity: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """The trimmed state placed with its lowest wheel ``height_m`` above the ground at the origin, its rotor at
    ``rotor_fraction`` of the trim's speed (an entry at reduced rotor speed: the power-on trim, slowed at the
    engine failure; the paper's 95 / 90 % cases 6b, 6c).

    ``earth_velocity`` (north, east, down, m/s) is added to the trim's velocity: the trim is relative to the air,
    so in a wind the state moves over the ground at the air velocity plus the wind (and any other offset the
    caller adds, e.g. an entry descent rate)."""
    x = trim.state.copy()
    x[State.OMEGA] *= rotor_fraction
    x[State.X] = 0.0
    x[State.Y] = 0.0
    x[State.Z] = 0.0
    x[State.Z] = lowest_wheel_height(x, model.gear) - height_m
    if earth_velocity is not None:
        c_eb = quat_to_dcm(np.ascontiguousarray(x[State.Q0 : State.Q3 + 1]))
        x[State.U : State.W + 1] += c_eb.T @ np.asarray(earth_velocity, dtype=float)
    return x


def run_open_loop(
    vehicle: Vehicle,
    speed_mps: float,
    duration_s: float = 10.0,
    controls: str | ControlSchedule | Controller = "frozen",
    *,
    height_m: float = 1000.0,
    model_config: ModelConfig | None = None,
    trim_config: TrimConfig | None = None,
    sim_config: SimConfig | None = None,
) -> SimResult:
    """Trim in power-on level flight at ``speed_mps``, cut the engine at t = 0 and fly open loop.

    Parameters
    ----------
    vehicle : Vehicle
    speed_mps : float
        Trim speed, m/s, in ``SPEED_RANGE_MPS``.
    duration_s : float
        Length of the run, s, in ``DURATION_RANGE_S`` (the run ends earlier at touchdown).
    controls : "frozen", ControlSchedule or callable
        ``"frozen"`` holds the trim controls; a :class:`ControlSchedule` (relative schedules are
        offsets from the trim controls); or a controller ``f(t, x, u_prev) -> u`` (rad).
    height_m : float
        Initial height of the lowest wheel above the ground, m (> 0).
    model_config, trim_config, sim_config : optional
        Modelling, trim and integration settings.

    Returns
    -------
    SimResult

    Raises
    ------
    ValueError
        One line naming the bad value and the allowed range.
    """
    lo, hi = SPEED_RANGE_MPS
    if not (isinstance(speed_mps, int | float) and math.isfinite(speed_mps) and lo <= speed_mps <= hi):
        raise ValueError(f"speed {speed_mps!r} m/s is outside the trim range [{lo:g}, {hi:g}] m/s")
    lo, hi = DURATION_RANGE_S
    if not (isinstance(duration_s, int | float) and math.isfinite(duration_s) and lo < duration_s <= hi):
        raise ValueError(f"duration {duration_s!r} s is outside the allowed range ({lo:g}, {hi:g}] s")
    if not (isinstance(height_m, int | float) and math.isfinite(height_m) and height_m > 0.0):
        raise ValueError(f"height {height_m!r} m must be a positive number of metres")
    if isinstance(controls, str):
        if controls != "frozen":
            raise ValueError(f"controls {controls!r}: expected 'frozen', a ControlSchedule or a controller")
    elif not callable(controls):
        raise ValueError(f"controls {controls!r}: expected 'frozen', a ControlSchedule or a controller")
    model = HelicopterModel.from_vehicle(vehicle, model_config)
    t0 = wall_clock()
    trim = trim_level_flight(model, float(speed_mps), trim_config)
    t1 = wall_clock()
    if not trim.converged:
        raise ValueError(f"trim at {speed_mps} m/s did not converge ({trim.status.value})")
    sim = Simulator(model, sim_config)
    x0 = initial_state(model, trim, float(height_m))
    u_trim = trim.controls.copy()
    if isinstance(controls, str):
        ctrl: Controller = FrozenControls(u=tuple(float(v) for v in u_trim))
    elif isinstance(controls, ControlSchedule):
        sched = controls

        def ctrl(t, x, u_prev, _s=sched, _u=u_trim):
            return _s(t, x, _u)
    else:
        ctrl = controls
    t2 = wall_clock()
    hist = sim.run(x0, ctrl, float(duration_s), u0=u_trim, mode=Mode.ENGINE_OFF)
    t3 = wall_clock()
    return SimResult(
        speed_mps=float(speed_mps),
        duration_s=float(duration_s),
        trim=trim,
        history=hist,
        sim_time_s=float(hist.t[-1]),
        wall_time_s=t3 - t2,
        trim_time_s=t1 - t0,
    )

"""Fixed-step simulator of the 6-DOF model, controller callbacks and the typed time history.

The simulator advances the compiled model (:mod:`autorot.sim6dof.dynamics`) with classical RK4 at a
fixed step ``dt = azimuth_step / Omega_0`` (5 deg of rotor azimuth at most, spec B: 3.5 ms at 235 rpm),
asking a controller callback for the controls once per step (zero-order hold). The run ends at the
requested time, at touchdown -- the first instant the lowest wheel reaches the ground (z = 0, no
ground reaction, spec B.7; the ground effect on the rotor inflow is the model's, :mod:`~autorot.sim6dof.inflow`),
located by linear interpolation within the step -- or when the state stops being finite.

Examples
--------
>>> sched = ControlSchedule(times=(0.0, 1.0), values=((0.0, 0, 0, 0), (-0.05, 0, 0, 0)))
>>> [round(float(v), 3) for v in sched(0.5, None, (0.1, 0.0, 0.0, 0.2))]
[0.075, 0.0, 0.0, 0.2]
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from enum import Enum
from pathlib import Path

import numpy as np

from .dynamics import rk4_step
from .helicopter import HelicopterModel, Param
from .rigid_body import euler_from_quat, quat_normalize, quat_to_dcm
from .state import Control, Mode, Output, State

__all__ = [
    "SimConfig",
    "SimStatus",
    "Controller",
    "FrozenControls",
    "ControlSchedule",
    "TouchdownState",
    "TimeHistory",
    "Simulator",
    "euler_angles",
    "earth_velocity",
    "lowest_wheel_height",
    "vehicle_hash",
]

SIM_FORMAT = "autorot-sim6dof/1"

Controller = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""``controller(t, x, u_prev) -> u``: time (s), state, previous controls (rad) -> controls (rad, length 4)."""


class SimStatus(Enum):
    """How a run ended."""

    COMPLETED = "completed: reached the requested duration"
    TOUCHDOWN = "touchdown: the lowest wheel reached the ground"
    NONFINITE = "stopped: the state became non-finite; reduce the time step or check the controls"


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    """Settings of :class:`Simulator`.

    Parameters
    ----------
    azimuth_step_deg : float
        Rotor azimuth per step at Omega_0, deg (0 < step <= 5).
    record_every : int
        Store every n-th step in the time history (the last point is always stored).
    stop_at_touchdown : bool
        End the run at ground contact (spec B.7).
    """

    azimuth_step_deg: float = 5.0
    record_every: int = 1
    stop_at_touchdown: bool = True

    def __post_init__(self) -> None:
        if not 0.0 < self.azimuth_step_deg <= 5.0:
            raise ValueError(f"azimuth_step_deg = {self.azimuth_step_deg}: must be in (0, 5] (spec B)")
        if self.record_every < 1:
            raise ValueError("record_every must be >= 1")


@dataclass(frozen=True, kw_only=True)
class FrozenControls:
    """Controller holding the controls ``u`` (rad, length 4) for the whole run."""

    u: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        v = np.asarray(self.u, dtype=np.float64)
        if v.shape != (4,) or not np.all(np.isfinite(v)):
            raise ValueError(f"controls {self.u!r}: need 4 finite angles in rad (collective, 1c, 1s, pedal)")

    def __call__(self, t: float, x: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
        return np.asarray(self.u, dtype=np.float64)


@dataclass(frozen=True, kw_only=True)
class ControlSchedule:
    """Piecewise-linear control schedule (held constant outside ``times``).

    Parameters
    ----------
    times : sequence of float
        Breakpoints, s, increasing.
    values : sequence of 4-sequences
        Controls at the breakpoints, rad (:class:`~autorot.sim6dof.state.Control` order).
    relative : bool
        ``True``: values are offsets added to the reference (trim) controls passed as ``u_prev`` of
        the first call; ``False``: absolute controls.
    """

    times: tuple[float, ...]
    values: tuple[tuple[float, ...], ...]
    relative: bool = True

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=np.float64)
        v = np.asarray(self.values, dtype=np.float64)
        if t.ndim != 1 or t.size < 1 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
            raise ValueError("times must be a finite, strictly increasing sequence")
        if v.shape != (t.size, 4) or not np.all(np.isfinite(v)):
            raise ValueError(f"values must have shape ({t.size}, 4) and be finite")

    def __call__(self, t: float, x: np.ndarray | None, u_ref: Sequence[float]) -> np.ndarray:
        tt = np.asarray(self.times, dtype=np.float64)
        vv = np.asarray(self.values, dtype=np.float64)
        u = np.array([np.interp(t, tt, vv[:, k]) for k in range(4)])
        return u + np.asarray(u_ref, dtype=np.float64) if self.relative else u


@dataclass(frozen=True, kw_only=True)
class TouchdownState:
    """State at touchdown (edge units in :meth:`to_dict`; SI/rad in the fields).

    Attributes
    ----------
    t : s.  vxb, vyb : body-axis forward and lateral velocity, m/s.  vz : earth descent rate (down +), m/s.
    phi, theta : roll and pitch, rad.  rotor_fraction : Omega / Omega_0.
    """

    t: float
    vxb: float
    vyb: float
    vz: float
    phi: float
    theta: float
    rotor_fraction: float

    def to_dict(self) -> dict:
        """Keys of the ``autorot track`` / ``autorot sim`` JSON contract (design.md)."""
        return {
            "t_s": self.t,
            "vxb_mps": self.vxb,
            "vyb_mps": self.vyb,
            "vz_mps": self.vz,
            "phi_deg": math.degrees(self.phi),
            "theta_deg": math.degrees(self.theta),
            "rotor_pct": 100.0 * self.rotor_fraction,
        }


def vehicle_hash(vehicle) -> str:
    """Short SHA-256 of the vehicle's field values (written into result files)."""
    text = ";".join(f"{f.name}={getattr(vehicle, f.name)!r}" for f in fields(vehicle))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def euler_angles(x: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch and yaw (rad, 3-2-1) of state ``x``."""
    return euler_from_quat(x[State.Q0 : State.Q3 + 1])


def earth_velocity(x: np.ndarray) -> np.ndarray:
    """Earth-axis velocity (north, east, down; m/s) of state ``x``."""
    c = quat_to_dcm(quat_normalize(np.ascontiguousarray(x[State.Q0 : State.Q3 + 1], dtype=np.float64)))
    return c @ x[State.U : State.W + 1]


def lowest_wheel_height(x: np.ndarray, gear: np.ndarray) -> float:
    """Height of the lowest wheel contact point above the ground (z = 0), m."""
    q = quat_normalize(np.ascontiguousarray(x[State.Q0 : State.Q3 + 1]))
    c = quat_to_dcm(q)
    z = x[State.Z] + gear @ c[2, :]
    return float(-np.max(z))


_CSV_COLUMNS = (
    ("t_s", None),
    ("x_m", None),
    ("y_m", None),
    ("height_m", None),
    ("vxb_mps", None),
    ("vyb_mps", None),
    ("vzb_mps", None),
    ("vx_mps", None),
    ("vy_mps", None),
    ("vz_mps", None),
    ("phi_deg", None),
    ("theta_deg", None),
    ("psi_deg", None),
    ("p_degps", None),
    ("q_degps", None),
    ("r_degps", None),
    ("rotor_rpm", None),
    ("rotor_pct", None),
    ("collective_deg", None),
    ("lateral_cyclic_deg", None),
    ("longitudinal_cyclic_deg", None),
    ("pedal_deg", None),
    ("inflow_v0_mps", None),
    ("inflow_vs_mps", None),
    ("inflow_vc_mps", None),
    ("beta1_deg", None),
    ("zeta1_deg", None),
    ("thrust_n", None),
    ("rotor_torque_nm", None),
    ("rotor_power_kw", None),
    ("tail_rotor_thrust_n", None),
    ("tail_rotor_power_kw", None),
)


@dataclass(frozen=True, kw_only=True)
class TimeHistory:
    """Recorded run of the 6-DOF simulator (SI units, radians).

    Attributes
    ----------
    t : (n,) time, s.   x : (n, n_states) state.   u : (n, 4) controls, rad.
    outputs : (n, Output.SIZE) diagnostics at the recorded instants (start-of-step values; the
        touchdown point repeats the last step's outputs).
    status : SimStatus.   touchdown : TouchdownState or None.
    vehicle_name, vehicle_hash : str.   rotor_speed_nominal : rad/s.   gear : (3, 3) wheel points.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    outputs: np.ndarray
    status: SimStatus
    touchdown: TouchdownState | None
    vehicle_name: str
    vehicle_hash: str
    rotor_speed_nominal: float
    gear: np.ndarray = field(repr=False)

    @property
    def rotor_fraction(self) -> np.ndarray:
        """Omega / Omega_0 (1): the hub (drive-shaft) speed, what a rotor tachometer reads.

        Right after an engine failure it dips by a few percent within ~0.1 s while the hub (light
        compared with the blades) settles against the lag hinges; see :attr:`blade_speed_fraction`.
        """
        return self.x[:, State.OMEGA] / self.rotor_speed_nominal

    @property
    def blade_speed_fraction(self) -> np.ndarray:
        """Mean blade speed about the shaft over Omega_0, ``(Omega - mean lag rate) / Omega_0`` (1)."""
        nb = (self.x.shape[1] - int(State.BLADES)) // 4
        b = int(State.BLADES) + 3 * nb
        return (self.x[:, State.OMEGA] - self.x[:, b : b + nb].mean(axis=1)) / self.rotor_speed_nominal

    @property
    def height(self) -> np.ndarray:
        """Height of the lowest wheel above the ground, m."""
        return np.array([lowest_wheel_height(xk, self.gear) for xk in self.x])

    @property
    def euler(self) -> np.ndarray:
        """(n, 3) roll, pitch, yaw, rad."""
        return np.array([euler_from_quat(xk[State.Q0 : State.Q3 + 1]) for xk in self.x])

    @property
    def earth_velocity(self) -> np.ndarray:
        """(n, 3) earth-axis velocity (north, east, down), m/s."""
        out = np.empty((self.x.shape[0], 3))
        for k, xk in enumerate(self.x):
            c = quat_to_dcm(quat_normalize(np.ascontiguousarray(xk[State.Q0 : State.Q3 + 1])))
            out[k] = c @ xk[State.U : State.W + 1]
        return out

    def state_dict(self, k: int = -1) -> dict:
        """Edge-unit description of recorded point ``k`` (deg, %, rpm)."""
        xk = self.x[k]
        ph, th, ps = euler_from_quat(xk[State.Q0 : State.Q3 + 1])
        c = quat_to_dcm(quat_normalize(np.ascontiguousarray(xk[State.Q0 : State.Q3 + 1])))
        ve = c @ xk[State.U : State.W + 1]
        om = xk[State.OMEGA]
        return {
            "t_s": float(self.t[k]),
            "x_m": float(xk[State.X]),
            "y_m": float(xk[State.Y]),
            "height_m": lowest_wheel_height(xk, self.gear),
            "vxb_mps": float(xk[State.U]),
            "vyb_mps": float(xk[State.V]),
            "vzb_mps": float(xk[State.W]),
            "vx_mps": float(ve[0]),
            "vy_mps": float(ve[1]),
            "vz_mps": float(ve[2]),
            "phi_deg": math.degrees(ph),
            "theta_deg": math.degrees(th),
            "psi_deg": math.degrees(ps),
            "p_degps": math.degrees(xk[State.P]),
            "q_degps": math.degrees(xk[State.Q]),
            "r_degps": math.degrees(xk[State.R]),
            "rotor_rpm": float(om * 30.0 / math.pi),
            "rotor_pct": float(100.0 * om / self.rotor_speed_nominal),
        }

    def table(self) -> tuple[tuple[str, ...], np.ndarray]:
        """Column names (with units) and the (n, n_columns) table written by :meth:`to_csv`."""
        n = self.t.shape[0]
        eul = np.degrees(self.euler)
        ve = self.earth_velocity
        nb = (self.x.shape[1] - int(State.BLADES)) // 4
        b0 = int(State.BLADES)
        om = self.x[:, State.OMEGA]
        cols = [
            self.t,
            self.x[:, State.X],
            self.x[:, State.Y],
            self.height,
            self.x[:, State.U],
            self.x[:, State.V],
            self.x[:, State.W],
            ve[:, 0],
            ve[:, 1],
            ve[:, 2],
            eul[:, 0],
            eul[:, 1],
            eul[:, 2],
            np.degrees(self.x[:, State.P]),
            np.degrees(self.x[:, State.Q]),
            np.degrees(self.x[:, State.R]),
            om * 30.0 / math.pi,
            100.0 * om / self.rotor_speed_nominal,
            np.degrees(self.u[:, Control.COLLECTIVE]),
            np.degrees(self.u[:, Control.LATERAL_CYCLIC]),
            np.degrees(self.u[:, Control.LONGITUDINAL_CYCLIC]),
            np.degrees(self.u[:, Control.PEDAL]),
            self.x[:, State.INFLOW_0],
            self.x[:, State.INFLOW_S],
            self.x[:, State.INFLOW_C],
            np.degrees(self.x[:, b0]),
            np.degrees(self.x[:, b0 + nb]),
            self.outputs[:, Output.THRUST],
            self.outputs[:, Output.ROTOR_TORQUE],
            self.outputs[:, Output.ROTOR_POWER] / 1e3,
            self.outputs[:, Output.TR_THRUST],
            self.outputs[:, Output.TR_POWER] / 1e3,
        ]
        data = np.column_stack([np.asarray(c, dtype=np.float64).reshape(n) for c in cols])
        return tuple(name for name, _ in _CSV_COLUMNS), data

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the history as CSV (atomically: temp file + rename); returns the path.

        The first comment lines carry the format tag, the vehicle and its hash and the run status.
        """
        path = Path(path)
        names, data = self.table()
        header = [
            f"# format: {SIM_FORMAT}",
            f"# vehicle: {self.vehicle_name} (hash {self.vehicle_hash})",
            f"# status: {self.status.name}",
            ",".join(names),
        ]
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent or ".")
        try:
            with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
                fh.write("\n".join(header) + "\n")
                np.savetxt(fh, data, delimiter=",", fmt="%.9g")
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path


class Simulator:
    """Fixed-step RK4 simulator of a :class:`~autorot.sim6dof.helicopter.HelicopterModel`.

    Parameters
    ----------
    model : HelicopterModel
    config : SimConfig, optional
    """

    def __init__(self, model: HelicopterModel, config: SimConfig | None = None) -> None:
        self.model = model
        self.config = config or SimConfig()
        om0 = model.vehicle.rotor_speed_nominal
        self.dt = math.radians(self.config.azimuth_step_deg) / om0
        self._args = model.args()

    def step(self, x: np.ndarray, u: np.ndarray, mode: Mode = Mode.ENGINE_OFF) -> tuple[np.ndarray, np.ndarray]:
        """One RK4 step of ``dt`` from state ``x`` with controls ``u`` (rad); returns ``(x_new, outputs)``."""
        return rk4_step(
            np.ascontiguousarray(x, dtype=np.float64),
            np.ascontiguousarray(u, dtype=np.float64),
            self.dt,
            int(mode),
            self._args,
        )

    def run(
        self,
        x0: np.ndarray,
        controller: Controller,
        duration: float,
        *,
        u0: np.ndarray | None = None,
        mode: Mode = Mode.ENGINE_OFF,
        wind: Callable[[float], Sequence[float]] | None = None,
    ) -> TimeHistory:
        """Integrate from ``x0`` for ``duration`` seconds (or to touchdown).

        Parameters
        ----------
        x0 : numpy.ndarray
            Initial state.
        controller : callable
            ``controller(t, x, u_prev) -> u`` (rad); ``u_prev`` of the first call is ``u0``.
        duration : float
            s, > 0.
        u0 : numpy.ndarray, optional
            Reference controls passed to the first controller call (e.g. the trim controls).
        mode : Mode
            :attr:`~Mode.ENGINE_OFF` after an engine failure (the default), or a governed rotor.
        wind : callable, optional
            ``wind(t) -> (north, east, down)``: the wind velocity in earth axes (m/s) at time ``t`` (s),
            uniform in space and held over each step (a gust of length L at airspeed V changes over L / V,
            hundreds of steps). ``None``: still air.
        """
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"duration = {duration}: must be a positive number of seconds")
        cfg = self.config
        dt = self.dt
        nsteps = max(1, math.ceil(duration / dt - 1e-9))
        nrec = nsteps // cfg.record_every + 2
        nx = x0.shape[0]
        ts = np.empty(nrec)
        xs = np.empty((nrec, nx))
        us = np.empty((nrec, 4))
        outs = np.zeros((nrec, int(Output.SIZE)))
        gear = self.model.gear
        x = np.array(x0, dtype=np.float64)
        u_prev = np.zeros(4) if u0 is None else np.asarray(u0, dtype=np.float64)
        status = SimStatus.COMPLETED
        touchdown = None
        k = 0
        t = 0.0
        h_prev = lowest_wheel_height(x, gear)
        args = self._args
        if wind is not None:  # a private copy of the parameters: the model's own stay still-air
            p_wind = args[0].copy()
            args = (p_wind, *args[1:])
        imode = int(mode)
        for i in range(nsteps):
            h = dt if i < nsteps - 1 else duration - t
            if wind is not None:
                w = np.asarray(wind(t), dtype=np.float64)
                if w.shape != (3,) or not np.all(np.isfinite(w)):
                    raise ValueError(f"wind returned {w!r} at t = {t:.4f} s: need 3 finite velocities in m/s")
                p_wind[Param.WIND_N : Param.WIND_D + 1] = w
            u = np.ascontiguousarray(controller(t, x, u_prev), dtype=np.float64)
            if u.shape != (4,) or not np.all(np.isfinite(u)):
                raise ValueError(f"controller returned {u!r} at t = {t:.4f} s: need 4 finite angles in rad")
            if h == dt:
                x_new, out = rk4_step(x, u, dt, imode, args)
            else:
                x_new, out = rk4_step(x, u, h, imode, args)
            if i % cfg.record_every == 0:
                ts[k], xs[k], us[k], outs[k] = t, x, u, out
                k += 1
            if not np.all(np.isfinite(x_new)):
                status = SimStatus.NONFINITE
                break
            h_new = lowest_wheel_height(x_new, gear)
            if cfg.stop_at_touchdown and h_new <= 0.0 < h_prev:
                s = h_prev / (h_prev - h_new)
                xt = x + s * (x_new - x)
                xt[State.Q0 : State.Q3 + 1] = quat_normalize(np.ascontiguousarray(xt[State.Q0 : State.Q3 + 1]))
                t_td = t + s * h
                ts[k], xs[k], us[k], outs[k] = t_td, xt, u, out
                k += 1
                touchdown = _touchdown(t_td, xt, self.model.vehicle.rotor_speed_nominal)
                status = SimStatus.TOUCHDOWN
                break
            x, h_prev, u_prev = x_new, h_new, u
            t += h
        else:
            ts[k], xs[k], us[k], outs[k] = t, x, u_prev, out
            k += 1
        v = self.model.vehicle
        return TimeHistory(
            t=ts[:k].copy(),
            x=xs[:k].copy(),
            u=us[:k].copy(),
            outputs=outs[:k].copy(),
            status=status,
            touchdown=touchdown,
            vehicle_name=v.name,
            vehicle_hash=vehicle_hash(v),
            rotor_speed_nominal=v.rotor_speed_nominal,
            gear=gear,
        )


def _touchdown(t: float, x: np.ndarray, om0: float) -> TouchdownState:
    q = x[State.Q0 : State.Q3 + 1]
    ph, th, _ = euler_from_quat(q)
    c = quat_to_dcm(quat_normalize(np.ascontiguousarray(q)))
    ve = c @ x[State.U : State.W + 1]
    return TouchdownState(
        t=float(t),
        vxb=float(x[State.U]),
        vyb=float(x[State.V]),
        vz=float(ve[2]),
        phi=ph,
        theta=th,
        rotor_fraction=float(x[State.OMEGA] / om0),
    )


def wall_clock() -> float:
    """Monotonic wall clock, s (perf_counter)."""
    return time.perf_counter()

"""Reference trajectories for testing and tuning the tracker, built from the 3-DOF model.

The FT-DP planner's trajectories replace these in production; the tracker accepts any
:class:`~autorot.planning.Trajectory`. Two builders:

* :func:`constant_velocity_trajectory` -- straight flight at constant velocity (power-on tracking tests);
* :func:`scheduled_autorotation` -- a flyable autorotation landing of the 3-DOF model from a given initial
  state, flown by :func:`autorot.planning.rollout` under a simple time- and height-scheduled control law
  (:func:`schedule_control`): collective down after the failure with a rotor-speed governor, a
  height-scheduled, rate-limited pitch attitude for the glide and the flare, levelling in the last metres,
  and the collective pulled when the descent rate exceeds a constant-deceleration profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from ..model import ModelOptions, ModelParams
from ..model import State as State3
from ..model.trim import trim_autorotation
from ..planning import Rollout, Termination, Trajectory, rollout, trajectory_from_rollout
from ._gains import TrackerError

__all__ = [
    "PAPER_6DOF_INITIAL_STATE",
    "PAPER_6DOF_SCHEDULE",
    "ScheduleParameters",
    "constant_velocity_trajectory",
    "paper_6dof_initial_state",
    "scheduled_autorotation",
]

FloatArray = NDArray[np.float64]

#: The paper's 6-DOF case s0 (eq 30): z −55 m, v_x 20 m/s, v_z 0, θ −0.7°, q 0, Ω 235 rpm (edge units).
PAPER_6DOF_INITIAL_STATE: tuple[float, ...] = (-55.0, 20.0, 0.0, -0.7, 0.0, 235.0)


def paper_6dof_initial_state() -> FloatArray:
    """The paper's 6-DOF case s0 (eq 30) as a 3-DOF state in SI units."""
    z, vx, vz, theta_deg, q_degps, rpm = PAPER_6DOF_INITIAL_STATE
    return np.array([z, vx, vz, math.radians(theta_deg), math.radians(q_degps), rpm * math.pi / 30.0])


def constant_velocity_trajectory(
    *, height: float, speed: float, duration: float, descent_rate: float = 0.0, dt: float = 0.05
) -> Trajectory:
    """Straight flight at constant forward speed and descent rate, as a :class:`Trajectory`.

    Parameters
    ----------
    height : float
        Initial height, m (> 0).
    speed : float
        Forward speed, m/s.
    duration : float
        s (> 0); the height must stay positive over it.
    descent_rate : float
        m/s, down positive.
    dt : float
        Sample step, s.

    Returns
    -------
    Trajectory
        Attitude and rotor columns hold the initial values; only the reference (X, z, v_x, v_z) is
        meaningful to the tracker.

    Examples
    --------
    >>> tr = constant_velocity_trajectory(height=50.0, speed=20.0, duration=2.0)
    >>> [round(float(v), 6) for v in tr.reference.velocity(np.array(1.3))]
    [20.0, 0.0]
    """
    if not (math.isfinite(height) and height > 0.0):
        raise TrackerError(f"height = {height!r} m must be positive")
    if not (math.isfinite(duration) and duration > 0.0 and math.isfinite(dt) and 0.0 < dt <= duration):
        raise TrackerError(f"duration = {duration!r} s and dt = {dt!r} s must satisfy 0 < dt <= duration")
    if not (math.isfinite(speed) and math.isfinite(descent_rate)):
        raise TrackerError("speed and descent_rate must be finite")
    if height - descent_rate * duration <= 0.0:
        raise TrackerError(f"height {height:g} m is reached before {duration:g} s at {descent_rate:g} m/s")
    n = int(math.ceil(duration / dt - 1e-9)) + 1
    t = np.linspace(0.0, (n - 1) * dt, n)
    x = np.zeros((n, len(State3)))
    x[:, State3.Z] = -height + descent_rate * t
    x[:, State3.VX] = speed
    x[:, State3.VZ] = descent_rate
    x[:, State3.OMEGA] = ModelParams().vehicle.rotor_speed_nominal
    r = Rollout(t=t, x=x, u=np.zeros((n - 1, 2)), termination=Termination.TIME_LIMIT,
                message="constant-velocity reference")  # fmt: skip
    return trajectory_from_rollout(r, n_points=max(2, min(20, n)))


@dataclass(frozen=True, kw_only=True)
class ScheduleParameters:
    """Parameters of the scheduled 3-DOF autorotation law (SI, rad); see :func:`scheduled_autorotation`.

    Pitch-attitude target against the height ``h``: ``theta_glide`` above ``flare_height``, a linear ramp
    to ``theta_flare`` over the next ``flare_ramp`` metres, held down to ``level_height``, then a linear
    ramp to ``theta_land`` at the ground; the command follows the target at most at ``pitch_rate``.

    Parameters
    ----------
    theta_glide, theta_flare, theta_land : float
        Pitch attitudes, rad.
    flare_height, flare_ramp, level_height : float
        m (``flare_ramp > 0``).
    rotor_target : float
        Rotor speed the collective governor holds, fraction of Ω_0.
    cushion_gain : float
        Collective per m/s of descent rate above ``sqrt(v_td² + 2 a h)``, rad·s/m.
    cushion_deceleration : float
        ``a`` of that profile, m/s².
    touchdown_rate : float
        ``v_td``, m/s.
    pitch_rate : float
        Largest rate of the attitude command, rad/s.
    governor_gain : float
        Collective per unit of rotor-speed fraction, rad.
    attitude_gain, rate_gain : float
        Cyclic per rad of attitude error (1) and per rad/s of pitch rate (s).
    collective_limits, cyclic_limits : (float, float)
        rad.
    """

    theta_glide: float
    flare_height: float
    flare_ramp: float
    theta_flare: float
    level_height: float
    theta_land: float
    rotor_target: float
    cushion_gain: float
    cushion_deceleration: float
    touchdown_rate: float
    pitch_rate: float = math.radians(12.0)
    governor_gain: float = 0.5
    attitude_gain: float = 1.5
    rate_gain: float = 1.0
    collective_limits: tuple[float, float] = (math.radians(-2.0), math.radians(16.0))
    cyclic_limits: tuple[float, float] = (math.radians(-12.0), math.radians(12.0))

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            if not all(isinstance(x, int | float) and math.isfinite(x) for x in vals):
                raise TrackerError(f"ScheduleParameters.{f.name} = {v!r} must be finite")
        for name in ("flare_height", "flare_ramp", "level_height", "rotor_target", "cushion_gain",
                     "cushion_deceleration", "touchdown_rate", "pitch_rate", "governor_gain",
                     "attitude_gain", "rate_gain"):  # fmt: skip
            if getattr(self, name) < 0.0:
                raise TrackerError(f"ScheduleParameters.{name} = {getattr(self, name)!r} must be >= 0")
        if self.flare_ramp <= 0.0 or self.level_height <= 0.0:
            raise TrackerError("ScheduleParameters.flare_ramp and level_height must be > 0 m")

    def theta_target(self, h: float) -> float:
        """Pitch-attitude target at height ``h`` (m), rad."""
        if h >= self.flare_height:
            return self.theta_glide
        if h >= self.flare_height - self.flare_ramp:
            return self.theta_glide + (self.theta_flare - self.theta_glide) * (self.flare_height - h) / self.flare_ramp
        if h >= self.level_height:
            return self.theta_flare
        return self.theta_land + (self.theta_flare - self.theta_land) * max(h, 0.0) / self.level_height


def schedule_control(
    x: FloatArray, theta_cmd: float, p: ScheduleParameters, auto: tuple[float, float], omega0: float, dt: float
) -> tuple[FloatArray, float]:
    """One step of the scheduled law: controls ``(θ_0, θ_1s)`` (rad) and the new attitude command (rad).

    A pure function: ``theta_cmd`` is the law's only state (the rate-limited attitude command); ``auto`` is
    the steady-autorotation ``(collective, cyclic)`` the law works around.
    """
    h = max(-float(x[State3.Z]), 0.0)
    step = p.pitch_rate * dt
    theta_cmd = theta_cmd + min(max(p.theta_target(h) - theta_cmd, -step), step)
    col0, cyc0 = auto
    cyc = cyc0 + p.attitude_gain * (theta_cmd - float(x[State3.THETA])) - p.rate_gain * float(x[State3.Q])
    vz_max = math.sqrt(p.touchdown_rate**2 + 2.0 * p.cushion_deceleration * h)
    col = col0 + p.governor_gain * (float(x[State3.OMEGA]) / omega0 - p.rotor_target)
    col += p.cushion_gain * max(0.0, float(x[State3.VZ]) - vz_max)
    u = np.array([min(max(col, p.collective_limits[0]), p.collective_limits[1]),
                  min(max(cyc, p.cyclic_limits[0]), p.cyclic_limits[1])])  # fmt: skip
    return u, theta_cmd


#: Schedule for the paper's 6-DOF case s0 (eq 30). Its parameters were chosen by a Nelder-Mead search on the
#: *6-DOF* touchdown that the tracker achieves with the default gains (each candidate is a 3-DOF rollout of
#: this law, then tracked), because the schedules that are best for the 3-DOF touchdown alone (differential
#: evolution: v_x 2.5 m/s, v_z 2.2 m/s at best, rotor down to 62-67 %) spend their rotor energy in a slow final
#: descent that the 6-DOF cannot afford. In the 3-DOF model (ground effect off) this schedule lands at
#: v_x 3.8 m/s, v_z 3.1 m/s with the rotor at 68 % at its lowest; see the tracker tests for the 6-DOF result.
PAPER_6DOF_SCHEDULE = ScheduleParameters(
    theta_glide=math.radians(-3.087),
    flare_height=45.446,
    flare_ramp=8.333,
    theta_flare=math.radians(20.892),
    level_height=13.342,
    theta_land=math.radians(4.248),
    rotor_target=1.019,
    cushion_gain=0.336,
    cushion_deceleration=3.0,
    touchdown_rate=1.5,
    collective_limits=(math.radians(-4.0), math.radians(16.0)),
    cyclic_limits=(math.radians(-15.0), math.radians(15.0)),
)


def scheduled_autorotation(
    x0: FloatArray | None = None,
    *,
    schedule: ScheduleParameters = PAPER_6DOF_SCHEDULE,
    ground_effect: bool = False,
    dt: float = 0.05,
    n_points: int = 20,
) -> Trajectory:
    """A flyable 3-DOF autorotation landing from ``x0`` under the scheduled law (:func:`schedule_control`).

    The law is flown by :func:`autorot.planning.rollout` (which calls the policy once per step, in order);
    the rate-limited attitude command is carried between calls in a closure.

    Parameters
    ----------
    x0 : ndarray, shape (6,), optional
        Initial 3-DOF state (SI); default the paper's 6-DOF case s0.
    schedule : ScheduleParameters
        Default: tuned for s0.
    ground_effect : bool
        3-DOF ground effect (off by default: the 6-DOF model has none, spec B.7).
    dt : float
        Rollout step, s (the paper's 0.05 s).
    n_points : int
        Hermite knots of the smooth reference (the paper's 20).

    Returns
    -------
    Trajectory

    Examples
    --------
    >>> tr = scheduled_autorotation()
    >>> tr.termination.value, bool(5.0 < tr.t[-1] < 10.0)
    ('touchdown', True)
    """
    x0 = paper_6dof_initial_state() if x0 is None else np.asarray(x0, dtype=float)
    if x0.shape != (len(State3),) or not np.all(np.isfinite(x0)):
        raise TrackerError(f"x0 must be 6 finite 3-DOF states (z, v_x, v_z, theta, q, Omega), got {x0!r}")
    params = ModelParams(options=ModelOptions(ground_effect=ground_effect))
    trim = trim_autorotation(float(np.clip(x0[State3.VX], 0.0, 60.0)), params)
    auto = (trim.collective, trim.cyclic)
    omega0 = params.vehicle.rotor_speed_nominal
    theta_cmd = [float(x0[State3.THETA])]

    def policy(x: FloatArray) -> FloatArray:
        u, theta_cmd[0] = schedule_control(x, theta_cmd[0], schedule, auto, omega0, dt)
        return u

    r = rollout(x0, policy, params, dt=dt, t_max=30.0)
    return trajectory_from_rollout(r, n_points=n_points)

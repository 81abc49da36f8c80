"""The value function's greedy policy flown as a feedback law on the 6-DOF model (closed-loop replanning at ~19 Hz).

A plan of :func:`autorot.planning.planner.plan` is the greedy rollout of the value function's policy on the 3-DOF
model: at every 0.05 s step the control that minimises the Bellman objective at the state reached, held for the
step. Replanning from the current 6-DOF state every 0.05 s and flying the first step of each new plan is therefore
exactly this: every ``options.policy_period`` the 6-DOF state is mapped to the 3-DOF planning state, the policy is
asked for its greedy control there (the first control of the plan from that state; a test checks the equality),
and the control is held until the next call. No trajectory is tracked, so there is nothing for a tracking error to
accumulate in: what the 6-DOF does differently from the 3-DOF model (blade stall, lag of the flapping and
inflow, a mass or wind the planner does not know) is answered by the next call from the state it led
to. Each call costs one greedy step (0.33 ms median in the seed-0 sweep, README), not a whole plan (32 ms on
2 threads, README planner speed).

The roll, heading and pitch-hold integrators have no anti-windup (the tracker's inner loop has): the cyclic and
pedal limits are not reached in the paper-start flights (at most 80 % of the cyclic limit), but a flight that
reaches them would wind up.

What is flown (one :class:`PolicyFeedback` step at the inner loop's rate ``gains.period``; the tracker's gains of
:mod:`autorot.tracking.tracker` for the inner loops):

* **collective**: the policy's θ0, shifted by the trim difference of the two models at the entry speed
  (``Δθ0 = θ0,6DOF trim − θ0,3DOF trim``: the 6-DOF rotor's NACA 0012 table against the 3-DOF model's linear
  lift and lumped drag, README "The 6-DOF simulator against its references");
* **longitudinal cyclic**: the policy's θ1s shifted likewise, plus a model-following correction that steers the
  6-DOF pitch towards the 3-DOF model's response to the same control: ``K (θ_3 − θ) + D (q_3 − q)`` with
  (θ_3, q_3) the 3-DOF RK4 prediction over one policy period from the mapped state, K and D the tracker's pitch
  gains times ``options.pitch_following``;
* **lateral cyclic and pedal**: the tracker's roll and heading stabilisers (PI with rate damping) holding wings
  level and the entry heading (the 3-DOF problem is longitudinal);
* **slow-landing reset** (spec A, paper sec. 5.2): with the lowest wheel at or below ``options.reset_height``
  (2 m) the pitch attitude is held where it was at the reset, capped at ``options.landing_pitch_max``, by the
  tracker's pitch PI about the trim cyclic (as the tracker's inner loop; about the policy's last cyclic instead,
  which the step-to-step search leaves anywhere in its range, 43 of the 200 sweep runs of seed 0 touched
  down pitched beyond 12°, up to 15°); collective stays with the policy (the cushion is the value function's).

The 3-DOF state given to the policy (:func:`policy_state`) is :func:`~autorot.tracking.replan.three_dof_state`
with one change: its height is that of the **lowest wheel** (``options.height = "wheel"``), because the 3-DOF
model lands at z = 0 and the 6-DOF lands when its lowest gear point does. In the flare (θ ≈ 12°) the tail wheel,
9 m aft of the CG, hangs ~1.5 m below the level-attitude reference point: with the reference point's height
(``"track"``) 2 of seed-1 sweep draws 0-79 landed, with the wheel's 30. A state
outside the value function's box is clamped into it before the call, and counted
(:attr:`FeedbackResult.clamped_calls`), so that the policy never extrapolates; the rotor speed below the box
floor is the usual reason: the default box ends at 62 %, a reserve above the verdict's 60 % floor
(:class:`~autorot.dp.problem.Problem`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..model.longitudinal import rk4
from ..model.trim import trim_level
from ..planning.policy import ValuePolicy
from ..sim6dof import (
    Control,
    HelicopterModel,
    Mode,
    SimConfig,
    Simulator,
    TimeHistory,
    TouchdownState,
    TrimResult,
    trim_level_flight,
)
from ..sim6dof import initial_state as initial_6dof_state
from ..vehicle import Vehicle
from ._gains import TrackerGains, load_gains
from .replan import three_dof_state
from .tracker import (
    _SIGN_PITCH,
    _SIGN_ROLL,
    _SIGN_YAW,
    SPEED_RANGE_MPS,
    SafeLandingLimits,
    TrackerError,
    check_start_state,
    measure,
    touchdown_dict,
)

__all__ = ["FeedbackOptions", "FeedbackResult", "PolicyFeedback", "fly_feedback", "policy_state"]

FloatArray = NDArray[np.float64]

HEIGHT_SOURCES = ("wheel", "track")
VELOCITY_SOURCES = ("ground", "air", "blend")
#: Longest flight of :func:`fly_feedback` before the run is stopped in the air, s.
MAX_DURATION_S = 120.0


@dataclass(frozen=True, kw_only=True)
class FeedbackOptions:
    """Settings of :class:`PolicyFeedback` (module docstring; each default was measured on seed-1 sweep draws).

    Parameters
    ----------
    policy_period : float
        Time between policy calls, s (rounded to a whole number of inner-loop steps). 0.05 s is the planner's
        step (planner.md sec. 5): the control the value function was computed for is held this long.
    reset_height : float
        Lowest-wheel height of the slow-landing reset, m: 2 m. Spec A's 1 m is the ADRC tracker's reset (kept
        there); for this law it was measured on sweep draws 0-79 of seed 1 (the reported
        sweep is seed 0): 0.5 / 1 / 1.5 / 2 / 3 m landed 7 / 22 / 28 / 30 / 22, and of the 8 paper starts
        1 m landed 3, 1.5 m and 2 m all 8, 2 m with the wider margins (rotor >= 60.9 % against 60.0 %).
    landing_pitch_max : float
        Cap on the pitch attitude held after the reset, rad: eq 28's 12°, where the value function's plans touch
        down. Lower caps trade pitch failures for rotor-floor ones (a flatter cushion needs more collective):
        on sweep draws 0-79 of seed 1 (the reported sweep is seed 0) 12° landed 6 (21 failed
        on pitch), 10° (the problem's landing aim) 9 and 9° 4; but 10° landed 2 of the 8 paper starts against
        12°'s 5, so 12° stays.
    pitch_following : float
        Scale on the tracker's pitch K and damping in the model-following correction (0: the policy's cyclic
        alone). On seed-1 sweep draws 0-79, 1 landed 30 and 0 landed 28; in the first version (1 m reset, hold
        about the last cyclic) 5 against 2 of seed-0 draws 0-19, and 2 and 4 broke the 6dof start (the
        correction fights the policy's step-to-step cyclic changes; README).
    height : {"wheel", "track"}
        Height given to the policy: the lowest wheel's, or the 3-DOF reference point's (level-attitude gear).
    velocity : {"ground", "air"}
        Velocity given to the policy: the earth (ground) velocity, or the velocity relative to the air (needs the
        wind, :func:`fly_feedback`'s ``wind``: an ideal wind estimate). The 3-DOF problem has no wind; its
        touchdown limits are ground-relative and its aerodynamics air-relative, so neither is exact. On seed-1
        sweep draws 0-79 "ground" landed 30 and "air" 18, hence the default. "blend": the
        air-relative velocity above ``blend_heights[1]``, the ground's below ``blend_heights[0]``, linear in the
        policy's height (``height``) between (also needs the wind). Measured on the same draws:
        blend 5-20 m landed 25, 30-60 m 28, so "ground" stays.
    blend_heights : tuple of 2 float
        The band of "blend", m (lower < upper).
    """

    policy_period: float = 0.05
    reset_height: float = 2.0
    landing_pitch_max: float = math.radians(12.0)
    pitch_following: float = 1.0
    height: str = "wheel"
    velocity: str = "ground"
    blend_heights: tuple[float, float] = (5.0, 20.0)

    def __post_init__(self) -> None:
        checks = (("policy_period", self.policy_period, 0.0, 1.0), ("reset_height", self.reset_height, 0.0, 10.0),
                  ("landing_pitch_max", self.landing_pitch_max, 0.0, math.pi / 4),
                  ("pitch_following", self.pitch_following, -1e-300, 10.0))  # fmt: skip
        for name, v, lo, hi in checks:
            if not (isinstance(v, int | float) and math.isfinite(v) and lo < v <= hi):
                raise TrackerError(f"FeedbackOptions.{name} = {v!r} is outside the allowed range ({lo:g}, {hi:g}]")
        if self.height not in HEIGHT_SOURCES:
            raise TrackerError(f"FeedbackOptions.height = {self.height!r}: expected one of {', '.join(HEIGHT_SOURCES)}")
        if self.velocity not in VELOCITY_SOURCES:
            raise TrackerError(f"FeedbackOptions.velocity = {self.velocity!r}: expected one of "
                               f"{', '.join(VELOCITY_SOURCES)}")  # fmt: skip
        band = self.blend_heights
        ok = isinstance(band, tuple) and len(band) == 2 and all(isinstance(b, int | float) for b in band)
        if not (ok and 0.0 <= band[0] < band[1] <= 200.0):
            raise TrackerError(f"FeedbackOptions.blend_heights = {self.blend_heights!r}: need 0 <= lower < upper "
                               "<= 200 m")  # fmt: skip


def policy_state(x: FloatArray, model: HelicopterModel, height: str = "wheel") -> FloatArray:
    """The 3-DOF state the policy is asked at for the 6-DOF state ``x`` (module docstring): SI, not clamped."""
    return three_dof_state(x, model, "wheel" if height == "wheel" else "reference")


@dataclass(frozen=True, kw_only=True)
class FeedbackLog:
    """One row per policy call: time (s), the mapped 3-DOF state (SI, before clamping), the policy's controls
    (θ0, θ1s, rad) and whether the state was clamped into the box (the reset's time is the result's)."""

    t: FloatArray
    x3: FloatArray
    u3: FloatArray
    clamped: NDArray[np.bool_]


class PolicyFeedback:
    """``controller(t, x, u_prev)`` of :meth:`Simulator.run <autorot.sim6dof.Simulator.run>` flying ``policy``
    (module docstring). Call :meth:`log` after the run for the policy-rate record."""

    def __init__(self, policy: ValuePolicy, model: HelicopterModel, trim6: TrimResult, *, dt: float,
                 gains: TrackerGains | None = None, options: FeedbackOptions | None = None,
                 wind: Callable[[float], FloatArray] | None = None) -> None:  # fmt: skip
        if not isinstance(policy, ValuePolicy):
            raise TrackerError(f"policy must be an autorot.planning.policy.ValuePolicy, got {type(policy).__name__}")
        self.options = FeedbackOptions() if options is None else options
        if self.options.velocity != "ground" and wind is None:
            raise TrackerError(f"FeedbackOptions.velocity = {self.options.velocity!r} needs the wind (wind=...), "
                               "none was given")  # fmt: skip
        self.wind = wind
        self.policy = policy
        self.problem = policy.problem
        self.model = model
        self.gains = load_gains() if gains is None else gains
        self.every = max(1, round(self.gains.period / dt))
        self.h = self.every * dt
        self.policy_every = max(1, round(self.options.policy_period / self.h))
        self.u_trim = np.array(trim6.controls, dtype=float)
        trim3 = trim_level(float(trim6.speed), self.problem.model)
        self.offset = np.array([self.u_trim[Control.COLLECTIVE] - trim3.collective,
                                self.u_trim[Control.LONGITUDINAL_CYCLIC] - trim3.cyclic])  # fmt: skip
        self._lower = np.asarray(self.problem.state_lower, dtype=float)
        self._upper = np.asarray(self.problem.state_upper, dtype=float)
        self.calls = 0
        self.u = self.u_trim.copy()
        self.integral = np.zeros(3)
        self.u3 = np.zeros(2)
        self.predicted = np.zeros(6)
        self.reset_at: float | None = None
        self.hold = 0.0  # pitch attitude held after the reset, rad
        self.policy_seconds = 0.0
        self.rows: list[tuple] = []

    def _ask_policy(self, t: float, x: FloatArray) -> None:
        x3 = policy_state(x, self.model, self.options.height)
        share = self._air_share(-float(x3[0]))
        if share > 0.0:
            w = np.asarray(self.wind(t), dtype=float)  # type: ignore[misc]  (checked in __init__)
            x3[1] -= share * w[0]
            x3[2] -= share * w[2]
        xc = np.clip(x3, self._lower, self._upper)
        xc[0] = min(xc[0], -1e-6)  # on the ground face the policy has nothing to choose
        clamped = bool(np.any(xc != x3))
        t0 = time.perf_counter()
        self.u3 = self.policy(xc)
        self.policy_seconds += time.perf_counter() - t0
        self.predicted = rk4(xc, self.u3, self.policy_every * self.h, self.problem.model)
        self.rows.append((t, x3, self.u3.copy(), clamped))

    def _air_share(self, height: float) -> float:
        """How much of the wind is taken out of the policy's velocity at ``height`` (m): 0 ground, 1 air."""
        if self.options.velocity == "ground":
            return 0.0
        if self.options.velocity == "air":
            return 1.0
        lo, hi = self.options.blend_heights
        return min(max((height - lo) / (hi - lo), 0.0), 1.0)

    def __call__(self, t: float, x: FloatArray, u_prev: FloatArray) -> FloatArray:
        if self.calls % self.every == 0:
            self.u = self._step(t, np.asarray(x, dtype=float), self.calls // self.every)
        self.calls += 1
        return self.u

    def _step(self, t: float, x: FloatArray, k: int) -> FloatArray:
        g, opt, h = self.gains, self.options, self.h
        m = measure(x, self.model.gear, self.model.vehicle.rotor_speed_nominal)
        if self.reset_at is None and m.height <= opt.reset_height:
            self.reset_at = t
            self.hold = min(float(m.euler[1]), opt.landing_pitch_max)
            self.integral[1] = 0.0
        if k % self.policy_every == 0:
            self._ask_policy(t, x)
        phi, theta, psi = (float(a) for a in m.euler)
        dpsi = math.remainder(psi, 2.0 * math.pi)  # entry heading 0 (the 6-DOF trims heading north)
        pitch_target = self.hold if self.reset_at is not None else float(self.predicted[3])
        err = np.array([-phi, pitch_target - theta, -dpsi])
        rate_err = np.array([0.0, 0.0 if self.reset_at is not None else float(self.predicted[4]), 0.0]) - m.rates
        self.integral += h * err
        lim = g.limits
        lat = self.u_trim[Control.LATERAL_CYCLIC] + _SIGN_ROLL * (g.roll.k * err[0] + g.roll.i * self.integral[0]
                                                                  + g.roll.damping * rate_err[0])  # fmt: skip
        ped = self.u_trim[Control.PEDAL] + _SIGN_YAW * (g.yaw.k * err[2] + g.yaw.i * self.integral[2]
                                                        + g.yaw.damping * rate_err[2])  # fmt: skip
        if self.reset_at is not None:  # the tracker's pitch PI about the trim holds the reset attitude
            lon = self.u_trim[Control.LONGITUDINAL_CYCLIC] + _SIGN_PITCH * (
                g.pitch.k * err[1] + g.pitch.i * self.integral[1] + g.pitch.damping * rate_err[1])  # fmt: skip
        else:
            follow = opt.pitch_following * (g.pitch.k * err[1] + g.pitch.damping * rate_err[1])
            lon = self.u3[1] + self.offset[1] + _SIGN_PITCH * follow
        u = np.empty(4)
        u[Control.COLLECTIVE] = self.u3[0] + self.offset[0]
        u[Control.LATERAL_CYCLIC] = min(max(lat, -lim.cyclic), lim.cyclic)
        u[Control.LONGITUDINAL_CYCLIC] = min(max(lon, -lim.cyclic), lim.cyclic)
        u[Control.PEDAL] = min(max(ped, -lim.pedal), lim.pedal)
        return u

    def log(self) -> FeedbackLog:
        if not self.rows:
            return FeedbackLog(t=np.zeros(0), x3=np.zeros((0, 6)), u3=np.zeros((0, 2)), clamped=np.zeros(0, bool))
        t, x3, u3, clamped = zip(*self.rows, strict=True)
        return FeedbackLog(t=np.array(t), x3=np.array(x3), u3=np.array(u3), clamped=np.array(clamped, dtype=bool))


@dataclass(frozen=True, kw_only=True)
class FeedbackResult:
    """A 6-DOF flight under :class:`PolicyFeedback` (:func:`fly_feedback`).

    Attributes
    ----------
    history : TimeHistory
        The 6-DOF run (engine off from t = 0).
    log : FeedbackLog
        The policy calls.
    trim : TrimResult
        The power-on trim the flight left.
    options : FeedbackOptions
    controller_period, policy_period : float
        Inner-loop step and time between policy calls actually used, s.
    touchdown : TouchdownState or None
    landed_safely : bool
        ``safe.check`` of the touchdown and the flight's lowest rotor speed.
    min_rotor_pct : float
    reset_time : float or None
        Time of the slow-landing reset, s.
    policy_time_s : float
        Wall time spent in the policy, s (all calls).
    sim_time_s, wall_time_s : float
    """

    history: TimeHistory
    log: FeedbackLog
    trim: TrimResult
    options: FeedbackOptions
    controller_period: float
    policy_period: float
    touchdown: TouchdownState | None
    landed_safely: bool
    min_rotor_pct: float
    reset_time: float | None
    policy_time_s: float
    sim_time_s: float
    wall_time_s: float

    @property
    def policy_calls(self) -> int:
        return int(self.log.t.size)

    @property
    def clamped_calls(self) -> int:
        return int(np.count_nonzero(self.log.clamped))

    def to_dict(self) -> dict:
        """The ``autorot track --feedback --json`` object: the keys of ``autorot track`` but the tracking error
        (no reference is tracked), and the policy's under ``"feedback"``."""
        calls = self.policy_calls
        return {
            "touchdown": touchdown_dict(self.touchdown),
            "landed_safely": bool(self.landed_safely),
            "min_rotor_pct": float(self.min_rotor_pct),
            "sim_time_s": float(self.sim_time_s),
            "wall_time_s": float(self.wall_time_s),
            "feedback": {
                "policy_calls": calls,
                "policy_period_s": float(self.policy_period),
                "clamped_calls": self.clamped_calls,
                "policy_ms_mean": 1e3 * self.policy_time_s / calls if calls else None,
                "reset_time_s": self.reset_time,
            },
        }


def fly_feedback(
    policy: ValuePolicy,
    vehicle: Vehicle,
    *,
    speed: float | None = None,
    height: float | None = None,
    rotor_fraction: float = 1.0,
    gains: TrackerGains | None = None,
    options: FeedbackOptions | None = None,
    safe: SafeLandingLimits | None = None,
    model: HelicopterModel | None = None,
    trim: TrimResult | None = None,
    x0: FloatArray | None = None,
    wind: Callable[[float], FloatArray] | None = None,
    sim_config: SimConfig | None = None,
    duration_s: float = 40.0,
) -> FeedbackResult:
    """Fly ``policy`` as feedback (module docstring) on the 6-DOF model after an engine failure at t = 0.

    Either ``speed`` and ``height`` (m/s, m of the lowest wheel: a power-on level trim there, the paper's start;
    the rotor at ``rotor_fraction`` of its nominal speed at the failure, the paper's 95 / 90 % entries 6b, 6c)
    or ``x0`` with the ``trim`` the flight left (e.g. the state after an entry delay). ``duration_s`` bounds the
    flight (a run that has not touched down by then ends in the air: ``touchdown`` None, not safe).

    Raises
    ------
    TrackerError
        One line naming the bad value and the allowed range.
    """
    if not isinstance(vehicle, Vehicle):
        raise TrackerError(f"vehicle must be an autorot.Vehicle, got {type(vehicle).__name__}")
    if not (isinstance(duration_s, int | float) and 0.0 < duration_s <= MAX_DURATION_S):
        raise TrackerError(f"duration_s = {duration_s!r} s is outside the allowed range (0, {MAX_DURATION_S:g}] s")
    safe = SafeLandingLimits() if safe is None else safe
    model = HelicopterModel.from_vehicle(vehicle) if model is None else model
    if x0 is None:
        lo, hi = SPEED_RANGE_MPS
        if speed is None or height is None:
            raise TrackerError("fly_feedback needs speed and height (a trimmed start), or x0 with its trim")
        if not (math.isfinite(speed) and lo <= speed <= hi):
            raise TrackerError(f"speed = {speed!r} m/s is outside the trim range [{lo:g}, {hi:g}] m/s")
        if not (math.isfinite(height) and height > 0.0):
            raise TrackerError(f"height = {height!r} m must be a positive number")
        if not (math.isfinite(rotor_fraction) and 0.5 <= rotor_fraction <= 1.2):
            raise TrackerError(f"rotor_fraction = {rotor_fraction!r} is outside the allowed range [0.5, 1.2]")
        trim = trim_level_flight(model, float(speed)) if trim is None else trim
        if not trim.converged:
            raise TrackerError(f"6-DOF trim at {speed:g} m/s did not converge ({trim.status.value})")
        x0 = initial_6dof_state(model, trim, float(height), float(rotor_fraction))
    else:
        if trim is None:
            raise TrackerError("fly_feedback(x0=...) needs trim=..., the power-on trim the flight started from")
        x0 = check_start_state(x0, model)
    sim = Simulator(model, sim_config)
    ctl = PolicyFeedback(policy, model, trim, dt=sim.dt, gains=gains, options=options, wind=wind)
    t0 = time.perf_counter()
    hist = sim.run(x0, ctl, float(duration_s), u0=trim.controls, mode=Mode.ENGINE_OFF, wind=wind)
    wall = time.perf_counter() - t0
    min_rotor = float(np.min(hist.rotor_fraction))
    return FeedbackResult(history=hist, log=ctl.log(), trim=trim, options=ctl.options, controller_period=ctl.h,
                          policy_period=ctl.policy_every * ctl.h, touchdown=hist.touchdown,
                          landed_safely=safe.check(hist.touchdown, min_rotor), min_rotor_pct=100.0 * min_rotor,
                          reset_time=ctl.reset_at, policy_time_s=ctl.policy_seconds, sim_time_s=float(hist.t[-1]),
                          wall_time_s=wall)  # fmt: skip

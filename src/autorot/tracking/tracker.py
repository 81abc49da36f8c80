"""ADRC trajectory tracker of the paper's Fig. 1, flown on the 6-DOF S-58 simulator.

Structure (spec ``tracking_and_sixdof.md`` part A; Wang et al. 2020, sec. 3 and eq 26)::

    Trajectory (X, z, v_x, v_z)(tau)      tau: reference clock, synchronised with the height
      -> earth-velocity reference  v_ref = [v_x,traj,  K_y (0 - y),  K_z (z_traj - z) + v_z,traj]
         (the K_z term bounded; the descent rate capped by a near-ground envelope)
      -> reference TDs (2nd order, trajectory frame; paper Table 4 "TD speed v_ref")
      -> body-velocity reference   v_b,ref = R_body<-traj(phi, theta, psi - psi_0) v_ref          (eq 26)
      -> 3rd-order ADRC on v_xb, v_yb, v_zb (TD eq 23 + LESO + linear SEF, vectorised, :mod:`.adrc`);
         each channel's control is the 2nd derivative of its command, integrated twice here:
             v_xb -> pitch-attitude reference and its rate     (v_xb''' ~ -g d2(theta_ref)/dt2)
             v_yb -> roll-attitude reference and its rate      (v_yb''' ~ +g d2(phi_ref)/dt2)
             v_zb -> collective                                (v_zb''' ~ Z_theta0 d2(theta_0)/dt2)
      -> inner loop, one PI law on the attitude error with damping on the rate error per axis, on
         (phi, p), (theta, q), (psi, r); the yaw axis is the PI heading stabiliser (psi_ref = psi_0)
      -> (collective, lateral cyclic, longitudinal cyclic, pedal)

Near the ground (lowest wheel at or below ``slow_landing.reset_height``, 1.0 m, paper sec. 5.2) the
controller is reset, once and for good, to a slow-landing mode: the attitude references are brought to
wings level and ``slow_landing.theta`` at a limited rate, the horizontal channels stop tracking and the
vertical channel's reference becomes the constant descent rate ``slow_landing.descent_rate`` (or, optionally,
the profile ``sqrt(v_td² + 2 a_l h)``, ``slow_landing.landing_deceleration``). Above it envelopes shape the
landing: the pitch limit shrinks below ``slow_landing.envelope_height``; the descent-rate reference is capped
at ``sqrt(v_td² + 2 a h)`` and, below ``slow_landing.floor_height``, kept at least at ``sqrt(v_td² + 2 a_f h)``;
the forward-speed reference is capped at ``sqrt(v_x,td² + 2 a_x h)`` (``slow_landing.forward_deceleration``).
Two further near-ground limits exist, off in the packaged set (gains.toml says what they measured): a pitch
limit that keeps the tail wheel clear (:meth:`Tracker.tail_pitch_limit`) and a collective limit scheduled on
rotor speed (:meth:`Tracker.collective_limit`, :class:`EnergyGains`).

Choices against the printed paper (documented where they are made; the gain file says why for each number):

* eq 26's matrix ``[[cos θ, 0, −sin θ], [0, cos φ, 0], [sin θ, 0, cos θ]]`` is not a rotation for φ ≠ 0
  (its rows are not unit vectors and it leaves out every sin φ coupling). :func:`body_velocity_rotation`
  is the proper earth→body direction-cosine matrix of the 3-2-1 Euler angles; with φ = ψ = 0 it equals
  the printed matrix. The heading enters relative to the trajectory's heading ψ_0, so the reference is
  expressed in the trajectory frame, which the yaw stabiliser keeps aligned with the body.
* the printed lateral entry ``v_y,traj − v_y`` is read as a cross-track correction
  ``v_y,traj + K_y (y_traj − y)`` with ``y_traj = v_y,traj = 0`` (the trajectory is longitudinal); the
  printed form would feed the measured velocity back as its own reference.
* the channels' control is the second derivative of the command (not the command itself), and the known
  kinematic term ``−ω × v_b`` of the body-axis equations is compensated before the ESO (output and reference
  shifted by its integral, the error unchanged); without either the channels did not track (see gains.toml).
* the reference TDs act in the trajectory frame, before the rotation (a filtered body-axis reference lags the
  attitude, and the lag looks like a velocity error).
* the reference clock ``tau`` runs at ``1 + clock_gain (h_ref(tau) − h)`` (bounded), a path-following
  reading of the K_z term: the flare happens at its planned height even when the descent builds up late.
* heights: the trajectory's z refers to the 3-DOF model's point (wheels on the ground at level attitude);
  the tracker compares it with the CG height less the level-attitude gear depth, while the reset, the
  envelopes and touchdown use the lowest wheel (the tail wheel, in a flare).
* the paper's 3rd-order TD (eq 23) is the cascade of two 2nd-order TDs (see :func:`.adrc.td3_step`).
* the paper's NLSEF gains (Table 3) do not stabilise a triple integrator (see :func:`.adrc.paper_adrc_channel`);
  the channels use the bandwidth-parameterised linear ADRC, tuned in ``gains.toml``.

Known limit: the direct-method references
-----------------------------------------
The direct method's references (``--reference direct``) end on the bounds of the 3-DOF model: touchdown at
v_z 1.5 m/s, v_x 2.5 m/s, θ 10° and the rotor at 70 % (the floor), after a last ~1 s at full collective (16°)
with 2.0–2.6 g of thrust. The 6-DOF rotor cannot produce that: body fixed at v_x 4.5, v_z 6.7 m/s its
steady thrust peaks (blade stall) at 14-16° collective: 2.28 g at 100 % rotor speed, 1.82 g at 90 %, 1.38 g
at 80 % and 1.10 g at 70 %, where the 3-DOF model (no stall, ground effect) gives 3.09, 2.53, 2.03 and 1.59 g
at 16°. With the packaged gains the 6dof case lands at v_z 5.9 m/s (cases 1-4: 5.4, 6.4, 4.8, 8.8 m/s).
Gain changes (v_zb bandwidths 2/6 → 3.2/9.6 rad/s, its reference TD 20 → 80 m/s³, envelope 5.5 → 6 m/s²,
v_td 1.0 → 1.3 m/s, collective limit 14.5°, v_xb bandwidth 0.8 → 0.65 rad/s) bring it to 3.2 m/s (cases 1-4:
2.8, 4.1, 3.5, 3.5 m/s), but such runs end with the rotor at the 70 % floor: the aircraft reaches 1.5 m in
about the plan's state (v_z 4.2 against 4.6 m/s, rotor 80 against 82 %) and then makes 1.3–1.4 g where the
plan makes 1.5–2.0 g. The touchdown is also a knife edge in the gains, and the packaged set is tuned to the
s0 landing of the scheduled reference (tests/tracking/test_tracker_landing.py): 39 of 40 random sets near the
improved one broke it (v_z > 2 m/s or rotor < 70 %). A feedforward of the plan's collective, a reaction-time
term in the descent-rate envelope, a wall-clock or faster reference clock and a forward-speed envelope were
tried and measured no better. The fix is in the plan (a stall-limited thrust and margin on the terminal rotor
speed in the planning model), not in this tracker. A first step, measured: with the direct method's blade-loading
limit (``DirectOptions(blade_loading_max=0.12)``, C_T/σ at every RK4 stage) the 6dof case touches down at
v_z 4.45 m/s (from 5.85) but v_xb 7.0 m/s (from 4.0) with the rotor still at 92 %, case 1 at v_z 4.3, v_xb 6.8 m/s:
the limited plan is no longer beyond the rotor, and the remaining gap is the tracker's final second.

A study of the direct references (one run each, cached direct references flown with gain overrides; the CLI runs
``autorot track --case 6dof --reference direct --preset 6dof``). Two findings:

* the tail wheel: the S-58's tail wheel is 9 m aft of the CG, so above ~3° nose up it is the lowest point; the
  direct references touch down at θ 10° and flare at 17-24° below 5 m, where the 6-DOF touches tail first while
  the 3-DOF point is still 1-3 m up. :meth:`DirectOptions.for_6dof <autorot.baselines.direct.DirectOptions.for_6dof>`
  (blade loading 0.12, touchdown θ ≤ 3°) gives, with the packaged gains, v_z 3.33 m/s (from 4.45), but v_x 8.99;
* the forward speed: the tracker arrives at the reset 3 m/s faster than the plan (the 6-DOF's pitch is held
  below the plan's by the near-ground pitch limit). The forward-speed envelope (``slow_landing.forward_deceleration``,
  off in the packaged set) at 4 m/s² with ``collective_max`` 14.5° lands that reference at v_x 3.10, v_z 2.68 m/s,
  θ 5.9°, rotor ≥ 73.9 %; with v_zb bandwidths 2.5/7.5 rad/s and ref_r 40 at v_x 2.55, v_z 1.88 m/s, θ −1.3°,
  φ 0.4° -- every touchdown limit met -- but the rotor falls to 62 % in the last second (collective_max 12°:
  rotor 71.9 %, v_z 3.22). Still a knife edge (a_x 4.5: v_x 4.4; 5: v_x 5.6, v_z 6.8 m/s). Tighter references
  (rotor_speed_min 0.8 or 0.75 with θ_td 3°, touchdown_vx_max 1.0, pitch_limit 15-18°, pitch_rate_limit
  0.25 rad/s) made the 6dof NLP infeasible for IPOPT. No closed-loop safe landing yet.

The landing the near-ground gains are tuned on
----------------------------------------------
The FT-DP plan of the 6dof case (tests/tracking/data/ftdp_plan_6dof.npz) with the gains of the study above
touched down at v_z 5.81, v_xb 10.04 m/s: the plan keeps 11-14 m/s down to 5 m and ends in a slow 1.5 s
descent at 12° pitch over the last 1.5 m that its 3-DOF model (ground effect, no stall) affords and the 6-DOF
rotor does not. Retuned near-ground envelopes (gains.toml, found by random, differential-evolution and local
searches, ~3000 runs of ~1 s) land it: v_z 1.88, v_xb 2.36 m/s, θ 11.5° (tail wheel first), φ 1.2°, rotor ≥ 70.3 %. What
does it: the forward-speed envelope (2.7 m/s², binding from ~70 m at 20 m/s) flares the aircraft early, to
~22°, converting speed while the descent still drives the rotor; an earlier, softer descent-rate envelope
(4.26 m/s²) with a floor below 4.3 m (no slow final descent); a pitch held near 12° through the last metre
(``theta_max`` 12.48°, ``attitude_rate`` 2.54°/s; levelling lifts the tail wheel and prolongs the float, each
second of which costs ~20 % rotor speed); a faster vertical channel (2.5 / 7.5 rad/s). The margin is small
(rotor 0.3 % above the floor) and the landing is a knife edge: 10 of 22 one-parameter changes of ±5 % stay safe.
The tail-wheel pitch limit and the rotor-speed collective limiter were measured and do not help: the energy is
short before the cushion, not in it. The same gains on other references: the scheduled reference v_z 2.64,
v_x 1.64 m/s, rotor 67.5 %; the direct reference (``--preset 6dof``) v_z 2.86, v_x 2.62 m/s, rotor 62.6 %; the
FT-DP plans of cases 1-4 v_z / v_x 1.42 / 2.18 (rotor 67.5 %), 3.80 / 4.25, 5.09 / 4.27, 4.16 / 6.90 m/s: unsafe.

Examples
--------
The body-velocity reference rotation is orthonormal and equals the printed matrix at φ = ψ = 0:

>>> r = body_velocity_rotation(0.0, math.radians(10.0), 0.0)
>>> np.allclose(r @ r.T, np.eye(3)), round(float(r[0, 2]), 4)
(True, -0.1736)
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..model import State as State3
from ..model._params import TOUCHDOWN_OPTIONS
from ..planning import Trajectory
from ..sim6dof import (
    Control,
    HelicopterModel,
    Mode,
    SimConfig,
    Simulator,
    State,
    TimeHistory,
    TouchdownState,
    TrimResult,
    earth_velocity,
    euler_angles,
    initial_state,
    lowest_wheel_height,
    trim_level_flight,
)
from ..sim6dof.run import SPEED_RANGE_MPS
from ..vehicle import Vehicle
from ._gains import (
    AxisGains,
    ChannelGains,
    ControlLimits,
    EnergyGains,
    SlowLandingGains,
    TrackerError,
    TrackerGains,
    default_gains_path,
    load_gains,
)
from ._reference import (
    PAPER_6DOF_SCHEDULE,
    ScheduleParameters,
    constant_velocity_trajectory,
    paper_6dof_initial_state,
    scheduled_autorotation,
)
from .adrc import ADRCChannel, ADRCState, td2_step
from .replan import ReplanLog, Replanner

__all__ = [
    "PAPER_6DOF_SCHEDULE",
    "PAPER_TOUCHDOWN",
    "AxisGains",
    "ChannelGains",
    "ControlLimits",
    "EnergyGains",
    "Measurement",
    "Reference",
    "SafeLandingLimits",
    "ScheduleParameters",
    "SlowLandingGains",
    "TrackResult",
    "Tracker",
    "TrackerError",
    "TrackerGains",
    "TrackerLog",
    "TrackerMode",
    "TrackerState",
    "body_velocity_rotation",
    "constant_velocity_trajectory",
    "default_gains_path",
    "load_gains",
    "measure",
    "paper_6dof_initial_state",
    "sample_reference",
    "scheduled_autorotation",
    "track",
]

FloatArray = NDArray[np.float64]

# Sign of each control's effect on its body rate in the 6-DOF model (Control docstring and the step
# responses at 20 m/s: +theta_1s pitches nose up, +theta_1c rolls left, +pedal yaws nose left).
_SIGN_ROLL = -1.0
_SIGN_PITCH = 1.0
_SIGN_YAW = -1.0

#: The paper's 6-DOF touchdown (sec. 5.2, Fig. 7), edge units, for comparison in reports.
PAPER_TOUCHDOWN: dict[str, float] = {
    "vxb_mps": -0.14, "vyb_mps": 0.42, "vz_mps": 1.15, "phi_deg": 3.21, "theta_deg": -2.33, "rotor_pct": 75.0,
}  # fmt: skip

#: Longest extra flight after the trajectory's last time before the run is stopped, s.
MAX_EXTRA_TIME_S = 30.0


class TrackerMode(IntEnum):
    """Mode of the tracker."""

    TRACKING = 0  #: follows the trajectory (paper Fig. 1)
    SLOW_LANDING = 1  #: reset near the ground (paper sec. 5.2), latched


def braking_speed(v_end: float, deceleration: float, height: float) -> float:
    """``sqrt(v_end^2 + 2 a h)``: the speed from which a constant deceleration ``a`` (m/s^2) over the height
    ``h`` (m, clamped at 0) ends at ``v_end`` (m/s) on the ground (the tracker's near-ground envelopes)."""
    return math.sqrt(v_end**2 + 2.0 * deceleration * max(height, 0.0))


def body_velocity_rotation(phi: float, theta: float, psi: float = 0.0) -> FloatArray:
    """Earth→body direction-cosine matrix of the 3-2-1 Euler angles (eq 26, proper form).

    ``v_body = R v_earth`` with ``R = R_x(φ)ᵀ R_y(θ)ᵀ R_z(ψ)ᵀ``, the transpose of the body→earth matrix
    the simulator integrates, so ``R @ earth_velocity(x)`` gives the body velocity ``(u, v, w)``.

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch and yaw, rad. For the tracker ψ is the heading relative to the trajectory's.

    Returns
    -------
    ndarray, shape (3, 3)
        Orthonormal, determinant +1.

    Notes
    -----
    The paper prints ``[[cos θ, 0, −sin θ], [0, cos φ, 0], [sin θ, 0, cos θ]]``, which is this matrix at
    ``φ = ψ = 0`` but is not orthonormal otherwise (e.g. its middle row has length ``cos φ``).

    Examples
    --------
    >>> r = body_velocity_rotation(0.3, -0.2, 1.0)
    >>> bool(np.allclose(r @ r.T, np.eye(3))), round(float(np.linalg.det(r)), 12)
    (True, 1.0)
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [ct * cp, ct * sp, -st],
            [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
            [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct],
        ]
    )


# ----------------------------------------------------------------------------------------------------------
# Reference and measurement
# ----------------------------------------------------------------------------------------------------------


class Reference(NamedTuple):
    """The trajectory's reference at one instant (trajectory frame: x along the initial heading, z down)."""

    x: float  #: horizontal distance, m
    z: float  #: height coordinate, m (z = −height, down positive)
    vx: float  #: forward velocity, m/s
    vz: float  #: descent rate, m/s (down positive)
    theta: float = 0.0  #: planned pitch attitude, rad (the pitch feedforward's)
    q: float = 0.0  #: planned pitch rate, rad/s
    collective: float = 0.0  #: planned collective, averaged over COLLECTIVE_WINDOW_S, rad (the feedforward's)
    collective_rate: float = 0.0  #: its rate, rad/s


def sample_reference(trajectory: Trajectory, t: float, collective_integral: FloatArray | None = None
                     ) -> Reference:  # fmt: skip
    """The smooth (cubic Hermite) reference of ``trajectory`` at time ``t`` (s), held beyond its ends.

    Parameters
    ----------
    trajectory : Trajectory
        Planned landing; its ``reference`` splines give position and velocity.
    t : float
        Time since the engine failure, s.
    collective_integral : ndarray, optional
        :func:`held_integral` of the trajectory's collective, if the caller keeps it (:func:`reference_sampler`).

    Returns
    -------
    Reference
    """
    ref = trajectory.reference
    t0, t1 = float(ref.knots[0]), float(ref.knots[-1])
    tc = min(max(float(t), t0), t1)
    pos = ref.position(np.array(tc))
    vel = ref.velocity(np.array(tc))
    x = float(pos[0])
    if t > t1:  # past the end: hold the final velocity, keep the horizontal distance consistent
        x += float(vel[0]) * (t - t1)
    tt = np.asarray(trajectory.t, dtype=float)
    theta = float(np.interp(tc, tt, trajectory.x[:, State3.THETA]))
    q = float(np.interp(tc, tt, trajectory.x[:, State3.Q])) if t <= t1 else 0.0
    coll, coll_rate = _window_average(tt, trajectory.u[:, 0], tc, COLLECTIVE_WINDOW_S, collective_integral)
    return Reference(x=x, z=float(pos[1]), vx=float(vel[0]), vz=float(vel[1]), theta=theta, q=q, collective=coll,
                     collective_rate=coll_rate)  # fmt: skip


def held_integral(t: FloatArray, held: FloatArray) -> FloatArray:
    """The integral from t[0] of the piecewise-constant ``held`` (``held[i]`` over ``[t[i], t[i+1])``) at each t."""
    return np.concatenate([[0.0], np.cumsum(held * np.diff(t))])


def reference_sampler(trajectory: Trajectory) -> Callable[[float], Reference]:
    """``sample_reference`` of ``trajectory`` as a function of the time alone, the collective's integral taken
    once (the tracker calls it at every step)."""
    integral = held_integral(np.asarray(trajectory.t, dtype=float), trajectory.u[:, 0])
    return functools.partial(sample_reference, trajectory, collective_integral=integral)


def _window_average(t: FloatArray, held: FloatArray, tc: float, window: float,
                    integral: FloatArray | None = None) -> tuple[float, float]:  # fmt: skip
    """Mean of the piecewise-constant ``held`` (``held[i]`` over ``[t[i], t[i+1])``, the ends held beyond) over
    ``[tc - window/2, tc + window/2]``, and its rate of change: (value, rate). ``integral``: its
    :func:`held_integral`, if the caller keeps it."""
    a, b = tc - 0.5 * window, tc + 0.5 * window
    integral = held_integral(t, held) if integral is None else integral

    def cum(s: float) -> float:  # integral of the held signal from t[0] to s, extended by the end values
        if s <= t[0]:
            return (s - t[0]) * held[0]
        if s >= t[-1]:
            return integral[-1] + (s - t[-1]) * held[-1]
        return float(np.interp(s, t, integral))

    def at(s: float) -> float:
        return float(held[min(max(int(np.searchsorted(t, s, side="right")) - 1, 0), held.size - 1)])

    return (cum(b) - cum(a)) / window, (at(b) - at(a)) / window


class Measurement(NamedTuple):
    """What the tracker reads from the 6-DOF state (SI, rad)."""

    height: float  #: lowest wheel above the ground, m (touchdown, reset and near-ground envelopes)
    track_height: float  #: height the trajectory's z = -height means, m (the 3-DOF reference point's, by default)
    y: float  #: earth lateral position, m
    v_earth: FloatArray  #: (3,) earth velocity (north, east, down), m/s
    v_body: FloatArray  #: (3,) body velocity (u, v, w), m/s
    euler: FloatArray  #: (3,) roll, pitch, yaw, rad
    rates: FloatArray  #: (3,) body rates p, q, r, rad/s
    rotor: float = 1.0  #: hub rotor speed, fraction of Ω_0 (the rotor-energy limiter, :class:`EnergyGains`)


def measure(x: FloatArray, gear: FloatArray, rotor_speed_nominal: float | None = None,
            plan_height: str = "reference") -> Measurement:  # fmt: skip
    """Extract the tracker's measurement from a 6-DOF state ``x`` (wheel points ``gear``, (3, 3) m, body axes).

    ``track_height`` is the height a trajectory's z means (:attr:`Trajectory.height
    <autorot.planning.Trajectory>`, ``plan_height``). For ``"reference"`` it is the CG height less the depth of
    the lowest wheel below the CG at level attitude: the 3-DOF model's height, whose z = 0 is "wheels on the
    ground at level attitude" (model eq 12, z0). The lowest wheel itself moves by metres against it in a flare
    (the tail wheel is 9 m aft of the CG), which is right for the ground-contact logic but not for following a
    plan of the reference point. For ``"wheel"`` (a plan of the model whose height is the lowest wheel's,
    :class:`~autorot.model.ModelOptions` ``touchdown``) it is the lowest wheel's. ``rotor`` is
    ``Ω / rotor_speed_nominal`` (1.0 when the nominal speed is not given).
    """
    if plan_height not in TOUCHDOWN_OPTIONS:
        raise TrackerError(f"plan height = {plan_height!r}: expected one of {list(TOUCHDOWN_OPTIONS)}")
    wheel = lowest_wheel_height(x, gear)
    return Measurement(
        height=wheel,
        track_height=wheel if plan_height == "wheel" else float(-x[State.Z] - np.max(gear[:, 2])),
        y=float(x[State.Y]),
        v_earth=np.asarray(earth_velocity(x), dtype=float),
        v_body=np.array(x[State.U : State.W + 1], dtype=float),
        euler=np.array(euler_angles(x), dtype=float),
        rates=np.array(x[State.P : State.R + 1], dtype=float),
        rotor=1.0 if rotor_speed_nominal is None else float(x[State.OMEGA]) / float(rotor_speed_nominal),
    )


# ----------------------------------------------------------------------------------------------------------
# The controller: a pure step function with explicit state
# ----------------------------------------------------------------------------------------------------------


class TrackerState(NamedTuple):
    """Explicit state of :class:`Tracker` (arrays are never modified in place)."""

    ref_td: FloatArray  #: (3, 2) reference TDs (trajectory frame x, y, z): value (m/s), rate (m/s²)
    adrc: ADRCState  #: the three ADRC channels (vxb, vyb, vzb)
    command: FloatArray  #: (3, 2) θ_ref, φ_ref, collective (rad) and their rates (rad/s)
    integral: FloatArray  #: (3,) integrals of the roll, pitch, heading errors, rad·s
    kinematic: FloatArray  #: (3,) integral of the kinematic term -omega x v_b, m/s
    clock: float  #: reference time tau, s
    mode: TrackerMode
    #: (3, 2) feedforward added to the commands (θ_ref, φ_ref, collective) and their rates, rad, rad/s
    feedforward: FloatArray = np.zeros((3, 2))
    plan0: Reference | None = None  #: the plan at tau = 0 (the feedforward is the change from it)


class StepLog(NamedTuple):
    """Signals of one controller step, for plots and error statistics."""

    mode: TrackerMode
    clock: float  #: reference time the reference was taken at, s
    reference: Reference  #: the trajectory's reference at ``clock``
    v_ref: FloatArray  #: (3,) earth-velocity reference (trajectory frame), m/s
    vb_ref: FloatArray  #: (3,) body-velocity reference after the reference TDs, m/s
    attitude_ref: FloatArray  #: (3,) roll, pitch, heading references, rad
    collective: float  #: collective command, rad


# Rows of TrackerState.command and the sign that makes each channel's |b0| positive:
# v_xb' ~ -g theta, v_yb' ~ +g phi, v_zb' ~ Z_theta0 collective with Z_theta0 < 0 (more collective climbs).
COLLECTIVE_WINDOW_S = 0.3  # s, the plan's collective averaged over this for its feedforward
_CMD_THETA, _CMD_PHI, _CMD_COLLECTIVE = 0, 1, 2
_CHANNEL_SIGN = np.array([-1.0, 1.0, -1.0])


@dataclass(frozen=True, kw_only=True)
class Tracker:
    """The tracker of paper Fig. 1 with a fixed step and trim (see the module docstring).

    Each ADRC channel's control is the second derivative of its command, integrated twice here, so that the
    channel is a genuine 3rd-order one: ``v_xb''' ≈ −g θ_ref''``, ``v_yb''' ≈ g φ_ref''`` and
    ``v_zb''' ≈ Z_θ0 θ_0''``. The doubly integrated attitude references and their rates go to the inner loop,
    the collective straight to the swashplate; the command limits and rate limits act on the integrators, and
    the ESO is told the acceleration actually applied (anti-windup).

    Parameters
    ----------
    gains : TrackerGains
        Tuned gain set (:func:`load_gains`).
    u_trim : array_like, shape (4,)
        Controls of the trim the flight starts from, rad (:class:`~autorot.sim6dof.Control` order): the
        inner loop's operating point.
    psi0 : float
        Heading of the trajectory (the yaw stabiliser's reference), rad.
    h : float or None
        Controller step, s; ``None`` takes ``gains.period``.
    gear : array_like, shape (n, 3), optional
        Wheel contact points in body axes (x forward, z down), m: needed by the tail-wheel pitch limit
        (``slow_landing.tail_clearance``); without it that limit is off.

    Examples
    --------
    >>> trk = Tracker(gains=load_gains(), u_trim=np.radians([5.2, 1.7, 0.6, 4.0]), psi0=0.0)
    >>> eul = np.radians([-1.0, -3.2, 0.0])
    >>> v_earth = np.array([20.0, 0.0, 0.0])
    >>> m = Measurement(height=100.0, track_height=100.0, y=0.0, v_earth=v_earth,
    ...                 v_body=body_velocity_rotation(*eul) @ v_earth, euler=eul, rates=np.zeros(3))
    >>> s = trk.initial_state(m)
    >>> s, u, log = trk.step(s, lambda tau: Reference(x=20.0 * tau, z=-100.0, vx=20.0, vz=0.0), m)
    >>> bool(np.allclose(u, trk.u_trim, atol=1e-9))     # on the reference: a bumpless start on the trim
    True
    """

    gains: TrackerGains
    u_trim: FloatArray
    psi0: float = 0.0
    h: float | None = None
    gear: FloatArray | None = None
    adrc: ADRCChannel = field(init=False, repr=False)
    ref_r: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.gains, TrackerGains):
            raise TrackerError(f"Tracker.gains must be a TrackerGains, got {type(self.gains).__name__}")
        u = np.array(self.u_trim, dtype=float)
        if u.shape != (4,) or not np.all(np.isfinite(u)):
            raise TrackerError(f"Tracker.u_trim must be 4 finite angles in rad, got {self.u_trim!r}")
        u.setflags(write=False)
        object.__setattr__(self, "u_trim", u)
        if not math.isfinite(self.psi0):
            raise TrackerError(f"Tracker.psi0 must be finite, got {self.psi0!r}")
        h = self.gains.period if self.h is None else float(self.h)
        if not (math.isfinite(h) and 0.0 < h <= 0.1):
            raise TrackerError(f"Tracker.h = {self.h!r} s is outside the allowed range (0, 0.1] s")
        object.__setattr__(self, "h", h)
        if self.gear is not None:
            gear = np.array(self.gear, dtype=float)
            if gear.ndim != 2 or gear.shape[1] != 3 or gear.shape[0] < 1 or not np.all(np.isfinite(gear)):
                raise TrackerError(f"Tracker.gear must be (n, 3) finite wheel points in m, got shape {gear.shape}")
            gear.setflags(write=False)
            object.__setattr__(self, "gear", gear)
        g = self.gains
        ch = (g.vxb, g.vyb, g.vzb)
        adrc = ADRCChannel.from_bandwidth(
            h=h,
            b0=[c.b0 for c in ch],
            omega_c=[c.omega_c for c in ch],
            omega_o=[c.omega_o for c in ch],
            td_r=[c.td_r for c in ch],
        )
        object.__setattr__(self, "adrc", adrc)
        ref_r = np.array([c.ref_r for c in ch])
        ref_r.setflags(write=False)
        object.__setattr__(self, "ref_r", ref_r)

    def initial_state(self, m: Measurement) -> TrackerState:
        """A bumpless start: references and ADRC at rest on the measured body velocity, commands on the trim."""
        command = np.zeros((3, 2))
        command[_CMD_THETA, 0] = m.euler[1]
        command[_CMD_PHI, 0] = m.euler[0]
        command[_CMD_COLLECTIVE, 0] = self.u_trim[Control.COLLECTIVE]
        ref_td = np.zeros((3, 2))
        ref_td[:, 0] = body_velocity_rotation(0.0, 0.0, self.psi0) @ m.v_earth  # trajectory-frame velocity
        return TrackerState(
            ref_td=ref_td,
            adrc=self.adrc.initial_state(y0=m.v_body),
            command=command,
            integral=np.zeros(3),
            kinematic=np.zeros(3),
            clock=0.0,
            mode=TrackerMode.TRACKING,
        )

    def theta_limit(self, height: float) -> float:
        """Pitch-attitude limit at ``height`` (m): ``limits.theta``, shrinking near the ground (rad).

        Linear from ``limits.theta`` at ``slow_landing.envelope_height`` to ``slow_landing.theta_max`` at
        ``slow_landing.reset_height`` and below, so that the aircraft arrives with a landing attitude.
        """
        sl = self.gains.slow_landing
        top = self.gains.limits.theta
        low = min(sl.theta_max, top)
        span = sl.envelope_height - sl.reset_height
        s = 1.0 if span <= 0.0 else min(max((height - sl.reset_height) / span, 0.0), 1.0)
        return low + s * (top - low)

    def tail_pitch_limit(self, track_height: float, descent_rate: float) -> float:
        """Pitch-attitude limit (rad) that keeps the wheels aft of the CG ``slow_landing.tail_clearance`` clear.

        With the CG height predicted ``slow_landing.pitch_lead_time`` ahead, ``H = track_height + d_0 −
        v_z t_lead − c`` (``d_0`` the depth of the lowest wheel at level attitude, :func:`measure`), a wheel at
        body ``(x < 0, z)`` is clear at pitch θ (wings level) while ``z cos θ − x sin θ = R cos(θ − α) ≤ H``,
        i.e. ``θ ≤ α − arccos(H / R)`` with ``R = hypot(x, z)``, ``α = atan2(−x, z)``. The tail wheel of the
        S-58 (9 m aft) is then the binding one: the aircraft is levelled before the tail wheel can touch. Returns
        ``inf`` when the limit is off (``tail_clearance`` 0 or no gear) and never less than
        ``slow_landing.theta``, so that the landing attitude is always allowed.
        """
        sl = self.gains.slow_landing
        if sl.tail_clearance <= 0.0 or self.gear is None:
            return math.inf
        gear = self.gear
        big = float(np.max(gear[:, 2]))
        h_cg = track_height + big - max(descent_rate, 0.0) * sl.pitch_lead_time - sl.tail_clearance
        out = math.inf
        for x, z in gear[gear[:, 0] < 0.0][:, [0, 2]]:
            r = math.hypot(x, z)
            alpha = math.atan2(-x, z)
            lim = alpha - math.acos(min(max(h_cg / r, -1.0), 1.0))
            out = min(out, lim)
        return max(out, sl.theta)

    def collective_limit(self, rotor: float, height: float) -> float:
        """Largest collective command (rad) at rotor speed ``rotor`` (fraction of Ω_0) and lowest-wheel ``height`` (m).

        The rotor-energy limiter of :class:`EnergyGains`: ``limits.collective_max`` with the rotor above
        ``rotor_reserve + rotor_band`` or the wheel at or below ``cushion_height``, shrinking linearly to
        ``collective_reserve`` at ``rotor_reserve`` in between.
        """
        e = self.gains.energy
        top = self.gains.limits.collective_max
        if e.rotor_band <= 0.0 or height <= e.cushion_height:
            return top
        s = min(max((rotor - e.rotor_reserve) / e.rotor_band, 0.0), 1.0)
        low = min(max(e.collective_reserve, self.gains.limits.collective_min), top)
        return low + s * (top - low)

    def _integrate_commands(
        self,
        command: FloatArray,
        accel: FloatArray,
        mode: TrackerMode,
        theta_max: float,
        collective_max: float | None = None,
    ) -> FloatArray:
        """Advance the command double integrators by ``h`` under rate and value limits; return the new (3, 2)."""
        h = self.h
        lim = self.gains.limits
        sl = self.gains.slow_landing
        lo = np.array([-theta_max, -lim.phi, lim.collective_min])
        hi = np.array([theta_max, lim.phi, lim.collective_max if collective_max is None else collective_max])
        rate_max = np.array([lim.attitude_rate, lim.attitude_rate, lim.collective_rate])
        value, rate = command[:, 0], command[:, 1]
        new_rate = np.clip(rate + h * accel, -rate_max, rate_max)
        new_value = value + h * new_rate
        if mode is TrackerMode.SLOW_LANDING:
            # paper sec. 5.2 reset: attitude to wings level and slow_landing.theta at a limited rate
            target = np.array([sl.theta, 0.0])
            step = np.clip(target - value[:2], -sl.attitude_rate * h, sl.attitude_rate * h)
            new_value[:2] = value[:2] + step
            new_rate[:2] = step / h
        clipped = np.clip(new_value, lo, hi)
        new_rate = np.where(clipped != new_value, (clipped - value) / h, new_rate)
        return np.stack([clipped, new_rate], axis=-1)

    def _feedforward(self, ref: Reference, plan0: Reference, command: FloatArray, mode: TrackerMode,
                     theta_max: float, collective_max: float) -> FloatArray:  # fmt: skip
        """What is added to the commands (rows θ_ref, φ_ref, collective; columns value, rate) while tracking:
        ``pitch_feedforward`` times the plan's pitch change since tau = 0 (and its pitch rate),
        ``collective_feedforward`` times its collective change (window-averaged); cut where a sum would pass
        its limit."""
        g = self.gains
        out = np.zeros((3, 2))
        if mode is not TrackerMode.TRACKING:
            return out
        lim = g.limits
        rows = ((_CMD_THETA, g.pitch_feedforward, ref.theta - plan0.theta, ref.q, -theta_max, theta_max),
                (_CMD_COLLECTIVE, g.collective_feedforward, ref.collective - plan0.collective, ref.collective_rate,
                 lim.collective_min, collective_max))  # fmt: skip
        for row, k, value, rate, lo, hi in rows:
            if k <= 0.0:
                continue
            total = min(max(command[row, 0] + k * value, lo), hi)
            out[row] = total - command[row, 0], (k * rate if total == command[row, 0] + k * value else 0.0)
        return out

    def step(
        self, state: TrackerState, reference_at: Callable[[float], Reference], m: Measurement
    ) -> tuple[TrackerState, FloatArray, StepLog]:
        """One controller step ``h``: new state, controls (4,) in rad, and the step's signals.

        Parameters
        ----------
        state : TrackerState
        reference_at : callable
            ``reference_at(tau) -> Reference``: the trajectory's reference at reference time ``tau`` (s), e.g.
            :func:`reference_sampler` ``(trajectory)``; evaluated at ``state.clock``.
        m : Measurement
            Current measurement.
        """
        g = self.gains
        lim = g.limits
        sl = g.slow_landing
        h = self.h
        phi, theta, psi = (float(a) for a in m.euler)
        dpsi = math.remainder(psi - self.psi0, 2.0 * math.pi)
        mode = state.mode
        adrc_state = state.adrc
        ref_td = state.ref_td
        base_command = state.command
        if mode is TrackerMode.TRACKING and m.height <= sl.reset_height:
            # paper sec. 5.2: reset to the slow-landing mode; the vertical reference TD restarts on the
            # measured body velocity (bumpless), the observers keep their estimates
            mode = TrackerMode.SLOW_LANDING
            ref_td = ref_td.copy()
            ref_td[2] = (m.v_earth[2], 0.0)  # (the trajectory frame shares the earth's vertical)
            # the pitch feedforward is folded into the command, which the slow-landing mode then levels
            base_command = base_command.copy()
            base_command += state.feedforward
            state = state._replace(command=base_command, feedforward=np.zeros((3, 2)))

        ref = reference_at(state.clock)
        plan0 = state.plan0 if state.plan0 is not None else reference_at(0.0)
        clock = state.clock + h
        if mode is TrackerMode.TRACKING:
            # reference clock synchronised with height: it runs slower while the aircraft is above the
            # reference and faster below it, so that the flare and the cushion happen at their planned heights
            rate = 1.0 + g.clock_gain * (-ref.z - m.track_height)
            clock = state.clock + h * min(max(rate, g.clock_rate_min), g.clock_rate_max)
            # eq 26 input vector (see the module docstring for the lateral entry)
            dz = min(max(g.k_z * (ref.z + m.track_height), -g.z_correction_max), g.z_correction_max)
            v_ref = np.array([ref.vx, g.k_y * (0.0 - m.y), dz + ref.vz])
            if sl.floor_deceleration > 0.0 and m.height <= sl.floor_height:
                # descent-rate floor near the ground: no slow final descent (it drains the rotor)
                v_ref[2] = max(v_ref[2], braking_speed(sl.descent_rate, sl.floor_deceleration, m.height))
        else:
            vz_land = sl.descent_rate
            if sl.landing_deceleration > 0.0:  # a constant-deceleration profile down to v_td at the ground
                vz_land = braking_speed(sl.descent_rate, sl.landing_deceleration, m.height)
            v_ref = np.array([m.v_earth[0], m.v_earth[1], vz_land])
        # near-ground descent-rate envelope: a constant-deceleration profile down to v_td at the ground
        v_ref[2] = min(v_ref[2], braking_speed(sl.descent_rate, sl.deceleration, m.height))
        if mode is TrackerMode.TRACKING and sl.forward_deceleration > 0.0:
            # forward-speed envelope: the same constant-deceleration profile for v_x
            v_ref[0] = min(v_ref[0], braking_speed(sl.forward_speed, sl.forward_deceleration, m.height))
        # paper Table 4 "TD speed v_ref": shape the reference in the trajectory frame, where it is smooth;
        # the rotation into body axes (eq 26) comes after, so that it stays consistent with the measurement
        ref_td = td2_step(ref_td, v_ref, self.ref_r, h, h)
        vb_ref = body_velocity_rotation(phi, theta, dpsi) @ ref_td[:, 0]  # eq 26, proper rotation
        # known part of the channels' dynamics: the kinematic term -omega x v_b of the body-axis equations
        # (e.g. w' = q u + ..., u' = -q w + ...) is compensated by shifting output and reference alike by its
        # integral s, so the ESO sees body velocities free of the frame's rotation (the error is unchanged)
        kin = state.kinematic + h * np.cross(m.v_body, m.rates)  # s' = -omega x v = v x omega
        adrc_state, u = self.adrc.step(adrc_state, vb_ref - kin, m.v_body - kin)  # eqs 23-25
        theta_max = min(self.theta_limit(m.height), self.tail_pitch_limit(m.track_height, float(m.v_earth[2])))
        collective_max = self.collective_limit(m.rotor, m.height)
        command = self._integrate_commands(state.command, _CHANNEL_SIGN * u, mode, theta_max, collective_max)
        feedforward = self._feedforward(ref, plan0, command, mode, theta_max, collective_max)
        # the ESO must integrate the acceleration actually applied (limits, slow-landing override, feedforward)
        rate, rate_before = command[:, 1] + feedforward[:, 1], state.command[:, 1] + state.feedforward[:, 1]
        applied = _CHANNEL_SIGN * (rate - rate_before) / h
        adrc_state = adrc_state._replace(u=applied)

        theta_ref, q_ref = command[_CMD_THETA] + feedforward[_CMD_THETA]
        phi_ref, p_ref = command[_CMD_PHI]
        # inner loop: PI on the attitude error, damping on the rate error, per axis (Table 5 form)
        err = np.array([phi_ref - phi, theta_ref - theta, -dpsi])
        rate_err = np.array([p_ref, q_ref, 0.0]) - m.rates
        integral = state.integral + h * err
        axes = (g.roll, g.pitch, g.yaw)
        signs = (_SIGN_ROLL, _SIGN_PITCH, _SIGN_YAW)
        trims = (self.u_trim[Control.LATERAL_CYCLIC], self.u_trim[Control.LONGITUDINAL_CYCLIC],
                 self.u_trim[Control.PEDAL])  # fmt: skip
        limits = (lim.cyclic, lim.cyclic, lim.pedal)
        out = np.empty(3)
        for k in range(3):
            a: AxisGains = axes[k]
            raw = trims[k] + signs[k] * (a.k * err[k] + a.i * integral[k] + a.damping * rate_err[k])
            out[k] = min(max(raw, -limits[k]), limits[k])
            if out[k] != raw:  # anti-windup: do not integrate into the limit
                integral[k] = state.integral[k]
        controls = np.empty(4)
        controls[Control.COLLECTIVE] = command[_CMD_COLLECTIVE, 0] + feedforward[_CMD_COLLECTIVE, 0]
        controls[Control.LATERAL_CYCLIC] = out[0]
        controls[Control.LONGITUDINAL_CYCLIC] = out[1]
        controls[Control.PEDAL] = out[2]
        new_state = TrackerState(ref_td=ref_td, adrc=adrc_state, command=command, integral=integral, kinematic=kin,
                                 clock=clock, mode=mode, feedforward=feedforward, plan0=plan0)  # fmt: skip
        log = StepLog(mode=mode, clock=state.clock, reference=ref, v_ref=v_ref, vb_ref=vb_ref,
                      attitude_ref=np.array([phi_ref, theta_ref, self.psi0]),
                      collective=float(controls[Control.COLLECTIVE]))  # fmt: skip
        return new_state, controls, log


# ----------------------------------------------------------------------------------------------------------
# Closed loop on the simulator
# ----------------------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class SafeLandingLimits:
    """Safe-landing criteria: paper eq 28 and |φ| ≤ 10° (spec B), and the rotor never below 60 % of Ω_0.

    The rotor floor is that of planner.md §1's state box (60 %); the default :class:`~autorot.dp.Problem`'s box
    ends at 62 %, a reserve above it (the greedy policy lets the rotor slip ~1 % below its box's floor; a test
    keeps the reserve): spec B's safe landing is eq 28 with roll alone. The paper's SQP path constraint, 70 %, is
    reported beside it ("a figure to report, not a demand", issue 8); the README reports the
    closed-loop results at both floors (``SafeLandingLimits(rotor=0.70)``, ``--rotor-floor 70``).

    Parameters
    ----------
    vz : float
        Largest descent rate at touchdown, m/s.
    vx : float
        Largest ``|v_xb|`` at touchdown, m/s.
    theta, phi : float
        Largest ``|θ|``, ``|φ|`` at touchdown, rad.
    rotor : float
        Lowest rotor speed over the whole flight, fraction of Ω_0.
    """

    vz: float = 2.0
    vx: float = 3.0
    theta: float = math.radians(12.0)
    phi: float = math.radians(10.0)
    rotor: float = 0.60  # autorot.dp.problem.VERDICT_ROTOR_FLOOR (tracking does not import dp; a test keeps them equal)

    def __post_init__(self) -> None:
        for name in ("vz", "vx", "theta", "phi", "rotor"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0.0):
                raise TrackerError(f"SafeLandingLimits.{name} = {v!r} must be a positive number")

    def check(self, td: TouchdownState | None, min_rotor: float) -> bool:
        """True when ``td`` exists and meets every criterion and the rotor never fell below the floor."""
        return (
            td is not None
            and td.vz <= self.vz
            and abs(td.vxb) <= self.vx
            and abs(td.theta) <= self.theta
            and abs(td.phi) <= self.phi
            and min_rotor >= self.rotor
        )


@dataclass(frozen=True, kw_only=True)
class TrackerLog:
    """Controller-rate record of a tracked flight (SI, rad), one row per controller step.

    Attributes
    ----------
    t : (n,) s.   clock : (n,) reference time the reference was sampled at, s.
    mode : (n,) :class:`TrackerMode` values.
    ref_height, ref_vx, ref_vz : (n,) the trajectory's reference at ``clock`` (height m, earth velocities m/s).
    height : (n,) measured height of the 3-DOF reference point (:attr:`Measurement.track_height`), m.
    v_earth : (n, 3) measured earth velocity, m/s.
    v_ref : (n, 3) earth-velocity reference of eq 26 (with the K_z, K_y corrections), m/s.
    vb_ref : (n, 3) body-velocity references of the ADRC channels, m/s.   v_body : (n, 3) measured, m/s.
    attitude_ref : (n, 3) roll, pitch, heading references, rad.   collective : (n,) collective command, rad.
    """

    t: FloatArray
    clock: FloatArray
    mode: NDArray[np.int64]
    ref_height: FloatArray
    ref_vx: FloatArray
    ref_vz: FloatArray
    height: FloatArray
    v_earth: FloatArray
    v_ref: FloatArray
    vb_ref: FloatArray
    v_body: FloatArray
    attitude_ref: FloatArray
    collective: FloatArray

    @property
    def reset_time(self) -> float | None:
        """Time of the reset to the slow-landing mode, s (None if it never happened)."""
        idx = np.flatnonzero(self.mode == TrackerMode.SLOW_LANDING)
        return float(self.t[idx[0]]) if idx.size else None


class _Recorder:
    """Adapter from the pure :class:`Tracker` to the simulator's ``controller(t, x, u_prev)`` callback.

    The simulator calls it once per integration step ``dt``; the tracker runs every ``every`` steps
    (zero-order hold in between), so its step is exactly ``every * dt``.
    """

    def __init__(
        self,
        tracker: Tracker,
        trajectory: Trajectory,
        gear: FloatArray,
        every: int,
        rotor_speed_nominal: float,
        replanner: Replanner | None = None,
    ) -> None:
        self.tracker = tracker
        self.replanner = replanner
        self.trajectory = trajectory
        self.reference_at = reference_sampler(trajectory)
        self.gear = gear
        self.rotor_speed_nominal = rotor_speed_nominal
        self.every = every
        self.calls = 0
        self.state: TrackerState | None = None
        self.u = np.array(tracker.u_trim)
        self.rows: list[tuple] = []

    def __call__(self, t: float, x: FloatArray, u_prev: FloatArray) -> FloatArray:
        if self.calls % self.every == 0:
            m = measure(x, self.gear, self.rotor_speed_nominal, self.trajectory.height)
            if self.state is None:
                self.state = self.tracker.initial_state(m)
            elif self.replanner is not None and self.state.mode is TrackerMode.TRACKING:
                new = self.replanner.update(t, x)
                if new is not None:  # fly the new plan from its start (replan.py: bumpless)
                    self.reference_at = reference_sampler(new)
                    self.state = self.state._replace(clock=0.0)
            self.state, self.u, log = self.tracker.step(self.state, self.reference_at, m)
            ref = log.reference
            self.rows.append((t, log.clock, int(log.mode), -ref.z, ref.vx, ref.vz, m.track_height, m.v_earth, log.v_ref,
                              log.vb_ref, m.v_body, log.attitude_ref, log.collective))  # fmt: skip
        self.calls += 1
        return self.u

    def log(self) -> TrackerLog:
        cols = list(zip(*self.rows, strict=True))
        arr = [np.array(c, dtype=float) for c in cols]
        return TrackerLog(t=arr[0], clock=arr[1], mode=arr[2].astype(np.int64), ref_height=arr[3], ref_vx=arr[4],
                          ref_vz=arr[5], height=arr[6], v_earth=arr[7], v_ref=arr[8], vb_ref=arr[9], v_body=arr[10],
                          attitude_ref=arr[11], collective=arr[12])  # fmt: skip


def _rms(x: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


@dataclass(frozen=True, kw_only=True)
class TrackResult:
    """Result of :func:`track`: the 6-DOF run, the references, touchdown and the tracking statistics.

    Attributes
    ----------
    trajectory : Trajectory
        The reference that was flown.
    history : TimeHistory
        The 6-DOF run at the simulator's step (engine off from t = 0 unless ``engine_failure=False``).
    log : TrackerLog
        References and measurements at the controller's rate.
    trim : TrimResult
        The power-on level-flight trim the run started from.
    gains : TrackerGains
    controller_period : float
        Controller step actually used (a whole number of simulator steps), s.
    touchdown : TouchdownState or None
        None if the run ended in the air.
    landed_safely : bool
        :meth:`SafeLandingLimits.check` of the touchdown.
    min_rotor_pct : float
        Lowest hub (tachometer) rotor speed of the flight, percent of Ω_0.
    rms_tracking_error : dict
        RMS over the tracking mode (before the slow-landing reset) of the height error (m) and of the
        earth-velocity errors v_x, v_y, v_z (m/s) against the trajectory's reference.
    sim_time_s, wall_time_s : float
        Simulated time flown and wall time of the closed-loop simulation (after trim), s.
    replan : ReplanLog or None
        What the replanner did (``track(replanner=...)``); the errors above are then against the reference
        in force at each step. None: the open-loop plan was flown.
    """

    trajectory: Trajectory
    history: TimeHistory
    log: TrackerLog
    trim: TrimResult
    gains: TrackerGains
    controller_period: float
    touchdown: TouchdownState | None
    landed_safely: bool
    min_rotor_pct: float
    rms_tracking_error: dict[str, float]
    sim_time_s: float
    wall_time_s: float
    replan: ReplanLog | None = None

    def to_dict(self) -> dict:
        """The ``autorot track --json`` object (design.md contract)."""
        out = {
            "touchdown": touchdown_dict(self.touchdown),
            "landed_safely": bool(self.landed_safely),
            "min_rotor_pct": float(self.min_rotor_pct),
            "rms_tracking_error": {k: float(v) for k, v in self.rms_tracking_error.items()},
            "sim_time_s": float(self.sim_time_s),
            "wall_time_s": float(self.wall_time_s),
        }
        if self.replan is not None:  # design.md's keys, plus this one with replanning
            out["replan"] = self.replan.to_dict()
        return out


def touchdown_dict(td: TouchdownState | None) -> dict[str, float] | None:
    """The design.md ``"touchdown"`` object of a touchdown (edge units), None without one."""
    if td is None:
        return None
    return {"vxb_mps": td.vxb, "vyb_mps": td.vyb, "vz_mps": td.vz, "phi_deg": math.degrees(td.phi),
            "theta_deg": math.degrees(td.theta), "rotor_pct": 100.0 * td.rotor_fraction}  # fmt: skip


def check_start_state(x0: object, model: HelicopterModel) -> FloatArray:
    """``x0`` as a float copy if it is a finite 6-DOF state of ``model``, else one :class:`TrackerError` line."""
    x = np.array(x0, dtype=float)
    if x.shape != (model.layout.size,) or not np.all(np.isfinite(x)):
        raise TrackerError(f"x0 has shape {x.shape}: need {model.layout.size} finite 6-DOF state values")
    return x


def _check_trajectory(trajectory: object) -> Trajectory:
    if not isinstance(trajectory, Trajectory):
        raise TrackerError(f"trajectory must be an autorot.planning.Trajectory, got {type(trajectory).__name__}")
    t = np.asarray(trajectory.t, dtype=float)
    x = np.asarray(trajectory.x, dtype=float)
    if t.ndim != 1 or t.size < 2 or x.shape != (t.size, len(State3)):
        raise TrackerError(f"trajectory needs >= 2 samples of the 6 3-DOF states, got t {t.shape}, x {x.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))) or np.any(np.diff(t) <= 0.0):
        raise TrackerError("trajectory times must be finite and increasing and its states finite")
    if t[0] != 0.0:
        raise TrackerError(f"trajectory must start at t = 0 (the engine failure), starts at {t[0]!r} s")
    return trajectory


def track(
    trajectory: Trajectory,
    vehicle: Vehicle,
    *,
    gains: TrackerGains | None = None,
    engine_failure: bool = True,
    extra_time_s: float = 5.0,
    safe: SafeLandingLimits | None = None,
    model: HelicopterModel | None = None,
    trim: TrimResult | None = None,
    sim_config: SimConfig | None = None,
    x0: FloatArray | None = None,
    wind: Callable[[float], FloatArray] | None = None,
    replanner: Replanner | None = None,
) -> TrackResult:
    """Fly ``trajectory`` with the ADRC tracker on the 6-DOF simulator (``autorot track``).

    The 6-DOF model is trimmed in power-on level flight at the trajectory's initial forward speed (its
    attitude is the 6-DOF trim's), placed with its lowest wheel at the trajectory's initial height, its rotor
    speed set to the trajectory's initial one (the trim's is nominal), and the engine fails at t = 0. The
    tracker runs at ``gains.period`` (rounded to a whole number of simulator steps) until touchdown or
    ``extra_time_s`` past the trajectory's end.

    Parameters
    ----------
    trajectory : Trajectory
        A planned landing (any :class:`~autorot.planning.Trajectory`: the planner's or a rollout's).
    vehicle : Vehicle
    gains : TrackerGains, optional
        Default: the packaged tuned set (:func:`load_gains`).
    engine_failure : bool
        ``False`` keeps the rotor governed (power-on tracking, for tests and tuning).
    extra_time_s : float
        Flight allowed after the trajectory's last time, s, in ``[0, 30]``.
    safe : SafeLandingLimits, optional
        Touchdown criteria (default: paper eq 28 plus |φ| ≤ 10° and Ω ≥ 60 %).
    model : HelicopterModel, optional
        Built from ``vehicle`` when omitted.
    trim : TrimResult, optional
        A converged power-on level trim of ``model`` at the trajectory's initial speed (skips the trim).
    sim_config : SimConfig, optional
    x0 : ndarray, optional
        6-DOF state to start from instead of the trim placed at the trajectory's height (e.g. the state after
        an entry delay flown with frozen controls); needs ``trim``, the trim the flight left, whose controls
        are the inner loop's operating point. The engine is off from this state on.
    wind : callable, optional
        ``wind(t) -> (north, east, down)`` wind velocity in earth axes, m/s, at time ``t`` of this run
        (:meth:`Simulator.run <autorot.sim6dof.Simulator.run>`). ``None``: still air.
    replanner : Replanner, optional
        Closed-loop replanning (:mod:`autorot.tracking.replan`): while tracking, a new plan from the current
        state at the replanner's rate replaces the reference; its log is ``result.replan``. ``None``: the
        open-loop plan is flown.

    Returns
    -------
    TrackResult

    Raises
    ------
    TrackerError
        One line naming the bad value and the allowed range.
    """
    trajectory = _check_trajectory(trajectory)
    if not isinstance(vehicle, Vehicle):
        raise TrackerError(f"vehicle must be an autorot.Vehicle, got {type(vehicle).__name__}")
    gains = load_gains() if gains is None else gains
    if not isinstance(gains, TrackerGains):
        raise TrackerError(f"gains must be a TrackerGains, got {type(gains).__name__}")
    if not (isinstance(extra_time_s, int | float) and 0.0 <= extra_time_s <= MAX_EXTRA_TIME_S):
        raise TrackerError(
            f"extra_time_s = {extra_time_s!r} s is outside the allowed range [0, {MAX_EXTRA_TIME_S:g}] s"
        )
    safe = SafeLandingLimits() if safe is None else safe
    if not isinstance(safe, SafeLandingLimits):
        raise TrackerError(f"safe must be a SafeLandingLimits, got {type(safe).__name__}")
    x0_3 = np.asarray(trajectory.x[0], dtype=float)
    speed = float(x0_3[State3.VX])
    lo, hi = SPEED_RANGE_MPS
    if not lo <= speed <= hi:
        raise TrackerError(f"trajectory initial speed {speed:g} m/s is outside the trim range [{lo:g}, {hi:g}] m/s")
    height0 = -float(x0_3[State3.Z])
    if not height0 > gains.slow_landing.reset_height:
        raise TrackerError(
            f"trajectory initial height {height0:g} m must be above the slow-landing reset height "
            f"{gains.slow_landing.reset_height:g} m"
        )
    model = HelicopterModel.from_vehicle(vehicle) if model is None else model
    if trim is None:
        if x0 is not None:
            raise TrackerError("track(x0=...) needs trim=..., the power-on trim the flight started from")
        trim = trim_level_flight(model, speed)
    if not trim.converged:
        raise TrackerError(f"6-DOF trim at {speed:g} m/s did not converge ({trim.status.value})")
    if x0 is None and abs(trim.speed - speed) > 1e-6:
        raise TrackerError(f"trim is for {trim.speed:g} m/s but the trajectory starts at {speed:g} m/s")

    sim = Simulator(model, sim_config)
    every = max(1, round(gains.period / sim.dt))
    tracker = Tracker(gains=gains, u_trim=trim.controls, psi0=0.0, h=every * sim.dt, gear=model.gear)
    if x0 is None:
        x0 = initial_state(model, trim, height0, float(x0_3[State3.OMEGA]) / model.vehicle.rotor_speed_nominal)
    else:
        x0 = check_start_state(x0, model)
    rec = _Recorder(tracker, trajectory, model.gear, every, model.vehicle.rotor_speed_nominal, replanner)
    duration = float(trajectory.t[-1]) + float(extra_time_s)
    t0 = time.perf_counter()
    hist = sim.run(
        x0, rec, duration, u0=trim.controls, mode=Mode.ENGINE_OFF if engine_failure else Mode.ENGINE_ON, wind=wind
    )
    wall = time.perf_counter() - t0
    log = rec.log()

    tracking = log.mode == TrackerMode.TRACKING
    rms = {
        "height_m": _rms((log.height - log.ref_height)[tracking]),
        "vx_mps": _rms((log.v_earth[:, 0] - log.ref_vx)[tracking]),
        "vy_mps": _rms(log.v_earth[tracking, 1]),
        "vz_mps": _rms((log.v_earth[:, 2] - log.ref_vz)[tracking]),
    }
    min_rotor = float(np.min(hist.rotor_fraction))
    return TrackResult(
        trajectory=trajectory,
        history=hist,
        log=log,
        trim=trim,
        gains=gains,
        controller_period=tracker.h,
        touchdown=hist.touchdown,
        landed_safely=safe.check(hist.touchdown, min_rotor),
        min_rotor_pct=100.0 * min_rotor,
        rms_tracking_error=rms,
        sim_time_s=float(hist.t[-1]),
        wall_time_s=wall,
        replan=None if replanner is None else replanner.log,
    )

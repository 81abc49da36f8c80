"""Tests of the trajectory tracker (spec tracking_and_sixdof.md part A, paper Fig. 1, eq 26, sec. 5.2).

Kinds: exactness (the body-velocity rotation against the simulator's own quaternion kinematics, to round-off),
properties (orthonormality over the attitude range, bumpless start, latched reset, no NaN), closed loop on the
6-DOF model (power-on constant-velocity tracking), and input validation (one-line errors).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autorot.planning import Termination, Trajectory
from autorot.sim6dof import State, earth_velocity, euler_angles
from autorot.sim6dof.rigid_body import quat_from_euler
from autorot.tracking._gains import default_gains_path
from autorot.tracking.tracker import (
    _CHANNEL_SIGN,
    Measurement,
    Reference,
    SafeLandingLimits,
    Tracker,
    TrackerError,
    TrackerGains,
    TrackerMode,
    _window_average,
    body_velocity_rotation,
    constant_velocity_trajectory,
    load_gains,
    sample_reference,
    scheduled_autorotation,
    track,
)

angles = st.floats(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3)  # 3-2-1 Euler angles away from gimbal lock
headings = st.floats(-math.pi, math.pi)


# ----------------------------------------------------------------------------------------------------------
# eq 26: the body-velocity reference rotation
# ----------------------------------------------------------------------------------------------------------


@given(phi=angles, theta=angles, psi=headings)
def test_rotation_is_proper(phi, theta, psi):
    r = body_velocity_rotation(phi, theta, psi)
    # orthonormal rows/columns and det +1, to a few ulps of the entries (|r_ij| <= 1)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)


@given(phi=angles, theta=angles, psi=headings, v=st.lists(st.floats(-30.0, 30.0), min_size=3, max_size=3))
def test_rotation_matches_the_simulators_earth_velocity(phi, theta, psi, v):
    """R(φ, θ, ψ) undoes the simulator's body→earth quaternion rotation: an independent construction."""
    x = np.zeros(35)
    x[State.Q0 : State.Q3 + 1] = quat_from_euler(phi, theta, psi)
    x[State.U : State.W + 1] = v
    eul = euler_angles(x)
    assert np.allclose(eul, (phi, theta, psi), atol=1e-9)
    assert np.allclose(body_velocity_rotation(*eul) @ earth_velocity(x), v, atol=1e-12)


def test_rotation_reduces_to_the_printed_matrix_only_at_zero_roll():
    th = math.radians(12.0)

    def printed(phi, theta):  # the paper's eq 26 as printed
        c, s = math.cos(theta), math.sin(theta)
        return np.array([[c, 0.0, -s], [0.0, math.cos(phi), 0.0], [s, 0.0, c]])

    assert np.allclose(body_velocity_rotation(0.0, th, 0.0), printed(0.0, th), atol=1e-15)
    p = printed(math.radians(10.0), th)
    assert not np.allclose(p @ p.T, np.eye(3), atol=1e-3)  # not a rotation once the aircraft rolls


# ----------------------------------------------------------------------------------------------------------
# The controller step: bumpless start, slow-landing reset, robustness
# ----------------------------------------------------------------------------------------------------------

U_TRIM = np.radians([5.22, 1.70, 0.58, 3.99])  # the 6-DOF trim at 20 m/s (rounded), rad


def _level_measurement(height, *, vz=0.0, theta=-3.2, phi=-1.0):
    eul = np.radians([phi, theta, 0.0])
    v_earth = np.array([20.0, 0.0, vz])
    v_body = body_velocity_rotation(*eul) @ v_earth
    return Measurement(height=height, track_height=height, y=0.0, v_earth=v_earth, v_body=v_body, euler=eul,
                       rates=np.zeros(3))  # fmt: skip


def test_bumpless_start_holds_the_trim_controls():
    trk = Tracker(gains=load_gains(), u_trim=U_TRIM)
    # 100 m: above the heights where the forward-speed envelope caps 20 m/s (sqrt(v_td^2 + 2 a_x h) > 20 m/s)
    m = _level_measurement(100.0)
    s = trk.initial_state(m)
    ref = lambda tau: Reference(x=20.0 * tau, z=-100.0, vx=20.0, vz=0.0)  # noqa: E731
    for _ in range(20):  # the aircraft is exactly on the reference: nothing may move (up to round-off)
        s, u, _log = trk.step(s, ref, m)
    assert np.allclose(u, U_TRIM, atol=1e-9)
    assert s.mode is TrackerMode.TRACKING


def test_reset_to_slow_landing_at_one_metre_is_latched():
    g = load_gains()
    assert g.slow_landing.reset_height == 1.0  # paper sec. 5.2
    trk = Tracker(gains=g, u_trim=U_TRIM)
    ref = lambda tau: Reference(x=20.0 * tau, z=-1.0, vx=20.0, vz=2.0)  # noqa: E731
    s = trk.initial_state(_level_measurement(1.05, vz=2.0, theta=8.0))
    s, _, log = trk.step(s, ref, _level_measurement(1.05, vz=2.0, theta=8.0))
    assert log.mode is TrackerMode.TRACKING
    theta_before = s.command[0, 0]
    s, _, log = trk.step(s, ref, _level_measurement(1.0, vz=2.0, theta=8.0))
    assert log.mode is TrackerMode.SLOW_LANDING
    # the vertical reference is now the slow descent rate, the horizontal one the measured velocity
    assert log.v_ref[2] == pytest.approx(g.slow_landing.descent_rate)
    assert log.v_ref[0] == pytest.approx(20.0)
    # the pitch reference moves toward slow_landing.theta at no more than attitude_rate
    thetas = [theta_before, s.command[0, 0]]
    n = math.ceil(abs(theta_before - g.slow_landing.theta) / (g.slow_landing.attitude_rate * trk.h)) + 20
    for _ in range(n):
        s, _, log = trk.step(s, ref, _level_measurement(1.5, vz=2.0, theta=8.0))  # higher again: still latched
        assert log.mode is TrackerMode.SLOW_LANDING
        thetas.append(s.command[0, 0])
    steps = np.abs(np.diff(thetas))
    assert np.all(steps <= g.slow_landing.attitude_rate * trk.h * (1 + 1e-12))
    assert thetas[-1] == pytest.approx(g.slow_landing.theta, abs=1e-12)


def test_pitch_limit_shrinks_near_the_ground():
    g = load_gains()
    trk = Tracker(gains=g, u_trim=U_TRIM)
    sl = g.slow_landing
    assert trk.theta_limit(sl.envelope_height + 5.0) == pytest.approx(g.limits.theta)
    assert trk.theta_limit(sl.reset_height) == pytest.approx(sl.theta_max)
    mid = 0.5 * (sl.envelope_height + sl.reset_height)
    assert trk.theta_limit(mid) == pytest.approx(0.5 * (g.limits.theta + sl.theta_max))


def test_forward_speed_envelope_caps_the_vx_reference_only_when_enabled():
    g = load_gains()
    ref = lambda tau: Reference(x=20.0 * tau, z=-5.0, vx=20.0, vz=0.0)  # noqa: E731
    m = _level_measurement(5.0)
    off = dataclasses.replace(g.slow_landing, forward_deceleration=0.0)
    trk = Tracker(gains=dataclasses.replace(g, slow_landing=off), u_trim=U_TRIM)
    _, _, log = trk.step(trk.initial_state(m), ref, m)
    assert log.v_ref[0] == pytest.approx(20.0)
    sl = dataclasses.replace(g.slow_landing, forward_deceleration=4.0, forward_speed=2.0)
    trk = Tracker(gains=dataclasses.replace(g, slow_landing=sl), u_trim=U_TRIM)
    _, _, log = trk.step(trk.initial_state(m), ref, m)
    # sqrt(v_td^2 + 2 a_x h) at the lowest wheel's height: the same constant-deceleration profile as for v_z
    assert log.v_ref[0] == pytest.approx(math.sqrt(2.0**2 + 2.0 * 4.0 * m.height))
    high = _level_measurement(60.0)
    _, _, log = trk.step(trk.initial_state(high), ref, high)
    assert log.v_ref[0] == pytest.approx(20.0)  # far above the ground the cap does not bind


def test_feedforward_adds_the_plans_pitch_and_collective_change_and_the_eso_is_told():
    g = dataclasses.replace(load_gains(), pitch_feedforward=0.5, collective_feedforward=1.0)
    trk = Tracker(gains=g, u_trim=U_TRIM)
    m = _level_measurement(100.0)
    d_theta, d_coll = math.radians(6.0), math.radians(4.0)

    def ref(tau):  # on the aircraft's own velocity; the plan's pitch and collective moved since tau = 0
        moved = tau > 0.0
        return Reference(x=20.0 * tau, z=-100.0, vx=20.0, vz=0.0, theta=d_theta if moved else 0.0,
                         collective=d_coll if moved else 0.0)  # fmt: skip

    s0 = trk.initial_state(m)
    s, u, log = trk.step(s0, ref, m)  # tau = 0: nothing to add yet
    assert np.allclose(u, U_TRIM, atol=1e-9) and s.plan0 == ref(0.0)
    s, u, log = trk.step(s, ref, m)
    assert s.feedforward[0, 0] == pytest.approx(0.5 * d_theta)
    assert log.attitude_ref[1] == pytest.approx(s.command[0, 0] + 0.5 * d_theta)
    assert u[0] == pytest.approx(s.command[2, 0] + d_coll)  # collective (Control.COLLECTIVE = 0)
    # the feedforward's rates (0 here) are the ESO's input: the observer saw no control it did not apply
    assert np.allclose(s.adrc.u, _CHANNEL_SIGN * (s.command[:, 1] - s0.command[:, 1]) / trk.h)
    off = Tracker(gains=load_gains(), u_trim=U_TRIM)
    s_off, u_off, _ = off.step(off.initial_state(m), ref, m)
    s_off, u_off, _ = off.step(s_off, ref, m)
    assert np.all(s_off.feedforward == 0.0) and np.allclose(u_off, U_TRIM, atol=1e-9)  # the packaged set: off


def test_collective_window_average_is_the_mean_of_the_held_signal():
    t = np.array([0.0, 0.05, 0.1, 0.15, 0.2])
    held = np.array([1.0, 3.0, -1.0, 2.0])
    value, rate = _window_average(t, held, 0.1, 0.1)  # [0.05, 0.15]: halves of 3 and -1
    assert value == pytest.approx(1.0) and rate == pytest.approx((2.0 - 3.0) / 0.1)
    fine = np.linspace(0.1 - 0.15, 0.1 + 0.15, 300001)  # held beyond the ends, as the reference is
    idx = np.clip(np.searchsorted(t, fine, side="right") - 1, 0, held.size - 1)
    assert _window_average(t, held, 0.1, 0.3)[0] == pytest.approx(np.mean(held[idx]), abs=1e-4)


# The S-58's wheel points in body axes (x forward, z down), m: the 6-DOF model's gear (vehicle file).
S58_GEAR = np.array([[1.0, 1.83, 1.96], [1.0, -1.83, 1.96], [-9.0, 0.0, 1.44]])


def test_rotor_energy_limiter_shrinks_the_collective_authority_and_releases_it_for_the_cushion():
    g = load_gains()
    e = dataclasses.replace(g.energy, rotor_reserve=0.75, rotor_band=0.10, collective_reserve=math.radians(6.0),
                            cushion_height=1.0)  # fmt: skip
    trk = Tracker(gains=dataclasses.replace(g, energy=e), u_trim=U_TRIM)
    top = g.limits.collective_max
    assert trk.collective_limit(0.95, 10.0) == pytest.approx(top)  # above reserve + band: full authority
    assert trk.collective_limit(0.75, 10.0) == pytest.approx(math.radians(6.0))  # at the reserve
    assert trk.collective_limit(0.60, 10.0) == pytest.approx(math.radians(6.0))  # below it: held there
    assert trk.collective_limit(0.80, 10.0) == pytest.approx(0.5 * (top + math.radians(6.0)))  # linear between
    assert trk.collective_limit(0.60, 1.0) == pytest.approx(top)  # at the cushion height: released
    off = Tracker(gains=dataclasses.replace(g, energy=dataclasses.replace(e, rotor_band=0.0)), u_trim=U_TRIM)
    assert off.collective_limit(0.60, 10.0) == pytest.approx(top)  # band 0: off
    # in the controller: the collective command never exceeds the limit at the measured rotor speed
    m = _level_measurement(10.0, vz=8.0)._replace(rotor=0.74)
    ref = lambda tau: Reference(x=20.0 * tau, z=-10.0, vx=20.0, vz=0.0)  # noqa: E731  (asks for a climb)
    s = trk.initial_state(m)
    for _ in range(200):
        s, u, _log = trk.step(s, ref, m)
        assert u[0] <= math.radians(6.0) + 1e-12


def test_tail_pitch_limit_keeps_the_tail_wheel_at_its_clearance():
    from autorot.sim6dof import lowest_wheel_height

    g = load_gains()
    sl = dataclasses.replace(g.slow_landing, tail_clearance=0.5, pitch_lead_time=0.3, theta=0.0)
    trk = Tracker(gains=dataclasses.replace(g, slow_landing=sl), u_trim=U_TRIM, gear=S58_GEAR)
    depth0 = float(np.max(S58_GEAR[:, 2]))  # lowest wheel below the CG at level attitude
    for track_height, vz in [(1.0, 0.0), (2.0, 3.0), (4.0, 6.0)]:
        lim = trk.tail_pitch_limit(track_height, vz)
        # oracle: the simulator's own wheel geometry (quaternion attitude) at the predicted CG height and the
        # limiting pitch puts the lowest wheel -- the tail wheel -- exactly at the clearance
        x = np.zeros(State.BLADES)
        x[State.Q0 : State.Q3 + 1] = quat_from_euler(0.0, lim, 0.0)
        x[State.Z] = -(track_height + depth0 - vz * sl.pitch_lead_time)
        assert lowest_wheel_height(x, S58_GEAR) == pytest.approx(sl.tail_clearance, abs=1e-9)
    assert trk.tail_pitch_limit(4.0, 0.0) > trk.tail_pitch_limit(2.0, 0.0) > trk.tail_pitch_limit(1.0, 0.0)
    assert trk.tail_pitch_limit(0.0, 5.0) == pytest.approx(sl.theta)  # never below the landing attitude
    assert Tracker(gains=g, u_trim=U_TRIM).tail_pitch_limit(1.0, 0.0) == math.inf  # no gear: off
    off = dataclasses.replace(g, slow_landing=dataclasses.replace(sl, tail_clearance=0.0))
    assert Tracker(gains=off, u_trim=U_TRIM, gear=S58_GEAR).tail_pitch_limit(1.0, 0.0) == math.inf


def test_descent_rate_floor_and_slow_landing_profile():
    g = load_gains()
    sl = dataclasses.replace(g.slow_landing, floor_deceleration=3.0, floor_height=6.0, landing_deceleration=2.0)
    trk = Tracker(gains=dataclasses.replace(g, slow_landing=sl), u_trim=U_TRIM)
    slow = lambda tau: Reference(x=20.0 * tau, z=-4.0, vx=20.0, vz=0.5)  # noqa: E731  (a slow final descent)
    m = _level_measurement(4.0, vz=0.5)
    _, _, log = trk.step(trk.initial_state(m), slow, m)
    floor = math.sqrt(sl.descent_rate**2 + 2.0 * 3.0 * 4.0)
    assert log.v_ref[2] == pytest.approx(min(floor, math.sqrt(sl.descent_rate**2 + 2.0 * sl.deceleration * 4.0)))
    high = _level_measurement(7.0, vz=0.5)
    _, _, log = trk.step(trk.initial_state(high), slow, high)
    assert log.v_ref[2] == pytest.approx(0.5 + g.k_z * (-4.0 + 7.0))  # above floor_height: the plan (+ K_z)
    low = _level_measurement(0.8, vz=2.0)
    _, _, log = trk.step(trk.initial_state(low), slow, low)
    assert log.mode is TrackerMode.SLOW_LANDING
    assert log.v_ref[2] == pytest.approx(math.sqrt(sl.descent_rate**2 + 2.0 * 2.0 * 0.8))


def test_measure_reads_the_rotor_speed():
    from autorot.tracking.tracker import measure

    x = np.zeros(State.BLADES)
    x[State.Q0] = 1.0
    x[State.Z] = -10.0
    x[State.OMEGA] = 0.8 * 24.6
    m = measure(x, S58_GEAR, 24.6)
    assert m.rotor == pytest.approx(0.8) and m.height == pytest.approx(10.0 - 1.96)
    assert measure(x, S58_GEAR).rotor == 1.0  # nominal speed not given


@settings(max_examples=60)
@given(
    height=st.floats(0.0, 100.0),
    v=st.lists(st.floats(-25.0, 25.0), min_size=3, max_size=3),
    eul=st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3),
    rates=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
)
def test_step_stays_finite_and_within_limits(height, v, eul, rates):
    g = load_gains()
    trk = Tracker(gains=g, u_trim=U_TRIM)
    v_body = body_velocity_rotation(*eul) @ np.array(v)
    m = Measurement(height=height, track_height=height, y=3.0, v_earth=np.array(v), v_body=v_body,
                    euler=np.array(eul), rates=np.array(rates))  # fmt: skip
    s = trk.initial_state(_level_measurement(50.0))
    ref = lambda tau: Reference(x=0.0, z=-40.0, vx=15.0, vz=8.0)  # noqa: E731
    for _ in range(30):
        s, u, _log = trk.step(s, ref, m)
    assert np.all(np.isfinite(u))
    lim = g.limits
    assert lim.collective_min <= u[0] <= lim.collective_max
    assert np.all(np.abs(u[1:3]) <= lim.cyclic) and abs(u[3]) <= lim.pedal


# ----------------------------------------------------------------------------------------------------------
# Closed loop on the 6-DOF model, engine on
# ----------------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def power_on_run(vehicle, model, trim20):
    """Level flight at 20 m/s asked to enter a steady 1.5 m/s descent at the same speed, rotor governed."""
    # 120 m: above the heights where the forward-speed envelope caps 20 m/s (slow_landing.forward_deceleration)
    traj = constant_velocity_trajectory(height=120.0, speed=20.0, duration=8.0, descent_rate=1.5)
    return track(traj, vehicle, engine_failure=False, extra_time_s=0.0, model=model, trim=trim20)


def test_power_on_constant_velocity_tracking_has_small_steady_error(power_on_run):
    res = power_on_run
    log = res.log
    late = log.t >= 5.0  # the descent is established within ~3 s (vertical channel ω_c = 2 rad/s)
    # tolerances: a few % of the 1.5 m/s step, and the height error its integral leaves
    assert np.max(np.abs(log.v_earth[late, 2] - 1.5)) < 0.3
    assert np.max(np.abs(log.v_earth[late, 0] - 20.0)) < 0.3
    assert np.max(np.abs(log.v_earth[late, 1])) < 0.3
    assert np.max(np.abs(log.height[late] - log.ref_height[late])) < 1.0
    assert res.touchdown is None and res.min_rotor_pct == pytest.approx(100.0)
    eul = np.degrees(res.history.euler)
    assert np.max(np.abs(eul[:, 2])) < 3.0  # the yaw stabiliser holds the heading
    # the controller runs every 3rd simulator step (5 deg of azimuth each): 10.6 ms, the paper's ~0.01 s
    assert res.controller_period == pytest.approx(3 * math.radians(5.0) / res.history.rotor_speed_nominal)


def test_to_dict_has_exactly_the_cli_contract_keys(power_on_run):
    d = power_on_run.to_dict()
    assert sorted(d) == sorted(["touchdown", "landed_safely", "min_rotor_pct", "rms_tracking_error", "sim_time_s",
                                "wall_time_s"])  # fmt: skip
    assert d["touchdown"] is None and d["landed_safely"] is False
    assert sorted(d["rms_tracking_error"]) == ["height_m", "vx_mps", "vy_mps", "vz_mps"]
    assert all(math.isfinite(v) for v in d["rms_tracking_error"].values())


def test_plot_tracking_writes_a_figure(power_on_run, tmp_path):
    pytest.importorskip("matplotlib")
    from autorot.plotting import plot_tracking

    out = plot_tracking(power_on_run, tmp_path / "track.png")
    assert (tmp_path / "track.png").stat().st_size > 10_000
    assert len(out.axes) >= 4
    assert not list(tmp_path.glob(".*tmp*"))  # atomic write leaves no temporary file


# ----------------------------------------------------------------------------------------------------------
# References and safe-landing criteria
# ----------------------------------------------------------------------------------------------------------


def test_reference_is_held_beyond_its_ends():
    tr = constant_velocity_trajectory(height=30.0, speed=10.0, duration=2.0, descent_rate=1.0)
    end = sample_reference(tr, 2.0)
    late = sample_reference(tr, 3.0)
    assert late.vx == pytest.approx(end.vx) and late.vz == pytest.approx(end.vz) and late.z == pytest.approx(end.z)
    assert late.x == pytest.approx(end.x + 10.0)
    assert sample_reference(tr, -1.0) == sample_reference(tr, 0.0)


def test_scheduled_autorotation_lands_in_the_3dof_model():
    tr = scheduled_autorotation()
    assert tr.termination is Termination.TOUCHDOWN
    assert tr.x[0, 0] == -55.0 and tr.x[0, 1] == 20.0  # the paper's s0 (eq 30)


def test_safe_landing_check():
    from autorot.sim6dof import TouchdownState

    lim = SafeLandingLimits()
    td = TouchdownState(t=7.0, vxb=-0.14, vyb=0.42, vz=1.15, phi=math.radians(3.21), theta=math.radians(-2.33),
                        rotor_fraction=0.8)  # the paper's touchdown  # fmt: skip
    assert lim.check(td, 0.75)
    assert lim.check(td, 0.61) and not lim.check(td, 0.59)  # the rotor fell below the 60 % floor on the way
    assert not SafeLandingLimits(rotor=0.70).check(td, 0.69)  # the paper's SQP floor, as an option
    assert not lim.check(dataclasses.replace(td, vz=2.1), 0.75)
    assert not lim.check(dataclasses.replace(td, vxb=-3.1), 0.75)
    assert not lim.check(dataclasses.replace(td, phi=math.radians(10.5)), 0.75)
    assert not lim.check(None, 0.9)


# ----------------------------------------------------------------------------------------------------------
# Gains file and input validation
# ----------------------------------------------------------------------------------------------------------


def test_every_gain_carries_the_papers_value_and_a_reason():
    raw = tomllib.loads(default_gains_path().read_text(encoding="utf-8"))
    entries = 0
    for section, table in raw.items():
        if section == "format":
            continue
        tables = table.values() if section in ("adrc", "inner") else [table]
        for tab in tables:
            for name, entry in tab.items():
                entries += 1
                assert "paper" in entry, f"{section}.{name}"
                assert len(entry.get("reason", "")) > 15, f"{section}.{name} needs a reason"
    assert entries >= 40


def _write_gains(tmp_path: Path, edit) -> Path:
    text = default_gains_path().read_text(encoding="utf-8")
    p = tmp_path / "gains.toml"
    p.write_text(edit(text), encoding="utf-8")
    return p


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace('format = "autorot-tracker-gains/1"', 'format = "x/0"'), "format"),
        (lambda t: t.replace("k_z = {", "k_zz = {", 1), "k_z"),
        (lambda t: t.replace('unit = "m/s^2/rad"', 'unit = "m/s^2"', 1), "unit"),
        (lambda t: t.replace("[adrc.vyb]\nb0 = { value = ", "[adrc.vyb]\nb0 = { value = -"), "b0"),
        (lambda t: t + "\n[adrc.vzb.extra]\n", "unknown field"),
        (lambda t: t + "\nbroken = [\n", "not valid TOML"),
    ],
)
def test_bad_gains_files_give_one_line_errors(tmp_path, edit, message):
    p = _write_gains(tmp_path, edit)
    with pytest.raises(TrackerError) as exc:
        load_gains(p)
    text = str(exc.value)
    assert "\n" not in text and message.lower() in text.lower()


def test_gain_dataclasses_validate():
    g = load_gains()
    with pytest.raises(TrackerError, match="omega_c"):
        dataclasses.replace(g.vxb, omega_c=0.0)
    with pytest.raises(TrackerError, match="collective_min"):
        dataclasses.replace(g.limits, collective_min=0.3, collective_max=0.2)
    with pytest.raises(TrackerError, match="envelope_height"):
        dataclasses.replace(g.slow_landing, envelope_height=0.5)
    with pytest.raises(TrackerError, match="TrackerGains.vxb"):
        dataclasses.replace(g, vxb=g.roll)
    with pytest.raises(TrackerError, match="u_trim"):
        Tracker(gains=g, u_trim=np.zeros(3))
    assert isinstance(g, TrackerGains)


def _traj_with(**changes) -> Trajectory:
    tr = constant_velocity_trajectory(height=30.0, speed=20.0, duration=2.0)
    return dataclasses.replace(tr, **changes)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(trajectory="not a trajectory"), "Trajectory"),
        (dict(vehicle="s58"), "Vehicle"),
        (dict(gains={"k_z": 1.0}), "TrackerGains"),
        (dict(extra_time_s=-1.0), "extra_time_s"),
        (dict(extra_time_s=100.0), "extra_time_s"),
    ],
)
def test_track_rejects_bad_arguments_in_one_line(vehicle, kwargs, message):
    args = dict(trajectory=_traj_with(), vehicle=vehicle) | kwargs
    with pytest.raises(TrackerError) as exc:
        track(args.pop("trajectory"), args.pop("vehicle"), **args)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_track_rejects_bad_trajectories(vehicle):
    tr = _traj_with()
    fast = tr.x.copy()
    fast[:, 1] = 70.0
    low = tr.x.copy()
    low[:, 0] = -0.5
    shifted = tr.t + 1.0
    nan = tr.x.copy()
    nan[3, 2] = np.nan
    for bad, message in [
        (dataclasses.replace(tr, x=fast), "trim range [0, 60] m/s"),
        (dataclasses.replace(tr, x=low), "reset height"),
        (dataclasses.replace(tr, t=shifted), "start at t = 0"),
        (dataclasses.replace(tr, x=nan), "finite"),
        (dataclasses.replace(tr, t=tr.t[:1], x=tr.x[:1]), ">= 2 samples"),
    ]:
        with pytest.raises(TrackerError, match=message.replace("[", r"\[").replace("]", r"\]")):
            track(bad, vehicle)


def test_track_starts_the_6dof_rotor_at_the_trajectorys_entry_speed(vehicle, model, trim20):
    """The paper's 95 / 90 % entries (cases 6b, 6c): the 6-DOF rotor starts at the plan's rotor speed, not at the
    power-on trim's nominal one."""
    from autorot.tracking.tracker import scheduled_autorotation

    x0 = np.array([-55.0, 20.0, 0.0, math.radians(-0.7), 0.0, 0.9 * vehicle.rotor_speed_nominal])
    traj = scheduled_autorotation(x0)
    res = track(traj, vehicle, model=model, trim=trim20, extra_time_s=0.0)
    assert res.history.rotor_fraction[0] == pytest.approx(0.9, rel=1e-12)

"""Plan-then-track glue (autorot.analysis.fly): reference sources, validation, the `autorot track --json` object.

The FT-DP path uses a tiny value function (5 nodes per dimension, rank 3, 3 sweeps: ~1 s) whose plan is not
expected to land; what is tested is that its trajectory and verdict are the planner's own. The closed-loop flight
(slow: direct solve ~4 s, 6-DOF trim ~2 s, ~6 s of flight ~1 s) flies the direct method's reference of the paper's
6-DOF case. It does NOT land safely with the packaged gains: on the 6-DOF model with its ground effect it touches
down at v_z 10.54 m/s, v_xb 4.28 m/s, theta 10.1 deg, with the rotor at 53.8 % (below the 60 % floor; without
ground effect v_z 10.67, v_xb 4.04 m/s, theta 10.5 deg, rotor 54.0 %); the landing test is a strict xfail with
those numbers, so that a fix shows up as an XPASS.
"""

import math

import numpy as np
import pytest

from autorot.analysis.fly import REFERENCES, FlyError, plan_and_track, plan_reference
from autorot.dp import Problem
from autorot.dp.ftsolve import FTSettings, solve_ft
from autorot.ft import Grid
from autorot.planning.cases import case_state
from autorot.planning.planner import plan
from autorot.planning.policy import ValuePolicy
from autorot.tracking.tracker import SafeLandingLimits

PROBLEM = Problem()
CASE_6DOF = case_state("6dof", PROBLEM.model.vehicle)
TRACK_KEYS = {"touchdown", "landed_safely", "min_rotor_pct", "rms_tracking_error", "sim_time_s", "wall_time_s"}
TOUCHDOWN_KEYS = {"vxb_mps", "vyb_mps", "vz_mps", "phi_deg", "theta_deg", "rotor_pct"}


@pytest.fixture(scope="module")
def value():
    grid = Grid(nodes=[np.linspace(lo, hi, 5) for lo, hi in zip(PROBLEM.lower, PROBLEM.upper, strict=True)])
    train = solve_ft(PROBLEM, grid, max_iterations=3, settings=FTSettings(r_max=3, cross_sweeps=1)).value
    return ValuePolicy(PROBLEM, train)  # a train of v itself; plan() refuses a bare train (it may be a transform)


def test_the_default_reference_is_the_papers_pipeline():
    assert REFERENCES[0] == "ftdp" and set(REFERENCES) == {"ftdp", "direct"}


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"reference": "rrt"}, "expected one of ftdp, direct"),
        ({"reference": "ftdp"}, "needs a value function"),
    ],
)
def test_bad_reference_input_is_one_line(kwargs, needle):
    with pytest.raises(FlyError, match=needle) as exc:
        plan_reference(CASE_6DOF, PROBLEM, **kwargs)
    assert "\n" not in str(exc.value)


def test_state_outside_the_box_is_refused_before_planning(value):
    x = CASE_6DOF.copy()
    x[1] = 45.0  # v_x beyond the box's 30 m/s
    with pytest.raises(ValueError, match="outside the value function's box"):
        plan_reference(x, PROBLEM, reference="ftdp", value=value)


def test_ftdp_reference_is_the_planners_trajectory_and_verdict(value):
    traj, safe, t_plan = plan_reference(CASE_6DOF, PROBLEM, reference="ftdp", value=value)
    ref = plan(CASE_6DOF, PROBLEM, value)
    # the same deterministic rollout: identical to round-off
    np.testing.assert_allclose(traj.x, ref.trajectory.x, rtol=0, atol=1e-12)
    assert safe == ref.landed_safely and t_plan >= 0.0
    np.testing.assert_allclose(traj.x[0], CASE_6DOF, rtol=0, atol=0)


@pytest.fixture(scope="module")
def flight(model, trim20):
    pytest.importorskip("casadi")
    return plan_and_track(CASE_6DOF, PROBLEM, reference="direct", model=model, trim=trim20)


@pytest.fixture(scope="module")
def trim20(model):
    from autorot.sim6dof import trim_level_flight

    return trim_level_flight(model, 20.0)


@pytest.mark.slow
def test_direct_reference_is_certified_and_its_flight_reported(flight):
    # the glue, not the landing: the verdict (a crash, see the module docstring) is the xfail below
    d = flight.to_dict()
    assert TRACK_KEYS <= set(d) and {"reference", "reference_landed_safely", "plan_time_s"} <= set(d)
    assert d["reference"] == "direct" and d["reference_landed_safely"]  # the IPOPT certificate on the 3-DOF model
    assert set(d["touchdown"]) == TOUCHDOWN_KEYS
    td = flight.tracked.touchdown
    assert td is not None
    # the JSON object is the touchdown state in edge units
    assert d["touchdown"]["vz_mps"] == pytest.approx(td.vz, abs=1e-12)
    assert d["touchdown"]["theta_deg"] == pytest.approx(math.degrees(td.theta), abs=1e-10)
    np.testing.assert_allclose(flight.trajectory.x[0], CASE_6DOF, rtol=0, atol=1e-12)
    # the flight ends on the ground within a few seconds of the planned touchdown (the tracker's reference clock
    # is synchronised with height and may run 0.5-1.5x the wall clock)
    assert abs(d["sim_time_s"] - float(flight.trajectory.t[-1])) < 2.0
    assert d["landed_safely"] == SafeLandingLimits().check(td, d["min_rotor_pct"] / 100.0)


@pytest.fixture(scope="module")
def following_flight(model, trim20):
    """The direct reference flown with the forward-speed envelope off: the packaged gains' envelope
    (slow_landing.forward_deceleration, session 6) leaves the reference on purpose below ~70 m."""
    import dataclasses

    from autorot.tracking.tracker import load_gains

    pytest.importorskip("casadi")
    g = load_gains()
    gains = dataclasses.replace(g, slow_landing=dataclasses.replace(g.slow_landing, forward_deceleration=0.0))
    return plan_and_track(CASE_6DOF, PROBLEM, reference="direct", model=model, trim=trim20, gains=gains)


@pytest.mark.slow
def test_direct_reference_is_tracked_closely(following_flight):
    rms = following_flight.to_dict()["rms_tracking_error"]
    # against the planned path (before the slow-landing reset): height within ~1 m and velocities within ~1.5
    # m/s over a flight whose velocities change by ~18 m/s (v_x) and ~15 m/s (v_z); measured 1.10 m, v_x 1.16,
    # v_y 0.54, v_z 1.54 m/s (without ground effect 1.09, 1.16, 0.54, 1.53); with the packaged envelope on, v_x 2.26
    assert rms["height_m"] < 1.5
    assert rms["vx_mps"] < 2.0 and rms["vz_mps"] < 2.0 and rms["vy_mps"] < 1.0


@pytest.mark.slow
@pytest.mark.xfail(
    raises=AssertionError,
    strict=True,
    reason="the 6-DOF touchdown from the direct reference is a crash: v_z 10.54 m/s, rotor 53.8 %",
)
def test_direct_reference_lands_safely_on_the_6dof_model(flight):
    assert flight.to_dict()["landed_safely"]


# ------------------------------------------------------------------------------------------------ replanning
@pytest.fixture(scope="module")
def packaged_policy():
    from autorot.io import PACKAGED_VALUE, load_value

    return load_value(PACKAGED_VALUE, PROBLEM).policy(PROBLEM)


def test_a_replanner_that_adopts_nothing_leaves_the_flight_bit_for_bit(model, trim20, packaged_policy):
    from autorot.tracking.replan import Replanner
    from autorot.tracking.tracker import track

    def refuse(x3):
        raise ValueError("no plan from here")

    traj = plan(CASE_6DOF, PROBLEM, packaged_policy).trajectory
    open_loop = track(traj, PROBLEM.model.vehicle, model=model, trim=trim20, extra_time_s=0.0)
    rp = Replanner(refuse, model, rate_hz=10.0)
    closed = track(traj, PROBLEM.model.vehicle, model=model, trim=trim20, extra_time_s=0.0, replanner=rp)
    np.testing.assert_array_equal(closed.history.x, open_loop.history.x)
    assert closed.replan is rp.log and rp.log.adopted_t == [] and rp.log.refused >= 40  # ~5 s of tracking
    assert "replan" not in open_loop.to_dict() and closed.to_dict()["replan"]["refused"] == rp.log.refused


def test_replanning_adopts_landing_plans_at_its_rate_while_tracking(model, trim20, packaged_policy):
    flight = plan_and_track(CASE_6DOF, PROBLEM, reference="ftdp", value=packaged_policy, model=model, trim=trim20,
                            replan_rate_hz=10.0)  # fmt: skip
    log, tracked = flight.tracked.replan, flight.tracked
    assert log is not None and len(log.adopted_t) >= 5
    slots = np.asarray(log.adopted_t) / 0.1  # at the controller step on or after each 0.1 s slot
    assert np.all(slots - np.floor(slots + 1e-6) < 0.011 / 0.1 + 1e-6)
    reset = tracked.log.reset_time
    assert reset is None or max(log.adopted_t) < reset  # not in the slow-landing mode
    assert len(log.planner_s) == len(log.adopted_t) + log.refused
    d = flight.to_dict()
    assert set(d) == TRACK_KEYS | {"replan", "reference", "reference_landed_safely", "plan_time_s"}


def test_replanning_is_refused_for_the_direct_reference():
    with pytest.raises(FlyError, match="replanning is for the 'ftdp' reference"):
        plan_and_track(CASE_6DOF, PROBLEM, reference="direct", replan_rate_hz=10.0)


@pytest.mark.parametrize("wind", [-4.0, 3.0])
def test_an_entry_in_a_steady_wind_is_trimmed_through_the_air_and_moves_over_the_ground(model, wind):
    # the 3-DOF state is ground-relative: the 6-DOF entry is the power-on trim at the air speed v_x - W, its
    # inertial (ground) velocity that air velocity plus the wind, its wheel at the height, its rotor at x0's
    from autorot.analysis.fly import entry_in_wind
    from autorot.sim6dof import State, lowest_wheel_height
    from autorot.sim6dof.rigid_body import quat_to_dcm

    x0 = CASE_6DOF.copy()
    trim, x, w = entry_in_wind(model, x0, wind, PROBLEM.model.vehicle.rotor_speed_nominal)
    assert trim.converged and trim.speed == pytest.approx(x0[1] - wind, abs=1e-12)
    c_eb = quat_to_dcm(np.ascontiguousarray(x[State.Q0 : State.Q3 + 1]))
    ground = c_eb @ x[State.U : State.W + 1]  # earth axes (north, east, down)
    air = c_eb @ trim.state[State.U : State.W + 1]
    np.testing.assert_allclose(ground, air + np.array([wind, 0.0, 0.0]), atol=1e-9)
    assert ground[0] == pytest.approx(x0[1], abs=0.05)  # level trim: nearly all of the speed is along the track
    assert lowest_wheel_height(x, model.gear) == pytest.approx(-x0[0], abs=1e-9)  # the wheel at the height
    assert x[State.OMEGA] == pytest.approx(x0[5], rel=1e-12)
    np.testing.assert_array_equal(w(3.0), [wind, 0.0, 0.0])

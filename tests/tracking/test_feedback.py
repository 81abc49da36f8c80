"""The value function's greedy policy as feedback on the 6-DOF model (autorot.tracking.feedback).

What is checked, independently of any tuning:

* the claim the module rests on: each policy call gives exactly the first control of the greedy plan from the
  mapped state (replanning every 0.05 s and flying each plan's first step *is* the feedback law);
* the state mapping (the lowest wheel's height, clamping into the box, counted) and the trim offsets;
* the planning box's rotor floor (62 %) keeps a reserve above the verdict's (60 %);
* bad input: one error line naming the value.

And the pinned flights (the packaged value function, the packaged tracker gains) on the 6-DOF model with its
ground effect (the default): every paper start lands safely under the feedback law (eq 28, |phi| <= 10 deg, the
rotor above 60 %), asked only inside the box but for the rotor reserve. The 6dof start is flown without ground
effect too (the paper's 6-DOF model). Case 1 is not flown apart: the 6-DOF starts from its own trim, so cases 1
and 6dof are the same flight. ``python benchmarks/paper_starts_6dof.py --flights feedback --ground-effect both``
flies them all.
"""

import dataclasses
import math

import numpy as np
import pytest

from autorot.dp import Problem
from autorot.dp.problem import VERDICT_ROTOR_FLOOR
from autorot.io import PACKAGED_VALUE, load_value
from autorot.planning.cases import case_state
from autorot.sim6dof import State, initial_state, lowest_wheel_height
from autorot.tracking.feedback import FeedbackOptions, PolicyFeedback, fly_feedback, policy_state
from autorot.tracking.replan import three_dof_state
from autorot.tracking.tracker import SafeLandingLimits, TrackerError


@pytest.fixture(scope="module")
def problem():
    return Problem()


@pytest.fixture(scope="module")
def policy(problem):
    return load_value(PACKAGED_VALUE, problem).policy(problem)


def test_the_planning_box_keeps_a_rotor_reserve_above_the_verdicts_floor(problem):
    floor = problem.state_lower[5] / problem.model.vehicle.rotor_speed_nominal
    assert SafeLandingLimits().rotor == VERDICT_ROTOR_FLOOR == 0.60  # planner.md §1
    assert floor == pytest.approx(0.62, rel=1e-12)  # Problem's docstring: the slip below the box floor is ~1 %


@pytest.mark.parametrize(
    ("field", "value"),
    [("policy_period", 0.0), ("policy_period", math.nan), ("reset_height", -1.0), ("landing_pitch_max", 2.0),
     ("pitch_following", -0.5), ("height", "cg"), ("velocity", "wind"), ("blend_heights", (20.0, 5.0)),
     ("blend_heights", (5.0,)), ("blend_heights", (math.nan, 5.0))],
)  # fmt: skip
def test_bad_options_are_one_line_naming_the_field(field, value):
    with pytest.raises(TrackerError, match=f"FeedbackOptions.{field}") as err:
        FeedbackOptions(**{field: value})
    assert "\n" not in str(err.value)


def test_policy_state_uses_the_lowest_wheel(model, trim20):
    x = initial_state(model, trim20, 30.0)
    wheel = policy_state(x, model, "wheel")
    track = policy_state(x, model, "track")
    assert wheel[0] == pytest.approx(-lowest_wheel_height(x, model.gear), abs=1e-9)
    assert wheel[0] == pytest.approx(-30.0, abs=1e-6)  # placed with the lowest wheel at 30 m
    np.testing.assert_array_equal(track, three_dof_state(x, model))
    np.testing.assert_array_equal(wheel[1:], track[1:])


def test_each_policy_call_is_the_first_step_of_the_greedy_plan_from_there(policy, problem, model, trim20, vehicle):
    """Receding horizon: the control applied is the greedy plan's first control from the state reached."""
    r = fly_feedback(policy, vehicle, model=model, trim=trim20, x0=initial_state(model, trim20, 55.0),
                     duration_s=1.0)  # fmt: skip
    log = r.log
    assert r.touchdown is None and log.t.size == pytest.approx(1.0 / r.policy_period, abs=1)
    box = (problem.state_lower, problem.state_upper)
    for x3, u3 in zip(log.x3, log.u3, strict=True):
        first = policy.rollout(x3, dt=0.05, t_max=0.05, box=box).u[0]
        np.testing.assert_array_equal(u3, first)
    # the controls differ from call to call: the loop is closed on the 6-DOF state, not a replayed plan
    assert np.ptp(log.u3[:, 1]) > 0.0


def test_a_state_outside_the_box_is_clamped_and_counted(policy, model, trim20):
    ctl = PolicyFeedback(policy, model, trim20, dt=0.0035)
    x = initial_state(model, trim20, 30.0)
    x_slow = x.copy()
    x_slow[State.OMEGA] *= 0.5  # 50 % rotor speed: below the box floor (60 %)
    ctl._ask_policy(0.0, x_slow)
    ctl._ask_policy(0.1, x)
    log = ctl.log()
    assert log.clamped.tolist() == [True, False]
    assert np.all(np.isfinite(log.u3))
    assert log.x3[0, 5] < policy.problem.state_lower[5]  # the log keeps the state as measured


def test_the_wind_share_of_the_policys_velocity(policy, model, trim20):
    """ "ground" gives the policy the earth velocity, "air" the air-relative one, "blend" the air-relative above
    its band and the earth's below it, linear in the lowest wheel's height between; the wind is asked for."""
    wind = lambda t: np.array([3.0, 0.0, -1.0])  # noqa: E731
    x = initial_state(model, trim20, 30.0)
    seen = {}
    for velocity in ("ground", "air", "blend"):
        ctl = PolicyFeedback(policy, model, trim20, dt=0.0035, wind=wind,
                             options=FeedbackOptions(velocity=velocity, blend_heights=(5.0, 20.0)))  # fmt: skip
        assert [ctl._air_share(h) for h in (0.0, 5.0, 12.5, 20.0, 60.0)] == {
            "ground": [0.0] * 5, "air": [1.0] * 5, "blend": [0.0, 0.0, 0.5, 1.0, 1.0]}[velocity]
        ctl._ask_policy(0.0, x)
        seen[velocity] = ctl.log().x3[0]
    height = -seen["ground"][0]
    share = min(max((height - 5.0) / 15.0, 0.0), 1.0)
    assert seen["air"][1] == pytest.approx(seen["ground"][1] - 3.0, abs=1e-12)
    assert seen["air"][2] == pytest.approx(seen["ground"][2] + 1.0, abs=1e-12)
    assert seen["blend"][1] == pytest.approx(seen["ground"][1] - 3.0 * share, abs=1e-12)
    with pytest.raises(TrackerError, match="needs the wind"):
        PolicyFeedback(policy, model, trim20, dt=0.0035, options=FeedbackOptions(velocity="blend"))


def test_trim_offsets_put_the_policys_level_trim_on_the_6dof_trim(policy, model, trim20):
    """At the 6-DOF trim the commanded collective and cyclic are the 3-DOF trim's, shifted to the 6-DOF's."""
    from autorot.model.trim import trim_level

    ctl = PolicyFeedback(policy, model, trim20, dt=0.0035)
    t3 = trim_level(20.0, policy.problem.model)
    assert ctl.offset[0] == pytest.approx(trim20.controls[0] - t3.collective, abs=1e-12)
    assert ctl.offset[1] == pytest.approx(trim20.controls[2] - t3.cyclic, abs=1e-12)
    assert abs(ctl.offset[0]) < math.radians(2.0)  # the two rotors' trims are ~0.7 deg apart (README)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["6dof", "2", "3", "4", "6a", "6b", "6c"])
def test_paper_starts_land_safely_under_feedback(policy, vehicle, model, case):
    _fly_paper_start_under_feedback(policy, vehicle, model, case)


@pytest.mark.slow
def test_the_6dof_start_lands_safely_under_feedback_without_ground_effect(policy, vehicle):
    # the paper's 6-DOF model (no ground effect)
    from autorot.sim6dof import HelicopterModel, ModelConfig

    _fly_paper_start_under_feedback(policy, vehicle, HelicopterModel.from_vehicle(vehicle, ModelConfig(
        ground_effect=False)), "6dof")  # fmt: skip


def _fly_paper_start_under_feedback(policy, vehicle, model, case):
    x0 = case_state(case, vehicle)
    r = fly_feedback(policy, vehicle, speed=float(x0[1]), height=-float(x0[0]), model=model,
                     rotor_fraction=float(x0[5]) / vehicle.rotor_speed_nominal)  # fmt: skip
    td = r.touchdown
    print(f"\n{case} under feedback:", {k: round(v, 2) for k, v in r.to_dict()["touchdown"].items()},
          f"min rotor {r.min_rotor_pct:.1f} %")  # fmt: skip
    lim = SafeLandingLimits()
    assert td is not None
    assert td.vz <= lim.vz and abs(td.vxb) <= lim.vx  # eq 28
    assert abs(td.theta) <= lim.theta and abs(td.phi) <= lim.phi
    assert r.min_rotor_pct >= 100.0 * lim.rotor
    assert r.landed_safely
    assert r.reset_time is not None and r.reset_time < td.t  # the slow-landing reset happened (spec A)
    log, box_lo, box_hi = r.log, policy.problem.state_lower, policy.problem.state_upper
    inside = (log.x3 >= box_lo) & (log.x3 <= box_hi)
    assert np.all(inside[:, :5])  # never outside the value function's box, but in the rotor reserve (62 -> 60 %):
    assert np.all(log.x3[:, 5] >= lim.rotor * vehicle.rotor_speed_nominal)
    assert r.clamped_calls == np.count_nonzero(~inside[:, 5])  # ... where the policy is asked at the box floor
    assert r.history.rotor_fraction[0] == pytest.approx(x0[5] / vehicle.rotor_speed_nominal, rel=1e-12)


def test_fly_feedback_input_errors(policy, vehicle, model, trim20):
    with pytest.raises(TrackerError, match="speed = 80"):
        fly_feedback(policy, vehicle, speed=80.0, height=50.0, model=model)
    with pytest.raises(TrackerError, match="needs trim"):
        fly_feedback(policy, vehicle, x0=np.zeros(model.layout.size), model=model)
    with pytest.raises(TrackerError, match="duration_s"):
        fly_feedback(policy, vehicle, speed=20.0, height=50.0, model=model, trim=trim20, duration_s=0.0)
    with pytest.raises(TrackerError, match="ValuePolicy"):
        PolicyFeedback(object(), model, trim20, dt=0.0035)  # type: ignore[arg-type]
    assert dataclasses.is_dataclass(FeedbackOptions())

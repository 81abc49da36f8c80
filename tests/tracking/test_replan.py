"""The replanner's schedule and its refusals (tracking/replan.py), with a planner that records its calls.

The closed-loop flights with replanning are in test_tracker_landing.py and tests/analysis/test_montecarlo.py.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from autorot.planning.rollout import Termination
from autorot.sim6dof import HelicopterModel, initial_state, trim_level_flight
from autorot.tracking.replan import Replanner, three_dof_state
from autorot.vehicle import load_vehicle


@pytest.fixture(scope="module")
def model():
    return HelicopterModel.from_vehicle(load_vehicle("s58"))


@pytest.fixture(scope="module")
def state(model):
    return initial_state(model, trim_level_flight(model, 20.0), 55.0)


class RecordingPlanner:
    def __init__(self, termination=Termination.TOUCHDOWN, error=None):
        self.calls, self.termination, self.error = [], termination, error

    def __call__(self, x3):
        self.calls.append(np.array(x3))
        if self.error:
            raise ValueError(self.error)
        return SimpleNamespace(termination=self.termination, message=f"ended by {self.termination.value}")


def test_plans_are_asked_for_at_the_rate_and_adopted_when_they_touch_down(model, state):
    planner = RecordingPlanner()
    rp = Replanner(planner, model, rate_hz=10.0)
    times = np.arange(0.0, 1.0, 0.01)  # the tracker's 100 Hz steps
    adopted = [t for t in times if rp.update(float(t), state) is not None]
    # due at 0.1, 0.2, ..., 0.9 s (not at 0: the flight starts on its initial plan), each within one step
    np.testing.assert_allclose(adopted, np.arange(1, 10) * 0.1, atol=1e-9)
    assert len(planner.calls) == 9 and rp.log.refused == 0 and len(rp.log.planner_s) == 9
    # what the planner is given is the 3-DOF state of the 6-DOF one: 55 m up, 20 m/s forward, level
    x3 = planner.calls[0]
    np.testing.assert_allclose(x3, three_dof_state(state, model))
    assert x3[0] == pytest.approx(-55.0, abs=0.5) and x3[1] == pytest.approx(20.0, abs=0.1)


def test_a_late_call_does_not_replan_twice(model, state):
    rp = Replanner(RecordingPlanner(), model, rate_hz=10.0)
    assert rp.update(0.35, state) is not None  # the 0.1, 0.2, 0.3 s slots are one plan, then 0.4 s is next
    assert rp.update(0.39, state) is None
    assert rp.update(0.40, state) is not None


@pytest.mark.parametrize(("planner", "reason"), [
    (RecordingPlanner(error="z = 130 m is outside the value function's box"), "outside the value function's box"),
    (RecordingPlanner(termination=Termination.LEFT_BOX), "ended by left_box"),
])  # fmt: skip
def test_refused_plans_keep_the_current_reference_and_are_counted(model, state, planner, reason):
    rp = Replanner(planner, model, rate_hz=20.0)
    assert all(rp.update(t, state) is None for t in (0.05, 0.10, 0.15))
    assert rp.log.refused == 3 and rp.log.adopted_t == []
    assert reason in rp.log.messages[0] and rp.log.messages[0].startswith("t = 0.05 s")
    assert rp.log.to_dict()["refused"] == 3


@pytest.mark.parametrize("rate", [0.5, 200.0, float("nan"), "10"])
def test_rate_outside_its_range_is_one_clear_error(model, rate):
    with pytest.raises(ValueError, match=r"replan rate = .* Hz is outside the allowed range \[1, 100\] Hz"):
        Replanner(RecordingPlanner(), model, rate_hz=rate)


def test_no_replanning_below_the_floor_height(model, state):
    planner = RecordingPlanner()
    assert Replanner(planner, model, rate_hz=10.0, floor_height=60.0).update(0.1, state) is None  # 55 m up
    assert planner.calls == []
    assert Replanner(planner, model, rate_hz=10.0, floor_height=50.0).update(0.1, state) is not None
    with pytest.raises(ValueError, match=r"replan floor height = -1 m: must be a finite number >= 0"):
        Replanner(planner, model, rate_hz=10.0, floor_height=-1)


def _pitched(state, theta_deg):
    from autorot.sim6dof.rigid_body import quat_from_euler
    from autorot.sim6dof.state import State as S6

    x = np.array(state)
    x[S6.Q0 : S6.Q3 + 1] = quat_from_euler(0.0, np.radians(theta_deg), 0.0)
    return x


def test_the_planning_height_is_the_reference_points_or_the_lowest_wheels(model, state):
    # pitched 20 deg nose up the tail wheel (9 m aft of the CG) is metres below the level-attitude main wheels:
    # a planner of the lowest-wheel model (ModelOptions.touchdown = "wheel") is given that height
    from autorot.model import ModelOptions, ModelParams
    from autorot.model.longitudinal import wheel_offset
    from autorot.sim6dof import lowest_wheel_height
    from autorot.tracking.tracker import TrackerError, measure

    x = _pitched(state, 20.0)
    ref, wheel = three_dof_state(x, model), three_dof_state(x, model, "wheel")
    assert wheel[0] == -lowest_wheel_height(x, model.gear)
    offset = float(wheel_offset(np.radians(20.0), ModelParams(options=ModelOptions(touchdown="wheel")).vector))
    assert wheel[0] - ref[0] == pytest.approx(offset, abs=1e-9)  # the 3-DOF model's own offset
    assert offset > 2.0
    np.testing.assert_array_equal(wheel[1:], ref[1:])
    assert measure(x, model.gear, plan_height="wheel").track_height == -wheel[0]
    assert measure(x, model.gear).track_height == pytest.approx(-ref[0], abs=1e-12)
    with pytest.raises(TrackerError, match="plan height = 'tail'"):
        measure(x, model.gear, plan_height="tail")


def test_a_wheel_replanner_asks_at_the_lowest_wheels_height(model, state):
    planner = RecordingPlanner()
    x = _pitched(state, 15.0)
    Replanner(planner, model, 10.0, height="wheel").update(0.1, x)
    Replanner(planner, model, 10.0).update(0.1, x)
    np.testing.assert_array_equal(planner.calls[0], three_dof_state(x, model, "wheel"))
    np.testing.assert_array_equal(planner.calls[1], three_dof_state(x, model))

"""The rollout repair of greedy plans that do not land (autorot.planning.repair)."""

import math

import numpy as np
import pytest

from autorot.dp import Problem
from autorot.model import State
from autorot.model.integrate import rk4_step
from autorot.planning.cases import case_state
from autorot.planning.planner import plan, trajectory_cost
from autorot.planning.repair import RolloutRepair, failure_reason, lands, repair
from autorot.planning.rollout import Rollout, Termination, rollout

PROBLEM = Problem()
OMEGA0 = PROBLEM.model.vehicle.rotor_speed_nominal


def _run(last, termination=Termination.TOUCHDOWN):
    x0 = np.array([-10.0, 5.0, 3.0, 0.1, 0.0, OMEGA0])
    return Rollout(t=np.array([0.0, 1.0]), x=np.array([x0, last]), u=np.zeros((1, 2)), termination=termination,
                   message="touchdown at t = 1.000 s")  # fmt: skip


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({}, None),
        ({State.VZ: 2.01}, "v_z"),
        ({State.VX: -3.01}, "v_x"),
        ({State.THETA: math.radians(12.1)}, "theta"),
        ({State.Q: math.radians(-10.5)}, "q"),
        ({State.OMEGA: 0.599 * OMEGA0}, "box"),  # safe by eq 28, but below the rotor-speed floor of the box
    ],
)
def test_failure_reasons_of_a_touchdown(change, reason):
    td = np.array([0.0, 2.9, 1.9, math.radians(11.9), math.radians(9.9), 0.61 * OMEGA0])
    for k, v in change.items():
        td[k] = v
    run = _run(td)
    assert failure_reason(run, PROBLEM) == reason
    assert lands(run, PROBLEM) is (reason is None)


def test_a_run_that_is_no_touchdown_fails_with_its_termination():
    run = _run(np.array([-3.0, 2.0, 1.0, 0.0, 0.0, 0.59 * OMEGA0]), Termination.LEFT_BOX)
    assert failure_reason(run, PROBLEM) == "left_box"


@pytest.mark.parametrize(
    ("field", "value"),
    [("controls_per_axis", 1), ("controls_per_axis", 2.5), ("hold_s", 0.0), ("branch_spacing_s", math.nan),
     ("window_s", -1.0)],  # fmt: skip
)
def test_bad_settings_are_one_line_errors(field, value):
    with pytest.raises(ValueError, match=f"RolloutRepair.{field} = ") as e:
        RolloutRepair(**{field: value})
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="window_s = 0.1 s: must be >= branch_spacing_s"):
        RolloutRepair(window_s=0.1)


def test_first_moves_span_the_control_box_corners_included():
    moves = RolloutRepair(controls_per_axis=3).first_moves(PROBLEM)
    assert moves.shape == (9, 2)
    lo, hi = np.asarray(PROBLEM.control_lower), np.asarray(PROBLEM.control_upper)
    assert np.allclose(PROBLEM.normalize_control(moves[[0, -1]]), [lo, hi])


def _glide(x):
    """A base policy that never flares: the descent's collective and cyclic held to the ground (no value
    function involved, so the test does not depend on a solve); batched like ``ValuePolicy``."""
    return np.broadcast_to(np.radians([2.0, 0.0]), np.shape(x)[:-1] + (2,))


X_LOW = np.array([-5.0, 2.0, 3.0, 0.0, 0.0, OMEGA0])  # 5 m, 2 m/s forward, 3 m/s down: a cushion saves it


def test_repair_lands_a_crash_and_keeps_the_plan_up_to_its_branch_point():
    x0, policy = X_LOW, _glide
    base = rollout(x0, policy, PROBLEM.model, box=(PROBLEM.state_lower, PROBLEM.state_upper))
    assert base.termination is Termination.TOUCHDOWN and failure_reason(base, PROBLEM) == "v_z"
    settings = RolloutRepair(controls_per_axis=3, hold_s=0.5, branch_spacing_s=0.25, window_s=2.0)
    fixed, rep = repair(base, policy, PROBLEM, lambda r: trajectory_cost(r, PROBLEM), settings, dt=0.05, t_max=40)
    assert lands(fixed, PROBLEM), fixed.message
    assert rep.greedy_reason == "v_z" and rep.branch_t_s is not None and rep.hold_s == pytest.approx(0.5)
    k = int(np.flatnonzero(np.isclose(base.t, rep.branch_t_s))[0])
    assert np.array_equal(fixed.x[: k + 1], base.x[: k + 1]) and np.array_equal(fixed.u[:k], base.u[:k])
    assert np.allclose(fixed.u[k], rep.held_control)
    # a flyable plan: its held controls re-integrated from x0 give its states (the touchdown step is partial)
    x = x0
    for i in range(len(fixed.u) - 1):
        x = rk4_step(x, fixed.u[i], fixed.t[i + 1] - fixed.t[i], PROBLEM.model)
        assert np.allclose(x, fixed.x[i + 1], rtol=0, atol=1e-9)
    # nothing to repair from states the base policy cannot save within the window: the base run, reported
    short = RolloutRepair(controls_per_axis=2, hold_s=0.05, branch_spacing_s=0.05, window_s=0.05)
    same, rep = repair(base, policy, PROBLEM, lambda r: trajectory_cost(r, PROBLEM), short, dt=0.05, t_max=40)
    assert same is base and rep.branch_t_s is None and rep.continuations == 4


def test_repair_is_deterministic():
    base = rollout(X_LOW, _glide, PROBLEM.model, box=(PROBLEM.state_lower, PROBLEM.state_upper))
    settings = RolloutRepair(controls_per_axis=3, hold_s=0.5, branch_spacing_s=0.25, window_s=2.0)
    runs = [repair(base, _glide, PROBLEM, lambda r: trajectory_cost(r, PROBLEM), settings, dt=0.05, t_max=40)[0]
            for _ in range(2)]  # fmt: skip
    assert np.array_equal(runs[0].x, runs[1].x) and np.array_equal(runs[0].u, runs[1].u)


def test_the_packaged_value_lands_every_paper_case_with_the_repair():
    """The greedy plans of cases 2, 4 and 6b do not land (v_x 3.3 m/s; the rotor floor 1-6 cm above the
    ground); repaired, all eight paper starts land inside the box, and the others are not touched."""
    from autorot.io import PACKAGED_VALUE, load_value
    from autorot.planning.cases import CASES

    policy = load_value(PACKAGED_VALUE, PROBLEM).policy(PROBLEM)
    repaired = []
    for name in CASES:
        res = plan(case_state(name, PROBLEM.model.vehicle), PROBLEM, policy)
        assert res.landed_safely and failure_reason(res.trajectory, PROBLEM) is None, (name, res.trajectory.message)
        assert res.min_rotor_pct >= 60.0
        if res.repair is not None:
            repaired.append(name)
            assert res.cost < res.repair.greedy_cost  # the unsafe greedy touchdown costs its exceedance
    assert repaired == ["2", "4", "6b"]


def test_plan_cli_reports_the_repair_and_can_do_without(capsys):
    import json

    from autorot.cli import main

    assert main(["plan", "--case", "4", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["landed_safely"] and r["repair"]["greedy_reason"] == "left_box" and r["repair"]["branch_t_s"] > 0
    assert main(["plan", "--case", "4", "--no-repair", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert not r["landed_safely"] and r["repair"] is None and r["termination"] == "left_box"
    assert main(["plan", "--case", "4"]) == 0
    out = capsys.readouterr().out
    assert "the greedy plan did not land (left the state box in OMEGA" in out and "repaired from t = " in out

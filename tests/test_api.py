"""The top-level API (autorot._api) calls the library functions the CLI calls: the same results as the deeper
paths, one clear error for bad input."""

import numpy as np
import pytest

import autorot


@pytest.fixture(scope="module")
def value():
    return autorot.load_value()


def test_load_value_is_the_problems(value):
    from autorot.dp import Problem

    assert value.problem_digest == Problem().digest
    assert value.complete


def test_plan_equals_the_planner_on_the_same_state(value):
    from autorot.dp import Problem
    from autorot.planning.cases import case_state
    from autorot.planning.planner import plan

    p = Problem()
    x0 = case_state("3", p.model.vehicle)
    ours = autorot.plan("3", value, repair=False)
    ref = plan(x0, p, value.policy(p), repair_with=None)
    np.testing.assert_array_equal(ours.trajectory.x, ref.trajectory.x)
    # a state given as numbers is the same start as its case name
    same = autorot.plan(list(x0), value, repair=False)
    np.testing.assert_array_equal(same.trajectory.x, ours.trajectory.x)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda v: autorot.plan("7", v), "unknown case '7'"),
        (lambda v: autorot.plan([1.0, 2.0], v), r"shape \(2,\)"),
        (lambda v: autorot.solve(solver="fast"), "solver = 'fast'"),
        (lambda v: autorot.hv_diagram(v, search="some"), "search = 'some'"),
        (lambda v: autorot.track("1", v, feedback=True, reference="direct"), "feedback=True"),
        (lambda v: autorot.sweep(2, v, feedback=True, replan_rate_hz=10.0), "feedback=True"),
    ],
)
def test_bad_input_is_one_clear_error(value, call, match):
    with pytest.raises(ValueError, match=match):
        call(value)


def test_sweep_checks_landability_with_the_sweeps_problem(value, monkeypatch):
    # the landability bound of a sweep is the direct method on the problem the sweep plans with (the check
    # itself is tested in tests/analysis/test_montecarlo.py); without it, no check
    from autorot.analysis import montecarlo as mc
    from autorot.dp import Problem

    seen = []
    monkeypatch.setattr(mc, "run_sweep", lambda config, flight, **kw: seen.append(kw["landability"]))
    problem = Problem()
    policy = value.policy(problem)
    autorot.sweep(2, policy, problem=problem, landability=True, workers=0)
    autorot.sweep(2, policy, problem=problem, workers=0)
    assert isinstance(seen[0], mc.LandabilityCheck) and seen[0].problem is problem
    assert seen[0].rotor_floor == 0.60
    assert seen[1] is None


def test_plan_refuses_a_problem_that_is_not_one(value):
    with pytest.raises(TypeError, match="expected an autorot.dp.Problem"):
        autorot.plan("1", value, problem="s58")


def test_simulate_is_the_open_loop_run(vehicle):
    from autorot.sim6dof import run_open_loop

    ours = autorot.simulate(20.0, 0.2)
    ref = run_open_loop(vehicle, 20.0, 0.2)
    np.testing.assert_array_equal(ours.history.x, ref.history.x)


def test_hv_diagram_on_a_tiny_grid(value):
    # the packaged value's greedy diagram (benchmarks/results/hv.json) has no avoid band above 76 m at 30 m/s:
    # both entries there are safe
    from autorot.analysis.hv import Verdict

    r = autorot.hv_diagram(value, speeds=[0.0, 30.0], heights=[100.0, 115.0], tol_m=10.0, search="none")
    assert r.verdicts.shape == (2, 2)
    assert all(v is Verdict.SAFE for v in r.verdicts[1])
    assert r.to_dict()["speeds_mps"] == [0.0, 30.0]

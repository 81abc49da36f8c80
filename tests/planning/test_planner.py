"""The implicit greedy policy, the planner's verdict and cost, and `autorot plan`."""

import json

import numpy as np
import pytest

from autorot.cli import main
from autorot.dp import Problem, bellman
from autorot.dp.ftsolve import FTSettings, solve_ft
from autorot.ft import Grid
from autorot.io import SolveSpec, ValueFile, save_value
from autorot.planning import Rollout, Termination
from autorot.planning.cases import CASES, case_state
from autorot.planning.planner import check_initial_state, plan, trajectory_cost
from autorot.planning.policy import ValuePolicy

PROBLEM = Problem()


@pytest.fixture(scope="module")
def value():
    grid = Grid(nodes=[np.linspace(lo, hi, 5) for lo, hi in zip(PROBLEM.lower, PROBLEM.upper, strict=True)])
    return solve_ft(PROBLEM, grid, max_iterations=3, settings=FTSettings(r_max=3, cross_sweeps=1)).value


def test_policy_at_a_grid_node_is_the_bellman_greedy_control(value, rng):
    # at interior nodes the off-grid stencil is the node's own neighbours: the same minimisation exactly
    idx = rng.integers(1, 4, size=(20, 6))
    idx[:, 0] = rng.integers(0, 4, size=20)  # not on the ground (index 4 is z = 0)
    ref = bellman(PROBLEM, value.grid, idx, value.evaluate_indices).controls
    pol = ValuePolicy(PROBLEM, value)
    u = pol.normalized(value.grid.points(idx))
    interior = idx[:, 0] > 0  # the bottom z face is an exit for the grid, for the stencil only beyond it
    assert np.allclose(u[interior], ref[interior], atol=1e-12)


def test_plan_verdict_and_keys_at_a_low_start_that_touches_down(value):
    # 0.3 m above the ground descending at 6 m/s: no control stops that in 0.3 m (full collective near the
    # ground decelerates by ~16 m/s^2: 4 m/s is stopped within 0.5 m),
    # so the plan ends on the ground and the verdict is read from a real touchdown state, checked against
    # planner.md sec. 1 eqs 21/28 written out here
    x0 = np.array([-0.3, 2.0, 6.0, 0.0, 0.0, PROBLEM.model.vehicle.rotor_speed_nominal])
    res = plan(x0, PROBLEM, ValuePolicy(PROBLEM, value))  # a train of v itself; plan() refuses a bare train
    d = res.to_dict()
    assert set(d) >= {"initial_state", "touchdown", "landed_safely", "min_rotor_pct", "cost", "plan_time_s",
                      "trajectory_points"}  # fmt: skip
    assert res.trajectory.termination is Termination.TOUCHDOWN and d["touchdown"] is not None
    td = res.trajectory.x[-1]
    assert abs(td[0]) <= 1e-6
    safe = td[2] <= 2.0 and abs(td[1]) <= 3.0 and abs(td[3]) <= np.radians(12.0) and abs(td[4]) <= np.radians(10.0)
    assert td[2] > 2.0 and d["landed_safely"] is bool(safe) is False  # a hard landing, and the verdict says so
    assert d["touchdown"]["vz_mps"] == pytest.approx(td[2], abs=1e-9)
    assert d["touchdown"]["vx_mps"] == pytest.approx(td[1], abs=1e-9)
    omega = res.trajectory.x[:, 5] / PROBLEM.model.vehicle.rotor_speed_nominal
    assert d["min_rotor_pct"] == pytest.approx(100.0 * omega.min(), rel=1e-9)
    assert d["cost"] == res.cost and d["trajectory_points"] == len(res.trajectory.t) > 1
    # the value function's own promise at the start, read independently of the planner
    assert d["predicted_cost"] == pytest.approx(float(value.evaluate(PROBLEM.normalize(x0)[None, :])[0]), rel=1e-12)


def test_a_plan_of_the_lowest_wheel_model_holds_the_tail_wheels_height(value):
    # nose up 15 deg and pitching up 10 deg/s, 0.5 m over the ground: the lowest wheel (the tail wheel) falls
    # ~1.5 m/s faster than the reference point; the trajectory says which height it holds (what the tracker
    # follows)
    wheel = Problem.with_touchdown("wheel")
    x0 = np.array([-0.5, 2.0, 3.0, np.radians(15.0), np.radians(10.0), PROBLEM.model.vehicle.rotor_speed_nominal])
    ref = plan(x0, PROBLEM, ValuePolicy(PROBLEM, value), repair_with=None).trajectory
    ours = plan(x0, wheel, ValuePolicy(wheel, value), repair_with=None).trajectory
    assert (ref.height, ours.height) == ("reference", "wheel")
    assert ours.x[1, 0] - ref.x[1, 0] > 0.04  # 0.05 s: the tail wheel 5 cm lower


@pytest.mark.parametrize("termination", [Termination.TOUCHDOWN, Termination.TIME_LIMIT])
def test_trajectory_cost_is_the_discounted_integral_in_closed_form(termination):
    """J of planner.md sec. 1 on a held state: g (1 - e^{-beta T})/beta + e^{-beta T} psi, psi the terminal or
    the exit cost. The trapezoid's error on e^{-beta t} is (beta dt)^2/12 relative: 2e-8 at dt = 0.05 s."""
    x = np.array([-20.0, 10.0, 5.0, 0.05, 0.01, 0.9 * PROBLEM.model.vehicle.rotor_speed_nominal])
    u = np.array([0.1, -0.02])
    t = np.linspace(0.0, 4.0, 81)
    r = Rollout(t=t, x=np.tile(x, (t.size, 1)), u=np.tile(u, (t.size - 1, 1)), termination=termination,
                message="held")  # fmt: skip
    xn, un = PROBLEM.normalize(x), PROBLEM.normalize_control(u)
    g = float(PROBLEM.stage_cost(xn, un))
    beta = PROBLEM.discount
    psi = float(PROBLEM.terminal_cost(xn) if termination is Termination.TOUCHDOWN else PROBLEM.exit_cost(xn))
    expected = g * (1.0 - np.exp(-beta * 4.0)) / beta + np.exp(-beta * 4.0) * psi
    assert g > 0 and psi > 0
    assert trajectory_cost(r, PROBLEM) == pytest.approx(expected, rel=1e-7)


def test_bad_initial_states_are_one_line_errors():
    v = PROBLEM.model.vehicle
    with pytest.raises(ValueError, match=r"z = -200 m is outside the value function's box \[-120, 0\] m"):
        check_initial_state(np.array([-200.0, 0, 0, 0, 0, v.rotor_speed_nominal]), PROBLEM)
    with pytest.raises(ValueError, match="v_x = nan"):
        check_initial_state(np.array([-50.0, np.nan, 0, 0, 0, v.rotor_speed_nominal]), PROBLEM)
    with pytest.raises(ValueError, match="unknown case '9'"):
        case_state("9", v)
    assert set(CASES) == {"1", "2", "3", "4", "6a", "6b", "6c", "6dof"}


def test_plan_cli(capsys, tmp_path, value):
    vf = tmp_path / "v.npz"
    save_value(vf, ValueFile(value=value, problem_digest=PROBLEM.digest, spec=SolveSpec(levels=(5,), r_max=3),
                             status="max_iterations", level=0, history=(), complete=True))  # fmt: skip
    csv, png = tmp_path / "p.csv", tmp_path / "p.png"
    code = main(["plan", "--state", "-40,15,2,-3,0,235", "--value", str(vf), "--json", "--csv", str(csv),
                 "--plot", str(png)])  # fmt: skip
    out, err = capsys.readouterr()
    r = json.loads(out)
    assert code == (0 if r["landed_safely"] else 3), err  # 3: computed, but not a safe landing
    assert r["initial_state"]["z_m"] == -40.0 and r["initial_state"]["rotor_rpm"] == pytest.approx(235.0)
    assert csv.read_text().splitlines()[1].startswith("t_s,") and png.stat().st_size > 1000
    code = main(["plan", "--state", "-200,0,0,0,0,235", "--value", str(vf)])
    out, err = capsys.readouterr()
    assert code == 2 and "outside the value function's box" in err and err.count("\n") == 1
    code = main(["plan", "--case", "1", "--value", str(vf), "--vehicle", str(tmp_path / "none.toml")])
    out, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1


# the paper starts the packaged value's greedy plans land safely (docs/planner.md, "The paper's starts"); 2
# touches down at v_x 3.4 m/s, and 1, 4 and 6dof pitched 12.01-12.07 deg, on the 12 deg limit (all four are
# repaired: test_repair.py); 6a lands with the rotor at 61.2 %, in the reserve below the box's 62 % floor
PACKAGED_LANDS = ("3", "6a", "6b", "6c")


def test_packaged_value_lands_the_paper_cases_it_is_reported_to_land():
    """Safe touchdowns by eqs 21/28 of the greedy plans of the shipped value (the exact DP on the landing grid,
    rank 120), without the rollout repair."""
    from autorot.io import PACKAGED_VALUE, load_value

    policy = load_value(PACKAGED_VALUE, PROBLEM).policy(PROBLEM)
    for name in CASES:
        res = plan(case_state(name, PROBLEM.model.vehicle), PROBLEM, policy, repair_with=None)
        assert res.repair is None
        if name in PACKAGED_LANDS:
            td = res.trajectory.x[-1]
            assert res.landed_safely, (name, res.touchdown(), res.trajectory.message)
            assert td[2] <= 2.0 and abs(td[1]) <= 3.0 and abs(np.degrees(td[3])) <= 12.0
        # the others fail honestly: a touchdown, or the rotor-speed floor (never another face of the box)
        assert res.landed_safely or res.touchdown() is not None or "rotor speed" in res.trajectory.message, name


@pytest.mark.xfail(raises=AssertionError, strict=True,
                   reason="the packaged (exact, landing-grid) value is pessimistic: it predicts 5337 at case 1 and "
                   "4980 at 6c where its plans cost 1172 and 995; interpolating between nodes mixes in unlandable "
                   "neighbours (docs/planner.md, 'The paper's starts and an envelope of states')")  # fmt: skip
def test_packaged_value_predicts_the_cost_of_its_own_plans():
    """For an exact value function the cost it predicts at a start is the cost of its greedy plan (up to the
    planner's finer step). Asked of the shipped value on the paper's cases: within a factor of 2."""
    from autorot.io import PACKAGED_VALUE, load_value

    policy = load_value(PACKAGED_VALUE, PROBLEM).policy(PROBLEM)
    for name in ("1", "6c"):
        res = plan(case_state(name, PROBLEM.model.vehicle), PROBLEM, policy)
        assert 0.5 * res.cost <= res.predicted_cost <= 2.0 * res.cost, (name, res.predicted_cost, res.cost)

"""FT-DP against the direct method (autorot.analysis.compare): keys, one cost functional, validation, Fig. 5.

The value function is a tiny one (5 nodes per dimension, rank 3, 3 sweeps: ~1 s), so its plan is not expected
to land safely; what is tested is the comparison itself. The direct solver uses 10 intervals (build ~0.7 s,
case 1 solves in ~60 IPOPT iterations) instead of the default 40.
"""

import json
import math

import numpy as np
import pytest

pytest.importorskip("casadi")

from autorot.analysis.compare import Comparison, check_state, compare, speed_ratio  # noqa: E402
from autorot.baselines.direct import DirectOptions, DirectSolver  # noqa: E402
from autorot.dp import Problem  # noqa: E402
from autorot.dp.ftsolve import FTSettings, solve_ft  # noqa: E402
from autorot.ft import Grid  # noqa: E402
from autorot.planning import Termination  # noqa: E402
from autorot.planning.cases import case_state  # noqa: E402
from autorot.planning.planner import trajectory_cost  # noqa: E402
from autorot.planning.policy import ValuePolicy  # noqa: E402

PROBLEM = Problem()
CASE_1 = case_state("1", PROBLEM.model.vehicle)
TOUCHDOWN_KEYS = {"t_s", "vx_mps", "vz_mps", "theta_deg", "q_degps", "rotor_pct"}


@pytest.fixture(scope="module")
def value():
    grid = Grid(nodes=[np.linspace(lo, hi, 5) for lo, hi in zip(PROBLEM.lower, PROBLEM.upper, strict=True)])
    train = solve_ft(PROBLEM, grid, max_iterations=3, settings=FTSettings(r_max=3, cross_sweeps=1)).value
    return ValuePolicy(PROBLEM, train)  # a train of v itself; plan() refuses a bare train (it may be a transform)


@pytest.fixture(scope="module")
def solver10() -> DirectSolver:
    return DirectSolver(PROBLEM, DirectOptions(intervals=10))


@pytest.fixture(scope="module")
def case1(value, solver10) -> Comparison:
    return compare(CASE_1, PROBLEM, value, solver=solver10)


def test_result_has_the_design_keys_and_is_json(case1):
    d = case1.to_dict()
    assert {"ftdp", "direct", "speedup"} <= set(d)
    assert set(d["ftdp"]) == set(case1.ftdp.to_dict())  # the plan keys of `autorot plan --json`
    assert {"initial_state", "touchdown", "landed_safely", "min_rotor_pct", "cost", "plan_time_s",
            "trajectory_points"} <= set(d["ftdp"])  # fmt: skip
    assert set(d["direct"]) == {"solver", "status", "setup_time_s", "solve_time_s", "iterations", "cost",
                                "landed_safely", "touchdown"}  # fmt: skip
    assert set(d["direct"]["touchdown"]) == TOUCHDOWN_KEYS
    # the tiny value's plan leaves the box (measured: v_z = -5.07 at 1.75 s), so it has no touchdown and is unsafe
    assert case1.ftdp.trajectory.termination is Termination.LEFT_BOX
    assert d["ftdp"]["touchdown"] is None and d["ftdp"]["landed_safely"] is False
    json.dumps(d, allow_nan=False)  # one JSON object, no NaN
    assert d["direct"]["solver"] == "ipopt" and d["direct"]["status"] == "solved"
    # case 1 is landable (planner.md sec. 8): the certificate's touchdown, against eqs 21/28 written out here
    # (measured: v_z 1.48, v_x 2.50 m/s, theta 8.8 deg, q 8.1 deg/s)
    td = case1.direct.certificate.trajectory.x[-1]
    assert abs(td[0]) <= 1e-6 and td[2] <= 2.0 and abs(td[1]) <= 3.0
    assert abs(td[3]) <= math.radians(12.0) and abs(td[4]) <= math.radians(10.0)
    assert d["direct"]["landed_safely"] is True
    assert d["direct"]["touchdown"]["vz_mps"] == pytest.approx(td[2], abs=1e-9)
    # IPOPT's optimum of the same functional is far below a plan that leaves the box (measured ratio 112)
    assert d["cost_ratio"] > 10.0 and d["speedup"] > 0.0
    assert d["warm_start"] is False
    np.testing.assert_array_equal(case1.initial_state, CASE_1)
    np.testing.assert_array_equal(case1.ftdp.trajectory.x[0], CASE_1)
    np.testing.assert_array_equal(case1.direct.certificate.trajectory.x[0], CASE_1)


def test_both_trajectories_are_costed_by_the_one_functional(case1):
    # exactness: the reported costs are trajectory_cost on each method's flown trajectory, bit for bit
    assert case1.ftdp_cost == trajectory_cost(case1.ftdp.trajectory, PROBLEM) == case1.ftdp.cost
    assert case1.direct_cost == trajectory_cost(case1.direct.certificate.trajectory, PROBLEM) == case1.direct.cost
    assert case1.to_dict()["direct"]["cost"] == case1.direct_cost


def _running_cost(result) -> tuple[float, float]:
    """(J minus its terminal term, the terminal term) on the direct certificate's trajectory."""
    traj = result.certificate.trajectory
    j = trajectory_cost(traj, PROBLEM)
    psi = math.exp(-PROBLEM.discount * traj.t[-1]) * float(PROBLEM.terminal_cost(PROBLEM.normalize(traj.x[-1])))
    return j - psi, psi


def test_functional_on_the_direct_trajectory_equals_the_solvers_objective(case1):
    # Two methods on the same functional: the NLP's objective is the RK4 quadrature (one step per interval,
    # h = T/10 ~ 0.6 s) of e^{-beta t} g on its own nodes and stages; trajectory_cost is the trapezoid rule
    # on the re-simulation with <= 0.01 s steps. They differ by the RK4 error at h (the re-simulated states and
    # the quadrature) and the trapezoid error at 0.01 s: measured 2.7e-4 relative at N = 10, 1.3-1.4e-5 at 20,
    # 2.5-7e-6 at 40 (~h^4; paper and tuned weights alike). 2e-3 leaves a factor 7 for platform differences and
    # still catches a different functional: dropping the discount (beta = 0.01 /s over 6 s) changes J by 3 %.
    # The NLP's objective has no terminal term: its final node lies inside the touchdown margins, where psi is
    # 0 (checked below to the solver's tolerance). The re-simulated touchdown can drift just past them (with
    # landing_penalty="exceedance" that costs psi > 0 there), so J's terminal term is set apart.
    r = case1.direct
    assert r.landed_safely
    x_nlp = r.trajectory.x[-1]
    assert float(PROBLEM.terminal_cost(PROBLEM.normalize(x_nlp))) <= 1e-3  # IPOPT tol 1e-6 x the penalty scale
    running, psi = _running_cost(r)
    assert psi >= 0.0
    assert running == pytest.approx(r.objective, rel=2e-3)


def test_the_difference_is_discretisation_it_falls_with_the_interval(case1, value):
    # convergence: doubling the intervals shrinks the gap between the two evaluations by RK4's order (16 for
    # h^4; measured 19-21). A factor 4 (second order) is asserted: any modelling difference would not shrink.
    r20 = compare(CASE_1, PROBLEM, value, options=DirectOptions(intervals=20)).direct
    assert r20.landed_safely
    gap10 = abs(_running_cost(case1.direct)[0] - case1.direct.objective)
    gap20 = abs(_running_cost(r20)[0] - r20.objective)
    assert gap20 < gap10 / 4.0


def test_invalid_states_and_arguments_fail_before_planning(value, solver10):
    x = CASE_1.copy()
    x[2] = 22.0  # inside the value function's box (v_z <= 25 m/s), outside the direct path bound (<= 19)
    with pytest.raises(ValueError, match=r"^initial vz = 22 m/s: must be in \[0, 19\] m/s$"):
        compare(x, PROBLEM, value, solver=solver10)
    with pytest.raises(ValueError, match=r"^initial vz = 22 m/s"):
        check_state(x, PROBLEM)  # no solver needed to say so
    x = CASE_1.copy()
    x[0] = -200.0
    with pytest.raises(ValueError, match=r"^z = -200 m is outside the value function's box \[-120, 0\] m$"):
        compare(x, PROBLEM, value, solver=solver10)
    with pytest.raises(ValueError, match="both methods must solve the same problem"):
        compare(CASE_1, Problem(discount=0.05), value, solver=solver10)
    with pytest.raises(ValueError, match="either solver or options"):
        compare(CASE_1, PROBLEM, value, solver=solver10, options=DirectOptions())
    with pytest.raises(TypeError, match=r"^warm_start = 1: expected True or False$"):
        compare(CASE_1, PROBLEM, value, solver=solver10, warm_start=1)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="expected an autorot.dp.Problem"):
        compare(CASE_1, "s58", value, solver=solver10)  # type: ignore[arg-type]


def test_speed_ratio():
    assert speed_ratio(3.0, 0.5) == 6.0
    assert speed_ratio(3.0, 0.0) is None and speed_ratio(math.nan, 1.0) is None


def test_fig5_is_written_atomically(case1, tmp_path):
    pytest.importorskip("matplotlib")
    from autorot.plotting import plot_compare

    png = tmp_path / "fig5.png"
    fig = plot_compare(case1, png, label="case 1")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["fig5.png"]  # no temporary file left behind
    assert len(fig.axes) == 4

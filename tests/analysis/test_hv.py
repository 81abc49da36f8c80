"""H-V machinery: bisection on synthetic classifiers with known boundaries; the FT-DP classifier's batch path
against the planner point by point; the frozen-control delay against the model's own RK4; the box."""

import math

import numpy as np
import pytest

from autorot.analysis.hv import FTDPClassifier, Verdict, check_hv_inputs, hv_boundary, pointwise


def band_classifier(knee: float = 26.0, low: float = 5.0, top: float = 60.0):
    """Avoid band low < h < top (1 - v / knee): the classic shape, closing at v = knee."""

    def f(h: float, v: float) -> Verdict:
        return Verdict.UNSAFE if low < h < top * (1.0 - v / knee) else Verdict.SAFE

    return f


def test_bisection_finds_a_known_boundary():
    speeds = np.arange(0.0, 31.0, 2.0)
    tol = 0.05
    r = hv_boundary(pointwise(band_classifier()), speeds=speeds, heights=np.linspace(1.0, 100.0, 25), tol_m=tol)
    high_true = 60.0 * (1.0 - speeds / 26.0)
    band = high_true > 5.0 + 4.2  # a band wider than the coarse spacing (4.1 m) is always seen on the grid
    # the bisection keeps a bracket of width <= tol around each transition and reports its midpoint
    np.testing.assert_allclose(r.low_m[band], 5.0, atol=tol / 2)
    np.testing.assert_allclose(r.high_m[band], high_true[band], atol=tol / 2)
    assert np.all(np.isnan(r.low_m[speeds >= 26.0])) and np.all(np.isnan(r.high_m[speeds >= 26.0]))
    assert r.knee_speed_mps is not None and 22.0 <= r.knee_speed_mps <= 26.0  # grid midpoint around the closure
    assert np.all(r.bands[band] == 1) and not r.low_open.any() and not r.high_open.any()
    # cost: coarse grid plus about log2(spacing / tol) midpoints per boundary
    n_brackets = int(np.isfinite(r.low_m).sum() + np.isfinite(r.high_m).sum())
    assert r.evaluations <= 25 * len(speeds) + n_brackets * math.ceil(math.log2(4.125 / tol))


def test_open_bands_and_outside_points():
    def f(h: float, v: float) -> Verdict:
        if h > 80.0:
            return Verdict.OUTSIDE
        return Verdict.UNSAFE if h < 30.0 + v else Verdict.SAFE

    r = hv_boundary(pointwise(f), speeds=[0.0, 10.0, 60.0], heights=np.linspace(2.0, 100.0, 15), tol_m=0.1,
                    messages=lambda h, v: f"{h:g} m is above the box")  # fmt: skip
    assert r.low_open.all() and np.allclose(r.low_m, 2.0)  # unsafe from the bottom of the grid
    np.testing.assert_allclose(r.high_m[:2], [30.0, 40.0], atol=0.05)
    assert r.high_open[2] and math.isnan(r.high_m[2])  # unsafe up to the last classified height
    assert r.knee_speed_mps is None
    assert len(r.outside) == 3 * 3 and all("above the box" in m for _, _, m in r.outside)
    d = r.to_dict()
    assert d["high_boundary_m"][2] is None and d["outside_box_points"] == 9


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [({"speeds": [70.0]}, "speed 70 m/s"), ({"speeds": [10.0, 5.0]}, "increasing"), ({"heights": [5.0, -1.0]},
     "height -1 m"), ({"delay_s": -0.5}, "delay = -0.5 s"), ({"tol_m": 0.0}, "tol = 0.0 m")],
)  # fmt: skip
def test_bad_inputs_name_the_value(kwargs, needle):
    from autorot.dp import Problem

    with pytest.raises(ValueError, match=needle):
        check_hv_inputs(Problem(), **kwargs)


@pytest.fixture(scope="module")
def tiny_value(tmp_path_factory):
    """A very coarse value function (N = 4, rank 2, one sweep): the tests compare two paths through the same
    planner, not the planner's quality."""
    from autorot.dp import Problem
    from autorot.io import SolveSpec, solve_to_file

    problem = Problem()
    vf = solve_to_file(problem, tmp_path_factory.mktemp("v") / "v.npz",
                       SolveSpec(levels=(4,), r_max=2, iterations_per_level=1))  # fmt: skip
    return problem, vf.value


def test_delay_matches_the_model_rk4(tiny_value):
    from autorot.model.integrate import simulate
    from autorot.model.trim import trim_level

    problem, value = tiny_value
    clf = FTDPClassifier(problem=problem, value=value, delay_s=1.0)
    x, landed = clf.entry_states(np.array([60.0, 0.5]), np.array([15.0, 0.0]))
    trim = trim_level(15.0, problem.model)
    x0 = trim.state.copy()
    x0[0] = -60.0
    _, xs, _ = simulate(x0, trim.control, 0.05, 1.0, problem.model)  # the same RK4 steps, one state at a time
    np.testing.assert_allclose(x[0], xs[-1], rtol=1e-13, atol=1e-12)  # batched vs single: round-off only
    assert not landed[0] and not landed[1]  # from 0.5 m the hover trim (out of ground effect) first climbs
    x, landed = FTDPClassifier(problem=problem, value=value, delay_s=2.5).entry_states(np.array([0.5]), np.array([0.0]))
    assert landed[0] and x[0, 0] == 0.0 and x[0, 2] > 0.0  # then sinks onto the ground within 2.5 s


def test_batch_rollouts_match_the_planner(tiny_value):
    problem, value = tiny_value
    heights = np.array([10.0, 40.0, 90.0, 25.0])
    speeds = np.array([0.0, 10.0, 20.0, 28.0])
    batch = FTDPClassifier(problem=problem, value=value, delay_s=0.5)
    single = FTDPClassifier(problem=problem, value=value, delay_s=0.5, batch=False)
    x, _ = batch.entry_states(heights, speeds)
    safe_b, end_b = batch.plan_outcomes(x)
    safe_s, end_s = single.plan_outcomes(x)
    np.testing.assert_array_equal(safe_b, safe_s)
    # the same steps with the policy evaluated on a batch instead of one state: equal to round-off growth
    # over ~100 steps (the greedy control search is discrete, so a flip would show as an O(1) difference)
    np.testing.assert_allclose(end_b, end_s, rtol=1e-9, atol=1e-9)
    assert batch(heights, speeds) == single(heights, speeds)


def test_the_repairing_classifier_is_the_planner_with_its_repair(tiny_value):
    from autorot.planning.repair import RolloutRepair

    problem, value = tiny_value
    repair = RolloutRepair(controls_per_axis=2, hold_s=0.5, window_s=1.0)
    heights, speeds = np.array([10.0, 40.0]), np.array([5.0, 20.0])
    batch = FTDPClassifier(problem=problem, value=value, delay_s=0.5, repair=repair)
    single = FTDPClassifier(problem=problem, value=value, delay_s=0.5, batch=False, repair=repair)
    x, _ = batch.entry_states(heights, speeds)
    (safe_b, end_b), (safe_s, end_s) = batch.plan_outcomes(x), single.plan_outcomes(x)
    np.testing.assert_array_equal(safe_b, safe_s)
    np.testing.assert_allclose(end_b, end_s, rtol=1e-9, atol=1e-9)
    # never fewer safe points than the greedy plans alone
    greedy = FTDPClassifier(problem=problem, value=value, delay_s=0.5).plan_outcomes(x)[0]
    assert np.all(safe_b >= greedy)


@pytest.fixture(scope="module")
def packaged_policy():
    """The packaged S-58 value function's policy (its greedy plans miss some landings narrowly; the tiny value's
    all leave the box)."""
    from autorot.dp import Problem
    from autorot.io import PACKAGED_VALUE, load_value

    problem = Problem()
    return problem, load_value(PACKAGED_VALUE, problem).policy(problem)


# entries of the 30 x 30 grid (m, m/s; benchmarks/results/hv.json and hv-nearmiss.json): greedy safe; two near
# misses the search lands; a near miss it does not (v_x 3.6 m/s at touchdown); a crash from a hover at 21.5 m
HV_HEIGHTS = np.array([1.0, 5.103, 9.207, 91.276, 21.517])
HV_SPEEDS = np.array([0.0, 4.138, 27.931, 6.207, 0.0])


def test_the_near_miss_search_never_calls_safe_what_the_repair_calls_unsafe(packaged_policy):
    from autorot.planning.repair import NearMissSearch

    problem, policy = packaged_policy
    search = NearMissSearch()
    fast = FTDPClassifier(problem=problem, value=policy, search=search)
    x, _ = fast.entry_states(HV_HEIGHTS, HV_SPEEDS)
    safe_fast, end_fast = fast.plan_outcomes(x)
    safe_full = FTDPClassifier(problem=problem, value=policy, repair=search.base).plan_outcomes(x)[0]
    safe_greedy = FTDPClassifier(problem=problem, value=policy).plan_outcomes(x)[0]
    assert np.all(safe_fast <= safe_full) and np.all(safe_greedy <= safe_fast)
    assert fast.searched.searched >= 1 and fast.searched.found >= 1 and fast.searched.found < fast.searched.searched
    assert (safe_fast & ~safe_greedy).sum() == fast.searched.found  # each landing found turns one point safe
    # point by point (each greedy plan and its search alone) gives the same verdicts and end states
    single = FTDPClassifier(problem=problem, value=policy, search=search, batch=False)
    safe_single, end_single = single.plan_outcomes(x)
    np.testing.assert_array_equal(safe_fast, safe_single)
    np.testing.assert_allclose(end_fast, end_single, rtol=1e-9, atol=1e-9)
    assert single.searched.searched == fast.searched.searched and single.searched.found == fast.searched.found


def test_repair_and_search_are_one_or_the_other(tiny_value):
    from autorot.analysis.hv import hv_diagram
    from autorot.planning.repair import NearMissSearch, RolloutRepair

    problem, value = tiny_value
    with pytest.raises(ValueError, match="give repair .* or search .*, not both"):
        FTDPClassifier(problem=problem, value=value, repair=RolloutRepair(), search=NearMissSearch())
    with pytest.raises(ValueError, match="not the direct method's"):
        hv_diagram(problem, None, speeds=[0.0], heights=[5.0, 10.0], method="direct", search=NearMissSearch())


def test_hv_cli_near_miss_reports_its_search(tiny_value, tmp_path, capsys):
    import json

    from autorot.cli import main
    from autorot.io import SolveSpec, solve_to_file

    problem, _ = tiny_value
    path = tmp_path / "v.npz"
    solve_to_file(problem, path, SolveSpec(levels=(4,), r_max=2, iterations_per_level=1))
    args = ["hv", "--value", str(path), "--speeds", "0,20", "--heights", "5,60", "--delay", "0.5", "--tol", "20"]
    assert main([*args, "--repair", "near-miss", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r["near_miss_search"]) == {"searched", "continuations", "steps", "found", "seconds"}
    assert main([*args, "--repair", "near-miss"]) == 0
    assert "near misses searched for a landing" in capsys.readouterr().out
    assert main([*args, "--repair", "none", "--json"]) == 0
    assert "near_miss_search" not in json.loads(capsys.readouterr().out)
    assert main([*args, "--json"]) == 0  # the CLI's default for the FT-DP planner is the near-miss search
    assert "near_miss_search" in json.loads(capsys.readouterr().out)


def test_outside_the_box_is_reported_not_clamped(tiny_value):
    problem, value = tiny_value
    clf = FTDPClassifier(problem=problem, value=value)
    v = clf(np.array([150.0, 50.0]), np.array([10.0, 40.0]))
    assert v == [Verdict.OUTSIDE, Verdict.OUTSIDE]
    assert "outside the box" in clf.why(150.0, 10.0) and "height <= 120" in clf.why(150.0, 10.0)


# ---------------------------------------------------------------------------------------------------- direct
def test_direct_classifier_lands_a_fast_low_entry_and_judges_delay_touchdowns_itself():
    """10 m at 25 m/s is a classic safe corner of an H-V chart (ample kinetic energy for the flare): the direct
    method must find a certified landing; an entry that reaches the ground during the frozen-control delay is
    judged on its own touchdown state (no solve); a point above the box is outside, with the box in the message."""
    pytest.importorskip("casadi")
    from autorot.analysis.hv import DirectClassifier
    from autorot.dp.problem import Problem

    problem = Problem()
    clf = DirectClassifier(problem=problem, delay_s=1.0)
    assert clf(np.array([10.0]), np.array([25.0])) == [Verdict.SAFE]
    slow = DirectClassifier(problem=problem, delay_s=2.5)  # 0.5 m hover settles onto the ground in the delay
    x, landed = slow.entry_states(np.array([0.5]), np.array([0.0]))
    assert landed[0]
    expected = Verdict.SAFE if problem.is_safe_landing(x[0]) else Verdict.UNSAFE
    assert slow(np.array([0.5]), np.array([0.0])) == [expected]
    assert slow._solver is None  # judged without building the NLP
    assert clf(np.array([150.0]), np.array([10.0])) == [Verdict.OUTSIDE]
    assert "height <= 120" in clf.why(150.0, 10.0)


def test_direct_classifier_worker_pool_gives_the_serial_verdicts():
    pytest.importorskip("casadi")
    from autorot.analysis.hv import DirectClassifier
    from autorot.dp.problem import Problem

    problem = Problem()
    heights, speeds = np.array([10.0, 20.0]), np.array([25.0, 20.0])
    serial = DirectClassifier(problem=problem, delay_s=0.5)
    pooled = DirectClassifier(problem=problem, delay_s=0.5, workers=2)
    try:
        assert pooled(heights, speeds) == serial(heights, speeds)
    finally:
        pooled.close()


def test_hv_diagram_rejects_an_unknown_method():
    from autorot.analysis.hv import hv_diagram
    from autorot.dp.problem import Problem

    with pytest.raises(ValueError, match="method = 'sqp'"):
        hv_diagram(Problem(), None, method="sqp")
    with pytest.raises(ValueError, match="needs a value function"):
        hv_diagram(Problem(), None, speeds=[10.0], heights=[10.0, 20.0])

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
        ({State.OMEGA: 0.619 * OMEGA0}, None),  # below the box's 62 % floor, in its reserve above the verdict's 60 %
        ({State.OMEGA: 0.599 * OMEGA0}, "box"),  # safe by eq 28, but below the verdict's 60 % rotor-speed floor
    ],
)
def test_failure_reasons_of_a_touchdown(change, reason):
    td = np.array([0.0, 2.9, 1.9, math.radians(11.9), math.radians(9.9), 0.63 * OMEGA0])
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
    """The greedy plans of cases 1, 2, 4 and 6dof do not land (2: v_x 3.4 m/s; the others pitched 12.01-12.07
    deg); repaired, all eight paper starts land inside the flight box, and the others are not touched."""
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
    assert repaired == ["1", "2", "4", "6dof"]


def test_plan_cli_reports_the_repair_and_can_do_without(capsys):
    import json

    from autorot.cli import main

    assert main(["plan", "--case", "4", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["landed_safely"] and r["repair"]["greedy_reason"] == "theta" and r["repair"]["branch_t_s"] > 0
    assert main(["plan", "--case", "4", "--no-repair", "--json"]) == 3  # computed, not a safe landing
    r = json.loads(capsys.readouterr().out)
    assert not r["landed_safely"] and r["repair"] is None and r["termination"] == "touchdown"
    assert main(["plan", "--case", "4"]) == 0
    out = capsys.readouterr().out
    assert "the greedy plan did not land (touchdown at t = " in out and "theta beyond its limit" in out
    assert "repaired from t = " in out


# ------------------------------------------------------------------------------------------- near-miss search
@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [({"collective_steps": (5,)}, "NearMissSearch.collective_steps = (5,): must be a non-empty tuple of grid "
      "indices in 0..4"), ({"cyclic_steps": ()}, "NearMissSearch.cyclic_steps = ()"),
     ({"branch_s": (0.3,)}, "NearMissSearch.branch_s = (0.3,): must be a non-empty tuple of multiples of "
      "base.branch_spacing_s = 0.5 s up to base.window_s = 6.0 s"), ({"branch_s": (6.5,)}, "branch_s = (6.5,)"),
     ({"vx_excess_mps": -0.1}, "NearMissSearch.vx_excess_mps = -0.1: must be a finite number >= 0"),
     ({"floor_height_m": math.inf}, "NearMissSearch.floor_height_m = inf")],
)  # fmt: skip
def test_near_miss_settings_are_one_line_errors(kwargs, needle):
    from autorot.planning.repair import NearMissSearch

    with pytest.raises(ValueError) as e:
        NearMissSearch(**kwargs)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_near_miss_moves_and_branch_points_are_the_repairs():
    from autorot.planning.repair import NearMissSearch

    s = NearMissSearch()
    full = s.base.first_moves(PROBLEM)
    moves = s.first_moves(PROBLEM)
    assert len(moves) == len(s.collective_steps) * len(s.cyclic_steps)
    assert all(any(np.array_equal(m, f) for f in full) for m in moves)  # the same floats, not recomputed
    repair_backs = range(10, round(s.base.window_s / 0.05) + 1, 10)  # repair(): every 0.5 s over its window
    assert set(s.branch_backs(0.05)) <= set(repair_backs) and len(set(s.branch_backs(0.05))) == len(s.branch_s)


@pytest.mark.parametrize(
    ("change", "termination", "near"),
    [
        ({}, Termination.TOUCHDOWN, False),  # lands: nothing to search
        ({State.VZ: 2.2}, Termination.TOUCHDOWN, True),
        ({State.VZ: 2.3}, Termination.TOUCHDOWN, False),  # 0.3 m/s over the limit: beyond the default 0.25
        ({State.VX: 3.7}, Termination.TOUCHDOWN, True),
        ({State.VX: 3.7, State.VZ: 2.3}, Termination.TOUCHDOWN, False),  # every excess must be small
        ({State.OMEGA: 0.599 * OMEGA0}, Termination.TOUCHDOWN, False),  # safe by eq 28: the verdict is safe
        ({State.OMEGA: 0.59 * OMEGA0, State.Z: -0.5}, Termination.LEFT_BOX, True),  # rotor floor at 0.5 m
        ({State.OMEGA: 0.59 * OMEGA0, State.Z: -20.0}, Termination.LEFT_BOX, False),  # ... at 20 m
        ({State.VZ: 25.5, State.Z: -0.5}, Termination.LEFT_BOX, False),  # left through the descent rate
    ],
)
def test_near_miss_is_a_narrow_miss_of_eq_28_or_the_rotor_floor_at_the_ground(change, termination, near):
    from autorot.planning.repair import NearMissSearch

    end = np.array([0.0, 2.9, 1.9, math.radians(11.9), math.radians(9.9), 0.63 * OMEGA0])
    for k, v in change.items():
        end[k] = v
    assert NearMissSearch().is_near_miss(_run(end, termination), PROBLEM) is near


def _generous_search(**changes):
    """A search of the small repair grid above that calls every failed touchdown a near miss (the glide policy
    crashes by metres per second)."""
    from autorot.planning.repair import NearMissSearch

    base = RolloutRepair(controls_per_axis=3, hold_s=0.5, branch_spacing_s=0.25, window_s=2.0)
    kw = {"base": base, "branch_s": (0.25, 0.5), "collective_steps": (0, 1, 2), "cyclic_steps": (0, 1, 2),
          "vz_excess_mps": 20.0, "vx_excess_mps": 20.0, "theta_excess_deg": 90.0, "q_excess_degps": 900.0}  # fmt: skip
    return NearMissSearch(**{**kw, **changes})


def test_near_miss_search_lands_only_with_a_continuation_the_repair_flies():
    from autorot.planning.repair import SearchCount, near_miss_landings

    box = (PROBLEM.state_lower, PROBLEM.state_upper)
    starts = [X_LOW, np.array([-8.0, 4.0, 3.0, 0.0, 0.0, OMEGA0]), np.array([-3.0, 1.0, 2.0, 0.0, 0.0, OMEGA0])]
    bases = [rollout(x, _glide, PROBLEM.model, box=box) for x in starts]
    search = _generous_search()
    count = SearchCount()
    found = near_miss_landings(bases, _glide, PROBLEM, search, dt=0.05, t_max=40.0, count=count)
    assert count.searched == 3 and count.found == sum(f is not None for f in found) >= 1
    assert count.continuations == 3 * 9 + 9 * sum(f is None for f in found)  # a found one stops after its batch
    for base, f in zip(bases, found, strict=True):
        full, _ = repair(base, _glide, PROBLEM, lambda r: trajectory_cost(r, PROBLEM), search.base, dt=0.05, t_max=40)
        assert (f is not None) <= lands(full, PROBLEM)  # never a landing the repair does not find
        assert near_miss_landings([base], _glide, PROBLEM, search, dt=0.05, t_max=40.0)[0] is None or f is not None
        if f is None:
            continue
        assert lands(f, PROBLEM)
        k = int(np.flatnonzero(np.any(f.x[: len(base.x)] != base.x[: len(f.x)], axis=1))[0]) - 1  # the branch point
        assert len(base.t) - 1 - k in search.branch_backs(0.05)
        held = f.u[k]
        assert any(np.array_equal(held, m) for m in search.first_moves(PROBLEM)) and np.all(f.u[k:k + 10] == held)
        # the continuation is the plain run from the branch state: the move held 0.5 s, then the base policy
        x = f.x[k]
        for i in range(k, len(f.u) - 1):
            x = rk4_step(x, f.u[i], 0.05, PROBLEM.model)
            assert np.allclose(x, f.x[i + 1], rtol=0, atol=1e-9)
            assert i < k + 10 or np.array_equal(f.u[i], _glide(x[None])[0]) or i == k + 9


def test_near_miss_search_is_no_search_for_crashes():
    from autorot.planning.repair import NearMissSearch, SearchCount, near_miss_landings

    base = rollout(X_LOW, _glide, PROBLEM.model, box=(PROBLEM.state_lower, PROBLEM.state_upper))
    count = SearchCount()
    assert near_miss_landings([base], _glide, PROBLEM, NearMissSearch(), dt=0.05, t_max=40.0, count=count) == [None]
    assert failure_reason(base, PROBLEM) == "v_z" and count.searched == 0 and count.continuations == 0  # 8.6 m/s

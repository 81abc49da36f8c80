"""FT value and policy iteration against the full-grid oracle, and their bookkeeping."""

import numpy as np
import pytest

from autorot.dp import ControlSearch, Problem, solve_policy_iteration, solve_value_iteration
from autorot.dp.ftsolve import FTSettings, FTStatus, solve_ft, solve_multilevel
from autorot.dp.toys import DoubleIntegratorLQ
from autorot.ft import Grid

EXACT_SEARCH = ControlSearch(coarse=9, zooms=0)  # a fixed control grid: both solvers solve the same finite MDP


class LQPlusDecay:
    """3-D test MDP: the discounted double-integrator LQ regulator times an uncontrolled decaying state
    x3' = -x3 with cost x3^2 (value separable in x3 and rank 2 across it)."""

    def __init__(self):
        self.base = DoubleIntegratorLQ()
        self.lower = np.array([-1.0, -1.0, -1.0])
        self.upper = np.array([1.0, 1.0, 1.0])
        self.control_lower = self.base.control_lower
        self.control_upper = self.base.control_upper
        self.discount = self.base.discount
        self.faces = "clamped"

    def drift(self, xn, un):
        x = np.asarray(xn, dtype=float)
        b2 = self.base.drift(x[..., :2], un)
        return np.concatenate([b2, np.broadcast_to(-x[..., 2:3], b2.shape[:-1] + (1,))], axis=-1)

    def diffusion(self, xn):
        return np.zeros(3)

    def stage_cost(self, xn, un):
        x = np.asarray(xn, dtype=float)
        return self.base.stage_cost(x[..., :2], un) + x[..., 2] ** 2

    def terminal_cost(self, xn):
        return np.zeros(np.asarray(xn).shape[:-1])

    exit_cost = terminal_cost
    initial_value = terminal_cost

    def absorbing(self, xn):
        return np.zeros(np.asarray(xn).shape[:-1], dtype=bool)


def _grids(n):
    nodes = [np.linspace(-1.0, 1.0, n)] * 3
    return Grid(nodes=nodes)


def test_full_rank_ft_value_iteration_equals_full_grid_value_iteration():
    problem = LQPlusDecay()
    grid = _grids(7)
    k = 12
    settings = FTSettings(r_max=49, cross_tol=1e-13, cross_sweeps=4, search=EXACT_SEARCH)
    ft = solve_ft(problem, grid, method="value_iteration", tol=1e-14, max_iterations=k, settings=settings)
    ref = solve_value_iteration(problem, grid, tol=1e-14, max_iterations=k, search=EXACT_SEARCH)
    assert len(ft.history) == k
    # 1e-8 relative as the issue asks: at full rank the cross is exact up to round-off (measured ~1e-14)
    assert np.max(np.abs(ft.value.to_full() - ref.values)) <= 1e-8 * np.max(np.abs(ref.values))


def test_full_rank_ft_policy_iteration_reaches_the_full_grid_fixed_point():
    # FT policy iteration freezes a node's control when the cross first touches it (c3sc), so its iterates
    # differ from full-grid MPI's; on a fixed control grid both must reach the same fixed point
    problem = LQPlusDecay()
    grid = _grids(7)
    settings = FTSettings(r_max=49, cross_tol=1e-13, cross_sweeps=4, search=EXACT_SEARCH, policy_sweeps=5)
    ft = solve_ft(problem, grid, method="policy_iteration", tol=1e-10, max_iterations=400, settings=settings)
    ref = solve_policy_iteration(problem, grid, tol=1e-10, max_iterations=200, search=EXACT_SEARCH)
    assert ft.status is FTStatus.CONVERGED
    # the change is not the error: a contraction of ~0.95 per sweep leaves ~20 x tol, so 1e-7 is generous
    assert np.max(np.abs(ft.value.to_full() - ref.values)) <= 1e-7 * np.max(np.abs(ref.values))
    # at full rank every sweep's train is its operator's image at every node, the held-out ones included
    assert max(h.holdout_residual for h in ft.history) <= 1e-9


def test_holdout_sees_the_rank_cap_and_does_not_change_the_solve():
    problem = LQPlusDecay()
    base = dict(r_max=2, search=EXACT_SEARCH, policy_sweeps=2)
    on = solve_ft(problem, _grids(7), max_iterations=8, settings=FTSettings(**base, holdout=64))
    off = solve_ft(problem, _grids(7), max_iterations=8, settings=FTSettings(**base, holdout=0))
    assert all(np.array_equal(x, y) for x, y in zip(on.value.cores, off.value.cores, strict=True))
    assert all(np.isnan(h.holdout_residual) for h in off.history)
    # the quadratic form in (x1, x2) has rank 3 across x1 | (x2, x3): a rank-2 train cannot be T v everywhere;
    # the holdout residual (the misfit at 64 random nodes) must show it
    last = on.history[-1]
    assert 1e-4 < last.holdout_residual < 1.0


def test_history_records_residuals_ranks_and_evaluations():
    problem = LQPlusDecay()
    res = solve_ft(problem, _grids(7), method="policy_iteration", tol=1e-3, max_iterations=30,
                   settings=FTSettings(r_max=4, search=EXACT_SEARCH, policy_sweeps=2))  # fmt: skip
    assert res.status in (FTStatus.CONVERGED, FTStatus.MAX_ITERATIONS)
    kinds = [h.kind for h in res.history]
    assert kinds[:4] == ["bellman", "policy", "policy", "bellman"]
    for h in res.history:
        assert max(h.ranks) <= 4 and h.node_evaluations > 0 and h.wall_time_s >= 0
        assert h.rel_residual == pytest.approx(h.abs_residual / h.value_norm)
    if res.status is FTStatus.CONVERGED:
        assert res.history[-1].kind == "bellman" and res.history[-1].rel_residual <= 1e-3


def test_a_richer_cross_rounded_to_the_rank_cap_is_closer_to_the_fixed_point():
    # the cross interpolates at its pivots; a higher-rank cross rounded by TT-SVD to r_max is nearer the best
    # rank-r_max approximation (measured: 1.2e-2 -> 4.2e-3 at rank 3, 0.215 -> 0.167 at rank 2)
    problem = LQPlusDecay()
    ref = solve_policy_iteration(problem, _grids(7), tol=1e-10, max_iterations=200, search=EXACT_SEARCH).values
    errors = []
    for cross_rank in (None, 49):
        s = FTSettings(r_max=3, cross_rank=cross_rank, search=EXACT_SEARCH, policy_sweeps=2)
        res = solve_ft(problem, _grids(7), max_iterations=40, tol=1e-9, settings=s)
        assert max(res.value.ranks) <= 3
        errors.append(np.linalg.norm(res.value.to_full() - ref) / np.linalg.norm(ref))
    assert errors[1] < 0.5 * errors[0]
    with pytest.raises(ValueError, match="cross_rank"):
        FTSettings(r_max=5, cross_rank=4)


def test_same_inputs_same_output_bit_for_bit():
    problem = LQPlusDecay()
    s = FTSettings(r_max=5, search=EXACT_SEARCH, policy_sweeps=2)
    a = solve_ft(problem, _grids(6), max_iterations=6, settings=s).value
    b = solve_ft(problem, _grids(6), max_iterations=6, settings=s).value
    assert all(np.array_equal(x, y) for x, y in zip(a.cores, b.cores, strict=True))


def test_multilevel_prolongs_and_continues():
    problem = LQPlusDecay()
    s = FTSettings(r_max=6, search=EXACT_SEARCH, policy_sweeps=2)
    res = solve_multilevel(problem, [_grids(5), _grids(9)], tol=1e-4, iterations_per_level=[8, 8], settings=s)
    levels = [h.level for h in res.history]
    assert levels[0] == 0 and levels[-1] == 1 and res.value.grid.shape == (9, 9, 9)
    assert [h.iteration for h in res.history] == list(range(1, len(res.history) + 1))


def test_autorotation_problem_runs_at_small_rank():
    problem = Problem()
    grid = Grid(nodes=[np.linspace(lo, hi, 5) for lo, hi in zip(problem.lower, problem.upper, strict=True)])
    res = solve_ft(problem, grid, max_iterations=2,
                   settings=FTSettings(r_max=3, cross_sweeps=1, search=ControlSearch(coarse=3, zooms=0)))  # fmt: skip
    assert len(res.history) == 2 and np.isfinite(res.history[-1].value_norm)


def test_rejects_bad_settings():
    with pytest.raises(ValueError, match="r_max"):
        FTSettings(r_max=0)
    with pytest.raises(ValueError, match="method"):
        solve_ft(LQPlusDecay(), _grids(5), method="newton")

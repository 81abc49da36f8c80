"""The FT iteration's routes: the residual train on a coarse exact base, and the mellowmax Bellman operator."""

import dataclasses

import numpy as np
import pytest

from autorot.dp import ControlSearch, solve_value_iteration
from autorot.dp.ftresidual import TableBase, nested_grid
from autorot.dp.ftsolve import FTSettings, FTStatus, solve_ft
from autorot.dp.fullgrid import interpolate, solve_sl_policy_iteration
from autorot.dp.semilag import SemiLagrangian, sl_bellman
from autorot.dp.softmin import mellowmin, sl_mellow_bellman
from autorot.dp.toys import DoubleIntegrator
from autorot.ft import Grid

from .test_ftsolve import EXACT_SEARCH, LQPlusDecay, _grids


def _base_from_exact(problem, grid, coarse_shape, k):
    """The base of the residual route: k full-grid value-iteration sweeps on a nested coarse grid."""
    coarse = nested_grid(grid, coarse_shape)
    ref = solve_value_iteration(problem, coarse, tol=1e-14, max_iterations=k, search=EXACT_SEARCH)
    return TableBase(grid=grid, coarse_grid=coarse, table=ref.values.reshape(coarse.shape))


# ----------------------------------------------------------------------------------------------------------
# nested grids and the table base
# ----------------------------------------------------------------------------------------------------------
def test_nested_grid_keeps_ends_kept_values_and_the_fine_clustering():
    fine = np.array([0.0, 0.5, 0.75, 0.875, 0.9375, 1.0])  # clustered towards 1
    g = Grid(nodes=(fine, np.linspace(-1.0, 1.0, 9)))
    c = nested_grid(g, (4, 4), keep={1: [0.26]})
    assert set(c.nodes[0]) <= set(fine) and set(c.nodes[1]) <= set(g.nodes[1])
    assert c.shape == (4, 4)
    assert c.nodes[1][0] == -1.0 and c.nodes[1][-1] == 1.0 and 0.25 in c.nodes[1]
    # the gap skipping most fine nodes is split: the clustered end keeps a node at 0.875, not 0.5 only
    assert c.nodes[0].tolist() == [0.0, 0.75, 0.875, 1.0] or c.nodes[0].tolist() == [0.0, 0.5, 0.875, 1.0]
    with pytest.raises(ValueError, match=r"shape\[1\] = 2: fewer than the 3 ends and kept nodes"):
        nested_grid(g, (4, 2), keep={1: [0.0]})
    with pytest.raises(ValueError, match=r"shape\[0\] = 7"):
        nested_grid(g, (7, 3))


def test_table_base_reads_the_coarse_interpolant_and_its_train_is_the_same_function():
    rng = np.random.default_rng(3)
    g = _grids(9)
    c = nested_grid(g, (5, 4, 3))
    table = rng.normal(size=c.shape)
    base = TableBase(grid=g, coarse_grid=c, table=table)
    pts = rng.uniform(-1.0, 1.0, size=(300, 3))
    np.testing.assert_allclose(base.evaluate(pts), interpolate(c, table, pts), rtol=0, atol=0)
    # nested nodes: the prolonged train equals the coarse interpolant everywhere, not only at the fine nodes
    np.testing.assert_allclose(base.to_train().evaluate(pts), base.evaluate(pts), atol=1e-12)
    idx = rng.integers(0, 9, size=(50, 3))
    np.testing.assert_allclose(base.evaluate_indices(idx), base.to_train().evaluate_indices(idx), atol=1e-12)
    with pytest.raises(ValueError, match="table shape"):
        TableBase(grid=g, coarse_grid=c, table=np.zeros((2, 2, 2)))


# ----------------------------------------------------------------------------------------------------------
# the residual route
# ----------------------------------------------------------------------------------------------------------
def test_residual_route_at_full_rank_equals_full_grid_value_iteration():
    # the base only moves what the train holds: at full rank each sweep is still T v at every node
    problem, grid, k = LQPlusDecay(), _grids(7), 10
    base = _base_from_exact(problem, grid, (4, 4, 4), 30)
    s = FTSettings(r_max=49, cross_tol=1e-13, cross_sweeps=4, search=EXACT_SEARCH, base=base)
    ft = solve_ft(problem, grid, method="value_iteration", tol=1e-14, max_iterations=k, settings=s,
                  initial=base.to_train())  # fmt: skip
    ref = solve_value_iteration(problem, grid, tol=1e-14, max_iterations=k, search=EXACT_SEARCH,
                                initial=base.to_train().to_full())  # fmt: skip
    assert np.max(np.abs(ft.value.to_full() - ref.values)) <= 1e-8 * np.max(np.abs(ref.values))


def test_residual_route_starts_from_the_base_and_its_rank_cap_acts_on_the_correction():
    problem, grid = LQPlusDecay(), _grids(7)
    exact = solve_value_iteration(problem, grid, tol=1e-12, max_iterations=400, search=EXACT_SEARCH).values
    base = _base_from_exact(problem, grid, (4, 4, 4), 400)
    errors = {}
    for name, b in (("plain", None), ("residual", base)):
        s = FTSettings(r_max=2, search=EXACT_SEARCH, policy_sweeps=4, base=b)
        res = solve_ft(problem, grid, max_iterations=40, tol=1e-9, settings=s)
        errors[name] = np.linalg.norm(res.value.to_full() - exact) / np.linalg.norm(exact)
        if b is not None:  # the value is base + a rank-2 correction
            assert max(res.value.ranks) <= max(base.to_train().ranks) + 2
    # measured: plain rank 2 2.15e-1, residual (a 4^3 exact base) 7.4e-2
    assert errors["residual"] < 0.5 * errors["plain"]


def test_residual_route_rejects_a_base_on_another_grid_and_bad_types():
    problem = LQPlusDecay()
    base = _base_from_exact(problem, _grids(7), (4, 4, 4), 5)
    with pytest.raises(ValueError, match="FTSettings.base is on another grid"):
        solve_ft(problem, _grids(6), max_iterations=1, settings=FTSettings(r_max=2, base=base))
    with pytest.raises(TypeError, match="base = ndarray: expected None or a TableBase"):
        FTSettings(base=np.zeros(3))
    with pytest.raises(ValueError, match="does not combine with estimator = 'double'"):
        FTSettings(base=base, estimator="double", scheme=SemiLagrangian())


# ----------------------------------------------------------------------------------------------------------
# the mellowmax Bellman operator
# ----------------------------------------------------------------------------------------------------------
def test_mellowmin_lies_between_min_and_mean_is_monotone_nonexpansive_and_tends_to_the_min():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(200, 99)) * 10.0
    for lam in (0.01, 1.0, 100.0):
        m = mellowmin(q, lam)
        assert np.all(m >= q.min(axis=1) - 1e-12) and np.all(m <= q.mean(axis=1) + 1e-12)
        assert np.all(m <= q.min(axis=1) + lam * np.log(99) + 1e-12)
        d = np.abs(rng.normal(size=q.shape))
        assert np.all(mellowmin(q + d, lam) >= m - 1e-12)  # monotone
        assert np.all(np.abs(mellowmin(q + d, lam) - m) <= d.max(axis=1) + 1e-9)  # sup-norm non-expansive
    np.testing.assert_allclose(mellowmin(q, 1e-6), q.min(axis=1), atol=1e-4)
    assert np.array_equal(mellowmin(q, 0.0), q.min(axis=1))
    with np.errstate(invalid="ignore"):
        with pytest.raises(ValueError, match="temperature = -1.0"):
            mellowmin(q, -1.0)


def test_mellowmax_is_not_pulled_down_by_one_low_candidate():
    # one candidate read 5 too low among 98 equal ones: the minimum takes the error, the mellowmax barely moves
    q = np.full((1, 99), 100.0)
    q[0, 17] = 95.0
    assert mellowmin(q, 0.0)[0] == 95.0
    # 95 - 2 log((1 + 98 e^-2.5) / 99) = 99.79
    assert mellowmin(q, 2.0)[0] == pytest.approx(95.0 - 2.0 * np.log((1.0 + 98.0 * np.exp(-2.5)) / 99.0))
    assert mellowmin(q, 2.0)[0] > 99.7


def test_sl_mellow_bellman_at_temperature_zero_is_sl_bellman_and_above_it_otherwise():
    problem, scheme = DoubleIntegrator(), SemiLagrangian(dt=0.2, dt_min=0.05)
    rng = np.random.default_rng(1)
    x = np.stack([rng.uniform(0.0, 2.0, 80), rng.uniform(-2.0, 2.0, 80)], axis=1)

    def values(p):
        return DoubleIntegrator.exact_value(p)

    v0, u0, n0 = sl_bellman(problem, x, values, scheme=scheme)
    v1, u1, n1 = sl_mellow_bellman(problem, x, values, temperature=0.0, scheme=scheme)
    assert np.array_equal(v0, v1) and np.array_equal(u0, u1, equal_nan=True) and n0 == n1
    v2, u2, _ = sl_mellow_bellman(problem, x, values, temperature=0.05, scheme=scheme)
    assert np.array_equal(u0, u2, equal_nan=True)  # the greedy controls are the search's
    assert np.all(v2 >= v0) and np.all(v2 <= v0 + 0.05 * np.log(99) + 1e-12)


def test_annealed_softmin_ft_reaches_the_exact_semi_lagrangian_fixed_point():
    # the temperatures fall to 0: the last sweeps are hard Bellman sweeps, so the fixed point is the hard one
    problem, scheme = DoubleIntegrator(), SemiLagrangian(dt=0.2, dt_min=0.05)
    grid = Grid(nodes=(np.linspace(0.0, 2.0, 9), np.linspace(-2.0, 2.0, 9)))
    search = ControlSearch(coarse=9, zooms=0)
    ref = solve_sl_policy_iteration(problem, grid, scheme, search=search, tol=1e-12, max_iterations=60,
                                    policy_sweeps=10, engine="numpy")  # fmt: skip
    s = FTSettings(r_max=9, cross_tol=1e-13, cross_sweeps=4, search=search, scheme=scheme, policy_sweeps=10,
                   softmin=(0.3, 0.1, 0.03, 0.0))  # fmt: skip
    ft = solve_ft(problem, grid, tol=1e-11, max_iterations=400, settings=s)
    assert ft.status is FTStatus.CONVERGED
    np.testing.assert_allclose(ft.value.to_full().reshape(-1), ref.values.reshape(-1), atol=1e-7)
    hot = dataclasses.replace(s, softmin=(0.3,))
    ft_hot = solve_ft(problem, grid, tol=1e-11, max_iterations=60, settings=hot)
    assert ft_hot.status is FTStatus.MAX_ITERATIONS  # a positive last temperature never counts as converged
    assert np.max(ft_hot.value.to_full().reshape(-1) - ref.values.reshape(-1)) > 1e-3  # it errs upwards


def test_softmin_settings_are_validated():
    with pytest.raises(ValueError, match=r"softmin = \(1.0, -2.0\): expected a tuple of finite temperatures"):
        FTSettings(softmin=(1.0, -2.0), scheme=SemiLagrangian())
    with pytest.raises(ValueError, match="softmin = 3.0"):
        FTSettings(softmin=3.0, scheme=SemiLagrangian())
    with pytest.raises(ValueError, match="softmin needs the semi-Lagrangian scheme"):
        FTSettings(softmin=(1.0,))

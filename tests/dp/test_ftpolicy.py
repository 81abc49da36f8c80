"""FT approximate policy iteration (dp.ftpolicy): the least-squares policy evaluation and the iteration, against
the full-grid semi-Lagrangian solution of the same scheme."""

import numpy as np
import pytest

from autorot.dp import ftpolicy
from autorot.dp.ftpolicy import APISettings, fit_policy_value, policy_transitions, sample_nodes, solve_api
from autorot.dp.fullgrid import interpolate, solve_sl_policy_iteration
from autorot.dp.semilag import SemiLagrangian, sl_fixed_policy
from autorot.dp.toys import DoubleIntegrator
from autorot.dp.transform import ValueTransform
from autorot.ft import FunctionTrain, Grid

from .test_ftsolve import EXACT_SEARCH, LQPlusDecay, _grids

SCHEME = SemiLagrangian(dt=0.25)


def _all_nodes(grid: Grid) -> np.ndarray:
    return grid.points(np.indices(grid.shape).reshape(grid.ndim, -1).T)


def _fixed_policy_value(problem, grid, controls, transform, scheme, sweeps=400):
    """The fixed-policy fixed point of the scheme on every node (the stored function), by plain iteration."""
    x = _all_nodes(grid)
    w = np.zeros(grid.shape)
    for _ in range(sweeps):
        v = sl_fixed_policy(problem, x, controls, lambda q, w=w: transform.inverse(interpolate(grid, w, q)),
                            scheme=scheme)  # fmt: skip
        w = transform.forward(v).reshape(grid.shape)
    return w


CASES = {
    # discounted LQ regulator x a decaying state, clamped faces: every step continues
    "lq": (LQPlusDecay(), _grids(7), lambda x: np.clip(-x[:, :1] - 1.5 * x[:, 1:2], -2.0, 2.0), SCHEME),
    # minimum time to the wall under full braking, steps of a fixed length: steps from the nodes near the wall
    # end on it (rows with a known value)
    "wall": (DoubleIntegrator(), Grid(nodes=(np.linspace(0.0, 2.0, 9), np.linspace(-2.0, 2.0, 11))),
             lambda x: -np.ones((x.shape[0], 1)), SemiLagrangian(dt=0.25, dt_min=0.25)),
}


@pytest.mark.parametrize("objective", ["residual", "galerkin"])
@pytest.mark.parametrize("kind", ["identity", "relative", "log"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_fit_of_a_fixed_policy_at_full_rank_on_every_node_is_its_exact_value(case, kind, objective):
    # at full rank with every node sampled the train can hold the exact fixed point and the fit's rows are the
    # scheme's equations at every node, so both objectives must reproduce it to round-off (measured ~3e-14);
    # "relative": the train holds v, the rows weighted by 1 / (1 + v)
    problem, grid, policy, scheme = CASES[case]
    transform = ValueTransform(kind="log" if kind == "log" else "identity", scale=1.0)
    x = _all_nodes(grid)
    u = policy(x)
    exact = _fixed_policy_value(problem, grid, u, transform, scheme)
    tr = policy_transitions(problem, x, u, scheme)
    if case == "wall":
        assert np.any(~tr.continues & ~problem.absorbing(x)), "some steps must end on the wall"
    # from zero a Galerkin step can overshoot under the log transform: one least-squares sweep first
    fit, history = fit_policy_value(FunctionTrain.constant(grid, 0.0), tr, transform=transform, r_max=100,
                                    sweeps=8, ridge=1e-13, objective=objective, residual_sweeps=1,
                                    relative=1.0 if kind == "relative" else None)  # fmt: skip
    assert np.max(np.abs(fit.to_full() - exact)) <= 1e-9 * np.max(np.abs(exact))
    assert history[-1] <= 1e-10


def test_the_matrix_free_core_product_and_its_adjoint_and_diagonal_are_the_dense_rows():
    # _values is linear in the core: <V G, s> = <G, V^T s> for random G and s, and the power-2 adjoint with
    # unit weights is the diagonal of V^T V, all against the explicit rows (every entry a hat x left x right)
    rng = np.random.default_rng(3)
    grid = Grid(nodes=(np.linspace(0, 1, 5), np.linspace(0, 1, 6), np.linspace(0, 1, 4)))
    pts = ftpolicy._Points(grid, rng.uniform(0, 1, (40, 3)))
    k, shape = 1, (3, 6, 2)
    left, right = rng.normal(size=(40, 3)), rng.normal(size=(40, 2))
    rows = np.zeros((40,) + shape)
    for i in range(40):
        c, t = pts.cell[i, k], pts.t[i, k]
        rows[i, :, c, :] += (1 - t) * np.outer(left[i], right[i])
        rows[i, :, c + 1, :] += t * np.outer(left[i], right[i])
    rows = rows.reshape(40, -1)
    g, s = rng.normal(size=shape), rng.normal(size=40)
    np.testing.assert_allclose(ftpolicy._values(pts, k, g, left, right), rows @ g.reshape(-1), rtol=1e-12)
    np.testing.assert_allclose(ftpolicy._values_fast(pts, k, g, left, right), rows @ g.reshape(-1), rtol=1e-12)
    np.testing.assert_allclose(ftpolicy._values_adjoint(pts, k, shape, left, right, s).reshape(-1), rows.T @ s,
                               rtol=1e-12, atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(ftpolicy._values_adjoint(pts, k, shape, left, right, np.ones(40), power=2).reshape(-1),
                               np.diag(rows.T @ rows), rtol=1e-12)  # fmt: skip


def _log_fixed_policy_case(case):
    """(grid, log transform, the rows at every node, the exact fixed-policy stored value) of a CASES entry."""
    problem, grid, policy, scheme = CASES[case]
    transform = ValueTransform(kind="log", scale=1.0)
    x = _all_nodes(grid)
    u = policy(x)
    exact = _fixed_policy_value(problem, grid, u, transform, scheme)
    return grid, transform, policy_transitions(problem, x, u, scheme), exact


@pytest.mark.parametrize("objective", ["residual", "galerkin"])
def test_the_krylov_core_solve_is_the_dense_one(objective):
    # the same systems (up to the ridge's scale, negligible here), solved matrix-free to a tight tolerance: the
    # fitted trains agree to the Krylov tolerance, at a binding rank and with every core updated twice
    grid, transform, tr, exact = _log_fixed_policy_case("lq")
    start = FunctionTrain.from_full(grid, exact + 0.05 * np.random.default_rng(2).normal(size=grid.shape), r_max=3)
    kw = dict(transform=transform, r_max=3, sweeps=2, ridge=1e-12, objective=objective)
    dense, _ = fit_policy_value(start, tr, **kw)
    krylov, _ = fit_policy_value(start, tr, **kw, core_solver="krylov", krylov_rtol=1e-12)
    d = dense.to_full()
    assert np.linalg.norm(krylov.to_full() - d) <= 1e-8 * np.linalg.norm(d)


@pytest.mark.parametrize("objective", ["residual", "galerkin"])
def test_a_krylov_fit_at_full_rank_on_every_node_is_the_exact_fixed_policy_value(objective):
    grid, transform, tr, exact = _log_fixed_policy_case("wall")
    fit, _ = fit_policy_value(FunctionTrain.constant(grid, 0.0), tr, transform=transform, r_max=100, sweeps=8,
                              ridge=1e-13, objective=objective, residual_sweeps=1, core_solver="krylov",
                              krylov_rtol=1e-13)  # fmt: skip
    assert np.max(np.abs(fit.to_full() - exact)) <= 1e-8 * np.max(np.abs(exact))


def test_api_at_full_rank_reaches_the_full_grid_policy_iteration_fixed_point():
    # on a fixed control grid the scheme is a finite MDP; exact evaluation makes API policy iteration, which
    # stops when no greedy control changes, at the fixed point of full-grid policy iteration
    problem, grid = LQPlusDecay(), _grids(9)
    transform = ValueTransform(kind="log", scale=1.0)
    ref = solve_sl_policy_iteration(problem, grid, SCHEME, search=EXACT_SEARCH, transform=transform, tol=1e-12,
                                    max_iterations=100)  # fmt: skip
    s = APISettings(r_max=81, samples=grid.size, iterations=12, ridge=1e-12, scheme=SCHEME, search=EXACT_SEARCH,
                    transform=transform, objective="galerkin")  # fmt: skip
    res = solve_api(problem, grid, initial=FunctionTrain.constant(grid, 0.0), settings=s)
    assert res.status.name == "POLICY_STABLE"
    wref = ref.stored.reshape(grid.shape)
    assert np.linalg.norm(res.value.to_full() - wref) <= 1e-8 * np.linalg.norm(wref)


@pytest.mark.parametrize("objective", ["residual", "galerkin"])
def test_api_at_a_binding_rank_ends_within_twice_the_best_train_of_its_rank(objective):
    # the iterate is one fit of one policy's value, so its error is the evaluation's, not a sum of per-sweep
    # errors: measured 1.4x the rank-4 TT-SVD's distance (residual) and 1.2x (galerkin); FT-DP's chained fits
    # are an order of magnitude off on the landing grids (docs/dp.md)
    problem, grid = LQPlusDecay(), _grids(9)
    transform = ValueTransform(kind="log", scale=1.0)
    ref = solve_sl_policy_iteration(problem, grid, SCHEME, search=EXACT_SEARCH, transform=transform, tol=1e-12,
                                    max_iterations=100)  # fmt: skip
    wref = ref.stored.reshape(grid.shape)
    best = np.linalg.norm(FunctionTrain.from_full(grid, wref, r_max=4).to_full() - wref)
    s = APISettings(r_max=4, samples=grid.size, iterations=10, ridge=1e-10, scheme=SCHEME, search=EXACT_SEARCH,
                    transform=transform, objective=objective)  # fmt: skip
    res = solve_api(problem, grid, initial=FunctionTrain.constant(grid, 0.0), settings=s)
    assert res.value.max_rank == 4
    assert np.linalg.norm(res.value.to_full() - wref) <= 2.0 * best


def test_the_fit_holds_the_rank_it_is_given_from_a_start_of_another_rank():
    problem, grid, policy, scheme = CASES["lq"]
    x = _all_nodes(grid)
    tr = policy_transitions(problem, x, policy(x), scheme)
    rng = np.random.default_rng(5)
    start = FunctionTrain.from_full(grid, rng.normal(size=grid.shape))  # ranks (7, 7)
    for r in (3, 12):
        fit, _ = fit_policy_value(start, tr, transform=ValueTransform(), r_max=r, sweeps=1)
        assert fit.ranks == (min(r, 7), min(r, 7))


def test_sample_nodes_are_distinct_seeded_and_capped_at_the_grid():
    g = _grids(5)
    a, b = sample_nodes(g, 60, 3), sample_nodes(g, 60, 3)
    np.testing.assert_array_equal(a, b)
    assert len(np.unique(a, axis=0)) == 60 and np.all((a >= 0) & (a < 5))
    assert len(sample_nodes(g, 10_000, 0)) == g.size


def test_a_galerkin_fit_from_zero_under_the_log_transform_overshoots_without_a_residual_sweep():
    # why residual_sweeps exists: the projected equation minimises nothing, and its first Gauss-Newton step from
    # v = 0 on the wall problem lands far off (measured after 4 sweeps: 64 in w where the exact value is <= 1.6;
    # 8e-7 with one least-squares sweep first)
    problem, grid, policy, scheme = CASES["wall"]
    transform = ValueTransform(kind="log", scale=1.0)
    x = _all_nodes(grid)
    tr = policy_transitions(problem, x, policy(x), scheme)
    exact = _fixed_policy_value(problem, grid, policy(x), transform, scheme)
    errors = {}
    for first in (0, 1):
        fit, _ = fit_policy_value(FunctionTrain.constant(grid, 0.0), tr, transform=transform, r_max=100, sweeps=4,
                                  ridge=1e-13, objective="galerkin", residual_sweeps=first)  # fmt: skip
        errors[first] = np.max(np.abs(fit.to_full() - exact))
    assert errors[0] > 10.0 > 1e-2 > errors[1]


def test_api_settings_are_validated():
    with pytest.raises(ValueError, match=r"APISettings.samples = 0: must be an integer >= 1"):
        APISettings(samples=0)
    with pytest.raises(ValueError, match="objective = 'lstd'"):
        APISettings(objective="lstd")
    with pytest.raises(ValueError, match="fit_space = 'w'"):
        APISettings(fit_space="w")
    with pytest.raises(ValueError, match="ridge = -1"):
        APISettings(ridge=-1.0)
    with pytest.raises(ValueError, match="core_solver = 'lu'"):
        APISettings(core_solver="lu")
    with pytest.raises(ValueError, match=r"krylov_rtol = 0.0: must be in \(0, 1\)"):
        APISettings(krylov_rtol=0.0)
    g = _grids(5)
    with pytest.raises(ValueError, match="another grid"):
        solve_api(LQPlusDecay(), g, initial=FunctionTrain.constant(_grids(4), 0.0))

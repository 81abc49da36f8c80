"""Full-grid value and policy iteration (planner.md §4): oracle agreement, determinism, statuses, records."""

import dataclasses

import numpy as np
import pytest

from autorot.dp import (
    ControlSearch,
    IterationRecord,
    Problem,
    Status,
    TensorGrid,
    bellman,
    solve_policy_iteration,
    solve_value_iteration,
)
from autorot.dp.toys import MinimumTime1D

P = Problem()


def grid(n):
    return TensorGrid.uniform(lower=P.lower, upper=P.upper, shape=(n,) * 6)


def test_value_and_policy_iteration_agree_on_a_fixed_control_grid():
    """With ``zooms=0`` the control set is a fixed 5 x 5 grid: a finite MDP with one fixed point. Measured at
    N = 6 (46,656 nodes), tol = 1e-7: VI 177 sweeps, MPI 12 Bellman + 220 policy sweeps; relative L2 difference
    1.0e-6 (the stopping error: change 1e-7 times 1/(1 - rho) with rho ~ 0.9-0.99 per sweep), identical
    greedy controls."""
    search = ControlSearch(coarse=5, zooms=0)
    g = grid(6)
    vi = solve_value_iteration(P, g, tol=1e-7, search=search)
    pi = solve_policy_iteration(P, g, tol=1e-7, search=search, policy_sweeps=20)
    assert vi.converged and pi.converged, (vi.message, pi.message)
    diff = np.linalg.norm(vi.values - pi.values) / np.linalg.norm(pi.values)
    assert diff <= 1e-5
    active = ~np.isnan(vi.controls[..., 0])
    assert np.mean(np.all(vi.controls == pi.controls, axis=-1)[active]) >= 0.999
    assert pi.bellman_sweeps < vi.bellman_sweeps / 5
    # the ground nodes keep psi; all costs are >= 0
    psi = P.terminal_cost(g.points(np.argwhere(np.ones(g.shape, bool)))).reshape(g.shape)
    np.testing.assert_array_equal(vi.values[-1], psi[-1])
    assert np.all(np.isfinite(vi.values)) and vi.values.min() >= 0.0


def test_refined_search_agrees_to_the_search_resolution():
    """With the default zoom search the candidates depend on the values, and the incumbent rule keeps a policy
    until a strictly better control appears, so the limit depends on the path a little: VI and MPI differ by
    2.9e-4 relative at N = 4 (the search's own accuracy, see test_bellman) although both converge to 1e-6."""
    g = grid(4)
    vi = solve_value_iteration(P, g, tol=1e-6)
    pi = solve_policy_iteration(P, g, tol=1e-6)
    assert vi.converged and pi.converged
    assert np.linalg.norm(vi.values - pi.values) / np.linalg.norm(pi.values) <= 1e-3


def test_deterministic_and_independent_of_chunking_and_caching():
    g = grid(4)
    kw = {"tol": 1e-4, "max_iterations": 6}
    a = solve_policy_iteration(P, g, **kw)
    b = solve_policy_iteration(P, g, **kw)
    c = solve_policy_iteration(P, g, chunk=777, cache_bytes=0, **kw)
    for other in (b, c):
        np.testing.assert_array_equal(a.values, other.values)
        np.testing.assert_array_equal(a.controls, other.controls)
        assert [r.abs_residual for r in a.history] == [r.abs_residual for r in other.history]
    assert a.memory.cached_levels == (0, 1, 2) and a.memory.drift_cache_bytes > 0
    assert c.memory.cached_levels == () and c.memory.drift_cache_bytes == 0
    # without a cache every sweep evaluates the model at every candidate; with it, only the first does
    evals_a = [r.drift_evaluations for r in a.history if r.kind == "bellman"]
    evals_c = [r.drift_evaluations for r in c.history if r.kind == "bellman"]
    n_active = int(np.sum(~np.isnan(a.controls[..., 0])))
    assert evals_c[0] == evals_a[0] == n_active * 99
    assert all(e == n_active * 99 for e in evals_c[1:])  # the incumbent's drift is kept from the last sweep
    assert all(e < n_active * 51 for e in evals_a[1:])  # only the zoom windows that moved


def test_result_records_and_shapes():
    g = grid(4)
    seen: list[IterationRecord] = []
    done: list[tuple[int, int]] = []
    res = solve_policy_iteration(P, g, tol=1e-3, policy_sweeps=5, callback=seen.append,
                                 progress=lambda a, b: done.append((a, b)))  # fmt: skip
    assert list(res.history) == seen and res.converged
    assert res.values.shape == g.shape and res.controls.shape == (*g.shape, 2)
    assert np.isnan(res.controls[-1]).all() and not np.isnan(res.controls[:-1]).any()
    n_active = 4**5 * 3
    assert all(r.node_evaluations == n_active for r in res.history)
    assert [r.kind for r in res.history][:2] == ["bellman", "policy"]
    assert [r.iteration for r in res.history] == list(range(1, len(res.history) + 1))
    assert all(r.wall_time_s > 0 and r.rel_residual >= 0 for r in res.history)
    assert res.residual == [r.rel_residual for r in res.history if r.kind == "bellman"][-1] <= 1e-3
    assert done[-1] == (n_active, n_active)
    assert res.problem_digest == P.digest and res.method == "policy_iteration"
    assert res.memory.total_bytes > res.memory.values_bytes > 0
    # warm start from the result: one Bellman sweep suffices
    again = solve_value_iteration(P, g, tol=1e-3, initial=res.values)
    assert again.converged and again.bellman_sweeps == 1


def test_fullgrid_value_is_the_bellman_operator_applied_to_itself():
    g = grid(4)
    res = solve_value_iteration(P, g, tol=1e-9, search=ControlSearch(coarse=5, zooms=0))
    idx = np.argwhere(np.ones(g.shape, dtype=bool))
    out = bellman(P, g, idx, lambda i: res.values[tuple(i.T)], search=ControlSearch(coarse=5, zooms=0))
    np.testing.assert_allclose(out.values.reshape(g.shape), res.values, rtol=1e-7)


def test_statuses_and_their_messages():
    g = grid(4)
    res = solve_value_iteration(P, g, max_iterations=2)
    assert res.status is Status.MAX_ITERATIONS and "increase max_iterations" in res.message
    assert not res.converged and res.bellman_sweeps == 2

    def interrupt(rec):
        if rec.iteration == 2:
            raise KeyboardInterrupt

    res = solve_value_iteration(P, g, callback=interrupt)
    assert res.status is Status.INTERRUPTED and "initial=" in res.message and res.bellman_sweeps == 2

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Broken(MinimumTime1D):
        def terminal_cost(self, xn):
            return np.full(np.asarray(xn).shape[:-1], np.inf)

    res = solve_value_iteration(Broken(), TensorGrid.uniform(lower=[0.0], upper=[1.0], shape=[5]))
    assert res.status is Status.NOT_FINITE and "non-finite" in res.message


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tol": 0.0}, r"tol = 0.0: must be finite and > 0"),
        ({"max_iterations": 0}, r"max_iterations = 0: must be >= 1"),
        ({"max_dt": -1.0}, r"max_dt = -1.0 s: must be finite and > 0"),
        ({"chunk": 0}, r"chunk = 0: must be >= 1"),
        ({"policy_sweeps": 0}, r"policy_sweeps = 0: must be >= 1"),
        ({"initial": np.zeros(3)}, r"initial has 3 values, the grid 5 nodes"),
    ],
)
def test_solver_argument_errors(kwargs, message):
    toy = MinimumTime1D()
    g = TensorGrid.uniform(lower=[0.0], upper=[1.0], shape=[5])
    with pytest.raises(ValueError, match=message):
        solve_policy_iteration(toy, g, **kwargs)
    with pytest.raises(ValueError, match="grid has 6 dimensions, the problem 1"):
        solve_value_iteration(toy, grid(2))

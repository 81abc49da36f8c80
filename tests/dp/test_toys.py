"""Known-solution problems through the same MCA / Bellman / iteration code as the helicopter (exactness and
convergence tests, design.md rule 9)."""

import numpy as np
import pytest

from autorot.dp import ControlSearch, Status, TensorGrid, solve_policy_iteration, solve_value_iteration
from autorot.dp.toys import DoubleIntegrator, DoubleIntegratorLQ, LinearQuadratic1D, MinimumTime1D

FINE_1D = ControlSearch(coarse=9, zoom=5, zooms=6)  # resolves u to 1/512 of the box: search error << O(h)


def orders(errors, sizes):
    e, h = np.asarray(errors), 1.0 / (np.asarray(sizes) - 1)
    return np.log(e[:-1] / e[1:]) / np.log(h[:-1] / h[1:])


@pytest.mark.parametrize("uniform", [True, False])
def test_minimum_time_is_exact_on_any_grid(uniform, rng):
    # full speed to the left: dt = h-, all mass to the left neighbour, so v_i = v_{i-1} + h-_i / c = x_i / c
    toy = MinimumTime1D(length=2.0, speed=1.5)
    x = np.linspace(0, 2, 15) if uniform else np.sort(np.r_[0.0, rng.uniform(0.05, 1.95, 13), 2.0])
    grid = TensorGrid(nodes=[x])
    res = solve_value_iteration(toy, grid, tol=1e-15, max_iterations=5000)
    assert res.status is Status.CONVERGED
    np.testing.assert_allclose(res.values, x / 1.5, rtol=0, atol=4e-16 * len(x))
    np.testing.assert_array_equal(res.controls[1:, 0], -1.5)
    pi = solve_policy_iteration(toy, grid, tol=1e-15, policy_sweeps=50)
    np.testing.assert_allclose(pi.values, x / 1.5, rtol=0, atol=4e-16 * len(x))


def test_lq_1d_converges_at_first_order():
    """Measured: max error 0.131, 0.065, 0.033, 0.016 for N = 21..161 (order 1.00), and on a grid graded towards
    0 (x = s|s|, the non-uniform form) 0.19, 0.10, 0.051, 0.026 (order 0.95-1.0)."""
    toy = LinearQuadratic1D()
    sizes = (21, 41, 81, 161)
    for graded in (False, True):
        errors = []
        for n in sizes:
            s = np.linspace(-1, 1, n)
            grid = TensorGrid(nodes=[s * np.abs(s) if graded else s])
            res = solve_policy_iteration(toy, grid, tol=1e-11, policy_sweeps=100, search=FINE_1D)
            assert res.converged, res.message
            errors.append(np.abs(res.values - toy.exact_value(grid.nodes[0][:, None])).max())
        assert np.all(np.diff(errors) < 0)
        assert np.all((orders(errors, sizes) > 0.9) & (orders(errors, sizes) < 1.1)), (graded, errors)


def test_double_integrator_lq_2d_converges():
    """2-D, control optimised at every node; error on the inner half of the box. Measured: 0.193, 0.117,
    0.065, 0.034 for N = 11..81 (orders 0.72, 0.86, 0.94 -> first order)."""
    toy = DoubleIntegratorLQ()
    sizes = (11, 21, 41)
    errors = []
    for n in sizes:
        grid = TensorGrid.uniform(lower=toy.lower, upper=toy.upper, shape=(n, n))
        res = solve_policy_iteration(toy, grid, tol=1e-10, policy_sweeps=50, search=FINE_1D)
        assert res.converged, res.message
        x = np.stack(np.meshgrid(*grid.nodes, indexing="ij"), axis=-1)
        inner = np.all(np.abs(x) <= 0.5, axis=-1)
        errors.append(np.abs(res.values - toy.exact_value(x))[inner].max())
    o = orders(errors, sizes)
    assert np.all(np.diff(errors) < 0) and o[-1] > 0.8 and np.all(o > 0.65), errors


def test_minimum_time_double_integrator_with_an_absorbing_face():
    """Absorbed at the wall x1 = 0; error where the value is smooth (0.5 <= x1 <= 1, |x2| <= 1). Measured:
    0.074, 0.039, 0.020, 0.010 for N = 11..81 (order 0.93-1.0)."""
    toy = DoubleIntegrator()
    sizes = (11, 21, 41)
    errors = []
    for n in sizes:
        grid = TensorGrid.uniform(lower=toy.lower, upper=toy.upper, shape=(n, 2 * n - 1))
        res = solve_policy_iteration(toy, grid, tol=1e-9, policy_sweeps=100, search=ControlSearch(coarse=3, zooms=0))
        assert res.converged, res.message
        x = np.stack(np.meshgrid(*grid.nodes, indexing="ij"), axis=-1)
        region = (x[..., 0] >= 0.5) & (x[..., 0] <= 1.0) & (np.abs(x[..., 1]) <= 1.0)
        errors.append(np.abs(res.values - toy.exact_value(x))[region].max())
        assert np.all(res.controls[region, 0] == -1.0)  # full braking (not on the clamped v faces, where it is futile)
    o = orders(errors, sizes)
    assert np.all((o > 0.85) & (o < 1.15)), errors

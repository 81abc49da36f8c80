"""The thrust balance by Newton (the model's solve) against the bracketed regula falsi (the reference).

Both start from the same bracket (autorot.model._inflow._bracket); where that bracket holds a single root the
two must agree to the reference's tolerance. The balance can hold three roots within ~1 % of each other in a
thin band at the vortex-ring blend's edge (vc ~ -1.7, vx ~ 0.9; measured: 11 of 200,000 random states of the
DP box and control box); there both solves return a root, not necessarily the same one.
"""

from __future__ import annotations

import numba
import numpy as np

from autorot.dp import Problem
from autorot.model._inflow import MAX_ITERATIONS, _balance, solve_hover_inflow, solve_hover_inflow_bracketed
from autorot.model.longitudinal import denormalize_control, induced_velocity_inputs


@numba.njit(cache=True)
def _both(x, u, pv, out):
    for i in range(x.shape[0]):
        uu, ww, om, k = induced_velocity_inputs(x[i, 0], x[i, 1], x[i, 2], x[i, 3], x[i, 5], pv)
        a = solve_hover_inflow(uu, ww, u[i, 0], u[i, 1], om, k, pv)
        b = solve_hover_inflow_bracketed(uu, ww, u[i, 0], u[i, 1], om, k, pv)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = a[0], b[0], a[1], b[1], a[2], b[2]
        out[i, 6] = _balance(a[0], uu, ww, u[i, 0], u[i, 1], om, k, pv)[0]


def _box(rng, n):
    p = Problem()
    x = p.denormalize(p.lower + (p.upper - p.lower) * rng.random((n, 6)))
    u = denormalize_control(p.control_lower + (p.control_upper - p.control_lower) * rng.random((n, 2)), p.model)
    return p, x, u


def test_newton_finds_the_reference_root_over_the_box(rng):
    p, x, u = _box(rng, 20000)
    out = np.empty((x.shape[0], 7))
    _both(x, u, p.model.vector, out)
    assert np.all(out[:, 4] <= MAX_ITERATIONS) and np.all(out[:, 5] <= MAX_ITERATIONS)  # both converged
    assert np.max(np.abs(out[:, 6])) < 1e-13  # a root of the balance: C_T ~ 5e-3, so ~1e-11 relative
    same = np.abs(out[:, 0] - out[:, 1]) <= 1e-10 * (1.0 + np.abs(out[:, 1]))
    # all but the rare three-root band agree to 1e-10 m/s, f_I too
    assert np.count_nonzero(~same) <= 5
    np.testing.assert_allclose(out[same, 2], out[same, 3], rtol=0.0, atol=1e-10)
    # the point of Newton: fewer residual evaluations than regula falsi
    assert out[:, 4].mean() < 0.7 * out[:, 5].mean()

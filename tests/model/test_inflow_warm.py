"""The warm-started thrust balance (autorot.model._inflow.solve_hover_inflow_from) against the cold solve.

Oracle: the cold Newton solve ``solve_hover_inflow`` (itself checked against the bracketed regula falsi in
test_inflow_newton.py). Where the balance has one root on the side of the residual's sign at tau = 0, every
bracket holds it: the warm solve must return it to the cold solve's tolerance (1e-13 (1 + |tau|) by its exits;
1e-10 asserted, as test_inflow_newton.py does), from any start: near the root, far from it, of the wrong sign,
none. Where the balance has three roots, the warm solve hands the root to the cold one; the property that makes
this safe, every root of a three-root balance lying within MULTI_ROOT_MARGIN of the blend band, is checked by
a scan of the residual's sign changes over random box states.
"""

from __future__ import annotations

import numba
import numpy as np

from autorot.dp import Problem
from autorot.model import Param
from autorot.model._inflow import (
    MAX_ITERATIONS,
    MULTI_ROOT_MARGIN,
    _balance,
    solve_hover_inflow,
    solve_hover_inflow_from,
)
from autorot.model.longitudinal import denormalize_control, induced_velocity_inputs
from autorot.model.rotor import vrs_metric

TOL = 1e-10  # m/s per (1 + |tau|): see the module docstring


def _flows(rng, n):
    """(n, 6) rows (u, w, theta0, theta1s, Omega R, kappa f_G) of uniform random states and controls of the box."""
    p = Problem()
    x = p.denormalize(p.lower + (p.upper - p.lower) * rng.random((n, 6)))
    u = denormalize_control(p.control_lower + (p.control_upper - p.control_lower) * rng.random((n, 2)), p.model)
    pv = p.model.vector
    rows = [(*induced_velocity_inputs(*x[i, [0, 1, 2, 3, 5]], pv)[:2], u[i, 0], u[i, 1],
             *induced_velocity_inputs(*x[i, [0, 1, 2, 3, 5]], pv)[2:]) for i in range(n)]  # fmt: skip
    return np.array(rows), pv


@numba.njit(cache=True)
def _cold(a, pv, out):
    for i in range(a.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = solve_hover_inflow(a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5], pv)


@numba.njit(cache=True)
def _warm(a, pv, tau_start, f_start, out):
    for i in range(a.shape[0]):
        t, f_i, f_mom, it = solve_hover_inflow_from(a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5], pv,
                                                    tau_start[i], f_start[i])  # fmt: skip
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = t, f_i, it, f_mom


def _starts(rng, tau):
    """Warm starts: none, near the root (1e-4 ... 30 % off), far (x10, x0.01), of the wrong sign, zero."""
    n = tau.size
    near = [tau * (1.0 + s * rng.standard_normal(n)) for s in (1e-4, 1e-2, 0.3)]
    return {"none": np.full(n, np.nan), "near 1e-4": near[0], "near 1e-2": near[1], "near 0.3": near[2],
            "x10": 10.0 * tau, "x0.01": 0.01 * tau, "wrong sign": -tau, "zero": np.zeros(n)}  # fmt: skip


def test_warm_started_solve_returns_the_cold_root_from_any_start_over_the_box(rng):
    a, pv = _flows(rng, 20000)
    cold = np.empty((a.shape[0], 3))
    _cold(a, pv, cold)
    assert np.all(cold[:, 2] <= MAX_ITERATIONS)
    for name, start in _starts(rng, cold[:, 0]).items():
        for f_start in (np.full(a.shape[0], -1.0), rng.uniform(0.1, 3.0, a.shape[0])):  # the momentum start
            warm = np.empty((a.shape[0], 4))
            _warm(a, pv, start, f_start, warm)
            assert np.all(warm[:, 2] <= MAX_ITERATIONS), name
            err = np.abs(warm[:, 0] - cold[:, 0]) / (1.0 + np.abs(cold[:, 0]))
            assert err.max() <= TOL, (name, int(np.argmax(err)), err.max())
            np.testing.assert_allclose(warm[:, 1], cold[:, 1], rtol=0.0, atol=TOL, err_msg=name)
            assert np.all(np.abs([_balance(t, *row, pv)[0] for t, row in zip(warm[:50, 0], a[:50, :6],
                                                                              strict=True)]) < 1e-13)  # fmt: skip
    # the point of the warm start: fewer residual evaluations from a start near the root than the cold solve's
    # bracket and Newton iterations
    warm = np.empty((a.shape[0], 4))
    _warm(a, pv, cold[:, 0] * (1.0 + 1e-4), np.full(a.shape[0], -1.0), warm)
    assert warm[:, 2].mean() < 0.7 * (cold[:, 2].mean() + 1.0)


@numba.njit(cache=True)
def _sign_changes(a, pv, tau, rows, out, metrics):
    """Sign changes of the residual on 601 points in [0.7, 1.3] tau at each of ``rows``, and the ellipse metric
    at the first three (the points miss tau itself, where the residual can be exactly 0)."""
    for q in range(rows.size):
        i = rows[q]
        args = (a[i, 0], a[i, 1], a[i, 2], a[i, 3], a[i, 4], a[i, 5], pv)
        prev = _balance(0.6995 * tau[i], *args)[0]
        c = 0
        for j in range(1, 601):
            g = tau[i] * (0.6995 + 0.6 * j / 600)
            r = _balance(g, *args)[0]
            if r * prev < 0.0:
                if c < 3:
                    metrics[q, c] = vrs_metric(-a[i, 1] / g, abs(a[i, 0]) / abs(g))
                c += 1
            prev = r
        out[q] = c


def test_every_root_of_a_three_root_balance_lies_where_the_warm_solve_defers_to_the_cold_one():
    """The property that keeps the root independent of the start: the warm solve answers itself only outside
    the band metric in [1 - m, 1 + 2 width + m]; a balance with several roots must have them all inside it.
    Fails if a root of a multi-root balance is found outside (the warm start could then select it)."""
    rng = np.random.default_rng(20)
    a, pv = _flows(rng, 60000)
    cold = np.empty((a.shape[0], 3))
    _cold(a, pv, cold)
    tau = cold[:, 0]
    metric = np.where(tau != 0.0, vrs_metric(-a[:, 1] / np.where(tau != 0, tau, 1.0),
                                             np.abs(a[:, 0]) / np.where(tau != 0, np.abs(tau), 1.0)), 99.0)  # fmt: skip
    rows = np.flatnonzero((metric > 0.3) & (metric < 2.0))  # the other roots are unique (scanned: none)
    count, metrics = np.zeros(rows.size, dtype=np.int64), np.full((rows.size, 3), np.nan)
    _sign_changes(a, pv, tau, rows, count, metrics)
    multi = count >= 2
    assert multi.sum() >= 3  # the band is hit: the property is exercised (measured: 9 three-root states)
    bw = pv[Param.BLEND_WIDTH]
    m = metrics[multi]
    m = m[np.isfinite(m)]
    assert np.all((m >= 1.0 - MULTI_ROOT_MARGIN) & (m <= 1.0 + 2.0 * bw + MULTI_ROOT_MARGIN)), m
    # warm-started at each of the roots, the solve returns the cold solve's root, bit for bit
    for q in np.flatnonzero(multi):
        i = rows[q]
        for g in tau[i] * (0.7 + 0.6 * np.arange(1, 601) / 600)[::50]:
            t, f_i, _, _ = solve_hover_inflow_from(*a[i], pv, g, -1.0)
            assert t == tau[i] and f_i == cold[i, 1]


def test_momentum_root_near_a_start_is_the_cold_selection_where_h_has_turning_points(rng):
    """momentum_inflow_ratio_near takes the start where h(f) = f sqrt(vx^2 + (vc + f)^2) - 1 is not monotone
    (vc < 0, vc^2 >= 8 vx^2), inside the piece where h increases that holds the cold iteration's root: from any
    start it must return that root (to MOMENTUM_TOL), and a root of h."""
    from autorot.model._inflow import momentum_inflow_ratio_from, momentum_inflow_ratio_near

    vc = rng.uniform(-4.0, 0.0, 4000)
    vx = np.abs(vc) / np.sqrt(8.0) * rng.uniform(0.0, 1.0, 4000)  # the non-monotone region
    turning = 0
    for c, x in zip(vc, vx, strict=True):
        cold, _ = momentum_inflow_ratio_from(c, x, -1.0)
        for start in (1e-6, 0.3, 0.8, 1.0, 1.7, 5.0, cold * 1.01, cold * 0.99):
            f, it = momentum_inflow_ratio_near(c, x, start)
            assert it <= MAX_ITERATIONS and abs(f - cold) <= 1e-12 * (1.0 + cold), (c, x, start, f, cold)
        turning += c * c >= 8.0 * x * x
    assert turning == vc.size

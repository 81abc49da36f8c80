"""The compiled full-grid engine against the numpy semi-Lagrangian operators on the same grid (exact oracle).

The engine keeps each candidate's step (its cell, fractions, stage cost and discount) instead of integrating
it again (autorot.dp._engine); with float64 fractions every sweep must be the numpy path's to round-off: the same
candidates, tie rules and objective, the reads the same multilinear function summed in another order.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from autorot.dp import Problem
from autorot.dp._engine import CompiledSLGrid, engine_supported, stencil_bytes
from autorot.dp.bellman import ControlSearch
from autorot.dp.fullgrid import solve_sl_policy_iteration
from autorot.dp.semilag import SemiLagrangian
from autorot.dp.transform import ValueTransform
from autorot.io import problem_grid

SCHEME = SemiLagrangian(dt=0.5)
LOG = ValueTransform(kind="log", scale=100.0)


@pytest.fixture(scope="module")
def small():
    p = Problem()
    return p, problem_grid(p, 5, 2.0, "landing")


def _solve(p, g, engine, **kw):
    return solve_sl_policy_iteration(p, g, SCHEME, transform=LOG, tol=1e-12, max_iterations=3, policy_sweeps=3,
                                     engine=engine, **kw)  # fmt: skip


@pytest.mark.parametrize("variant", ["default", "wheel_depth"])
def test_compiled_sweeps_are_the_numpy_sweeps_to_round_off(small, variant):
    p, g = small
    if variant == "wheel_depth":  # the state-only stage term the kernels add to the soft faces' (Problem's Notes)
        p = Problem(wheel_depth_cost=100.0, beyond_limit_slope=10.0)
    ref = _solve(p, g, "numpy")
    new = _solve(p, g, "compiled")
    assert [r.kind for r in new.history] == [r.kind for r in ref.history]
    # every sweep of the history: the same change, to round-off (3 Bellman sweeps, incumbents from the 2nd)
    for a, b in zip(new.history, ref.history, strict=True):
        assert a.abs_residual == pytest.approx(b.abs_residual, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(new.stored, ref.stored, rtol=0.0, atol=1e-10)
    np.testing.assert_array_equal(np.isnan(new.controls), np.isnan(ref.controls))
    ok = np.isfinite(ref.controls)
    np.testing.assert_allclose(new.controls[ok], ref.controls[ok], rtol=0.0, atol=1e-12)


def test_kept_steps_make_later_sweeps_drift_free_and_fixed_policy_sweeps_read_only(small):
    p, g = small
    res = _solve(p, g, "compiled")
    bell = [r for r in res.history if r.kind == "bellman"]
    pol = [r for r in res.history if r.kind == "policy"]
    per_node = ControlSearch().evaluations(2) * SCHEME.drift_evaluations()
    every = _solve(p, g, "compiled", search=ControlSearch(reuse=False))
    first = [r for r in every.history if r.kind == "bellman"][0]
    assert first.drift_evaluations == first.node_evaluations * per_node  # everything computed once
    # with reuse a zoom point on the previous level's grid is not integrated again: 81 of 99 candidates where no
    # window is clipped (9 of each 5 x 5 zoom), more where the box clips one
    distinct = (7 * 7 + 2 * (5 * 5 - 9)) * SCHEME.drift_evaluations()
    assert bell[0].node_evaluations * distinct < bell[0].drift_evaluations < first.drift_evaluations
    np.testing.assert_allclose(res.stored, every.stored, rtol=0.0, atol=1e-10)
    assert bell[-1].drift_evaluations < bell[0].drift_evaluations / 2  # coarse kept; zoom windows mostly kept
    assert all(r.drift_evaluations == 0 for r in pol)
    assert res.memory.cached_levels == (0, 1, 2)


def test_results_do_not_depend_on_the_thread_count_or_the_budget(small):
    p, g = small
    base = _solve(p, g, "compiled")
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = _solve(p, g, "compiled")
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(one.stored, base.stored)
    nothing_kept = _solve(p, g, "compiled", cache_bytes=0, precision="double")  # all integrated every sweep
    assert nothing_kept.memory.cached_levels == ()
    np.testing.assert_array_equal(nothing_kept.stored, base.stored)


def test_single_precision_steps_agree_to_single_precision(small):
    p, g = small
    base = _solve(p, g, "compiled")
    assert base.memory.drift_cache_bytes > 0
    half = _solve(p, g, "compiled", precision="single")
    assert (stencil_bytes("single"), stencil_bytes("double")) == (36, 68)
    # stored log1p(v / 100) ~ 0-5; float32 carries ~6e-8 relative per factor, summed over 3 sweeps
    np.testing.assert_allclose(half.stored, base.stored, rtol=0.0, atol=1e-5)
    assert not np.array_equal(half.stored, base.stored)  # it is another precision, not the same path
    # "auto" falls back to single when the double steps do not all fit the budget
    fits = CompiledSLGrid(p, g, SCHEME, ControlSearch(), LOG)
    tight = CompiledSLGrid(p, g, SCHEME, ControlSearch(), LOG, cache_bytes=fits.nbytes * 3 // 4)
    assert (fits.precision, tight.precision) == ("double", "single")


def test_engine_choice_and_its_errors(small):
    p, g = small
    assert engine_supported(p, g, ControlSearch())
    assert not engine_supported(p, g, ControlSearch(starts=2))
    with pytest.raises(TypeError, match="one-start ControlSearch"):
        CompiledSLGrid(p, g, SCHEME, ControlSearch(starts=2), LOG)
    with pytest.raises(ValueError, match="precision = 'half'"):
        CompiledSLGrid(p, g, SCHEME, ControlSearch(), LOG, precision="half")
    with pytest.raises(ValueError, match="engine = 'gpu'"):
        _solve(p, g, "gpu")
    eng = CompiledSLGrid(p, g, SCHEME, ControlSearch(), LOG)
    with pytest.raises(RuntimeError, match="before a Bellman sweep"):
        eng.policy(np.zeros(g.size))

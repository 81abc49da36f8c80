"""The exact full-grid solve delivered as a function train (autorot.dp.exact) and its place in solve_to_file."""

import numpy as np
import pytest

from autorot.dp import Problem
from autorot.dp.exact import full_ranks, solve_exact
from autorot.dp.fullgrid import solve_sl_policy_iteration
from autorot.io import SolveSpec, load_value, problem_grid, solve_to_file

SPEC = SolveSpec(levels=(4,), solver="exact", r_max=200, tol=1e-6, iterations_per_level=3, policy_sweeps=2)


@pytest.fixture(scope="module")
def tiny():
    problem = Problem()
    grid = problem_grid(problem, 4, 2.0)
    st = SPEC.settings()
    ref = solve_sl_policy_iteration(problem, grid, st.scheme, search=st.search, transform=st.transform, tol=1e-6,
                                    max_iterations=3, policy_sweeps=2)  # fmt: skip
    return problem, grid, st, ref


def test_exact_solve_is_the_full_grid_iteration_as_a_train(tiny):
    problem, grid, st, ref = tiny
    seen = []
    res = solve_exact(problem, grid, settings=st, tol=1e-6, max_iterations=3, policy_sweeps=2,
                      callback=lambda rec, v: seen.append((rec, v)))  # fmt: skip
    # at a rank cap above the full ranks the train is the full-grid iterate to round-off
    np.testing.assert_allclose(res.value.to_full(), ref.stored, rtol=1e-10, atol=1e-10)
    assert [h.kind for h in res.history] == [h.kind for h in ref.history]
    np.testing.assert_allclose([h.rel_residual for h in res.history], [h.rel_residual for h in ref.history])
    assert len(seen) == len(ref.history) and all(rec.ranks == full_ranks(grid.shape) for rec, _ in seen)
    # the checkpoint of each record is its outer iteration's exact iterate (the last one: the result)
    np.testing.assert_allclose(seen[-1][1].to_full(), ref.stored, rtol=1e-10, atol=1e-10)
    # a rank cap compresses once, at the end
    low = solve_exact(problem, grid, settings=SolveSpec(levels=(4,), solver="exact", r_max=3).settings(), tol=1e-6,
                      max_iterations=3, policy_sweeps=2)  # fmt: skip
    assert low.value.max_rank <= 3
    err = np.linalg.norm(low.value.to_full() - ref.stored) / np.linalg.norm(ref.stored)
    assert 0 < err < 0.2


def test_exact_solve_to_file_resumes_from_its_checkpoint(tiny, tmp_path):
    problem, grid, _, ref = tiny
    first = SolveSpec(**{**SPEC.__dict__, "iterations_per_level": 1})
    part = solve_to_file(problem, tmp_path / "one.npz", first)
    assert sum(h.kind == "bellman" for h in part.history) == 1
    # a checkpoint of the full spec with one outer iteration done: the solve picks it up and does two more
    path = tmp_path / "v.npz"
    from autorot.io import ValueFile, _partial_path, save_value

    save_value(_partial_path(path), ValueFile(value=part.value, problem_digest=problem.digest, spec=SPEC,
                                              status="in_progress", level=0, history=part.history,
                                              complete=False))  # fmt: skip
    vf = solve_to_file(problem, path, SPEC)
    assert sum(h.kind == "bellman" for h in vf.history) == 3 and not _partial_path(path).exists()
    # it continued from the checkpoint: the same as two more outer iterations started from it
    more = solve_exact(problem, grid, settings=SPEC.settings(), tol=SPEC.tol, max_iterations=2, policy_sweeps=2,
                       initial=part.value)  # fmt: skip
    np.testing.assert_allclose(vf.value.to_full(), more.value.to_full(), rtol=1e-12, atol=1e-12)
    # and close to the uninterrupted solve (not equal: the resumed Bellman sweep has no incumbent controls)
    np.testing.assert_allclose(vf.value.to_full(), ref.stored, rtol=2e-2)
    assert load_value(path, problem).spec.solver == "exact"


def test_exact_solver_rejects_what_it_cannot_do():
    for kwargs, message in (({"estimator": "double"}, "needs scheme"), ({"scheme": "mca"}, "needs scheme"),
                            ({"method": "value_iteration"}, "needs scheme")):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            SolveSpec(solver="exact", **kwargs)
    with pytest.raises(ValueError, match="solver = 'cross'"):
        SolveSpec(solver="cross")

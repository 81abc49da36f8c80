"""Regression of the value function of the real problem: a small landing grid solved in the suite, a stored
reference solve, and the Bellman equation at random nodes, for that solve and for the packaged value file.

The reference (``data/value_landing_n4.npz``, made by ``python tests/dp/value_reference.py``) is the packaged
recipe (``autorot.io.EXACT_SPEC``: semi-Lagrangian scheme, log transform, policy iteration) on the 4,800-node
landing grid ``problem_grid(Problem(), 4, 2.0, "landing")``, iterated to a relative Bellman residual of 1e-9.
"""

from pathlib import Path

import numpy as np
import pytest

from autorot.dp import Problem
from autorot.dp.fullgrid import interpolate, solve_sl_policy_iteration
from autorot.dp.semilag import sl_bellman
from autorot.io import EXACT_SPEC, PACKAGED_VALUE, load_value, problem_grid

N_HEIGHTS = 4  # as in value_reference.py
PATH = Path(__file__).parent / "data" / f"value_landing_n{N_HEIGHTS}.npz"

PROBLEM = Problem()
SETTINGS = EXACT_SPEC.settings()
SUITE_TOL = 1e-5  # the in-suite solve: 9 Bellman sweeps, ~15 s of one core


@pytest.fixture(scope="module")
def reference():
    with np.load(PATH, allow_pickle=False) as d:
        return {k: d[k] for k in d.files}


@pytest.fixture(scope="module")
def grid():
    return problem_grid(PROBLEM, N_HEIGHTS, EXACT_SPEC.z_power, "landing")


@pytest.fixture(scope="module")
def suite_solve(grid):
    return solve_sl_policy_iteration(PROBLEM, grid, SETTINGS.scheme, search=SETTINGS.search,
                                     transform=SETTINGS.transform, tol=SUITE_TOL, max_iterations=40,
                                     policy_sweeps=4)  # fmt: skip


def _bellman_residual(grid, stored, controls, idx, scheme=SETTINGS.scheme, search=SETTINGS.search):
    """forward(T v) - w at the nodes ``idx``, v read from the stored nodal array w as the solver reads it."""
    tr = SETTINGS.transform
    table = np.asarray(stored)

    def read(x):
        return tr.inverse(interpolate(grid, table, x))

    inc = None if controls is None else controls[tuple(idx.T)]
    v, _, _ = sl_bellman(PROBLEM, grid.points(idx), read, scheme=scheme, search=search, incumbent=inc)
    return tr.forward(v) - table[tuple(idx.T)]


def _random_nodes(rng, shape, n):
    return np.stack([rng.integers(0, s, n) for s in shape], axis=1)


def test_reference_file_is_this_problem_and_grid(reference, grid):
    assert str(reference["problem_digest"]) == PROBLEM.digest
    for k, nodes in enumerate(grid.nodes):
        np.testing.assert_array_equal(reference[f"nodes_{k}"], nodes)
    assert grid.shape == (4, 5, 4, 4, 5, 3) == reference["stored"].shape
    assert str(reference["status"]) == "CONVERGED" and float(reference["last_rel_residual"]) <= 1e-9


def test_stored_reference_is_a_fixed_point_of_todays_bellman_operator(reference, grid, rng):
    """The current model, scheme and control search still have the stored values as their fixed point.

    The reference was converged to 1e-9 (relative 2-norm of a sweep), so at its nodes with its greedy controls
    offered as incumbents, as the solver offers them, T reproduces it to 1e-7 (measured 5e-8). A change of the
    dynamics, the costs or the operator moves it by > 1e-3.
    """
    idx = _random_nodes(rng, grid.shape, 80)
    res = _bellman_residual(grid, reference["stored"], reference["controls"], idx)
    assert np.max(np.abs(res)) < 1e-7


def test_small_landing_grid_solve_reproduces_the_reference(suite_solve, reference):
    # the solve at 1e-5 stops on another path of the control search (incumbents) than the 1e-9 reference:
    # measured max |dw| 7.6e-3 (w = log(1 + v/100)) and 9e-5 in the relative 2-norm; 4x those as tolerances
    assert suite_solve.status.name == "CONVERGED"
    dw = suite_solve.stored - reference["stored"]
    assert np.linalg.norm(dw) / np.linalg.norm(reference["stored"]) < 4e-4
    assert np.max(np.abs(dw)) < 3e-2
    # values span the start cost to the unsafe-landing cost: the same spread, not just the same norm
    v, ref_v = suite_solve.values, reference["values"]
    assert np.max(np.abs(v - ref_v) / (100.0 + ref_v)) < 3e-2
    assert np.min(v) == pytest.approx(np.min(ref_v), abs=1e-6) and np.max(v) == pytest.approx(np.max(ref_v), rel=3e-2)


def test_small_landing_grid_solve_satisfies_the_bellman_equation(suite_solve, grid, rng):
    # relative RMS of forward(T v) - w over 60 random nodes against the solve's tolerance (a sweep's relative
    # 2-norm change <= 1e-5): within 10x (the sample is not the whole grid; measured ~1e-6)
    idx = _random_nodes(rng, grid.shape, 60)
    w = suite_solve.stored
    res = _bellman_residual(grid, w, suite_solve.controls, idx)
    assert np.sqrt(np.mean(res**2)) / np.sqrt(np.mean(w[tuple(idx.T)] ** 2)) < 10 * SUITE_TOL


@pytest.mark.slow
def test_packaged_value_satisfies_its_own_bellman_equation(rng):
    """The shipped file at random nodes of its own grid, to the tolerance recorded in it.

    Read generically: the grid, scheme, search, transform and tolerance come from the file's SolveSpec, so a
    new packaged solve is checked the same way. The file holds the rank-capped train and no greedy controls, so
    the residual includes the TT truncation and a control search without incumbents: allowed 2x the solve's
    tolerance (measured 7.2e-4 relative RMS against tol 1e-3 on the N = 13, rank-120 file).
    """
    vf = load_value(PACKAGED_VALUE, PROBLEM)
    spec = vf.spec
    bellman = [h.rel_residual for h in vf.history if h.kind == "bellman"]
    assert vf.complete and bellman and bellman[-1] <= spec.tol  # the file says it converged
    grid = spec.level_grid(PROBLEM, spec.levels[-1])
    assert grid.shape == vf.value.grid.shape
    idx = _random_nodes(rng, grid.shape, 50)
    values = vf.values()
    v, _, _ = sl_bellman(PROBLEM, grid.points(idx), values.evaluate, scheme=spec.semi_lagrangian(),
                         search=spec.settings().search)  # fmt: skip
    w = vf.value.evaluate_indices(idx)
    res = spec.value_transform().forward(v) - w
    assert np.sqrt(np.mean(res**2)) / np.sqrt(np.mean(w**2)) < 2.0 * spec.tol

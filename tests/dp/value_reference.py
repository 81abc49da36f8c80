"""The small landing-grid solve of the real problem pinned by tests/dp/test_value_regression.py.

Run from the repository root to (re)make the reference file (a few seconds):

    python tests/dp/value_reference.py

It writes ``tests/dp/data/value_landing_n4.npz``: the grid nodes, the converged nodal values ``v`` and stored
values ``w`` (``log(1 + v/100)``, the packaged recipe's transform), the greedy controls and the settings. The
solve is the packaged recipe (``autorot.io.EXACT_SPEC``: semi-Lagrangian scheme, log transform, policy iteration)
on ``problem_grid(Problem(), 4, 2.0, "landing")``, iterated to a much tighter tolerance than the packaged one
so that a regression of the DP or of the model shows above the iteration's own error.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

N_HEIGHTS = 4
TOL = 1e-9
MAX_ITERATIONS = 40
POLICY_SWEEPS = 20
PATH = Path(__file__).parent / "data" / f"value_landing_n{N_HEIGHTS}.npz"


def solve():
    """The reference solve: returns (problem, grid, settings, fullgrid Result)."""
    from autorot.dp import Problem
    from autorot.dp.fullgrid import solve_sl_policy_iteration
    from autorot.io import EXACT_SPEC, problem_grid

    problem = Problem()
    grid = problem_grid(problem, N_HEIGHTS, EXACT_SPEC.z_power, "landing")
    st = EXACT_SPEC.settings()
    res = solve_sl_policy_iteration(problem, grid, st.scheme, search=st.search, transform=st.transform, tol=TOL,
                                    max_iterations=MAX_ITERATIONS, policy_sweeps=POLICY_SWEEPS)  # fmt: skip
    return problem, grid, st, res


def main() -> int:
    problem, grid, _, res = solve()
    PATH.parent.mkdir(parents=True, exist_ok=True)
    tmp = PATH.with_suffix(".tmp.npz")
    arrays = {f"nodes_{k}": np.asarray(n) for k, n in enumerate(grid.nodes)}
    np.savez_compressed(tmp, values=res.values, stored=res.stored, controls=res.controls,
                        problem_digest=np.array(problem.digest), status=np.array(res.status.name),
                        bellman_sweeps=np.array(sum(h.kind == "bellman" for h in res.history)),
                        last_rel_residual=np.array(res.history[-1].rel_residual), tol=np.array(TOL),
                        **arrays)  # fmt: skip
    tmp.replace(PATH)
    print(f"{PATH}: grid {grid.shape}, {res.status.name}, {len(res.history)} sweeps, "
          f"last relative residual {res.history[-1].rel_residual:.2e}, {res.wall_time_s:.1f} s")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())

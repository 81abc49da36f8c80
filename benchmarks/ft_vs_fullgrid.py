"""FT-DP against the full-grid oracle on the autorotation problem (same MDP, same control search).

    python benchmarks/ft_vs_fullgrid.py [--n 8] [--max-rank 15] [--iterations 60]

One run, one table: relative L2 difference of the value functions, greedy-control agreement at the grid nodes,
memory ratio, time ratio. Writes benchmarks/results/ft_vs_fullgrid.json.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from autorot.dp import Problem, greedy_controls, solve_policy_iteration  # noqa: E402
from autorot.dp.ftsolve import FTSettings, solve_ft  # noqa: E402
from autorot.io import problem_grid  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--max-rank", type=int, default=15)
    ap.add_argument("--iterations", type=int, default=60, help="FT sweeps (Bellman + fixed-policy)")
    ap.add_argument("--tol", type=float, default=1e-5)
    args = ap.parse_args()
    problem = Problem()
    grid = problem_grid(problem, args.n)
    t0 = time.perf_counter()
    full = solve_policy_iteration(problem, grid, tol=args.tol, max_iterations=30)
    t_full = time.perf_counter() - t0
    t0 = time.perf_counter()
    ft = solve_ft(problem, grid, tol=args.tol, max_iterations=args.iterations, settings=FTSettings(r_max=args.max_rank))
    t_ft = time.perf_counter() - t0
    v_ft = ft.value.to_full()
    diff = float(np.linalg.norm(v_ft - full.values) / np.linalg.norm(full.values))
    rng = np.random.default_rng(0)
    idx = np.stack([rng.integers(0, args.n - 1, 500) for _ in range(6)], axis=1)  # not on the ground face
    u_ft = greedy_controls(problem, grid, idx, ft.value.evaluate_indices)
    u_full = full.controls.reshape(-1, 2)[np.ravel_multi_index(tuple(idx.T), grid.shape)]
    span = np.asarray(problem.control_upper) - np.asarray(problem.control_lower)
    agree = float(np.mean(np.all(np.abs(u_ft - u_full) <= 0.05 * span, axis=1)))
    mem_full = full.memory.values_bytes + full.memory.drift_cache_bytes + full.memory.geometry_bytes
    rows = {
        "n": args.n, "max_rank": args.max_rank, "ft_status": ft.status.name.lower(),
        "ft_sweeps": len(ft.history), "full_status": full.status.value,
        "relative_l2_difference": diff, "greedy_control_agreement_5pct": agree,
        "memory_full_bytes": mem_full, "memory_ft_value_bytes": ft.value.nbytes,
        "memory_ratio_full_over_ft": mem_full / ft.value.nbytes,
        "time_full_s": t_full, "time_ft_s": t_ft, "time_ratio_full_over_ft": t_full / t_ft,
    }  # fmt: skip
    for k, v in rows.items():
        print(f"{k:32s} {v}")
    out = Path(__file__).parent / "results" / "ft_vs_fullgrid.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()

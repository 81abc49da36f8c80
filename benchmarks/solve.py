"""FT-DP solve of the autorotation problem: convergence, wall time, peak memory, node evaluations per second.

Default: the paper's setting, N = 20 -> 40, r_max = 15, modified policy iteration, to a relative change <= 1e-5
or 100 iterations per level. Smaller runs for exploration, e.g.:

    python benchmarks/solve.py --levels 12 --max-rank 10 --iterations 30 [--method value_iteration]

Prints one line per iteration (stderr) and a summary table; writes benchmarks/results/solve.json and, with
--plot, the paper's Fig. 3 (value norm and relative change against iteration).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from dataclasses import asdict
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from autorot.dp import Problem  # noqa: E402
from autorot.dp.ftsolve import FTSettings, solve_multilevel  # noqa: E402
from autorot.io import problem_grid  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="20,40")
    ap.add_argument("--max-rank", type=int, default=15)
    ap.add_argument("--iterations", type=int, default=100, help="per level")
    ap.add_argument("--method", default="policy_iteration", choices=["policy_iteration", "value_iteration"])
    ap.add_argument("--tol", type=float, default=1e-5)
    ap.add_argument("--plot", help="write the Fig. 3 convergence plot here")
    args = ap.parse_args()
    levels = [int(n) for n in args.levels.split(",")]
    problem = Problem()
    grids = [problem_grid(problem, n) for n in levels]

    def report(rec, value) -> None:
        sys.stderr.write(f"{rec.iteration:4d} N={levels[rec.level]} {rec.kind:7s} rel {rec.rel_residual:.3e} "
                         f"norm {rec.value_norm:.4g} max rank {max(rec.ranks)} nodes {rec.node_evaluations} "
                         f"{rec.wall_time_s:.1f} s\n")  # fmt: skip

    t0 = time.perf_counter()
    res = solve_multilevel(problem, grids, method=args.method, tol=args.tol, iterations_per_level=args.iterations,
                           settings=FTSettings(r_max=args.max_rank), callback=report)  # fmt: skip
    wall = time.perf_counter() - t0
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    h = res.history
    nodes = sum(x.node_evaluations for x in h)
    summary = {
        "levels": levels, "max_rank": args.max_rank, "method": args.method, "status": res.status.name.lower(),
        "iterations": len(h), "final_rel_change": h[-1].rel_residual, "best_rel_change": min(x.rel_residual for x in h),
        "wall_time_s": wall, "peak_memory_gb": peak_gb, "node_evaluations": nodes,
        "node_evaluations_per_s": nodes / wall, "drift_evaluations": sum(x.drift_evaluations for x in h),
        "storage_bytes": res.value.nbytes, "history": [asdict(x) for x in h],
    }  # fmt: skip
    for k, v in summary.items():
        if k != "history":
            print(f"{k:26s} {v}")
    out = Path(__file__).parent / "results" / "solve.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(summary, indent=1) + "\n")
    if args.plot:
        from autorot.plotting import plot_convergence

        plot_convergence([h], args.plot, labels=[f"N = {args.levels}, r <= {args.max_rank}"])


if __name__ == "__main__":
    main()

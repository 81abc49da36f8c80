"""FT-DP solve of the autorotation problem: convergence, wall time, peak memory, node evaluations per second.

The method ``autorot solve`` ships (:class:`autorot.io.SolveSpec`: semi-Lagrangian scheme, log transform,
incremental cross, heights clustered towards the ground, modified policy iteration) with the paper's levels and
rank by default, N = 20 -> 40, r_max = 15, to a relative change <= 1e-5 or 100 iterations per level. Smaller
runs for exploration, e.g.:

    python benchmarks/solve.py --levels 12,20 --max-rank 10 --iterations 40 [--method value_iteration]

Besides the change between sweeps it reports each sweep's holdout residual (the new train against the sweep's
operator at 512 fixed random nodes, ``FTIteration.holdout_residual``): the change alone can look converged
while the train is a fixed point only at the cross's pivots.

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
from autorot.dp.ftsolve import solve_multilevel  # noqa: E402
from autorot.io import SolveSpec, problem_grid, write_text_atomic  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="20,40")
    ap.add_argument("--max-rank", type=int, default=15)
    ap.add_argument("--iterations", type=int, default=100, help="per level")
    ap.add_argument("--method", default="policy_iteration", choices=["policy_iteration", "value_iteration"])
    ap.add_argument("--tol", type=float, default=1e-5)
    ap.add_argument("--plot", help="write the Fig. 3 convergence plot here")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "solve.json"))
    ap.add_argument("--value-out", help="also save the final function train (stored transform) here")
    args = ap.parse_args()
    levels = [int(n) for n in args.levels.split(",")]
    spec = SolveSpec(levels=tuple(levels), r_max=args.max_rank, method=args.method, tol=args.tol,
                     iterations_per_level=args.iterations)  # fmt: skip
    problem = Problem()
    grids = [problem_grid(problem, n, spec.z_power) for n in levels]

    def report(rec, value) -> None:
        sys.stderr.write(f"{rec.iteration:4d} N={levels[rec.level]} {rec.kind:7s} rel {rec.rel_residual:.3e} "
                         f"holdout {rec.holdout_residual:.3e} norm {rec.value_norm:.4g} max rank {max(rec.ranks)} "
                         f"nodes {rec.node_evaluations} {rec.wall_time_s:.1f} s\n")  # fmt: skip

    t0 = time.perf_counter()
    res = solve_multilevel(problem, grids, method=args.method, tol=args.tol, iterations_per_level=args.iterations,
                           settings=spec.settings(), callback=report)  # fmt: skip
    wall = time.perf_counter() - t0
    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    h = res.history
    nodes = sum(x.node_evaluations for x in h)
    summary = {
        "levels": levels, "max_rank": args.max_rank, "method": args.method, "status": res.status.name.lower(),
        "spec": asdict(spec), "iterations": len(h), "final_rel_change": h[-1].rel_residual,
        "best_rel_change": min(x.rel_residual for x in h), "final_holdout_residual": h[-1].holdout_residual,
        "best_holdout_residual": min(x.holdout_residual for x in h),
        "wall_time_s": wall, "peak_memory_gb": peak_gb, "node_evaluations": nodes,
        "node_evaluations_per_s": nodes / wall, "drift_evaluations": sum(x.drift_evaluations for x in h),
        "storage_bytes": res.value.nbytes, "history": [asdict(x) for x in h],
    }  # fmt: skip
    for k, v in summary.items():
        if k != "history":
            print(f"{k:26s} {v}")
    write_text_atomic(args.out, json.dumps(summary, indent=1) + "\n")
    if args.value_out:
        res.value.save(args.value_out)
    if args.plot:
        from autorot.plotting import plot_convergence

        plot_convergence([h], args.plot, labels=[f"N = {args.levels}, r <= {args.max_rank}"])


if __name__ == "__main__":
    main()

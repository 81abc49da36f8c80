"""Solve the flare grid (3.0 M nodes at N = 20) with the compiled exact engine: the packaged value's recipe.

The recipe is :data:`autorot.io.FLARE_SPEC` (one-way multigrid 13 -> 20 on the "flare" grid of
:func:`autorot.io.problem_grid`, modified policy iteration, compressed by TT-SVD to the rank cap). Prints each
sweep (stderr), then the wall time and peak memory, and writes the value file and a JSON summary:

    python benchmarks/studies/flare_value.py --out value-flare.npz

The same file comes from ``autorot solve --grid flare --levels 13,20 --max-rank 200 --policy-sweeps 60``.
``--recipe landing`` solves the packaged value's recipe (:data:`autorot.io.EXACT_SPEC`, 573,300 nodes) instead,
and ``--touchdown wheel`` the problem whose height is the lowest wheel's
(:class:`autorot.model.ModelOptions` ``touchdown``; docs/dp.md, "Touchdown at the lowest wheel"):

    python benchmarks/studies/flare_value.py --recipe landing --touchdown wheel --out value-wheel13.npz \
        --json benchmarks/results/wheel13_value.json
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from dataclasses import replace
from pathlib import Path

from autorot.io import EXACT_SPEC, FLARE_SPEC, solve_to_file, write_text_atomic

sys.path.insert(0, str(Path(__file__).parents[1]))
from problem_options import add_problem_option, problem_changes, problem_from  # noqa: E402

RECIPES = {"flare": FLARE_SPEC, "landing": EXACT_SPEC, "aim": replace(EXACT_SPEC, grid="aim"),
           "aim-limits": replace(EXACT_SPEC, grid="aim-limits"), "flare-band": replace(EXACT_SPEC, grid="flare-band")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="value-function file to write (.npz)")
    ap.add_argument("--json", default=str(Path(__file__).parents[1] / "results" / "flare_value.json"))
    ap.add_argument("--recipe", choices=sorted(RECIPES), default="flare",
                    help="flare: FLARE_SPEC (3.0 M nodes, default); landing: EXACT_SPEC (the packaged value's); "
                         "aim: EXACT_SPEC on the aim grid (the landing aim among the nodes instead of the limits); "
                         "aim-limits: EXACT_SPEC on the aim-limits grid (the aim and the limits among the nodes); "
                         "flare-band: EXACT_SPEC on the landing grid with heights added at 3-31 m")
    ap.add_argument("--touchdown", choices=("reference", "wheel"), default="reference",
                    help="what the height is of: the reference point (default) or the lowest wheel")
    add_problem_option(ap)
    args = ap.parse_args()
    problem = problem_from(ap, args)
    spec = RECIPES[args.recipe]
    t0 = time.perf_counter()

    def report(rec) -> None:
        print(f"{rec.iteration:4d} level {rec.level} {rec.kind:7s} rel {rec.rel_residual:.3e} "
              f"drifts {rec.drift_evaluations:,} {rec.wall_time_s:.1f} s (total {time.perf_counter() - t0:.0f} s)",
              file=sys.stderr, flush=True)  # fmt: skip

    vf = solve_to_file(problem, args.out, spec, progress=report)
    wall = time.perf_counter() - t0
    h = vf.history
    summary = {
        "spec": str(spec), "touchdown": args.touchdown, "problem_changes": problem_changes(args),
        "grid_shape": list(vf.value.grid.shape),
        "nodes": vf.value.grid.size,
        "status": vf.status, "wall_time_s": wall,
        "peak_memory_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
        "bellman_sweeps": [sum(1 for x in h if x.level == lv and x.kind == "bellman")
                           for lv in range(len(spec.levels))],
        "last_bellman_rel_change": [x.rel_residual for x in h if x.kind == "bellman"][-1],
        "ranks": list(vf.value.ranks), "storage_bytes": int(vf.value.nbytes),
        "history": [{"iteration": x.iteration, "level": x.level, "kind": x.kind, "rel": x.rel_residual,
                     "drifts": x.drift_evaluations, "wall_time_s": x.wall_time_s} for x in h],
    }  # fmt: skip
    for k, v in summary.items():
        if k != "history":
            print(f"{k:26s} {v}")
    write_text_atomic(args.json, json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""Solve the members of a wind and mass value-function family: the packaged recipe at other steady winds / masses.

Each member is :data:`autorot.io.EXACT_SPEC` (the packaged value's recipe, the landing grid at N = 13) for the
default problem with the model's steady along-track wind ``wind_x`` (m/s, tailwind positive) and gross mass
(kg); :class:`autorot.io.ValueFamily` reads them and interpolates between members at run time. Prints each
sweep (stderr) and writes the file (resumable from its checkpoint) and a JSON summary:

    python benchmarks/studies/wind_family.py --wind 5 --out src/autorot/data/value-s58-wind+5.npz
    python benchmarks/studies/wind_family.py --mass-factor 1.1 --out src/autorot/data/value-s58-mass1.10.npz

``--problem FIELD=VALUES`` (benchmarks/problem_options.py) solves the member of a variant of the default problem;
``--recipe flare`` solves it on the flare grid (:data:`autorot.io.FLARE_SPEC`, 3.0 M nodes, ~30 min, 11 GB).
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

from autorot.io import EXACT_SPEC, FLARE_SPEC, family_member_problem, solve_to_file, write_text_atomic

sys.path.insert(0, str(Path(__file__).parents[1]))
from problem_options import add_problem_option, problem_from  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wind", type=float, default=0.0, help="steady along-track wind, m/s (tailwind positive)")
    ap.add_argument("--mass-factor", type=float, default=1.0, help="gross mass / the vehicle's (default 1)")
    ap.add_argument("--out", required=True, help="value-function file to write (.npz)")
    ap.add_argument("--json", help="summary JSON (default: next to --out, .json)")
    ap.add_argument("--recipe", choices=("landing", "flare"), default="landing",
                    help="landing: EXACT_SPEC, the packaged members' (default); flare: FLARE_SPEC, 3.0 M nodes")
    add_problem_option(ap)
    args = ap.parse_args()
    problem = family_member_problem(args.wind, args.mass_factor, problem_from(ap, args))
    t0 = time.perf_counter()

    def report(rec) -> None:
        print(f"{rec.iteration:4d} {rec.kind:7s} rel {rec.rel_residual:.3e} drifts {rec.drift_evaluations:,} "
              f"{rec.wall_time_s:.1f} s (total {time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    vf = solve_to_file(problem, args.out, EXACT_SPEC if args.recipe == "landing" else FLARE_SPEC, progress=report)
    summary = {"recipe": args.recipe, "wind_x_mps": args.wind, "mass_kg": problem.model.vehicle.mass,
               "problem_digest": problem.digest,
               "status": vf.status, "wall_time_s": time.perf_counter() - t0,
               "peak_memory_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
               "bellman_sweeps": sum(1 for x in vf.history if x.kind == "bellman"),
               "last_bellman_rel_change": [x.rel_residual for x in vf.history if x.kind == "bellman"][-1],
               "ranks": list(vf.value.ranks)}  # fmt: skip
    for k, v in summary.items():
        print(f"{k:24s} {v}")
    write_text_atomic(args.json or str(Path(args.out).with_suffix(".json")), json.dumps(summary, indent=1) + "\n")


if __name__ == "__main__":
    main()

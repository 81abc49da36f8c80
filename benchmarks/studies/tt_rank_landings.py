"""What a function train of a given rank can land: greedy plans of the exact value's TT-SVD truncations.

The packaged value is the exact solution of the landing grid compressed at rank <= 120 (io.EXACT_SPEC); its
TT-SVD rounding to rank r is, within that compression's error, the best train of rank r (Oseledets 2011,
Thm 2.2, up to sqrt(d - 1)). For each rank: the distance of the rounded train from the packaged one (relative
L2 of the stored log transform over every node, as benchmarks/ft_landing.py reports it), and its greedy plans
(no repair) of the 8 starts and of the 200-state envelope of benchmarks/envelope.py. What an FT iteration of
that rank could land at best (issue: an FT iteration that reaches what the format can hold).

    python benchmarks/studies/tt_rank_landings.py [--ranks 10,20,30,40] [--states 200] [--value FILE]

Writes benchmarks/results/tt_rank_landings.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from autorot.dp import Problem
from autorot.io import PACKAGED_VALUE, load_value, write_text_atomic

sys.path.insert(0, str(Path(__file__).parents[1]))
from envelope import envelope_states  # noqa: E402
from ft_landing import greedy_landings  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ranks", default="10,20,30,40", help="comma list of TT ranks")
    ap.add_argument("--states", type=int, default=200, help="envelope states")
    ap.add_argument("--value", default=str(PACKAGED_VALUE), help="value file (default: the packaged one)")
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "results" / "tt_rank_landings.json"))
    args = ap.parse_args()
    problem = Problem()
    vf = load_value(args.value, problem)
    states = envelope_states(args.states, 0, problem.model.vehicle.rotor_speed_nominal)
    full = vf.value.to_full()
    rows = []
    for r in [int(x) for x in args.ranks.split(",")] + [max(vf.value.ranks)]:
        train = vf.value if r >= max(vf.value.ranks) else vf.value.round(0.0, r)
        dist = float(np.linalg.norm(train.to_full() - full) / np.linalg.norm(full))
        got = greedy_landings(problem, dataclasses.replace(vf, value=train).policy(problem), states, f"rank {r}")
        starts, env = got["starts_greedy_safe"], got["envelope_greedy_safe_fraction"] or 0.0
        rows.append({"rank": r, "ranks": list(train.ranks), "stored_rel_distance": dist, "starts_greedy_safe": starts,
                     "envelope_greedy_safe_fraction": env})  # fmt: skip
        print(f"rank {r:4d}  stored distance {dist:.2e}  greedy starts {starts} of 8  envelope {100 * env:5.1f} %",
              file=sys.stderr, flush=True)  # fmt: skip
    write_text_atomic(args.out, json.dumps({"value": Path(args.value).name, "envelope_states": args.states,
                                            "rows": rows}, indent=1) + "\n")  # fmt: skip


if __name__ == "__main__":
    main()

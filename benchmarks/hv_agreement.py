"""H-V verdicts of the FT-DP planner against the direct method's on the direct method's coarse points (issue 7).

Reads the direct method's diagram (benchmarks/results/hv-direct.json, from ``benchmarks/hv.py --method direct``:
IPOPT from up to 4 initial guesses per point, a point safe when a certified solution lands), classifies the same
(height, speed) points with the same entry (power-on level trim, engine failure, the same frozen-control delay)
by the FT-DP planner, greedy, with its rollout repair and with the near-miss search (NearMissSearch defaults;
also compared with the repaired verdicts), and prints the agreement tables; with --sample N also N random
entries, greedy and near-miss against the repaired verdicts.

    python benchmarks/hv_agreement.py [--value FILE] [--direct benchmarks/results/hv-direct.json] [--sample N]

Writes benchmarks/results/hv-agreement.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from autorot.analysis.hv import FTDPClassifier, Verdict
from autorot.cli import _problem, _value_for
from autorot.dp.problem import DEFAULT_TOUCHDOWN
from autorot.io import write_text_atomic
from autorot.planning.repair import NearMissSearch, RolloutRepair

sys.path.insert(0, str(Path(__file__).parent))
from recorded import recorded_path  # noqa: E402

RESULTS = Path(__file__).parent / "results"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", help="value-function file (default: the cached one, else the packaged one)")
    ap.add_argument("--direct", default=str(RESULTS / "hv-direct.json"), help="the direct method's diagram")
    ap.add_argument("--out", default=str(RESULTS / "hv-agreement.json"))
    ap.add_argument("--sample", type=int, default=0, metavar="N", help="also N random entries (height 1-110 m, "
                    "speed 0-30 m/s, --seed): greedy and near-miss verdicts against the repaired ones")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    direct = json.loads(Path(args.direct).read_text())
    problem = _problem("s58", DEFAULT_TOUCHDOWN)
    if direct["problem_digest"] != problem.digest:
        sys.stderr.write(f"note: {args.direct} was made for problem {direct['problem_digest'][:16]}, this is "
                         f"{problem.digest[:16]} (the direct method's limits are its own options)\n")  # fmt: skip
    value = _value_for(problem, args.value, "hv")[0]
    speeds, heights = np.array(direct["speeds_mps"]), np.array(direct["heights_m"])
    vv, hh = np.meshgrid(speeds, heights, indexing="ij")  # verdicts[speed][height], as hv-direct.json
    ref = np.array(direct["verdicts"])
    out = {"direct": recorded_path(args.direct), "delay_s": direct["delay_s"], "speeds_mps": speeds.tolist(),
           "heights_m": heights.tolist(), "direct_verdicts": ref.tolist()}  # fmt: skip
    variants = (("greedy", None, None), ("repaired", RolloutRepair(), None), ("near-miss", None, NearMissSearch()))
    for name, repair, search in variants:
        clf = FTDPClassifier(problem=problem, value=value, delay_s=direct["delay_s"], repair=repair, search=search)
        t0 = time.perf_counter()
        got = np.array([v.value for v in clf(hh.ravel(), vv.ravel())]).reshape(ref.shape)
        wall = time.perf_counter() - t0
        both = (got != Verdict.OUTSIDE.value) & (ref != Verdict.OUTSIDE.value)
        agree = int(np.sum((got == ref) & both))
        out[name] = {"verdicts": got.tolist(), "agree": agree, "compared": int(both.sum()), "wall_time_s": wall,
                     "dp_safe_direct_unsafe": int(np.sum((got == "safe") & (ref == "unsafe"))),
                     "dp_unsafe_direct_safe": int(np.sum((got == "unsafe") & (ref == "safe")))}  # fmt: skip
        r = out[name]
        if name == "near-miss":  # against the full repair, point by point
            full = np.array(out["repaired"]["verdicts"])
            r["agree_with_repaired"] = int(np.sum(got == full))
            r["safe_where_repaired_unsafe"] = int(np.sum((got == "safe") & (full == "unsafe")))
            r["near_miss_search"] = dataclasses.asdict(clf.searched)
        print(f"FT-DP {name:9s}: agrees with the direct method on {agree} of {r['compared']} points "
              f"(DP safe / direct unsafe {r['dp_safe_direct_unsafe']}, DP unsafe / direct safe "
              f"{r['dp_unsafe_direct_safe']}), {wall:.1f} s")  # fmt: skip
        if name == "near-miss":
            print(f"  with the repaired DP on {r['agree_with_repaired']} of {got.size} points (safe where the repaired "
                  f"DP is unsafe: {r['safe_where_repaired_unsafe']}); search {r['near_miss_search']}")  # fmt: skip
        print("  speed \\ height " + " ".join(f"{h:6g}" for h in heights))
        for i, v in enumerate(speeds):
            cells = " ".join(f"{(a[0] + b[0]).upper() if a != b else a[0]:>6s}" for a, b in zip(got[i], ref[i],
                                                                                             strict=True))
            print(f"  {v:13g}   {cells}")
    print("s / u: both safe / both unsafe; SU: FT-DP safe, direct unsafe; US: the reverse")
    if args.sample:
        out["sample"] = sample_against_repaired(problem, value, args.sample, args.seed, direct["delay_s"])
    write_text_atomic(args.out, json.dumps(out, indent=1) + "\n")


def sample_against_repaired(problem, value, n: int, seed: int, delay_s: float) -> dict:
    """Greedy and near-miss verdicts of ``n`` random entries against the repaired ones; printed."""
    rng = np.random.default_rng(seed)
    heights, speeds = rng.uniform(1.0, 110.0, n), rng.uniform(0.0, 30.0, n)
    got, out = {}, {"seed": seed, "heights_m": heights.tolist(), "speeds_mps": speeds.tolist()}
    for name, repair, search in (("repaired", RolloutRepair(), None), ("greedy", None, None),
                                 ("near-miss", None, NearMissSearch())):  # fmt: skip
        clf = FTDPClassifier(problem=problem, value=value, delay_s=delay_s, repair=repair, search=search)
        t0 = time.perf_counter()
        got[name] = np.array([v.value for v in clf(heights, speeds)])
        wall = time.perf_counter() - t0
        full = got["repaired"]
        out[name] = {"verdicts": got[name].tolist(), "wall_time_s": wall, "agree_with_repaired": int(np.sum(got[name]
                     == full)), "safe_where_repaired_unsafe": int(np.sum((got[name] == "safe") & (full == "unsafe"))),
                     "unsafe_where_repaired_safe": int(np.sum((got[name] == "unsafe") & (full == "safe")))}  # fmt: skip
        r = out[name]
        print(f"{n} random entries (seed {seed}), FT-DP {name:9s}: {int(np.sum(got[name] == 'safe'))} safe, "
              f"{wall:.1f} s; agrees with the repaired on {r['agree_with_repaired']} (safe where it is unsafe "
              f"{r['safe_where_repaired_unsafe']}, unsafe where it is safe {r['unsafe_where_repaired_safe']})")
    return out


if __name__ == "__main__":
    main()

"""H-V diagram benchmark: a 30 x 30 (speed x height) grid with bisection, timed (issue 7 asks for <= 60 s).

    python benchmarks/hv.py [--value FILE] [--n 30] [--delay 1.0] [--tol 0.5] [--plot hv.png]
        [--repair [full|near-miss]] [--compare benchmarks/results/hv-repair.json]
    python benchmarks/hv.py --method direct --speeds 0,5,10,15,20,25,30 --heights 2,5,10,20,40,70,110 \
        --tol 2 --workers 2 --plot hv-direct.png   # the direct method's (benchmarks/results/hv-direct.json)

Without --value it uses the cached default value function of the default problem (solved first if absent, as
``autorot plan`` does). Prints the boundary table and writes benchmarks/results/hv.json (hv-repair.json with
--repair, the planner's rollout repair of greedy plans that do not land; hv-nearmiss.json with --repair near-miss,
the classification search of narrowly failed greedy plans; hv-direct.json with --method direct). --compare
prints the agreement of the coarse verdicts and boundaries with another run's file on the same grid.
The greedy control of the lock-step batch runs on numba's threads (all cores unless NUMBA_NUM_THREADS is set).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from autorot.analysis.hv import PLANNERS, hv_diagram  # noqa: E402
from autorot.cli import _floats_arg, _problem, _value_for  # noqa: E402
from autorot.dp.problem import DEFAULT_TOUCHDOWN  # noqa: E402
from autorot.io import write_text_atomic  # noqa: E402
from autorot.planning.repair import NearMissSearch, RolloutRepair  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", help="value-function file (default: the cached one)")
    ap.add_argument("--n", type=int, default=30, help="speeds and heights on the coarse grid (default 30)")
    ap.add_argument("--delay", type=float, default=1.0)
    ap.add_argument("--tol", type=float, default=0.5)
    ap.add_argument("--plot")
    ap.add_argument("--method", choices=("ftdp", "direct"), default="ftdp")
    ap.add_argument("--workers", type=int, default=1, help="--method direct: solver processes")
    ap.add_argument("--repair", nargs="?", const="full", choices=("full", "near-miss"),
                    help="--method ftdp: 'full' (or bare --repair): the planner's rollout repair of greedy plans "
                         "that do not land; 'near-miss': the classification search (NearMissSearch defaults)")
    ap.add_argument("--compare", help="an H-V results file on the same grid (e.g. benchmarks/results/hv-repair.json): "
                                      "print the coarse verdicts' agreement and the boundary differences")
    ap.add_argument("--margins", metavar="FILE", help="instead of a diagram: by how much the greedy plans of FILE's "
                    "coarse grid (e.g. benchmarks/results/hv-repair.json) miss a safe landing, split by FILE's "
                    "verdict, and which of them NearMissSearch() searches (writes benchmarks/results/hv-margins.json)")
    ap.add_argument("--out", help="results file (default benchmarks/results/hv[-repair|-nearmiss|-direct].json)")
    ap.add_argument("--speeds", type=_floats_arg, help="speeds, m/s, comma-separated (default: --n up to the box top)")
    ap.add_argument("--heights", type=_floats_arg, help="coarse heights, m, comma-separated (default: --n from 1 m)")
    args = ap.parse_args()
    problem = _problem("s58", DEFAULT_TOUCHDOWN)
    value = _value_for(problem, args.value, "hv")[0] if args.method == "ftdp" else None
    if args.margins:
        out = Path(args.out) if args.out else Path(__file__).parent / "results" / "hv-margins.json"
        write_text_atomic(out, json.dumps(margins(problem, value, args.margins), indent=1) + "\n")
        return
    speeds = np.linspace(0.0, float(problem.state_upper[1]), args.n)
    heights = np.linspace(1.0, -float(problem.state_lower[0]), args.n)
    if args.speeds:
        speeds = np.array(args.speeds)
    if args.heights:
        heights = np.array(args.heights)
    t0, cpu0 = time.perf_counter(), time.process_time()
    repair = RolloutRepair() if args.repair == "full" else None
    search = NearMissSearch() if args.repair == "near-miss" else None
    res = hv_diagram(problem, value, speeds=speeds, heights=heights, delay_s=args.delay, tol_m=args.tol,
                     method=args.method, workers=args.workers, repair=repair, search=search)
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    if args.plot:
        from autorot.plotting import plot_hv

        label = {None: "", "full": ", repaired", "near-miss": ", near misses searched"}[args.repair]
        plot_hv(res, args.plot, planner=PLANNERS[args.method] + label)
    d = res.to_dict()
    counts = {v: sum(row.count(v) for row in d["verdicts"]) for v in ("safe", "unsafe", "outside_box")}
    summary = {"method": args.method, "repair": args.repair, "numba_threads": numba.get_num_threads(),
               "grid": [len(speeds), len(heights)], "delay_s": args.delay, "tol_m": args.tol,
               "wall_time_s": wall, "cpu_time_s": cpu, "load_average_1min_after": os.getloadavg()[0],
               "evaluations": d["evaluations"], "near_miss_search": d.get("near_miss_search"),
               "verdict_counts": counts, "knee_speed_mps": d["knee_speed_mps"],
               "speeds_mps": d["speeds_mps"], "low_boundary_m": d["low_boundary_m"],
               "high_boundary_m": d["high_boundary_m"], "heights_m": d["heights_m"], "verdicts": d["verdicts"],
               "value": (args.value or "default cache") if args.method == "ftdp" else None,
               "problem_digest": problem.digest}  # fmt: skip
    sys.stdout.write(f"H-V ({args.method}) {len(speeds)} x {len(heights)}: {d['evaluations']} classifications in "
                     f"{wall:.1f} s (CPU {cpu:.1f} s, all threads; load average {os.getloadavg()[0]:.1f}); verdicts "
                     f"{counts}; knee {d['knee_speed_mps']}\n")  # fmt: skip
    if d.get("near_miss_search"):
        sys.stdout.write(f"  near-miss search: {d['near_miss_search']}\n")
    for v, lo, hi in zip(d["speeds_mps"], d["low_boundary_m"], d["high_boundary_m"], strict=True):
        sys.stdout.write(f"  {v:5.1f} m/s  low {lo if lo is None else round(lo, 1)}  high "
                         f"{hi if hi is None else round(hi, 1)}\n")  # fmt: skip
    if args.compare:
        summary["compared_with"] = compared(summary, json.loads(Path(args.compare).read_text()), args.compare)
    stem = "hv-direct" if args.method == "direct" else {None: "hv", "full": "hv-repair", "near-miss": "hv-nearmiss"}[
        args.repair]
    out = Path(args.out) if args.out else Path(__file__).parent / "results" / f"{stem}.json"
    write_text_atomic(out, json.dumps(summary, indent=1) + "\n")


def miss(run, problem) -> tuple[str, float]:
    """How a greedy run fails: the first limit of eq 28 exceeded at touchdown (``failure_reason``'s order) and by
    how much (m/s, deg, deg/s), or the state through which it left the box and the height there, m."""
    from autorot.model import State
    from autorot.planning.repair import failure_reason
    from autorot.planning.rollout import Termination

    x = run.x[-1]
    if run.termination is not Termination.TOUCHDOWN:
        lo, hi = problem.flight_box()
        bad = int(np.argmax((x < lo) | (x > hi))) if np.any((x < lo) | (x > hi)) else State.Z
        return f"{run.termination.value} {State(bad).name}", float(-x[State.Z])
    over = {"v_z": x[State.VZ] - problem.landing_vz_max, "v_x": abs(x[State.VX]) - problem.landing_vx_max,
            "theta": np.degrees(abs(x[State.THETA]) - problem.landing_theta_max),
            "q": np.degrees(abs(x[State.Q]) - problem.landing_q_max)}  # fmt: skip
    first = failure_reason(run, problem)
    return f"touchdown {first}", float(over[first])


def margins(problem, policy, ref_file: str) -> dict:
    """Greedy failures of ``ref_file``'s coarse grid by kind: how far off, whether the reference (the full repair)
    lands them, whether NearMissSearch() searches them; printed."""
    from autorot.analysis.hv import FTDPClassifier
    from autorot.planning.rollout import rollout_batch

    ref = json.loads(Path(ref_file).read_text())
    vv, hh = np.meshgrid(ref["speeds_mps"], ref["heights_m"], indexing="ij")
    verdict = np.array(ref["verdicts"]).ravel()
    x, _ = FTDPClassifier(problem=problem, value=policy, delay_s=ref["delay_s"]).entry_states(hh.ravel(), vv.ravel())
    runs = rollout_batch(x, policy, problem.model, box=problem.flight_box())
    search, rows = NearMissSearch(), {}
    for run, v in zip(runs, verdict, strict=True):
        if problem.is_safe_landing(run.x[-1]) and run.termination.value == "touchdown":
            continue
        kind, amount = miss(run, problem)
        row = rows.setdefault(kind, {"landed_by_ref": [], "not_landed_by_ref": [], "searched_landed": 0,
                                     "searched_not_landed": 0})  # fmt: skip
        row["landed_by_ref" if v == "safe" else "not_landed_by_ref"].append(amount)
        if search.is_near_miss(run, problem):
            row["searched_landed" if v == "safe" else "searched_not_landed"] += 1
    sys.stdout.write(f"greedy failures on {ref_file}'s {verdict.size} coarse points, by kind (amount over the limit "
                     f"of eq 28 at touchdown, or the height where the box was left, m), split by its verdict:\n")
    for kind, row in sorted(rows.items()):
        for side in ("landed_by_ref", "not_landed_by_ref"):
            a = np.array(row[side])
            q = "" if a.size == 0 else " min/median/90%/max " + "/".join(f"{v:.2f}" for v in
                                                                            np.percentile(a, [0, 50, 90, 100]))
            sys.stdout.write(f"  {kind:18s} {side:18s} {a.size:4d}{q}\n")
        sys.stdout.write(f"  {kind:18s} NearMissSearch() searches {row['searched_landed']} of those landed, "
                         f"{row['searched_not_landed']} of those not\n")  # fmt: skip
    return {"reference": ref_file, "search": dataclasses.asdict(search), "kinds": rows}


def compared(mine: dict, ref: dict, name: str) -> dict:
    """Agreement of the coarse verdicts with ``ref``'s (same grid), the boundary differences; printed."""
    if ref["speeds_mps"] != mine["speeds_mps"] or ref["heights_m"] != mine["heights_m"]:
        raise SystemExit(f"--compare {name}: not the same speed and height grid")
    a, b = np.array(mine["verdicts"]), np.array(ref["verdicts"])
    out = {"file": name, "coarse_agree": int((a == b).sum()), "coarse_points": int(a.size),
           "safe_here_unsafe_there": int(((a == "safe") & (b == "unsafe")).sum()),
           "unsafe_here_safe_there": int(((a == "unsafe") & (b == "safe")).sum()), "knee_there": ref["knee_speed_mps"]}
    for side in ("low", "high"):
        x = np.array([np.nan if v is None else v for v in mine[f"{side}_boundary_m"]])
        y = np.array([np.nan if v is None else v for v in ref[f"{side}_boundary_m"]])
        both = np.isfinite(x) & np.isfinite(y)
        out[f"{side}_max_abs_diff_m"] = float(np.max(np.abs(x - y)[both])) if both.any() else None
        out[f"{side}_band_presence_differs"] = int(np.sum(np.isfinite(x) != np.isfinite(y)))
    sys.stdout.write(f"  against {name}: coarse verdicts agree on {out['coarse_agree']} of {out['coarse_points']} "
                     f"(safe here / unsafe there {out['safe_here_unsafe_there']}, the reverse "
                     f"{out['unsafe_here_safe_there']}); boundary |diff| max low {out['low_max_abs_diff_m']} m, high "
                     f"{out['high_max_abs_diff_m']} m; band present in one only at {out['low_band_presence_differs']}"
                     f" speeds; knee there {ref['knee_speed_mps']}\n")  # fmt: skip
    return out


if __name__ == "__main__":
    main()

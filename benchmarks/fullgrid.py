"""Full-grid reference solve of the autorotation MDP (planner.md §4) at N = 8 and 10 nodes per dimension.

Modified policy iteration (one Bellman sweep, then up to 10 fixed-policy sweeps; repeat) from the start cost
(eq 29) to a relative change of a Bellman sweep <= 1e-5 or the iteration cap, with the default problem
(``Problem()``), the default control search (7 x 7, two 5 x 5 zooms) and a drift-cache budget large enough to
cache every search level. Reports wall time per Bellman sweep (the first, which fills the drift cache, and the
median of the others) and per fixed-policy sweep, the total time, peak traced memory (tracemalloc: numpy
buffers included) and the process's peak RSS, node and drift evaluations per second.

Run: python benchmarks/fullgrid.py [--sizes 8,10] [--max-iterations 40] [--vi]
(prints a table, shows progress on stderr, writes benchmarks/results/fullgrid.json)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from autorot.dp import (  # noqa: E402
    ControlSearch,
    Problem,
    Result,
    TensorGrid,
    solve_policy_iteration,
    solve_value_iteration,
)

TOL = 1e-5
POLICY_SWEEPS = 10
CACHE_BYTES = 12 * 2**30


def run(n: int, method: str, max_iterations: int) -> tuple[Result, dict]:
    problem = Problem()
    grid = TensorGrid.uniform(lower=problem.lower, upper=problem.upper, shape=(n,) * 6)
    bar = tqdm(total=0, desc=f"N={n} {method}", unit="node", file=sys.stderr, leave=False, dynamic_ncols=True)
    state = {"sweep": 0, "res": float("nan")}

    def progress(done: int, total: int) -> None:
        if bar.total != total:
            bar.reset(total=total)
        bar.n = done
        bar.set_postfix(sweep=state["sweep"] + 1, rel=f"{state['res']:.2e}", refresh=False)
        bar.refresh()

    def callback(rec) -> None:
        if rec.kind == "bellman":
            state["sweep"] += 1
            state["res"] = rec.rel_residual
            msg = (f"N={n} {method} Bellman sweep {state['sweep']}: rel change {rec.rel_residual:.3e} "
                   f"({rec.wall_time_s:.1f} s, {rec.drift_evaluations:,} drift evaluations)")  # fmt: skip
            tqdm.write(msg, file=sys.stderr)

    tracemalloc.start()
    tracemalloc.reset_peak()
    t0 = time.perf_counter()
    common = {"tol": TOL, "max_iterations": max_iterations, "cache_bytes": CACHE_BYTES, "callback": callback,
              "progress": progress}  # fmt: skip
    if method == "policy_iteration":
        res = solve_policy_iteration(problem, grid, policy_sweeps=POLICY_SWEEPS, **common)
    else:
        res = solve_value_iteration(problem, grid, **common)
    wall = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    bar.close()
    bell = [r for r in res.history if r.kind == "bellman"]
    pol = [r for r in res.history if r.kind == "policy"]
    t_bell = sum(r.wall_time_s for r in bell)
    row = {
        "n": n,
        "nodes": grid.size,
        "active_nodes": bell[0].node_evaluations,
        "method": method,
        "status": res.status.value,
        "bellman_sweeps": len(bell),
        "policy_sweeps": len(pol),
        "final_rel_change": res.residual,
        "first_bellman_sweep_s": bell[0].wall_time_s,
        "median_later_bellman_sweep_s": statistics.median(r.wall_time_s for r in bell[1:]) if len(bell) > 1 else None,
        "median_policy_sweep_s": statistics.median(r.wall_time_s for r in pol) if pol else None,
        "total_time_s": wall,
        "setup_time_s": wall - sum(r.wall_time_s for r in res.history),
        "bellman_node_evaluations": res.node_evaluations,
        "bellman_node_evaluations_per_s": res.node_evaluations / t_bell,
        "drift_evaluations": res.drift_evaluations,
        "drift_evaluations_per_s_in_first_sweep": bell[0].drift_evaluations / bell[0].wall_time_s,
        "peak_traced_memory_bytes": peak,
        "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "memory_held_bytes": res.memory.total_bytes,
        "drift_cache_bytes": res.memory.drift_cache_bytes,
        "cached_levels": list(res.memory.cached_levels),
        "value_median": float(np.median(res.values)),
    }
    return res, row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="8,10", help="comma-separated N (nodes per dimension)")
    ap.add_argument("--max-iterations", type=int, default=40, help="cap on Bellman sweeps")
    ap.add_argument("--vi", action="store_true", help="also run plain value iteration (slow: ~150 sweeps)")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    methods = ["policy_iteration"] + (["value_iteration"] if args.vi else [])
    rows = []
    for n in sizes:
        for method in methods:
            _, row = run(n, method, args.max_iterations if method == "policy_iteration" else 10 * args.max_iterations)
            rows.append(row)
    cols = [("n", "N", "{}"), ("method", "method", "{}"), ("status", "status", "{}"),
            ("bellman_sweeps", "Bellman", "{}"), ("policy_sweeps", "T_pi", "{}"),
            ("final_rel_change", "rel chg", "{:.1e}"), ("first_bellman_sweep_s", "1st sweep s", "{:.1f}"),
            ("median_later_bellman_sweep_s", "later s", "{:.2f}"), ("median_policy_sweep_s", "T_pi s", "{:.3f}"),
            ("total_time_s", "total s", "{:.0f}"), ("bellman_node_evaluations_per_s", "nodes/s", "{:,.0f}"),
            ("drift_evaluations_per_s_in_first_sweep", "drift/s", "{:,.0f}"),
            ("peak_traced_memory_bytes", "peak GB", "{}"), ("drift_cache_bytes", "cache GB", "{}")]  # fmt: skip
    fmt = []
    for key, _, f in cols:
        vals = []
        for r in rows:
            v = r[key]
            vals.append("-" if v is None else (f"{v / 1e9:.2f}" if key.endswith("bytes") else f.format(v)))
        fmt.append(vals)
    widths = [max(len(h), *(len(v) for v in col)) for (_, h, _), col in zip(cols, fmt, strict=True)]
    print("  ".join(h.rjust(w) for (_, h, _), w in zip(cols, widths, strict=True)))
    for i in range(len(rows)):
        print("  ".join(col[i].rjust(w) for col, w in zip(fmt, widths, strict=True)))
    out = Path(__file__).parent / "results" / "fullgrid.json"
    out.parent.mkdir(exist_ok=True)
    meta = {"tol": TOL, "policy_sweeps": POLICY_SWEEPS, "search": str(ControlSearch()), "problem": Problem().digest,
            "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "numba_threads": os.environ.get("NUMBA_NUM_THREADS")}  # fmt: skip
    out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()

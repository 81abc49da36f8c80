"""Measure the constants of autorot.dp._budget: bytes per node and node rates of the exact and FT solvers.

Each size runs in a fresh process (peak RSS is per process): the exact solver on the landing grid (one Bellman
sweep and its fixed-policy sweeps), FT-DP on a uniform grid. Peak resident memory above the process's after
imports and kernel loading, divided by the nodes (exact) or by the largest cross batch (FT), gives the per-node
bytes; the history's wall times give the node rates. Prints one JSON object.

The exact solver's node table (built at once, its transient peak the per-node bytes of a big grid) is measured
by tracemalloc at the sizes of ``--table``.

    python benchmarks/solve_budget.py                 # exact at landing N = 7, 8; FT at N = 8, 16, rank 10
    python benchmarks/solve_budget.py --exact 8 10 --ft 8 12 --table 10 13
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
from autorot.dp import Problem
from autorot.io import SolveSpec, solve_to_file
import tempfile, os
solver, n, r = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
p = Problem()
if solver == "exact":
    spec = SolveSpec(solver="exact", grid="landing", levels=(n,), r_max=r, iterations_per_level=1, policy_sweeps=2)
else:
    spec = SolveSpec(levels=(n,), r_max=r, iterations_per_level=2, policy_sweeps=1)
with tempfile.TemporaryDirectory() as d:  # warm the kernels on a tiny grid first (not counted)
    solve_to_file(p, os.path.join(d, "w.npz"), SolveSpec(levels=(3,), r_max=1, iterations_per_level=1))
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
with tempfile.TemporaryDirectory() as d:
    vf = solve_to_file(p, os.path.join(d, "v.npz"), spec)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
grid = spec.level_grid(p, n)
b = [h for h in vf.history if h.kind == "bellman"]
pol = [h for h in vf.history if h.kind == "policy"]
print(json.dumps({"solver": solver, "n": n, "r": r, "nodes": grid.size, "shape": grid.shape,
                  "peak_growth_bytes": peak - base,
                  "bellman_nodes": sum(h.bellman_nodes for h in b), "bellman_s": sum(h.wall_time_s for h in b),
                  "bellman_iterations": len(b),
                  "policy_nodes": sum(h.node_evaluations for h in pol), "policy_s": sum(h.wall_time_s for h in pol)}))
"""


TABLE = r"""
import json, sys, tracemalloc
import numpy as np
from autorot.dp import Problem
from autorot.dp.bellman import ControlSearch
from autorot.dp.fullgrid import _sl_grid
from autorot.io import EXACT_SPEC, problem_grid
p, n = Problem(), int(sys.argv[1])
g = problem_grid(p, n, EXACT_SPEC.z_power, "landing")
tracemalloc.start()
sg = _sl_grid(p, g, EXACT_SPEC.semi_lagrangian(), ControlSearch(), EXACT_SPEC.value_transform(), 4096)
setup_peak = tracemalloc.get_traced_memory()[1]
w = sg.store(p.initial_value(sg.points))
controls, new = np.full((g.size, 2), np.nan), np.empty_like(w)
resident = tracemalloc.get_traced_memory()[0]
print(json.dumps({"n": n, "nodes": g.size, "setup_peak_bytes_per_node": setup_peak / g.size,
                  "resident_bytes_per_node": resident / g.size}))
"""


def run_table(n: int) -> dict:
    out = subprocess.run([sys.executable, "-c", TABLE, str(n)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(solver: str, n: int, r: int) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, solver, str(n), str(r)], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--exact", type=int, nargs=2, default=(7, 8), metavar="N", help="two landing-grid sizes")
    ap.add_argument("--ft", type=int, nargs=2, default=(8, 16), metavar="N", help="two uniform FT grid sizes")
    ap.add_argument("--rank", type=int, default=10, help="FT rank cap (default 10)")
    ap.add_argument("--table", type=int, nargs="+", default=(10, 13), metavar="N",
                    help="landing-grid sizes of the node-table measurement (default 10 13)")
    args = ap.parse_args()
    tables = [run_table(n) for n in args.table]
    ex = [run("exact", n, 120) for n in args.exact]
    ft = [run("ft", n, args.rank) for n in args.ft]
    a, b = ex
    per_node = (b["peak_growth_bytes"] - a["peak_growth_bytes"]) / (b["nodes"] - a["nodes"])
    out = {
        "exact_node_tables": tables,
        "exact_runs": ex,
        "ft_runs": ft,
        "exact_bytes_per_node_slope": per_node,
        "exact_bellman_nodes_per_s": b["bellman_nodes"] / b["bellman_s"],
        "exact_policy_nodes_per_s": b["policy_nodes"] / max(b["policy_s"], 1e-9),
        "ft_bellman_nodes_per_s": ft[-1]["bellman_nodes"] / ft[-1]["bellman_s"],
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

"""The exact DP engine: compiled sweeps with kept steps against the numpy operators, on the same grid, in one run.

Times one Bellman sweep of each engine from the same stored values (by default the packaged value, on its own
573,300-node landing grid), the compiled engine's first sweep (every step integrated and kept) and a later one
(kept steps read), and a fixed-policy sweep of each, and prints the ratios and node evaluations per second; and
the compiled first sweep with every candidate integrated (``ControlSearch(reuse=False)``), what reusing the zoom
points on the previous level's grid saves.
With ``--solve`` it then runs the default ``autorot solve`` recipe (io.EXACT_SPEC) with the compiled engine,
reporting wall time and peak memory, and the numpy engine's time for the same sweeps (its Bellman and
fixed-policy sweeps timed above, times the solve's counts of each). The numpy sweep takes minutes at 573 k
nodes; ``--numpy-nodes`` times it on an evenly spaced subset of the nodes instead and scales the time to the
grid. The compiled kernels are run once on a 3-level grid first, so that no timed sweep includes their compile.

    python benchmarks/engine.py                       # sweeps, side by side
    python benchmarks/engine.py --levels 13 --solve   # and the full default solve

Writes benchmarks/results/engine.json.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np

import autorot
from autorot.dp import Problem
from autorot.dp._engine import CompiledSLGrid
from autorot.dp.fullgrid import _sl_bellman_sweep, _sl_grid, _sl_policy_sweep
from autorot.io import EXACT_SPEC, load_value, problem_grid, write_text_atomic


def _peak_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6


def _initial_stored(problem, grid, transform) -> np.ndarray:
    """The problem's initial value at every node of ``grid`` (C order), as the iteration stores it."""
    nodes = np.stack(np.unravel_index(np.arange(grid.size), grid.shape), axis=1)
    return transform.forward(problem.initial_value(grid.points(nodes)))


def _compile(problem, spec, scheme, transform) -> None:
    """Both compiled sweeps once on a 3-level landing grid, so that no timed sweep includes numba's compile (or
    its load from the on-disk cache)."""
    small = problem_grid(problem, 3, spec.z_power, spec.grid)
    eng = CompiledSLGrid(problem, small, scheme, spec.settings().search, transform, precision="double")
    stored = _initial_stored(problem, small, transform)
    eng.bellman(stored, incumbent=True)
    eng.policy(stored)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=int, default=13, help="heights of the landing grid (default 13: 573,300 nodes)")
    ap.add_argument("--numpy-nodes", type=int, default=0, help="time the numpy sweep on this many nodes (0: all)")
    ap.add_argument("--solve", action="store_true", help="also run the default solve with the compiled engine")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "engine.json"))
    args = ap.parse_args()
    problem = Problem()
    spec = EXACT_SPEC
    grid = problem_grid(problem, args.levels, spec.z_power, spec.grid)
    scheme, transform = spec.semi_lagrangian(), spec.value_transform()
    packaged = Path(autorot.__file__).parent / "data" / "value-s58.npz"
    vf = load_value(packaged, problem)
    if vf.value.grid == grid:
        stored = vf.value.to_full().reshape(-1)
        start = "the packaged value"
    else:
        stored = _initial_stored(problem, grid, transform)
        start = "the initial value"
    out: dict = {"grid_shape": list(grid.shape), "nodes": grid.size, "start": start, "threads": numba.get_num_threads()}
    print(f"grid {grid.shape} = {grid.size:,} nodes, from {start}, numba threads {out['threads']}", file=sys.stderr)

    # numpy: one Bellman sweep (incumbent: none, as a first sweep) and one fixed-policy sweep
    sg = _sl_grid(problem, grid, scheme, spec.settings().search, transform, 4096)
    rows = np.arange(grid.size)
    if args.numpy_nodes and args.numpy_nodes < grid.size:
        rows = np.linspace(0, grid.size - 1, args.numpy_nodes).astype(np.int64)
        sg.points = sg.points[rows]
    controls = np.full((rows.size, 2), np.nan)
    full_read = sg.reader(stored)  # the value is read on the whole grid, whatever nodes are swept
    sg.reader = lambda _w: full_read  # type: ignore[method-assign]
    t = time.perf_counter()
    numpy_new, _ = _sl_bellman_sweep(sg, np.zeros(rows.size), controls, True, None)
    numpy_bellman = (time.perf_counter() - t) * grid.size / rows.size
    t = time.perf_counter()
    _sl_policy_sweep(sg, np.zeros(rows.size), controls)
    numpy_policy = (time.perf_counter() - t) * grid.size / rows.size
    print(f"numpy: Bellman sweep {numpy_bellman:.1f} s, policy sweep {numpy_policy:.2f} s "
          f"(timed on {rows.size:,} nodes)", file=sys.stderr)  # fmt: skip

    _compile(problem, spec, scheme, transform)
    # the first sweep integrating every candidate (ControlSearch.reuse off): what reusing the zoom points on the
    # previous level's grid saves
    every = CompiledSLGrid(problem, grid, scheme, replace(spec.settings().search, reuse=False), transform,
                           precision="double")  # fmt: skip
    t = time.perf_counter()
    _, _, drifts_every = every.bellman(stored, incumbent=True)
    first_every = time.perf_counter() - t
    del every
    print(f"compiled, every candidate integrated: first Bellman sweep {first_every:.1f} s, {drifts_every:,} drift "
          "evaluations", file=sys.stderr)  # fmt: skip
    t = time.perf_counter()
    eng = CompiledSLGrid(problem, grid, scheme, spec.settings().search, transform, precision="double")
    setup = time.perf_counter() - t
    sweeps = []
    for k in range(3):
        t = time.perf_counter()
        new, _, drifts = eng.bellman(stored, incumbent=True)
        sweeps.append({"wall_time_s": time.perf_counter() - t, "drift_evaluations": drifts})
        print(f"compiled: Bellman sweep {k + 1}: {sweeps[-1]['wall_time_s']:.1f} s, {drifts:,} drift evaluations",
              file=sys.stderr)  # fmt: skip
        if k == 0:  # no incumbent yet in either engine: the same operator at the nodes numpy swept
            max_diff = float(np.max(np.abs(new[rows] - numpy_new)))
    t = time.perf_counter()
    eng.policy(stored)
    policy = time.perf_counter() - t
    active = eng.active.size
    out.update({
        "numpy_bellman_sweep_s": numpy_bellman, "numpy_policy_sweep_s": numpy_policy,
        "compiled_setup_s": setup, "compiled_bellman_sweeps": sweeps, "compiled_policy_sweep_s": policy,
        "kept_levels": list(eng.kept_levels), "kept_bytes": eng.nbytes,
        "compiled_first_sweep_every_candidate_s": first_every, "drift_evaluations_every_candidate": drifts_every,
        "reuse_speedup_first_sweep": first_every / sweeps[0]["wall_time_s"],
        "speedup_first_bellman_sweep": numpy_bellman / sweeps[0]["wall_time_s"],
        "speedup_later_bellman_sweep": numpy_bellman / sweeps[-1]["wall_time_s"],
        "speedup_policy_sweep": numpy_policy / policy,
        "numpy_node_evaluations_per_s": active / numpy_bellman,
        "compiled_node_evaluations_per_s_first": active / sweeps[0]["wall_time_s"],
        "compiled_node_evaluations_per_s_later": active / sweeps[-1]["wall_time_s"],
        "first_sweep_max_abs_difference_to_numpy": max_diff,
    })  # fmt: skip
    if args.solve:
        from autorot.dp.exact import solve_exact

        t = time.perf_counter()
        res = solve_exact(problem, grid, settings=spec.settings(), tol=spec.tol,
                          max_iterations=spec.iterations_per_level, policy_sweeps=spec.policy_sweeps)  # fmt: skip
        wall = time.perf_counter() - t
        bellman = sum(h.kind == "bellman" for h in res.history)
        policy_sweeps = sum(h.kind == "policy" for h in res.history)
        # the numpy engine's solve of the same sweeps, from its sweeps timed above in this run
        numpy_solve = bellman * numpy_bellman + policy_sweeps * numpy_policy
        out.update({"solve_wall_time_s": wall, "solve_status": res.status.name.lower(),
                    "solve_bellman_sweeps": bellman, "solve_policy_sweeps": policy_sweeps,
                    "solve_last_rel_change": [h.rel_residual for h in res.history if h.kind == "bellman"][-1],
                    "numpy_solve_estimate_s": numpy_solve, "solve_over_numpy_solve": wall / numpy_solve,
                    })  # fmt: skip
    out["peak_memory_gb"] = _peak_gb()
    for k, v in out.items():
        if k != "compiled_bellman_sweeps":
            print(f"{k:40s} {v}")
    write_text_atomic(args.out, json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()

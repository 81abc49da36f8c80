"""FT-DP against the full-grid oracle on the autorotation problem (same scheme, same operators, same search).

    python benchmarks/ft_vs_fullgrid.py [--scheme semi_lagrangian] [--n 8] [--max-rank 10] [--iterations 60]

``--scheme semi_lagrangian`` (default, the shipped discretisation): FT-DP with ``SolveSpec()``'s settings (log
transform, incremental, z_power 2, policy iteration with 4 fixed-policy sweeps, tol 1e-3, 60 sweeps) against the
full-grid semi-Lagrangian solve with the same scheme, transform and control search
(:func:`autorot.dp.fullgrid.solve_sl_policy_iteration`, converged further: ``--oracle-tol``). One table:
relative L2 difference of the value functions (of v and of the stored log(1 + v/100)), greedy-control
agreement at a random sample of nodes, memory and time ratios, and the touchdowns of the eight planning cases
planned with each value function (greedy semi-Lagrangian control, the numpy path for both). Writes
benchmarks/results/ft_vs_fullgrid.json. A progress line per sweep goes to stderr.

``--scheme mca``: the earlier comparison on the Markov chain approximation (uniform grid, r_max 15), written
to benchmarks/results/ft_vs_fullgrid-mca.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from dataclasses import asdict
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from autorot.dp import greedy_controls, solve_policy_iteration  # noqa: E402
from autorot.dp.ftsolve import FTIteration, FTSettings, solve_ft  # noqa: E402
from autorot.dp.fullgrid import IterationRecord, Result, interpolate, solve_sl_policy_iteration  # noqa: E402
from autorot.dp.semilag import sl_bellman  # noqa: E402
from autorot.dp.transform import TransformedValue  # noqa: E402
from autorot.ft import FunctionTrain  # noqa: E402
from autorot.io import SolveSpec, problem_grid, write_text_atomic  # noqa: E402
from autorot.planning.cases import CASES, case_state  # noqa: E402
from autorot.planning.planner import plan  # noqa: E402
from autorot.planning.policy import ValuePolicy  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from problem_options import add_problem_option, problem_from  # noqa: E402

RESULTS = Path(__file__).parent / "results"
SAMPLE_NODES = 500
RANKS_FOR_BOUNDS = [5, 10, 15, 20, 30, 40, 50, 70, 100]
TARGET_DIFFERENCE = 1e-3  # issue 3: FT-DP within 1e-3 of the oracle with >= 100x less memory


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def oracle_progress(rec: IterationRecord) -> None:
    log(f"oracle sweep {rec.iteration:3d} {rec.kind:7s} rel change {rec.rel_residual:.3e} "
        f"{rec.wall_time_s:7.1f} s  drifts {rec.drift_evaluations}")  # fmt: skip


def ft_progress(rec: FTIteration, _value: object) -> None:
    log(f"FT     sweep {rec.iteration:3d} {rec.kind:7s} rel change {rec.rel_residual:.3e} "
        f"{rec.wall_time_s:7.1f} s  ranks {max(rec.ranks)}  nodes {rec.node_evaluations}")  # fmt: skip


# ----------------------------------------------------------------------------------------------------------
# semi-Lagrangian
# ----------------------------------------------------------------------------------------------------------
class GridValue:
    """The oracle's value function as :class:`ValuePolicy` reads one: ``.grid`` and ``.evaluate(points)``,
    the interpolated stored array read through the transform (what the oracle's iteration used)."""

    def __init__(self, res: Result) -> None:
        self.grid, self.table, self.transform = res.grid, res.stored, res.transform

    def evaluate(self, points: np.ndarray) -> np.ndarray:
        w = interpolate(self.grid, self.table, points)
        return w if self.transform is None else self.transform.inverse(w)


def rel_l2(a: np.ndarray, ref: np.ndarray) -> float | None:
    return float(np.linalg.norm(a - ref) / np.linalg.norm(ref)) if ref.size else None


def control_agreement(problem, grid, oracle, ft_value, scheme, search, seed: int = 0) -> dict:
    """Greedy controls of both value functions at random non-ground nodes, in DP units (the same code)."""
    rng = np.random.default_rng(seed)
    idx = np.stack([rng.integers(0, n - 1 if i == 0 else n, SAMPLE_NODES) for i, n in enumerate(grid.shape)], 1)
    x = grid.points(idx)
    _, u_or, _ = sl_bellman(problem, x, oracle.evaluate, scheme=scheme, search=search)
    _, u_ft, _ = sl_bellman(problem, x, ft_value.evaluate, scheme=scheme, search=search)
    cell = (np.asarray(problem.control_upper) - np.asarray(problem.control_lower)) / (search.coarse - 1)
    diff = np.abs(u_ft - u_or)
    return {
        "sample_nodes": SAMPLE_NODES,
        "control_cell": cell.tolist(),
        "within_one_cell": float(np.mean(np.all(diff <= cell, axis=1))),
        "median_abs_difference": np.median(diff, axis=0).tolist(),
        "median_abs_difference_in_cells": (np.median(diff, axis=0) / cell).tolist(),
    }


def touchdowns(problem, value, scheme, search) -> dict:
    policy = ValuePolicy(problem, value, scheme=scheme, search=search, compiled=False)
    out = {}
    for name in CASES:
        res = plan(case_state(name, problem.model.vehicle), problem, policy)
        tr, td = res.trajectory, res.touchdown()
        end = {
            "termination": tr.termination.name.lower(),
            "message": tr.message,
            "t_end_s": float(tr.t[-1]),
            "z_end_m": float(tr.x[-1, 0]),
            "vx_end_mps": float(tr.x[-1, 1]),
            "vz_end_mps": float(tr.x[-1, 2]),
        }
        out[name] = {"safe": bool(res.landed_safely), "cost": float(res.cost), **end, **(td or {})}
    return out


def unfolding_tails(a: np.ndarray) -> list[np.ndarray]:
    """Each of the d - 1 unfoldings of ``a``: the relative Frobenius error of its best rank-r matrix, r = 0, 1, ..."""
    tails = []
    norm2 = float(np.sum(a * a))
    for k in range(1, a.ndim):
        s = np.linalg.svd(a.reshape(math.prod(a.shape[:k]), -1), compute_uv=False)
        tail2 = np.concatenate([np.cumsum((s * s)[::-1])[::-1], [0.0]])
        tails.append(np.sqrt(np.maximum(tail2, 0.0) / norm2))
    return tails


def smallest_train(tails: list[np.ndarray], shape: tuple[int, ...], tol: float, full_bytes: int) -> dict:
    """The least any tensor train of ``shape`` within ``tol`` (relative Frobenius) of the array whose
    :func:`unfolding_tails` are ``tails`` must hold: each bond's rank at least the smallest rank whose unfolding
    tail is <= tol (a necessary condition, bond by bond), hence at least sum_k r_{k-1} n_k r_k numbers; with the
    memory ratio that leaves against ``full_bytes`` at most."""
    bonds = [int(np.argmax(t <= tol)) for t in tails]
    r = [1, *bonds, 1]
    numbers = sum(r[k] * shape[k] * r[k + 1] for k in range(len(shape)))
    return {"tol": tol, "min_bond_ranks": bonds, "min_numbers": numbers, "min_bytes": 8 * numbers,
            "max_memory_ratio": full_bytes / (8 * numbers)}  # fmt: skip


def rank_bounds(grid, a: np.ndarray, tails: list[np.ndarray], ranks: list[int], full_bytes: int) -> list[dict]:
    """What any tensor train of ranks <= r can do for the oracle's array ``a`` (its :func:`unfolding_tails`).

    ``lower``: the largest relative error of the best rank-r matrix of any unfolding, a lower bound on every
    train's error (its unfoldings have rank <= r). ``tt_svd``: the error of one train that reaches it within
    sqrt(d - 1) (Oseledets 2011, Thm 2.2), with its size and the memory ratio against the oracle's arrays.
    """
    rows = []
    for r in ranks:
        lower = max(float(t[min(r, t.size - 1)]) for t in tails)
        tt = FunctionTrain.from_full(grid, a, tol=1e-15, r_max=r)
        err = float(np.linalg.norm(tt.to_full() - a) / np.linalg.norm(a))
        rows.append({"rank": r, "lower_bound": lower, "tt_svd_error": err, "tt_svd_bytes": tt.nbytes,
                     "memory_ratio": full_bytes / tt.nbytes, "ranks": list(tt.ranks)})  # fmt: skip
    return rows


def history_rows(history) -> list[dict]:
    keep = ("iteration", "kind", "rel_residual", "wall_time_s", "drift_evaluations", "node_evaluations", "ranks")
    return [{k: v for k, v in asdict(h).items() if k in keep} for h in history]


def run_sl(args: argparse.Namespace) -> None:
    spec = SolveSpec(r_max=args.max_rank if args.max_rank is not None else SolveSpec().r_max)
    settings = spec.settings()
    scheme, transform, search = settings.scheme, settings.transform, settings.search
    problem = args.problem_built
    grid = problem_grid(problem, args.n, spec.z_power)
    iterations = args.iterations if args.iterations is not None else spec.iterations_per_level
    ft_tol = args.tol if args.tol is not None else spec.tol
    log(f"N = {args.n}: {grid.size} nodes; scheme {scheme}; transform {transform}; search {search}")
    t0 = time.perf_counter()
    full = solve_sl_policy_iteration(problem, grid, scheme, search=search, transform=transform, tol=args.oracle_tol,
                                     max_iterations=args.oracle_iterations, policy_sweeps=args.oracle_policy_sweeps,
                                     callback=oracle_progress)  # fmt: skip
    t_full = time.perf_counter() - t0
    log(f"oracle: {full.status.value} in {t_full:.0f} s")
    t0 = time.perf_counter()
    ft = solve_ft(problem, grid, method=spec.method, tol=ft_tol, max_iterations=iterations, settings=settings,
                  callback=ft_progress)  # fmt: skip
    t_ft = time.perf_counter() - t0
    log(f"FT: {ft.status.name.lower()} in {t_ft:.0f} s")
    w_ft = ft.value.to_full()
    v_ft = transform.inverse(w_ft)
    ft_value = TransformedValue(ft.value, transform)
    oracle = GridValue(full)
    landable = full.values <= args.landable
    agree = control_agreement(problem, grid, oracle, ft_value, scheme, search)
    log("planning the cases ...")
    td_or = touchdowns(problem, oracle, scheme, search)
    td_ft = touchdowns(problem, ft_value, scheme, search)
    mem_full = full.memory.total_bytes
    tails = unfolding_tails(full.stored)  # the SVDs of its 5 unfoldings, once
    bounds = rank_bounds(grid, full.stored, tails, RANKS_FOR_BOUNDS, mem_full)
    within = smallest_train(tails, full.stored.shape, TARGET_DIFFERENCE, mem_full)
    rows = {
        "scheme": "semi_lagrangian", "n": args.n, "nodes": grid.size, "max_rank": spec.r_max,
        "ft_status": ft.status.name.lower(), "ft_sweeps": len(ft.history), "ft_final_ranks": list(ft.value.ranks),
        "ft_last_bellman_rel_change": [h.rel_residual for h in ft.history if h.kind == "bellman"][-1],
        "full_status": full.status.value, "full_bellman_sweeps": full.bellman_sweeps,
        "full_policy_sweeps": full.policy_sweeps, "full_last_rel_change": full.residual,
        "full_error_estimate": full.error_estimate,
        "rel_l2_difference_v": rel_l2(v_ft, full.values),
        "rel_l2_difference_stored": rel_l2(w_ft, full.stored),
        "rel_l2_difference_v_landable": rel_l2(v_ft[landable], full.values[landable]),
        "landable_threshold": args.landable, "landable_fraction": float(np.mean(landable)),
        "median_rel_abs_difference_v": float(np.median(np.abs(v_ft - full.values) / np.maximum(full.values, 1.0))),
        "greedy_within_one_control_cell": agree["within_one_cell"],
        "greedy_median_abs_difference": agree["median_abs_difference"],
        "memory_full_bytes": mem_full, "memory_ft_value_bytes": ft.value.nbytes,
        "memory_ratio_full_over_ft": mem_full / ft.value.nbytes,
        "time_full_s": t_full, "time_ft_s": t_ft, "time_ratio_full_over_ft": t_full / t_ft,
        "full_bellman_sweep_s": float(np.median([r.wall_time_s for r in full.history if r.kind == "bellman"])),
        "safe_landings_full": sum(t["safe"] for t in td_or.values()),
        "safe_landings_ft": sum(t["safe"] for t in td_ft.values()),
    }  # fmt: skip
    for k, v in rows.items():
        print(f"{k:34s} {v}")
    print(f"\n{'case':5s} | {'oracle v_z   v_x  theta  safe':31s} | {'FT-DP  v_z   v_x  theta  safe':31s}")
    for name in CASES:
        cells = []
        for td in (td_or[name], td_ft[name]):
            if td.get("vz_mps") is None:
                cells.append(f"  {td['termination']} at {td['t_end_s']:.1f} s, z {td['z_end_m']:.0f} m"[:31].ljust(31))
            else:
                cells.append(f"{td['vz_mps']:10.2f} {td['vx_mps']:5.2f} {td['theta_deg']:6.1f}  "
                             f"{'yes' if td['safe'] else 'no':8s}")  # fmt: skip
        print(f"{name:5s} | {cells[0]} | {cells[1]}")
    print("\nany train of the oracle's stored value: rank, lower bound on the error, TT-SVD error, memory ratio")
    for b in bounds:
        print(f"{b['rank']:4d}  {b['lower_bound']:.2e}  {b['tt_svd_error']:.2e}  {b['memory_ratio']:8.0f}x")
    print(f"any train within {within['tol']:g}: bond ranks >= {within['min_bond_ranks']}, >= {within['min_bytes']} "
          f"bytes, memory ratio <= {within['max_memory_ratio']:.1f}x")  # fmt: skip
    out = {
        "meta": {"command": " ".join(sys.argv), "spec": asdict(spec), "scheme": asdict(scheme),
                 "transform": asdict(transform), "search": repr(search), "oracle_tol": args.oracle_tol,
                 "oracle_policy_sweeps": args.oracle_policy_sweeps, "oracle_max_bellman": args.oracle_iterations,
                 "ft_tol": ft_tol, "ft_max_sweeps": iterations, "problem": problem.digest,
                 "machine": platform.machine(), "cpus": os.cpu_count()},
        "rows": rows,
        "control_agreement": agree,
        "memory_full": asdict(full.memory),
        "touchdowns": {"full": td_or, "ft": td_ft},
        "rank_bounds_stored": bounds,
        "smallest_train_within_target": within,
        "history": {"full": history_rows(full.history), "ft": history_rows(ft.history)},
    }  # fmt: skip
    if args.save_oracle:
        np.savez_compressed(args.save_oracle, stored=full.stored, values=full.values, controls=full.controls,
                            ft_stored=w_ft)  # fmt: skip
    write_text_atomic(args.out or RESULTS / "ft_vs_fullgrid.json", json.dumps(out, indent=1, default=_json) + "\n")


def _json(x: object) -> object:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    raise TypeError(type(x))


# ----------------------------------------------------------------------------------------------------------
# Markov chain approximation (the earlier comparison)
# ----------------------------------------------------------------------------------------------------------
def run_mca(args: argparse.Namespace) -> None:
    max_rank = args.max_rank if args.max_rank is not None else 15
    tol = args.tol if args.tol is not None else 1e-5
    problem = args.problem_built
    grid = problem_grid(problem, args.n)
    t0 = time.perf_counter()
    full = solve_policy_iteration(problem, grid, tol=tol, max_iterations=30, callback=oracle_progress)
    t_full = time.perf_counter() - t0
    t0 = time.perf_counter()
    ft = solve_ft(problem, grid, tol=tol, max_iterations=args.iterations or 60, settings=FTSettings(r_max=max_rank),
                  callback=ft_progress)  # fmt: skip
    t_ft = time.perf_counter() - t0
    v_ft = ft.value.to_full()
    diff = float(np.linalg.norm(v_ft - full.values) / np.linalg.norm(full.values))
    rng = np.random.default_rng(0)
    idx = np.stack([rng.integers(0, args.n - 1, 500) for _ in range(6)], axis=1)  # not on the ground face
    u_ft = greedy_controls(problem, grid, idx, ft.value.evaluate_indices)
    u_full = full.controls.reshape(-1, 2)[np.ravel_multi_index(tuple(idx.T), grid.shape)]
    span = np.asarray(problem.control_upper) - np.asarray(problem.control_lower)
    agree = float(np.mean(np.all(np.abs(u_ft - u_full) <= 0.05 * span, axis=1)))
    mem_full = full.memory.values_bytes + full.memory.drift_cache_bytes + full.memory.geometry_bytes
    rows = {
        "n": args.n, "max_rank": max_rank, "ft_status": ft.status.name.lower(),
        "ft_sweeps": len(ft.history), "full_status": full.status.value,
        "relative_l2_difference": diff, "greedy_control_agreement_5pct": agree,
        "memory_full_bytes": mem_full, "memory_ft_value_bytes": ft.value.nbytes,
        "memory_ratio_full_over_ft": mem_full / ft.value.nbytes,
        "time_full_s": t_full, "time_ft_s": t_ft, "time_ratio_full_over_ft": t_full / t_ft,
    }  # fmt: skip
    for k, v in rows.items():
        print(f"{k:32s} {v}")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "ft_vs_fullgrid-mca.json").write_text(json.dumps(rows, indent=1) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scheme", choices=("semi_lagrangian", "mca"), default="semi_lagrangian")
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--max-rank", type=int, default=None, help="FT rank cap (default SolveSpec's 10; mca: 15)")
    ap.add_argument("--iterations", type=int, default=None, help="FT sweeps, Bellman + fixed-policy (default 60)")
    ap.add_argument("--tol", type=float, default=None, help="FT tol (default SolveSpec's 1e-3; mca: 1e-5)")
    ap.add_argument("--oracle-tol", type=float, default=1e-4, help="full-grid SL tol (relative change)")
    ap.add_argument("--oracle-iterations", type=int, default=12, help="full-grid SL Bellman sweeps at most")
    ap.add_argument("--oracle-policy-sweeps", type=int, default=20, help="full-grid SL fixed-policy sweeps")
    ap.add_argument("--landable", type=float, default=1000.0, help="v threshold of the 'landable' node subset")
    ap.add_argument("--save-oracle", help="write the oracle's and FT's nodal arrays to this .npz")
    ap.add_argument("--out", help="semi-Lagrangian results JSON (default benchmarks/results/ft_vs_fullgrid.json)")
    add_problem_option(ap)
    args = ap.parse_args()
    args.problem_built = problem_from(ap, args)
    (run_sl if args.scheme == "semi_lagrangian" else run_mca)(args)


if __name__ == "__main__":
    main()

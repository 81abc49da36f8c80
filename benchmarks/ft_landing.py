"""FT-DP iterations on the landing grid against its exact solution, per method in one run.

    python benchmarks/ft_landing.py [--n 13] [--methods plain,residual,residual-soft] [--rank 30]
                                    [--iterations 30] [--states 200] [--out FILE]

The oracle: at ``--n 13`` the packaged value (``src/autorot/data/value-s58.npz``, the exact solution of the
573,300-node landing grid compressed to rank 120); at other ``--n`` the exact solve of that landing grid
(:func:`autorot.dp.exact.solve_exact`, uncompressed). Methods (FT-DP with ``SolveSpec()``'s settings: log
transform, incremental update, modified policy iteration with 4 fixed-policy sweeps, at rank ``--rank``):

* ``plain``: FT-DP as shipped (the train holds the whole stored function);
* ``residual``: the train holds the correction to a coarse exact base (:mod:`autorot.dp.ftresidual`: the exact
  solve of a nested grid of at most 1/8 of the nodes, read by interpolation);
* ``residual-soft``: the residual route with the mellowmax Bellman operator (:mod:`autorot.dp.softmin`) at the
  annealed temperatures ``--softmin``;
* ``soft``: the mellowmax operator without a base;
* ``api``: approximate policy iteration, each policy's value one least-squares fit of its fixed-policy
  Bellman equation in the train's cores (:mod:`autorot.dp.ftpolicy`), from the greedy policy of the coarse
  exact base (the residual routes' base) and its rank-``--rank`` rounding; ``--iterations`` policy
  iterations on ``--samples`` random nodes, ``--als-sweeps`` sweeps per fit, the fit's equations
  ``--objective`` (the projected Bellman equation, or least squares of the Bellman residual), the train
  holding the stored log transform or v (``--fit-space``);
* ``plain-from-oracle`` (a diagnostic, not a solver: it starts from the oracle's array): plain FT-DP started at
  the oracle's rank-``--rank`` TT-SVD, the best start its rank allows; its history shows how far the iteration
  walks from there.

Per method: each sweep's distance to the oracle at 20,000 fixed random nodes (in the history), the relative L2
distance to the oracle (stored log transform and v, over every node), the TT-SVD
distance of the oracle at the train's rank and at the rank of base + train, greedy plans (no repair) of the 8
paper starts, the greedy envelope of ``--states`` seeded states (benchmarks/envelope.py's), sweeps, time, the
process's peak memory; the same landings for the oracle; with a residual method (or ``--base-only``) the base's
distance and the TT-SVD errors of the exact value and of the exact correction ``oracle - base`` at ranks 10-40.
Writes benchmarks/results/ft_landing[-n{N}].json (``--base-only``: ft_landing-base[-n{N}].json).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from autorot.dp import Problem  # noqa: E402
from autorot.dp.exact import full_ranks, solve_exact  # noqa: E402
from autorot.dp.ftpolicy import APIIteration, APISettings, solve_api  # noqa: E402
from autorot.dp.ftresidual import coarse_base, nested_grid  # noqa: E402
from autorot.dp.ftsolve import FTIteration, solve_ft  # noqa: E402
from autorot.dp.transform import TransformedValue, ValueTransform  # noqa: E402
from autorot.ft import FunctionTrain  # noqa: E402
from autorot.io import EXACT_SPEC, PACKAGED_VALUE, SolveSpec, _landing_breakpoints, load_value, write_text_atomic  # noqa: E402, I001
from autorot.planning.cases import CASES, case_state  # noqa: E402
from autorot.planning.planner import plan  # noqa: E402
from autorot.planning.policy import ValuePolicy  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from envelope import envelope_states  # noqa: E402  (the same seeded envelope)
from problem_options import add_problem_option, problem_from  # noqa: E402

RESULTS = Path(__file__).parent / "results"
METHODS = ("plain", "residual", "residual-soft", "soft", "api", "plain-from-oracle")
# coarse nested grids of at most 1/8 of the landing grid's nodes (every landing limit kept)
COARSE_SHAPES = {13: (9, 7, 7, 6, 5, 5), 9: (6, 5, 4, 4, 5, 3)}
FORMAT_RANKS = (10, 20, 30, 40)
PROBE_NODES = 20_000  # fixed random nodes at which each sweep's iterate is compared with the oracle


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def landing_keep(problem: Problem) -> dict[int, list[float]]:
    """The landing grid's breakpoints in DP coordinates (what a nested coarse grid keeps)."""
    scale = problem.normalize(np.ones(6))
    return {k: [b * scale[k] for b in pts] for k, pts in _landing_breakpoints(problem).items()}


def oracle_stored(problem: Problem, grid, n: int, exact: Path = PACKAGED_VALUE) -> tuple[np.ndarray, dict]:
    """The exact stored function on the landing grid at ``n``: the value file ``exact`` (default the packaged
    one, ``problem``'s) at 13, else a solve."""
    if n == 13:
        vf = load_value(exact, problem)
        if vf.value.grid != grid:
            raise SystemExit(f"{exact}: not on the landing grid at N = 13")
        return vf.value.to_full(), {"source": str(Path(exact).name), "ranks": list(vf.value.ranks)}
    settings = dataclasses.replace(EXACT_SPEC.settings(), r_max=max(full_ranks(grid.shape)))
    t0 = time.perf_counter()
    res = solve_exact(problem, grid, settings=settings, tol=EXACT_SPEC.tol,
                      max_iterations=EXACT_SPEC.iterations_per_level, policy_sweeps=EXACT_SPEC.policy_sweeps,
                      cache_bytes=2**30)  # fmt: skip
    return res.value.to_full(), {"source": "solve_exact", "status": res.status.name.lower(),
                                 "time_s": time.perf_counter() - t0}  # fmt: skip


def greedy_landings(problem: Problem, policy: ValuePolicy, states: np.ndarray, label: str) -> dict:
    veh = problem.model.vehicle
    starts = {}
    for name in CASES:
        r = plan(case_state(name, veh), problem, policy, repair_with=None)
        starts[name] = {"safe": bool(r.landed_safely), "touchdown": r.to_dict()["touchdown"]}
    safe = 0
    for x0 in tqdm(states, desc=f"envelope {label}", unit="state", file=sys.stderr, disable=not len(states)):
        safe += plan(x0, problem, policy, repair_with=None).landed_safely
    return {"starts_greedy_safe": sum(s["safe"] for s in starts.values()), "starts": starts,
            "envelope_greedy_safe_fraction": safe / len(states) if len(states) else None}  # fmt: skip


def tt_svd_error(grid, a: np.ndarray, rank: int) -> float:
    tt = FunctionTrain.from_full(grid, a, tol=1e-15, r_max=rank)
    return float(np.linalg.norm(tt.to_full() - a) / np.linalg.norm(a))


def probe_nodes(grid, oracle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The fixed random nodes at which each iterate is compared with the oracle, and the oracle there."""
    rng = np.random.default_rng(7)
    probe = np.stack([rng.integers(0, n, PROBE_NODES) for n in grid.shape], axis=1)
    return probe, oracle[tuple(probe.T)]


def run_method(method: str, args, problem, grid, spec, base_info, oracle, states) -> dict:
    settings = spec.settings()
    temps = tuple(float(t) for t in args.softmin.split(",")) if method.endswith("soft") else ()
    settings = dataclasses.replace(settings, base=base_info["base"] if method.startswith("residual") else None,
                                   softmin=temps)  # fmt: skip
    bar = tqdm(total=args.iterations, desc=method, unit="sweep", file=sys.stderr)
    probe, w_probe = probe_nodes(grid, oracle)
    distances = []

    def progress(rec: FTIteration, value: FunctionTrain) -> None:
        distances.append(float(np.linalg.norm(value.evaluate_indices(probe) - w_probe) / np.linalg.norm(w_probe)))
        bar.update(1)
        bar.set_postfix_str(f"{rec.kind} change {rec.rel_residual:.2e} to oracle {distances[-1]:.2e} "
                            f"{rec.wall_time_s:.0f} s")  # fmt: skip

    start = FunctionTrain.from_full(grid, oracle, tol=1e-15, r_max=args.rank) if method.endswith("oracle") else None
    t0 = time.perf_counter()
    res = solve_ft(problem, grid, method=spec.method, tol=spec.tol, max_iterations=args.iterations,
                   settings=settings, initial=start, callback=progress)  # fmt: skip
    t_solve = time.perf_counter() - t0
    bar.close()
    if method.startswith("residual"):
        t_solve_total = t_solve + base_info["time_s"]
    else:
        t_solve_total = t_solve
    row = {
        "method": method, "rank": args.rank, "softmin": list(temps), "status": res.status.name.lower(),
        "sweeps": len(res.history), "bellman_sweeps": sum(h.kind == "bellman" for h in res.history),
        "last_bellman_rel_change": [h.rel_residual for h in res.history if h.kind == "bellman"][-1],
        "last_holdout_residual": res.history[-1].holdout_residual,
        "time_solve_s": t_solve, "time_with_base_s": t_solve_total,
        "node_evaluations": sum(h.node_evaluations for h in res.history),
        "history": [{"kind": h.kind, "rel_change": h.rel_residual, "holdout": h.holdout_residual,
                     "to_oracle_at_probe_nodes": d, "ranks": list(h.ranks), "s": h.wall_time_s,
                     "nodes": h.node_evaluations} for h, d in zip(res.history, distances, strict=True)],
    }  # fmt: skip
    return row | measured(method, args, problem, grid, res.value, settings.transform, settings.scheme, oracle,
                          states, f"{row['sweeps']} sweeps in {t_solve:.0f} s")  # fmt: skip


def measured(method, args, problem, grid, value: FunctionTrain, transform, scheme, oracle, states, how: str) -> dict:
    """The distances of a method's stored train to the oracle, the best train's at its rank, and its greedy
    landings."""
    stored = SolveSpec().value_transform()  # what the oracle holds
    w = value.to_full()  # evaluation only: the solve never held an array of the grid's size
    if transform != stored:  # a train of v (api --fit-space value): compared through the oracle's transform
        w = stored.forward(transform.inverse(w))
    v, v_or = stored.inverse(w), stored.inverse(oracle)
    row = {
        "rel_l2_stored": float(np.linalg.norm(w - oracle) / np.linalg.norm(oracle)),
        "rel_l2_v": float(np.linalg.norm(v - v_or) / np.linalg.norm(v_or)),
        "best_train_at_rank": tt_svd_error(grid, oracle, args.rank),
        "value_ranks": list(value.ranks),
        "best_train_at_total_rank": tt_svd_error(grid, oracle, max(value.ranks)),
        "peak_rss_bytes_so_far": peak_rss_bytes(),
    }
    row["ratio_to_best_train"] = row["rel_l2_stored"] / row["best_train_at_rank"]
    log(f"{method}: {how}; stored {row['rel_l2_stored']:.2e} from the oracle (best rank-{args.rank} train "
        f"{row['best_train_at_rank']:.2e}, x{row['ratio_to_best_train']:.1f}), v {row['rel_l2_v']:.2e}")  # fmt: skip
    if args.save_values:
        np.save(Path(args.save_values) / f"ft_landing-{method}-n{args.n}.npy", w)
    policy = ValuePolicy(problem, TransformedValue(value, transform), scheme=scheme)
    row |= greedy_landings(problem, policy, states, method)
    log(f"{method}: greedy starts {row['starts_greedy_safe']} of 8, envelope {row['envelope_greedy_safe_fraction']}")
    return row


def run_api(args, problem, grid, spec, base_info, oracle, states) -> dict:
    """Approximate policy iteration from the coarse exact base's greedy policy (:mod:`autorot.dp.ftpolicy`)."""
    fts = spec.settings()
    settings = APISettings(r_max=args.rank, samples=args.samples, iterations=args.iterations,
                           als_sweeps=args.als_sweeps, ridge=args.ridge, objective=args.objective,
                           residual_sweeps=args.residual_sweeps, fit_space=args.fit_space, scheme=fts.scheme,
                           search=fts.search, core_solver=args.core_solver, krylov_rtol=args.krylov_rtol,
                           transform=fts.transform, seed=fts.seed)  # fmt: skip
    base = base_info["base"]
    held = ValueTransform(kind="identity") if args.fit_space == "value" else fts.transform  # what the train holds
    probe, w_probe = probe_nodes(grid, oracle)
    bar = tqdm(total=args.iterations, desc="api", unit="iteration", file=sys.stderr)
    history: list[dict] = []
    skipped = [0.0]  # seconds spent on the per-iteration landings, taken off the solve's time

    def progress(rec: APIIteration, value: FunctionTrain) -> None:
        w_at = fts.transform.forward(held.inverse(value.evaluate_indices(probe)))
        d = float(np.linalg.norm(w_at - w_probe) / np.linalg.norm(w_probe))
        history.append({"iteration": rec.iteration, "to_oracle_at_probe_nodes": d,
                        "bellman_residual_at_samples": rec.bellman_residual,
                        "fit_residual_first": rec.fit_residuals[0], "fit_residual_last": rec.fit_residuals[-1],
                        "policy_changed": rec.policy_changed, "ranks": list(rec.ranks), "s": rec.wall_time_s,
                        "drift_evaluations": rec.drift_evaluations})  # fmt: skip
        if args.starts_each:  # the 8 paper starts' greedy plans of this iterate (outside the solve's time)
            t = time.perf_counter()
            policy = ValuePolicy(problem, TransformedValue(value, held), scheme=fts.scheme)
            history[-1]["starts_greedy_safe"] = greedy_landings(problem, policy, np.empty((0, 6)), "")[
                "starts_greedy_safe"]  # fmt: skip
            skipped[0] += time.perf_counter() - t
        bar.update(1)
        bar.set_postfix_str(f"to oracle {d:.2e} residual {rec.bellman_residual:.2e} changed "
                            f"{rec.policy_changed:.3f} {rec.wall_time_s:.0f} s")  # fmt: skip

    t0 = time.perf_counter()
    if args.fit_space == "value":  # the train holds v: the base's v, rounded
        base_v = dataclasses.replace(base, table=fts.transform.inverse(base.table))
        initial = base_v.to_train().round(1e-12, args.rank)
    else:
        initial = base.to_train().round(1e-12, args.rank)
    res = solve_api(problem, grid, initial=initial, settings=settings, callback=progress,
                    start_value=lambda x: fts.transform.inverse(base.evaluate(x)))  # fmt: skip
    t_solve = time.perf_counter() - t0 - skipped[0]
    bar.close()
    row = {"method": "api", "rank": args.rank, "status": res.status.name.lower(), "samples": res.samples,
           "iterations": len(res.history), "als_sweeps": args.als_sweeps, "ridge": args.ridge,
           "objective": args.objective, "residual_sweeps": args.residual_sweeps, "fit_space": args.fit_space,
           "core_solver": args.core_solver, "krylov_rtol": args.krylov_rtol,
           "time_solve_s": t_solve, "time_with_base_s": t_solve + base_info["time_s"], "history": history}  # fmt: skip
    return row | measured("api", args, problem, grid, res.value, res.transform, fts.scheme, oracle, states,
                          f"{len(res.history)} policy iterations in {t_solve:.0f} s")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=13, choices=sorted(COARSE_SHAPES), help="landing grid's heights")
    ap.add_argument("--methods", default="plain,residual,residual-soft", help=f"comma list of {', '.join(METHODS)}")
    ap.add_argument("--rank", type=int, default=30, help="rank cap of the FT train")
    ap.add_argument("--iterations", type=int, default=30,
                    help="FT sweeps, Bellman + fixed-policy (api: policy iterations)")
    ap.add_argument("--samples", type=int, default=40_000, help="api: sampled nodes")
    ap.add_argument("--als-sweeps", type=int, default=3, help="api: least-squares sweeps per policy evaluation")
    ap.add_argument("--ridge", type=float, default=1e-6, help="api: proximal weight of each core's fit")
    ap.add_argument("--starts-each", action="store_true", help="api: greedy plans of the 8 starts after each iteration")
    ap.add_argument("--objective", default="galerkin", choices=("galerkin", "residual"),
                    help="api: the fit's equations (projected Bellman equation, or residual least squares)")
    ap.add_argument("--fit-space", default="stored", choices=("stored", "value"),
                    help="api: the train holds the stored log transform (Gauss-Newton) or v (relative weights)")
    ap.add_argument("--core-solver", default="dense", choices=("dense", "krylov"),
                    help="api: each core's system assembled and factored, or solved matrix-free (GMRES / CG)")
    ap.add_argument("--krylov-rtol", type=float, default=1e-6, help="api, krylov: relative residual of a core solve")
    ap.add_argument("--residual-sweeps", type=int, default=0,
                    help="api, galerkin: residual least-squares sweeps first in each fit")  # fmt: skip
    ap.add_argument("--policy-sweeps", type=int, default=4, help="fixed-policy sweeps per Bellman sweep")
    ap.add_argument("--softmin", default="30,10,3,1,0", help="mellowmax temperatures per Bellman sweep (cost)")
    ap.add_argument("--states", type=int, default=200, help="envelope states (0: the 8 starts only)")
    ap.add_argument("--base-only", action="store_true",
                    help="only the base and the TT-SVD errors of the exact value and correction")  # fmt: skip
    ap.add_argument("--save-values", help="folder for each method's stored nodal array (.npy)")
    ap.add_argument("--out", help="results JSON (default benchmarks/results/ft_landing[-n{N}].json)")
    ap.add_argument("--exact", type=Path, default=PACKAGED_VALUE,
                    help="N = 13: the exact value file of the problem (default: the packaged one)")
    add_problem_option(ap)
    args = ap.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    bad = [m for m in methods if m not in METHODS]
    if bad or not methods:
        ap.error(f"--methods {args.methods}: expected a comma list of {', '.join(METHODS)}")
    if args.rank < 1 or args.iterations < 1 or args.policy_sweeps < 0 or args.states < 0:
        ap.error("--rank and --iterations must be >= 1, --policy-sweeps and --states >= 0")
    problem = problem_from(ap, args)
    spec = dataclasses.replace(SolveSpec(grid="landing", levels=(args.n,)), r_max=args.rank,
                               policy_sweeps=args.policy_sweeps)  # fmt: skip
    grid = spec.level_grid(problem, args.n)
    log(f"landing grid N = {args.n}: {grid.shape}, {grid.size} nodes")
    oracle, oracle_meta = oracle_stored(problem, grid, args.n, args.exact)
    states = envelope_states(args.states, 0, problem.model.vehicle.rotor_speed_nominal)
    out: dict = {"meta": {"command": " ".join(sys.argv), "n": args.n, "shape": list(grid.shape),
                          "nodes": grid.size, "oracle": oracle_meta, "problem": problem.digest,
                          "machine": platform.machine(), "cpus": os.cpu_count()}}  # fmt: skip
    base_info: dict = {}
    if args.base_only or any(m.startswith("residual") or m == "api" for m in methods):
        coarse = nested_grid(grid, COARSE_SHAPES[args.n], landing_keep(problem))
        cb = coarse_base(problem, grid, coarse, settings=spec.settings())
        wb = cb.base.to_train().to_full()
        base_info = {"base": cb.base, "time_s": cb.wall_time_s}
        out["base"] = {"coarse_shape": list(coarse.shape), "coarse_nodes": coarse.size,
                       "share_of_nodes": coarse.size / grid.size, "time_s": cb.wall_time_s,
                       "status": cb.coarse.status.name.lower(),
                       "rel_l2_stored": float(np.linalg.norm(wb - oracle) / np.linalg.norm(oracle))}  # fmt: skip
        log(f"coarse base {coarse.shape} ({coarse.size} nodes, 1/{grid.size / coarse.size:.1f}): "
            f"{cb.wall_time_s:.0f} s, {out['base']['rel_l2_stored']:.2e} from the oracle")  # fmt: skip
        # what the format can hold: the exact correction's TT-SVD against the exact value's, both relative to
        # the value's norm
        norm = float(np.linalg.norm(oracle))
        out["base"]["format"] = [{"rank": r, "value_tt_svd": tt_svd_error(grid, oracle, r),
                                  "correction_tt_svd": tt_svd_error(grid, oracle - wb, r)
                                  * float(np.linalg.norm(oracle - wb)) / norm} for r in FORMAT_RANKS]  # fmt: skip
        for f in out["base"]["format"]:
            log(f"rank {f['rank']:3d}: TT-SVD of the value {f['value_tt_svd']:.2e}, of the exact correction "
                f"{f['correction_tt_svd']:.2e} (relative to the value)")  # fmt: skip
    if args.base_only:
        path = Path(args.out) if args.out else RESULTS / f"ft_landing-base-n{args.n}.json"
        write_text_atomic(path, json.dumps(out, indent=1) + "\n")
        log(f"wrote {path}")
        return
    vt = spec.value_transform()
    oracle_policy = ValuePolicy(problem, TransformedValue(FunctionTrain.from_full(grid, oracle), vt),
                                scheme=spec.semi_lagrangian())  # fmt: skip
    out["oracle_landings"] = greedy_landings(problem, oracle_policy, states, "oracle")
    log(f"oracle: greedy starts {out['oracle_landings']['starts_greedy_safe']} of 8, envelope "
        f"{out['oracle_landings']['envelope_greedy_safe_fraction']}")  # fmt: skip
    name = "ft_landing.json" if args.n == 13 else f"ft_landing-n{args.n}.json"
    path = Path(args.out) if args.out else RESULTS / name
    out["methods"] = {}
    for m in methods:  # the file is rewritten (atomically) after each method, so a stopped run keeps those done
        out["methods"][m] = (run_api(args, problem, grid, spec, base_info, oracle, states) if m == "api"
                             else run_method(m, args, problem, grid, spec, base_info, oracle, states))  # fmt: skip
        out["complete"] = len(out["methods"]) == len(methods)
        write_text_atomic(path, json.dumps(out, indent=1) + "\n")
    print(f"{'method':14s} {'stored':>9s} {'best@r':>9s} {'ratio':>6s} {'v':>9s} {'starts':>6s} {'env':>6s} "
          f"{'sweeps':>6s} {'time s':>7s}")  # fmt: skip
    o = out["oracle_landings"]
    print(f"{'oracle':14s} {'':>9s} {'':>9s} {'':>6s} {'':>9s} {o['starts_greedy_safe']:6d} "
          f"{o['envelope_greedy_safe_fraction'] or 0:6.3f}")  # fmt: skip
    for m, r in out["methods"].items():
        print(f"{m:14s} {r['rel_l2_stored']:9.2e} {r['best_train_at_rank']:9.2e} {r['ratio_to_best_train']:6.1f} "
              f"{r['rel_l2_v']:9.2e} {r['starts_greedy_safe']:6d} {r['envelope_greedy_safe_fraction'] or 0:6.3f} "
              f"{r.get('sweeps', r.get('iterations')):6d} {r['time_with_base_s']:7.0f}")  # fmt: skip
    log(f"wrote {path}")


if __name__ == "__main__":
    main()

"""The drift evaluation with the cold thrust-balance solve against the warm-started one, in one run, one core.

Three measurements, each the cold path (``solve_hover_inflow``: bracket, then Newton; what ``rhs`` uses) next to
the new one (``solve_hover_inflow_from``: the DP kernels' drift, Heun's predictor warm-started from the first
stage's solution):

1. random states and controls of the DP box: microseconds per inflow solve (at the state; at Heun's predictor
   state, cold and warm-started from the state's solution), per drift and per Heun step (two drifts);
2. the same on a block of the packaged value's landing-grid nodes with the 49 coarse candidate controls;
3. the engine's first Bellman sweep (every candidate integrated, nothing kept) on a block of those nodes.

Each reports the largest difference between the two paths (tau, the drift, the swept value) and, for the
sweep, the greedy controls that differ (ties to round-off: the value differences are printed with them).

Run: python benchmarks/drift.py   (~2 min; writes benchmarks/results/drift.json)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402
from rhs import best_time  # noqa: E402  (the best of repeated timings)

import autorot  # noqa: E402
from autorot.dp import Problem, _engine, _kernels  # noqa: E402
from autorot.io import EXACT_SPEC, load_value, problem_grid, write_text_atomic  # noqa: E402
from autorot.model._inflow import solve_hover_inflow, solve_hover_inflow_from  # noqa: E402
from autorot.model.longitudinal import induced_velocity_inputs  # noqa: E402

RESULT = Path(__file__).parent / "results" / "drift.json"


@numba.njit
def _pairs_inputs(xs, us, lower, upper, p, f, dt):  # pragma: no cover - compiled
    """Per (state, control) pair: the inflow inputs at the SI state and at Heun's predictor state (clamped to
    the box, as _kernels._step does), and the state's cold tau (the warm start)."""
    n = xs.shape[0]
    out = np.empty((n, 2, 6))
    start = np.empty(n)
    b0 = np.empty(6)
    s = f[_kernels._XSCALE : _kernels._XSCALE + 6]
    for r in range(n):
        _kernels._drift(xs[r], us[r, 0], us[r, 1], p, f, b0, np.nan, -1.0, True)
        for stage in range(2):
            x = np.empty(6)
            for k in range(6):
                xn = xs[r, k] if stage == 0 else min(max(xs[r, k] + dt * b0[k], lower[k]), upper[k])
                x[k] = xn / s[k]
            uu, ww, om, kf = induced_velocity_inputs(x[0], x[1], x[2], x[3], x[5], p)
            out[r, stage, 0], out[r, stage, 1], out[r, stage, 4], out[r, stage, 5] = uu, ww, om, kf
            out[r, stage, 2], out[r, stage, 3] = us[r, 0] / f[_kernels._USCALE], us[r, 1] / f[_kernels._USCALE + 1]
        c = out[r, 0]
        start[r] = solve_hover_inflow(c[0], c[1], c[2], c[3], c[4], c[5], p)[0]
    return out, start


@numba.njit
def _solve_cold(a, p, tau):  # pragma: no cover - compiled
    for r in range(a.shape[0]):
        tau[r] = solve_hover_inflow(a[r, 0], a[r, 1], a[r, 2], a[r, 3], a[r, 4], a[r, 5], p)[0]


@numba.njit
def _solve_new(a, p, start, tau):  # pragma: no cover - compiled
    for r in range(a.shape[0]):
        tau[r] = solve_hover_inflow_from(a[r, 0], a[r, 1], a[r, 2], a[r, 3], a[r, 4], a[r, 5], p, start[r], -1.0)[0]


@numba.njit
def _drifts(xs, us, p, f, cold, out):  # pragma: no cover - compiled
    for r in range(xs.shape[0]):
        _kernels._drift(xs[r], us[r, 0], us[r, 1], p, f, out[r], np.nan, -1.0, cold)


@numba.njit
def _steps(xs, us, p, f, i, out):  # pragma: no cover - compiled
    w = np.empty((4, 6))
    for r in range(xs.shape[0]):
        _kernels._step(xs[r], us[r, 0], us[r, 1], p, f, i, w)
        for k in range(6):
            out[r, k] = w[3, k]


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / (1.0 + np.abs(b))))


def compare_pairs(xs: np.ndarray, us: np.ndarray, problem: Problem, scheme, f, i, repeats: int) -> dict:
    """Cold against new on (state, control) pairs in DP units: solves, drifts, Heun steps (us each)."""
    p = np.ascontiguousarray(problem.model.vector)
    lower, upper = np.asarray(problem.lower, dtype=float), np.asarray(problem.upper, dtype=float)
    a, start = _pairs_inputs(xs, us, lower, upper, p, f, float(scheme.dt))
    base, pred = np.ascontiguousarray(a[:, 0]), np.ascontiguousarray(a[:, 1])
    n = xs.shape[0]
    nan = np.full(n, np.nan)
    tau = {k: np.empty(n) for k in ("cold", "new", "pred_cold", "pred_warm")}
    out = {k: np.empty((n, 6)) for k in ("drift_cold", "drift_new", "step_cold", "step_new")}
    i_cold, i_new = i.copy(), i.copy()
    i_cold[_kernels._I_COLD_INFLOW], i_new[_kernels._I_COLD_INFLOW] = 1, 0
    runs = {
        "solve_cold_us": (lambda: _solve_cold(base, p, tau["cold"]), 1),
        "solve_new_us": (lambda: _solve_new(base, p, nan, tau["new"]), 1),
        "predictor_solve_cold_us": (lambda: _solve_cold(pred, p, tau["pred_cold"]), 1),
        "predictor_solve_warm_us": (lambda: _solve_new(pred, p, start, tau["pred_warm"]), 1),
        "drift_cold_us": (lambda: _drifts(xs, us, p, f, True, out["drift_cold"]), 1),
        "drift_new_us": (lambda: _drifts(xs, us, p, f, False, out["drift_new"]), 1),
        "heun_step_cold_us": (lambda: _steps(xs, us, p, f, i_cold, out["step_cold"]), 1),
        "heun_step_new_us": (lambda: _steps(xs, us, p, f, i_new, out["step_new"]), 1),
    }
    row = {"pairs": n}
    for name, (fn, _) in runs.items():
        row[name] = best_time(fn, repeats) / n * 1e6
    for kind in ("solve", "predictor_solve", "drift", "heun_step"):
        row[f"{kind}_ratio"] = row[f"{kind}_cold_us"] / row[f"{kind}_new_us" if kind != "predictor_solve" else
                                                               "predictor_solve_warm_us"]  # fmt: skip
    row["max_tau_difference_rel"] = max(_relative(tau["new"], tau["cold"]),
                                        _relative(tau["pred_warm"], tau["pred_cold"]))  # fmt: skip
    row["max_drift_difference_rel"] = _relative(out["drift_new"], out["drift_cold"])
    row["max_step_end_difference_rel"] = _relative(out["step_new"], out["step_cold"])
    return row


def first_sweep(engine, table: np.ndarray, start: int, stop: int,
                cold: bool) -> tuple[float, np.ndarray, np.ndarray, int]:  # fmt: skip
    """The engine's Bellman sweep over nodes [start, stop) with nothing kept (every candidate integrated, as in
    the first sweep): (seconds, values, greedy controls, drift evaluations)."""
    n = engine.active.size
    ii = engine._i.copy()
    ii[_kernels._I_COLD_INFLOW] = 1 if cold else 0
    out_w, status, drifts = np.empty(n), np.zeros(n, np.int64), np.zeros(n, np.int64)
    pol = [a.copy() for a in engine._pol]
    pol_u = engine._pol_u.copy()
    t0 = time.perf_counter()
    _engine._bellman_sweep(start, stop, engine._xs, table, out_w, status, drifts, engine._p, engine._f, ii,
                           engine._nodes, engine._node_start, engine._strides, engine._coarse, engine._zoom_t,
                           engine._coarse_kept, engine._z_levels, *engine._c, *engine._z, engine._zkey, *pol, pol_u,
                           0)  # fmt: skip
    seconds = time.perf_counter() - t0
    _engine._check(status[start:stop])
    return seconds, out_w[start:stop], pol_u[start:stop], int(drifts[start:stop].sum())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)  # fmt: skip
    parser.add_argument("--states", type=int, default=100_000, help="random (state, control) pairs of the box")
    parser.add_argument("--grid-nodes", type=int, default=4000, help="landing-grid nodes (x 49 coarse controls)")
    parser.add_argument("--sweep-nodes", type=int, default=4000, help="nodes of the first-sweep block")
    parser.add_argument("--first-node", type=int, default=100_000, help="first active node of both blocks")
    parser.add_argument("--repeats", type=int, default=3, help="timings per quantity (the best is kept)")
    parser.add_argument("--out", type=Path, default=RESULT, help="JSON file written")
    args = parser.parse_args(argv)
    problem, spec = Problem(), EXACT_SPEC
    scheme, search = spec.semi_lagrangian(), spec.settings().search
    grid = problem_grid(problem, 13, spec.z_power, spec.grid)  # the packaged value's landing grid
    print("building the landing grid's engine (nothing kept) ...", file=sys.stderr)
    engine = _engine.CompiledSLGrid(problem, grid, scheme, search, spec.value_transform(), cache_bytes=0,
                                    precision="double")  # fmt: skip
    f, i = engine._f, engine._i
    rng = np.random.default_rng(0)
    lo, hi = np.asarray(problem.lower), np.asarray(problem.upper)
    ulo, uhi = np.asarray(problem.control_lower), np.asarray(problem.control_upper)
    xs = lo + (hi - lo) * rng.random((args.states, 6))
    us = ulo + (uhi - ulo) * rng.random((args.states, 2))
    compare_pairs(xs[:10], us[:10], problem, scheme, f, i, 1)  # compile outside the timings
    print("random box pairs ...", file=sys.stderr)
    box = compare_pairs(xs, us, problem, scheme, f, i, args.repeats)
    a = args.first_node
    nodes = engine._xs[a : a + args.grid_nodes]
    gx = np.ascontiguousarray(np.repeat(nodes, engine._coarse.shape[0], axis=0))
    gu = np.ascontiguousarray(np.tile(engine._coarse, (nodes.shape[0], 1)))
    print("landing-grid nodes x coarse controls ...", file=sys.stderr)
    landing = compare_pairs(gx, gu, problem, scheme, f, i, args.repeats)
    print("first Bellman sweep block ...", file=sys.stderr)
    value = load_value(Path(autorot.__file__).parent / "data" / "value-s58.npz", problem)
    table = engine._table(value.value.to_full().reshape(-1))
    first_sweep(engine, table, 0, 10, True), first_sweep(engine, table, 0, 10, False)  # compile
    b = a + args.sweep_nodes
    runs: dict[bool, list] = {True: [], False: []}
    for _ in range(args.repeats):  # interleaved, so that a change of the machine's load hits both
        for cold in (True, False):
            runs[cold].append(first_sweep(engine, table, a, b, cold))
    best = [min(runs[c], key=lambda r: r[0]) for c in (True, False)]
    (t_old, v_old, u_old, d_old), (t_new, v_new, u_new, d_new) = best
    differ = np.any(u_old != u_new, axis=1)
    dv = np.abs(v_new - v_old)
    sweep = {
        "nodes": b - a, "first_node": a, "drift_evaluations": d_new, "cold_s": t_old, "new_s": t_new,
        "ratio": t_old / t_new, "cold_us_per_drift": t_old / d_old * 1e6, "new_us_per_drift": t_new / d_new * 1e6,
        "max_value_difference": float(dv.max()), "controls_differ": int(differ.sum()),
        "max_value_difference_where_controls_differ": float(dv[differ].max()) if differ.any() else 0.0,
    }  # fmt: skip
    command = "python benchmarks/drift.py " + " ".join(argv if argv is not None else sys.argv[1:])
    result = {"random_box": box, "landing_grid_coarse_controls": landing, "first_sweep_block": sweep,
              "command": command.strip()}  # fmt: skip
    heads = ("box cold", "box new", "ratio", "grid cold", "grid new", "ratio")
    print(f"{'us per':28s} " + " ".join(f"{h:>9s}" for h in heads))
    for kind, new in (("solve", "solve_new"), ("predictor_solve", "predictor_solve_warm"), ("drift", "drift_new"),
                      ("heun_step", "heun_step_new")):  # fmt: skip
        print(f"{kind:28s} {box[kind + '_cold_us']:9.3f} {box[new + '_us']:9.3f} {box[kind + '_ratio']:9.2f} "
              f"{landing[kind + '_cold_us']:9.3f} {landing[new + '_us']:9.3f} {landing[kind + '_ratio']:9.2f}")
    for key in ("max_tau_difference_rel", "max_drift_difference_rel", "max_step_end_difference_rel"):
        print(f"{key:28s} box {box[key]:.2e}   grid {landing[key]:.2e}")
    print(f"first sweep, {sweep['nodes']} nodes ({sweep['drift_evaluations']:,} drifts): cold {t_old:.2f} s, "
          f"new {t_new:.2f} s, ratio {sweep['ratio']:.2f} ({sweep['cold_us_per_drift']:.2f} vs "
          f"{sweep['new_us_per_drift']:.2f} us/drift); max value difference {sweep['max_value_difference']:.1e}; "
          f"greedy controls differ at {sweep['controls_differ']} nodes (value difference there <= "
          f"{sweep['max_value_difference_where_controls_differ']:.1e}: ties)")
    write_text_atomic(args.out, json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the TT-cross alternatives behind ``autorot.ft.cross`` (d = 6, N = 20 and 40, r_max = 15).

Compared in one run, on the same black boxes and the same random test nodes:

* ``own``            -- autorot's rank-adaptive, rank-capped maxvol cross, cold start;
* ``own warm``       -- the same, warm-started from the result for a nearby function (what a DP iteration
                        sees: the previous iterate's pivots);
* ``teneva capped``  -- ``cross(..., backend="teneva")``: teneva.cross one sweep at a time with the rank cap;
* ``teneva raw``     -- plain ``teneva.cross`` (no rank cap, its own tuple-keyed cache), then truncated
                        to r_max, as teneva's documentation suggests;
* ``tt-svd full``    -- TT-SVD of the full tensor at r_max (the quasi-optimal reference; N = 20 only, the
                        N = 40 tensor would take 33 GB).

Test functions on [0, 1]^6: ``quadexp`` = x'Px + exp(-(x - c)'P(x - c)/2) with a fixed random SPD P
(smooth, not separable, not exactly low-rank) and ``tt5``, a random rank-5 tensor train (exact rank 5).

Columns: distinct black-box evaluations, cache hits, half-sweeps, ranks, relative RMS error on 20 000
random grid nodes, wall time, time inside the black box, the cross's own overhead, and the time the DP
would see with a black box of ``--cost-us`` microseconds per node (overhead + cost x evaluations). Ratios
are against ``own`` of the same function and N, measured in this run.

Usage::

    .venv/bin/python benchmarks/ft_cross.py            # writes benchmarks/results/ft_cross.json
    .venv/bin/python benchmarks/ft_cross.py --quick    # N = 20 only, no full TT-SVD
"""

from __future__ import annotations

import os

# Small-matrix LAPACK calls (SVD/QR/LU of ~600 x 15) are several times slower with OpenBLAS threads than
# single-threaded; the DP runs the cross in a single thread (or one per worker). Override from the shell.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import teneva  # noqa: E402

from autorot.ft import CrossResult, FunctionTrain, Grid, cross  # noqa: E402

D = 6
R_MAX = 15
MAX_SWEEPS = 6
N_TEST = 20_000

BlackBox = Callable[[np.ndarray], np.ndarray]


class Timed:
    """Black box wrapper measuring the time spent inside it and the rows asked for."""

    def __init__(self, fn: BlackBox) -> None:
        self.fn = fn
        self.seconds = 0.0
        self.rows = 0

    def __call__(self, idx: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        out = self.fn(np.asarray(idx))
        self.seconds += time.perf_counter() - t0
        self.rows += len(idx)
        return out


def quadexp_box(grid: Grid, scale: float = 1.0) -> BlackBox:
    rng = np.random.default_rng(2020)
    q = rng.standard_normal((D, D))
    p = scale * (q @ q.T / D + np.eye(D))
    c = np.full(D, 0.5)

    def fn(idx: np.ndarray) -> np.ndarray:
        x = grid.points(idx)
        y = x - c
        return np.einsum("bi,ij,bj->b", x, p, x) + np.exp(-0.5 * np.einsum("bi,ij,bj->b", y, p, y))

    return fn


def tt5_box(grid: Grid, scale: float = 1.0) -> BlackBox:
    rng = np.random.default_rng(2021)
    ranks = [1, 5, 5, 5, 5, 5, 1]
    cores = [rng.standard_normal((ranks[k], n, ranks[k + 1])) for k, n in enumerate(grid.shape)]
    cores[0] = cores[0] * scale
    if scale != 1.0:  # the "nearby function": a small rank-1 perturbation as well
        cores[1] = cores[1] + 0.01 * rng.standard_normal(cores[1].shape)
    train = FunctionTrain(grid=grid, cores=tuple(cores))
    return train.evaluate_indices


FUNCTIONS = {"quadexp": quadexp_box, "tt5": tt5_box}
# (function, tol): quadexp at a tolerance rank 15 can meet (1e-4) and at one it cannot (1e-6: the cap binds);
# tt5 is exactly rank 5, so any tolerance is met
CASES = (("quadexp", 1e-4), ("quadexp", 1e-6), ("tt5", 1e-6))


def rel_rms(train: FunctionTrain, idx: np.ndarray, exact: np.ndarray) -> float:
    return float(np.linalg.norm(train.evaluate_indices(idx) - exact) / np.linalg.norm(exact))


def row(
    func: str, n: int, method: str, *, evals: int, hits: int | None, half_sweeps: int | None,
    cross_rank: int | None, rank: int, err: float, wall: float, fn_s: float, cost_us: float,
    status: str = "-",
) -> dict:  # fmt: skip
    overhead = max(wall - fn_s, 0.0)
    return {
        "function": func,
        "N": n,
        "method": method,
        "status": status,
        "evaluations": evals,
        "evaluations_pct_of_grid": 100.0 * evals / n**D,
        "cache_hits": hits,
        "half_sweeps": half_sweeps,
        "max_cross_rank": cross_rank,
        "max_rank": rank,
        "rel_rms_error": err,
        "wall_s": wall,
        "black_box_s": fn_s,
        "overhead_s": overhead,
        "overhead_us_per_eval": 1e6 * overhead / max(evals, 1),
        "est_s_at_cost": overhead + cost_us * 1e-6 * evals,
    }


def from_result(
    func: str, n: int, method: str, res: CrossResult, box: Timed, err: float, wall: float, c: float
) -> dict:
    return row(
        func, n, method, evals=res.n_evaluations, hits=res.cache_hits, half_sweeps=res.half_sweeps,
        cross_rank=max(res.cross_ranks), rank=res.train.max_rank, err=err, wall=wall, fn_s=box.seconds,
        cost_us=c, status=res.status.value,
    )  # fmt: skip


def run_own(func, n, grid, make, idx, exact, cost_us, tol) -> list[dict]:
    out = []
    box = Timed(make(grid))
    t0 = time.perf_counter()
    res = cross(box, grid, r_max=R_MAX, tol=tol, max_sweeps=MAX_SWEEPS, rng=0)
    wall = time.perf_counter() - t0
    out.append(from_result(func, n, "own", res, box, rel_rms(res.train, idx, exact), wall, cost_us))

    previous = cross(make(grid, 1.02), grid, r_max=R_MAX, tol=tol, max_sweeps=MAX_SWEEPS, rng=1)
    box = Timed(make(grid))
    t0 = time.perf_counter()
    res = cross(box, grid, r_max=R_MAX, tol=tol, max_sweeps=MAX_SWEEPS, start=previous)
    wall = time.perf_counter() - t0
    out.append(from_result(func, n, "own warm", res, box, rel_rms(res.train, idx, exact), wall, cost_us))

    box = Timed(make(grid))
    t0 = time.perf_counter()
    res = cross(box, grid, r_max=R_MAX, tol=tol, max_sweeps=MAX_SWEEPS, rng=0, backend="teneva")
    wall = time.perf_counter() - t0
    out.append(from_result(func, n, "teneva capped", res, box, rel_rms(res.train, idx, exact), wall, cost_us))
    return out


def run_teneva_raw(func, n, grid, make, idx, exact, cost_us, tol) -> dict:
    box = Timed(make(grid))
    t0 = time.perf_counter()
    y0 = teneva.rand(list(grid.shape), 2, seed=np.random.default_rng(0))
    info: dict = {}
    y = teneva.cross(box, y0, e=tol, nswp=MAX_SWEEPS, dr_min=1, dr_max=2, cache={}, info=info)
    cross_rank = max(teneva.ranks(y))
    y = teneva.truncate(y, tol, R_MAX)
    wall = time.perf_counter() - t0
    train = FunctionTrain(grid=grid, cores=tuple(y))
    return row(
        func, n, "teneva raw", evals=box.rows, hits=int(info["m_cache"]), half_sweeps=2 * int(info["nswp"]),
        cross_rank=int(cross_rank), rank=train.max_rank, err=rel_rms(train, idx, exact), wall=wall,
        fn_s=box.seconds, cost_us=cost_us, status=str(info["stop"]),
    )  # fmt: skip


def run_full_svd(func, n, grid, make, idx, exact, cost_us, tol) -> dict:
    box = Timed(make(grid))
    t0 = time.perf_counter()
    full = np.empty(grid.shape)
    rest = np.indices(grid.shape[1:]).reshape(D - 1, -1).T
    for i in range(grid.shape[0]):  # one slab at a time: the (N^6, 6) index array alone would be 3 GB
        slab = np.concatenate([np.full((rest.shape[0], 1), i), rest], axis=1)
        full[i] = box(slab).reshape(grid.shape[1:])
    train = FunctionTrain.from_full(grid, full, tol=tol, r_max=R_MAX)
    wall = time.perf_counter() - t0
    return row(
        func, n, "tt-svd full", evals=full.size, hits=None, half_sweeps=None, cross_rank=None,
        rank=train.max_rank, err=rel_rms(train, idx, exact), wall=wall, fn_s=box.seconds, cost_us=cost_us,
    )  # fmt: skip


def add_ratios(rows: list[dict]) -> None:
    for r in rows:
        key = (r["function"], r["N"], r["tol"], "own")
        base = next(b for b in rows if (b["function"], b["N"], b["tol"], b["method"]) == key)
        r["evaluations_vs_own"] = r["evaluations"] / base["evaluations"]
        r["est_time_vs_own"] = r["est_s_at_cost"] / base["est_s_at_cost"]


def _opt(v: object, fmt: str) -> str:
    return format(v, fmt) if v is not None else format("-", fmt[0] + fmt[1:].split(".")[0].rstrip("f"))


def print_table(rows: list[dict], cost_us: float) -> None:
    head = (
        f"{'function':8} {'N':>3} {'tol':>5} {'method':14} {'status':12} {'evals':>9} {'%grid':>7} "
        f"{'hits':>8} {'hsw':>3} {'rX':>3} {'r':>3} {'rel.err':>8} {'wall s':>7} {'bbox s':>7} "
        f"{'ovh us/ev':>9} {f'est s@{cost_us:g}us':>12} {'evals/own':>9} {'est/own':>7}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        print(
            f"{r['function']:8} {r['N']:>3} {r['tol']:>5.0e} {r['method']:14} {r['status']:12} "
            f"{r['evaluations']:>9} {r['evaluations_pct_of_grid']:>7.3f} {_opt(r['cache_hits'], '>8')} "
            f"{_opt(r['half_sweeps'], '>3')} {_opt(r['max_cross_rank'], '>3')} {r['max_rank']:>3} "
            f"{r['rel_rms_error']:>8.1e} {r['wall_s']:>7.2f} {r['black_box_s']:>7.2f} "
            f"{r['overhead_us_per_eval']:>9.2f} {r['est_s_at_cost']:>12.2f} "
            f"{r['evaluations_vs_own']:>9.2f} {r['est_time_vs_own']:>7.2f}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 20 only, without the full-tensor TT-SVD")
    ap.add_argument("--cost-us", type=float, default=20.0, help="assumed black-box cost per node (us)")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "ft_cross.json")
    args = ap.parse_args(argv)

    sizes = (20,) if args.quick else (20, 40)
    rows: list[dict] = []
    for n in sizes:
        grid = Grid.uniform(lower=(0.0,) * D, upper=(1.0,) * D, shape=(n,) * D)
        rng = np.random.default_rng(7)
        idx = rng.integers(0, n, size=(N_TEST, D))
        for func, tol in CASES:
            make = FUNCTIONS[func]
            exact = make(grid)(idx)
            print(f"# {func}, N = {n}, tol = {tol:g} ...", file=sys.stderr, flush=True)
            case = run_own(func, n, grid, make, idx, exact, args.cost_us, tol)
            case.append(run_teneva_raw(func, n, grid, make, idx, exact, args.cost_us, tol))
            if n <= 20 and not args.quick:
                case.append(run_full_svd(func, n, grid, make, idx, exact, args.cost_us, tol))
            for r in case:
                r["tol"] = tol
            rows += case
    add_ratios(rows)
    print_table(rows, args.cost_us)

    result = {
        "benchmark": "ft_cross",
        "d": D,
        "r_max": R_MAX,
        "cases": [{"function": f, "tol": t} for f, t in CASES],
        "max_sweeps": MAX_SWEEPS,
        "test_nodes": N_TEST,
        "cost_us_per_eval": args.cost_us,
        "environment": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "teneva": teneva.__version__,
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
            "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
        },
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    os.replace(tmp, args.out)
    print(f"# wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

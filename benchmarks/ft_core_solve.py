"""One FT-API core update on the landing grid: the dense solve against the matrix-free (Krylov) one, side by side.

The packaged value rounded to rank r is the current train; M random nodes and, for each, a successor a
semi-Lagrangian step away (the node moved by a random fraction of a cell in every dimension, clipped to the
box) give the rows ``W(p) - g W(q) = y`` of a fixed-policy Bellman equation (g = 0.98, y the rounded train's
own residual plus noise), the shape of every system :func:`autorot.dp.ftpolicy.fit_policy_value` solves. For
each rank and each interior core, both solvers run on the same system, in one process: wall time, and the
distance between their solutions.

    python benchmarks/ft_core_solve.py [--ranks 20,30,40] [--samples 60000] [--cores 2]

Writes benchmarks/results/ft_core_solve.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from autorot.dp import Problem
from autorot.dp import ftpolicy as ftp
from autorot.io import PACKAGED_VALUE, load_value, write_text_atomic


def system(train, samples: int, seed: int):
    """Points, successors, the train's padded cores and their interfaces at both, and rows (a, b, y)."""
    grid = train.grid
    rng = np.random.default_rng(seed)
    idx = ftp.sample_nodes(grid, samples, seed)
    p = grid.points(idx)
    lo = np.array([n[0] for n in grid.nodes])
    hi = np.array([n[-1] for n in grid.nodes])
    width = np.array([np.diff(n).mean() for n in grid.nodes])
    q = np.clip(p + rng.uniform(-1.0, 1.0, p.shape) * width, lo, hi)
    cores = ftp._padded(train, max(train.ranks))
    pp, pq = ftp._Points(grid, p), ftp._Points(grid, q)
    lp, rp = ftp._interfaces(cores, pp)
    lq, rq = ftp._interfaces(cores, pq)
    wp, wq = train.evaluate(p), train.evaluate(q)
    a, b = np.ones(p.shape[0]), np.full(p.shape[0], 0.98)
    y = wp - b * wq + 0.01 * np.std(wp) * rng.standard_normal(p.shape[0])
    return cores, pp, pq, lp, rp, lq, rq, a, b, y


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ranks", default="20,30,40", help="comma list of TT ranks")
    ap.add_argument("--samples", type=int, default=60_000, help="sampled nodes (M)")
    ap.add_argument("--cores", default="2", help="comma list of the interior cores to update (0-based)")
    ap.add_argument("--rtol", type=float, default=1e-6, help="the Krylov solve's relative residual")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "ft_core_solve.json"))
    args = ap.parse_args()
    vf = load_value(PACKAGED_VALUE, Problem())
    rows = []
    for r in [int(x) for x in args.ranks.split(",")]:
        train = vf.value.round(0.0, r)
        cores, pp, pq, lp, rp, lq, rq, a, b, y = system(train, args.samples, 0)
        for k in [int(x) for x in args.cores.split(",")]:
            shape = cores[k].shape
            t0 = time.perf_counter()
            dense = ftp._solve_core(pp, pq, k, shape, lp[k], rp[k], lq[k], rq[k], a, b, y, cores[k], 1e-6,
                                    "galerkin")  # fmt: skip
            t_dense = time.perf_counter() - t0
            t0 = time.perf_counter()
            krylov = ftp._solve_core_iterative(pp, pq, k, shape, lp[k], rp[k], lq[k], rq[k], a, b, y, cores[k],
                                               1e-6, "galerkin", args.rtol)  # fmt: skip
            t_krylov = time.perf_counter() - t0
            diff = float(np.linalg.norm(krylov - dense) / np.linalg.norm(dense))
            rows.append({"rank": r, "core": k, "unknowns": int(np.prod(shape)), "dense_s": t_dense,
                         "krylov_s": t_krylov, "dense_over_krylov": t_dense / t_krylov,
                         "relative_difference": diff})  # fmt: skip
            print(f"rank {r:3d} core {k}: {np.prod(shape):6d} unknowns  dense {t_dense:7.2f} s  krylov "
                  f"{t_krylov:7.2f} s  ratio {t_dense / t_krylov:5.1f}x  solutions differ by {diff:.1e}",
                  file=sys.stderr, flush=True)  # fmt: skip
    write_text_atomic(args.out, json.dumps({"samples": args.samples, "rtol": args.rtol, "rows": rows}, indent=1)
                      + "\n")  # fmt: skip


if __name__ == "__main__":
    main()

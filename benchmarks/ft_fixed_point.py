"""How far a solved value function is from its own Bellman image, and how low-rank that image is.

A cross-approximated DP sweep only ever looks at its pivot nodes, so a solve can settle into a train that is a
fixed point *at the pivots* and nothing more. This script measures, at ``--samples`` random grid nodes of a value
file's grid (seeded; none of them chosen by a cross):

* the Bellman residual there, ``|| T v - v || / || T v ||`` of the stored function (the transform, as the solver's
  history reports it) and of v itself;
* the error of the control search, ``T v`` with the default search against a fine one (15^2 coarse, 3 zooms of
  7^2, 3 starts) at the first ``--search-samples`` nodes;
* how well *any* tensor train of rank r represents ``T v``: a least-squares fit (teneva's TT-ALS, an independent
  method, from a random start) on 5/6 of the samples, its error on the other 1/6, for several ranks and for several
  orders of the state variables in the train (the TT rank depends on the order); and the same for ``T v`` itself,
  without the log transform (a nonlinear transform of a low-rank function need not be low-rank).

    python benchmarks/ft_fixed_point.py [--value FILE] [--samples 48000] [--ranks 6 10 14] [--seed 0]

Without ``--value`` it uses the packaged value function. Writes benchmarks/results/ft_fixed_point.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import teneva  # noqa: E402

from autorot.dp import Problem  # noqa: E402
from autorot.dp.bellman import ControlSearch  # noqa: E402
from autorot.dp.semilag import sl_bellman  # noqa: E402
from autorot.dp.transform import TransformedValue  # noqa: E402
from autorot.io import PACKAGED_VALUE, load_value, write_text_atomic  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from recorded import recorded_path  # noqa: E402

NAMES = ("z", "v_x", "v_z", "theta", "q", "Omega")
ORDERS = ((0, 1, 2, 3, 4, 5), (0, 2, 5, 1, 3, 4), (4, 3, 1, 0, 2, 5))
FINE_SEARCH = ControlSearch(coarse=15, zoom=7, zooms=3, starts=3)
CHUNK = 4000


def bellman_image(problem, points, value, settings, search) -> np.ndarray:
    """T v (of v, not of the transform) at normalised points, in chunks."""
    out = np.empty(len(points))
    for a in range(0, len(points), CHUNK):
        vals, _, _ = sl_bellman(problem, points[a : a + CHUNK], value.evaluate, scheme=settings.scheme, search=search)
        out[a : a + CHUNK] = vals
        print(f"  T v: {min(a + CHUNK, len(points))}/{len(points)} nodes", file=sys.stderr, flush=True)
    return out


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def als_fit_errors(idx: np.ndarray, y: np.ndarray, shape: list[int], ranks, seed: int, orders=ORDERS) -> list[dict]:
    """Train/test relative errors of rank-r TT-ALS fits of y(idx) for each rank and variable order."""
    n_train = len(y) * 5 // 6
    rows = []
    for order in orders:
        p = idx[:, order]
        dims = [shape[i] for i in order]
        for r in ranks:
            t0 = time.perf_counter()
            fit = teneva.als(p[:n_train], y[:n_train], teneva.rand(dims, r, seed=seed), nswp=12, lamb=1e-6)
            rows.append({"order": [NAMES[i] for i in order], "rank": r,
                         "train_error": rel(teneva.get_many(fit, p[:n_train]), y[:n_train]),
                         "test_error": rel(teneva.get_many(fit, p[n_train:]), y[n_train:]),
                         "time_s": time.perf_counter() - t0})  # fmt: skip
            print(f"  ALS order {'-'.join(rows[-1]['order'])} rank {r}: test {rows[-1]['test_error']:.2e}",
                  file=sys.stderr, flush=True)  # fmt: skip
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", help="value file (default: the packaged one)")
    ap.add_argument("--samples", type=int, default=48000)
    ap.add_argument("--search-samples", type=int, default=3000)
    ap.add_argument("--ranks", type=int, nargs="+", default=[6, 10, 14])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="benchmarks/results/ft_fixed_point.json")
    args = ap.parse_args()
    problem = Problem()
    path = args.value or str(PACKAGED_VALUE)
    vf = load_value(path, problem)
    settings = vf.spec.settings()
    fwd = settings.transform.forward
    value = TransformedValue(vf.value, settings.transform)
    grid = vf.value.grid
    rng = np.random.default_rng(args.seed)
    idx = rng.integers(0, np.asarray(grid.shape), size=(args.samples, grid.ndim))
    points = grid.points(idx)

    t0 = time.perf_counter()
    tv = bellman_image(problem, points, value, settings, settings.search)
    t_bellman = time.perf_counter() - t0
    v_here = value.evaluate(points)
    stored, stored_image = fwd(v_here), fwd(tv)
    m = args.search_samples
    tv_fine = bellman_image(problem, points[:m], value, settings, FINE_SEARCH)
    fits = als_fit_errors(idx, stored_image, list(grid.shape), args.ranks, args.seed)
    raw_fits = als_fit_errors(idx, tv, list(grid.shape), args.ranks, args.seed, orders=ORDERS[:1])
    result = {
        "meta": {
            "value": recorded_path(path),
            "spec": asdict(vf.spec),
            "grid": list(grid.shape),
            "ranks": list(vf.value.ranks),
            "samples": args.samples,
            "seed": args.seed,
            "bellman_time_s": t_bellman,
        },  # fmt: skip
        "bellman_residual_stored": rel(stored, stored_image),
        "bellman_residual_value": rel(v_here, tv),
        "last_history_rel_residual": vf.history[-1].rel_residual if vf.history else None,
        "search_error": rel(tv[:m], tv_fine),
        "fine_search_lower_fraction": float(np.mean(tv_fine < tv[:m] - 1e-12)),
        "als_fits": fits,
        "als_fits_of_v": raw_fits,
    }
    write_text_atomic(args.out, json.dumps(result, indent=1) + "\n")
    print(f"value {path}: grid {list(grid.shape)}, ranks {list(vf.value.ranks)}, {args.samples} random nodes")
    print("| quantity | value |\n|---|---|")
    res = result["bellman_residual_stored"]
    print(f"| Bellman residual at random nodes, stored function (log transform) | {res:.2%} |")
    print(f"| same, of v | {result['bellman_residual_value']:.2%} |")
    if result["last_history_rel_residual"] is not None:
        print(f"| the solve's last reported relative change (over the cross's train) | "
              f"{result['last_history_rel_residual']:.2%} |")  # fmt: skip
    print(f"| control search error (default vs fine search, {m} nodes) | {result['search_error']:.2%} |")
    for f in fits:
        print(f"| rank-{f['rank']} TT-ALS fit of T v, order {'-'.join(f['order'])}: train / test error | "
              f"{f['train_error']:.2%} / {f['test_error']:.2%} |")  # fmt: skip
    for f in raw_fits:
        print(f"| rank-{f['rank']} TT-ALS fit of T v without the transform: train / test error | "
              f"{f['train_error']:.2%} / {f['test_error']:.2%} |")  # fmt: skip
    print(f"wrote {Path(args.out)}")


if __name__ == "__main__":
    main()

"""States per second of the batched 3-DOF right-hand side (batch 10^5, one core).

Run: python benchmarks/rhs.py   (prints a table and writes benchmarks/results/rhs.json)
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from autorot.model import ModelParams, induced_velocity, rhs  # noqa: E402

BATCH = 100_000
REPEATS = 5


def random_box_states(n: int, params: ModelParams, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Uniform samples of the planner's state and control box (spec planner.md sec. 1)."""
    om0 = params.vehicle.rotor_speed_nominal
    lo = np.array([-120.0, -5.0, -5.0, np.radians(-30), -0.5, 0.6 * om0])
    hi = np.array([0.0, 30.0, 25.0, np.radians(30), 0.5, 1.15 * om0])
    ulo, uhi = np.radians([-2.0, -10.0]), np.radians([16.0, 10.0])
    return rng.uniform(lo, hi, (n, 6)), rng.uniform(ulo, uhi, (n, 2))


def best_time(fn, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    params = ModelParams()
    x, u = random_box_states(BATCH, params, np.random.default_rng(0))
    rhs(x[:10], u[:10], params)  # compile / load the numba cache outside the timing
    t_rhs = best_time(lambda: rhs(x, u, params))
    t_inflow = best_time(lambda: induced_velocity(x, u, params))
    t_numpy = best_time(lambda: np.sin(x) * np.cos(u[:, :1]))  # a trivial numpy pass for scale
    rows = {
        "batch": BATCH,
        "rhs_states_per_s": BATCH / t_rhs,
        "inflow_solve_states_per_s": BATCH / t_inflow,
        "inflow_share_of_rhs": t_inflow / t_rhs,
        "rhs_time_over_trivial_numpy_pass": t_rhs / t_numpy,
    }
    print(f"{'quantity':40s} value")
    for k, v in rows.items():
        print(f"{k:40s} {v:,.3g}")
    out = Path(__file__).parent / "results" / "rhs.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()

"""Benchmark of the 6-DOF blade-element simulator: wall time for 10 s of simulated flight on one core.

Measured in one run:

* ``trim``         -- power-on level trim at the chosen speed (Newton/Broyden on revolution averages);
* ``flight``       -- 10 s of engine-off flight from that trim, frozen controls, RK4 with 5 deg of azimuth
                      per step (3.55 ms at 235 rpm, 2 820 steps, 11 280 right-hand-side evaluations);
* ``rhs``          -- one right-hand-side evaluation (15-DOF multibody, 4 x 12 blade elements, 6 x 8
                      tail-rotor stations, Pitt-Peters + VRS inflow, airframe), compiled;
* ``interpreted``  -- the same right-hand side and RK4 step with numba's JIT disabled
                      (``NUMBA_DISABLE_JIT=1``, i.e. the numpy code as written, in a subprocess) -- the
                      "before" of design.md rule 11; the "after" is the compiled figure.

The process is pinned to one core (``sched_setaffinity``) and BLAS threads are set to 1. Targets (issue 5):
10 s of flight in <= 5 s wall on one core. Writes ``benchmarks/results/sim6dof.json``.

Usage::

    .venv/bin/python benchmarks/sim6dof.py                 # 20 m/s, 3 repeats
    .venv/bin/python benchmarks/sim6dof.py --speed 0 --repeats 5
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402

from autorot import load_vehicle  # noqa: E402
from autorot.sim6dof import FrozenControls, HelicopterModel, Mode, Simulator, initial_state, trim_level_flight  # noqa: E402
from autorot.sim6dof.dynamics import rhs, rk4_step  # noqa: E402
from autorot.sim6dof.simulator import vehicle_hash  # noqa: E402

RESULTS = Path(__file__).parent / "results" / "sim6dof.json"

_INTERPRETED = r"""
import json, sys, time
import numpy as np
from autorot import load_vehicle
from autorot.sim6dof import HelicopterModel, trim_level_flight
from autorot.sim6dof.dynamics import rhs, rk4_step
from autorot.sim6dof.state import State
v = load_vehicle()
model = HelicopterModel.from_vehicle(v)
m = model.args()
x = np.zeros(model.layout.size); x[State.Q0] = 1.0; x[State.OMEGA] = v.rotor_speed_nominal
x[State.INFLOW_0] = 10.0; x[model.layout.beta] = 0.05
u = np.array([0.12, 0.0, 0.0, 0.15])
n = int(sys.argv[1])
t0 = time.perf_counter()
for _ in range(n):
    rhs(x, u, 0, m)
t1 = time.perf_counter()
for _ in range(max(1, n // 4)):
    x, _ = rk4_step(x, u, 0.0035, 0, m)
t2 = time.perf_counter()
print(json.dumps({"rhs_us": (t1 - t0) / n * 1e6, "step_ms": (t2 - t1) / max(1, n // 4) * 1e3}))
"""


def pin_one_core() -> str:
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        return "pinned to one core"
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return "not pinned (sched_setaffinity unavailable)"


def interpreted(n: int) -> dict:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", _INTERPRETED, str(n)], env=env, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=20.0, help="trim speed, m/s (default 20)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated flight, s (default 10)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--interpreted-calls", type=int, default=40, help="rhs calls timed without the JIT")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    pinning = pin_one_core()
    vehicle = load_vehicle("s58")
    model = HelicopterModel.from_vehicle(vehicle)
    m = model.args()

    t0 = time.perf_counter()
    trim = trim_level_flight(model, args.speed)  # also loads (or compiles, first time) the cached machine code
    first_trim = time.perf_counter() - t0
    trims, flights, steps = [], [], 0
    sim = Simulator(model)
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        trim = trim_level_flight(model, args.speed)
        trims.append(time.perf_counter() - t0)
        x0 = initial_state(model, trim, 3000.0)
        t0 = time.perf_counter()
        hist = sim.run(x0, FrozenControls(tuple(trim.controls)), args.duration, u0=trim.controls)
        flights.append(time.perf_counter() - t0)
        steps = hist.t.size - 1
    x = trim.state
    u = trim.controls
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        rhs(x, u, int(Mode.ENGINE_OFF), m)
    rhs_us = (time.perf_counter() - t0) / n * 1e6
    t0 = time.perf_counter()
    for _ in range(n // 4):
        rk4_step(x, u, sim.dt, int(Mode.ENGINE_OFF), m)
    step_ms = (time.perf_counter() - t0) / (n // 4) * 1e3
    slow = interpreted(args.interpreted_calls)
    best = min(flights)
    result = {
        "benchmark": "sim6dof",
        "vehicle": vehicle.name,
        "vehicle_hash": vehicle_hash(vehicle),
        "speed_mps": args.speed,
        "simulated_s": args.duration,
        "dt_s": sim.dt,
        "steps": steps,
        "rhs_evaluations": 4 * steps,
        "flight_wall_s_best": best,
        "flight_wall_s_all": flights,
        "steps_per_s": steps / best,
        "real_time_factor": args.duration / best,
        "trim_wall_s_best": min(trims),
        "trim_iterations": trim.iterations,
        "trim_evaluations": trim.evaluations,
        "first_trim_wall_s_incl_cache_load_or_compile": first_trim,
        "rhs_us_compiled": rhs_us,
        "rk4_step_ms_compiled": step_ms,
        "rhs_us_interpreted": slow["rhs_us"],
        "rk4_step_ms_interpreted": slow["step_ms"],
        "jit_speedup_rhs": slow["rhs_us"] / rhs_us,
        "interpreted_flight_wall_s_estimate": slow["step_ms"] * 1e-3 * steps,
        "target_wall_s": 5.0,
        "meets_target": best <= 5.0,
        "cpu": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "cores": pinning,
    }
    print(f"6-DOF S-58, {args.duration:g} s engine-off flight from {args.speed:g} m/s trim, {pinning}")
    print(f"  flight : {best:7.3f} s wall (best of {args.repeats}), {steps} RK4 steps of {sim.dt * 1e3:.2f} ms, "
          f"{steps / best:,.0f} steps/s, {args.duration / best:.1f}x real time   [target <= 5 s]")
    print(f"  trim   : {min(trims):7.3f} s wall ({trim.iterations} iterations, {trim.evaluations} evaluations)")
    print(f"  rhs    : {rhs_us:7.1f} us compiled, {slow['rhs_us']:9.0f} us interpreted "
          f"(x{slow['rhs_us'] / rhs_us:.0f}); RK4 step {step_ms:.3f} ms compiled")
    print(f"  without the JIT the flight would take ~{slow['step_ms'] * 1e-3 * steps:.0f} s")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    tmp.replace(args.out)
    print(f"  wrote {args.out}", file=sys.stderr)
    return result


if __name__ == "__main__":
    main()

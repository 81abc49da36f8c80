"""Planner speed: median time per trajectory over the seven paper cases, compiled vs numpy greedy control.

Per case, with the value function already loaded: the greedy ``plan`` (``repair_with=None``: greedy
semi-Lagrangian control every 0.05 s, RK4, touchdown location, Hermite smoothing, verdict and cost) with the
compiled greedy control
(:mod:`autorot.planning._fast_policy`, its default reader: dense up to 2^24 grid nodes), the same kernel reading
the train's cores (``reader="train"``), and the numpy reference path (``ValuePolicy(..., compiled=False)``), and,
in the same run, a bare RK4 rollout of the same number of steps with fixed controls (``model.simulate``): the
floor the model's right-hand side sets; and the planner's default, the greedy plan with the rollout repair
of a plan that does not land (:mod:`autorot.planning.repair`; its continuations fly in lock-step batches on
numba's threads); the compiled plan with every candidate integrated (``ControlSearch(reuse=False)``: what
reusing the zoom points on the previous level's grid saves). The compiled plans are timed twice: with numba's
threads (each step's search shares its candidates among them, the default when there is more than one) and on
one thread. Reported: the median over the cases of each case's median time, the ratios, the policy's share,
whether the two paths give the same trajectory, and the compile time (building the compiled policy and its
first call in this process, from numba's disk cache if present, and the same in a subprocess with an empty
cache).

    python benchmarks/plan.py [--value FILE] [--repeats 5] [--numpy-repeats 1] [--integrator euler] [--no-cold]

Without ``--value`` it solves a small value function first (N = 6, r 4, 4 semi-Lagrangian sweeps, log
transform). Writes benchmarks/results/plan.json.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from autorot.dp import ControlSearch, Problem  # noqa: E402
from autorot.dp.ftsolve import FTSettings, solve_ft  # noqa: E402
from autorot.dp.semilag import SemiLagrangian  # noqa: E402
from autorot.dp.transform import TransformedValue, ValueTransform  # noqa: E402
from autorot.io import load_value, problem_grid, write_text_atomic  # noqa: E402
from autorot.model.integrate import simulate  # noqa: E402
from autorot.planning import _fast_policy  # noqa: E402
from autorot.planning.cases import case_state  # noqa: E402
from autorot.planning.planner import plan  # noqa: E402
from autorot.planning.policy import ValuePolicy  # noqa: E402

PAPER_CASES = ("1", "2", "3", "4", "6a", "6b", "6c")
TARGET_MS = 10.0  # issue 8: <= 10 ms median per trajectory (a planner at 50 Hz or more)

COLD_SNIPPET = """
import time, numpy as np
from autorot.dp import Problem
from autorot.dp.semilag import SemiLagrangian
from autorot.ft import FunctionTrain, Grid
from autorot.planning._fast_policy import CompiledSLPolicy
p = Problem()
v = FunctionTrain.constant(Grid(nodes=[np.linspace(a, b, 3) for a, b in zip(p.lower, p.upper)]), 1.0)
t0 = time.perf_counter()
fast = CompiledSLPolicy(p, v, SemiLagrangian())  # compiles the kernel
fast.bellman(0.5 * (p.lower + p.upper)[None])
print(time.perf_counter() - t0)
"""


def small_value(problem: Problem) -> tuple[TransformedValue, SemiLagrangian, dict]:
    """A small semi-Lagrangian FT value function (not converged; enough for timing and for landings)."""
    scheme = SemiLagrangian()
    settings = FTSettings(r_max=4, cross_sweeps=1, scheme=scheme, transform=ValueTransform(kind="log"))
    t0 = time.perf_counter()
    res = solve_ft(problem, problem_grid(problem, 6, z_power=2.0), max_iterations=4, settings=settings)
    info = {"source": "built: N = 6, r_max 4, 4 sweeps, log transform", "build_s": time.perf_counter() - t0}
    return TransformedValue(res.value, settings.transform), scheme, info


def cache_present() -> bool:
    cache = Path(_fast_policy.__file__).parent / "__pycache__"
    return any(cache.glob("_fast_policy.*.nbi"))


def cold_compile_s() -> float:
    """First call of the kernel in a fresh process with an empty numba cache (the model's kernels compile too)."""
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        out = subprocess.run([sys.executable, "-c", COLD_SNIPPET], capture_output=True, text=True, check=True, env=env)
    return float(out.stdout.split()[-1])


def timed(fn, repeats: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def _state_difference(a, b) -> float:
    """Largest state difference of two plans' trajectories (inf if their lengths differ)."""
    if a.trajectory.x.shape != b.trajectory.x.shape:
        return float("inf")
    return float(np.max(np.abs(a.trajectory.x - b.trajectory.x)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", help="a value file (autorot solve / io.save_value) for the default Problem()")
    ap.add_argument("--repeats", type=int, default=5, help="timed plans per case, compiled path and bare RK4")
    ap.add_argument("--numpy-repeats", type=int, default=1, help="timed plans per case, numpy path (slow)")
    ap.add_argument("--integrator", choices=["heun", "euler"], help="override the scheme's integrator")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-compile subprocess")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "plan.json"))
    args = ap.parse_args()
    if args.repeats < 1 or args.numpy_repeats < 1:
        ap.error(f"--repeats {args.repeats} / --numpy-repeats {args.numpy_repeats}: must be >= 1")
    problem = Problem()
    if args.value:
        vf = load_value(args.value, problem)
        scheme = vf.spec.semi_lagrangian()
        if scheme is None:
            ap.error(f"--value {args.value}: solved with the Markov chain scheme; this benchmark is for the "
                     "semi-Lagrangian planner")  # fmt: skip
        value, info = vf.values(), {"source": str(args.value), "spec": asdict(vf.spec)}
    else:
        value, scheme, info = small_value(problem)
    if args.integrator:
        scheme = replace(scheme, integrator=args.integrator)
    info["ranks"] = list(value.train.ranks)
    info["grid"] = list(value.train.grid.shape)

    had_cache = cache_present()
    t0 = time.perf_counter()
    fast = ValuePolicy(problem, value, scheme=scheme)  # builds the compiled kernel (numba's disk cache, or compiles)
    fast.normalized(0.5 * (np.asarray(problem.lower) + np.asarray(problem.upper)))
    first_call = time.perf_counter() - t0
    by_train = ValuePolicy(problem, value, scheme=scheme, reader="train")
    # every candidate integrated (ControlSearch.reuse off): what reusing the zoom points on the previous level's
    # grid saves
    every = ValuePolicy(problem, value, scheme=scheme, search=ControlSearch(reuse=False))
    slow = ValuePolicy(problem, value, scheme=scheme, compiled=False)
    cold = None if args.no_cold else cold_compile_s()

    rows = []
    u_fixed = problem.denormalize_control(0.5 * (np.asarray(problem.control_lower) + np.asarray(problem.control_upper)))
    for case in PAPER_CASES:
        x0 = case_state(case, problem.model.vehicle)
        t_fast, res = timed(lambda x0=x0: plan(x0, problem, fast, repair_with=None), args.repeats)
        steps = len(res.trajectory.u)
        threads = numba.get_num_threads()
        numba.set_num_threads(1)  # the same plans with each step's candidates on one thread
        t_one, res_one = timed(lambda x0=x0: plan(x0, problem, fast, repair_with=None), args.repeats)
        numba.set_num_threads(threads)
        t_train, res_train = timed(lambda x0=x0: plan(x0, problem, by_train, repair_with=None), args.repeats)
        t_every, res_every = timed(lambda x0=x0: plan(x0, problem, every, repair_with=None), args.repeats)
        t_slow, res_slow = timed(lambda x0=x0: plan(x0, problem, slow, repair_with=None), args.numpy_repeats)
        t_default, res_default = timed(lambda x0=x0: plan(x0, problem, fast), args.repeats)
        t_bare, _ = timed(lambda x0=x0, n=steps: simulate(x0, u_fixed, 0.05, 0.05 * n, problem.model), args.repeats)
        xs = problem.normalize(res.trajectory.x[:-1])
        before = fast.drift_evaluations
        numba.set_num_threads(1)  # the greedy control alone, on one thread as inside a plan
        t_policy, _ = timed(lambda xs=xs: fast.normalized(xs), args.repeats)
        numba.set_num_threads(threads)
        drifts_per_step = (fast.drift_evaluations - before) / (args.repeats * steps)
        diff = _state_difference(res, res_slow)
        diff_train = _state_difference(res, res_train)
        rows.append({
            "case": case, "steps": steps, "termination": res.trajectory.termination.value,
            "landed_safely": res.landed_safely, "compiled_ms": 1e3 * t_fast,
            "compiled_one_thread_ms": 1e3 * t_one, "one_thread_over_threads": t_one / t_fast,
            "same_as_one_thread": bool(np.array_equal(res.trajectory.x, res_one.trajectory.x)),
            "repaired": res_default.repair is not None, "with_repair_ms": 1e3 * t_default,
            "with_repair_landed_safely": res_default.landed_safely, "train_reader_ms": 1e3 * t_train,
            "numpy_ms": 1e3 * t_slow, "train_reader_over_compiled": t_train / t_fast,
            "bare_rk4_ms": 1e3 * t_bare, "policy_ms": 1e3 * t_policy, "policy_us_per_step": 1e6 * t_policy / steps,
            "compiled_over_bare_rk4": t_fast / t_bare, "numpy_over_compiled": t_slow / t_fast,
            "drift_evaluations_per_step": drifts_per_step, "max_state_difference_numpy_vs_compiled": diff,
            "max_state_difference_train_reader_vs_compiled": diff_train,
            "every_candidate_ms": 1e3 * t_every, "every_candidate_over_compiled": t_every / t_fast,
            "max_state_difference_every_candidate_vs_compiled": _state_difference(res, res_every),
        })  # fmt: skip
        r = rows[-1]
        sys.stderr.write(f"case {case:3s} {steps:4d} steps  compiled {r['compiled_ms']:8.1f} ms (one thread "
                         f"{r['compiled_one_thread_ms']:.1f})  train reader "
                         f"{r['train_reader_ms']:8.1f} ms  numpy "
                         f"{r['numpy_ms']:8.1f} ms  bare RK4 {r['bare_rk4_ms']:6.1f} ms  policy "
                         f"{r['policy_us_per_step']:6.0f} us/step  diff {diff:.1e}  with repair "
                         f"{r['with_repair_ms']:8.1f} ms{' (repaired)' if r['repaired'] else ''}\n")  # fmt: skip

    def med(key: str) -> float:
        return statistics.median(r[key] for r in rows)

    summary = {
        "median_compiled_ms": med("compiled_ms"),
        "median_compiled_one_thread_ms": med("compiled_one_thread_ms"),
        "median_every_candidate_ms": med("every_candidate_ms"),
        "every_candidate_over_compiled": med("every_candidate_over_compiled"),
        "max_state_difference_every_candidate_vs_compiled": max(r["max_state_difference_every_candidate_vs_compiled"]
                                                                 for r in rows),  # fmt: skip
        "one_thread_over_threads": med("one_thread_over_threads"),
        "threads_same_trajectories": all(r["same_as_one_thread"] for r in rows),
        "median_with_repair_ms": med("with_repair_ms"),
        "repaired_cases": [r["case"] for r in rows if r["repaired"]],
        "repaired_ms": [r["with_repair_ms"] for r in rows if r["repaired"]],
        "with_repair_landed_safely": sum(r["with_repair_landed_safely"] for r in rows),
        "numba_threads": numba.get_num_threads(),
        "reader": fast._fast.reader,
        "median_train_reader_ms": med("train_reader_ms"),
        "train_reader_over_compiled": med("train_reader_over_compiled"),
        "median_numpy_ms": med("numpy_ms"),
        "median_bare_rk4_ms": med("bare_rk4_ms"),
        "median_steps": med("steps"),
        "median_policy_us_per_step": med("policy_us_per_step"),
        "compiled_over_bare_rk4": med("compiled_over_bare_rk4"),
        "numpy_over_compiled": med("numpy_over_compiled"),
        "policy_share_of_one_thread_plan": statistics.median(r["policy_ms"] / r["compiled_one_thread_ms"]
                                                             for r in rows),  # fmt: skip
        "drift_evaluations_per_step": med("drift_evaluations_per_step"),
        "same_trajectories": all(max(r["max_state_difference_numpy_vs_compiled"],
                                     r["max_state_difference_train_reader_vs_compiled"]) <= 1e-9 for r in rows),
        "target_ms": TARGET_MS,
        "meets_target": med("compiled_ms") <= TARGET_MS,
        "first_call_s": first_call,
        "first_call_from_disk_cache": had_cache,
        "cold_compile_s": cold,
        "load_average_1min": os.getloadavg()[0],
    }  # fmt: skip
    meta = {"value": info, "scheme": asdict(scheme), "cpu_count": os.cpu_count(), "python": sys.version.split()[0]}
    print(f"{'case':5s} {'steps':>5s} {'compiled ms':>12s} {'numpy ms':>10s} {'bare RK4 ms':>12s} {'ratio':>7s}")
    for r in rows:
        print(f"{r['case']:5s} {r['steps']:5d} {r['compiled_ms']:12.2f} {r['numpy_ms']:10.1f} {r['bare_rk4_ms']:12.2f} "
              f"{r['compiled_over_bare_rk4']:7.1f}")  # fmt: skip
    for k, v in summary.items():
        print(f"{k:34s} {v if isinstance(v, bool | str | list) or v is None else f'{v:.4g}'}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out, json.dumps({"meta": meta, "summary": summary, "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()

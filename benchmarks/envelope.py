"""The planner over the paper's cases and an envelope of initial states; the paper's figures from our runs.

With the default value function (the user's cache, the packaged file, or a solve: ``autorot.io.default_value``)
or ``--value FILE``:

* the seven paper cases (planner.md §6) and the 6-DOF start: touchdown, verdict by eqs 21/28, minimum rotor
  speed, whether the plan left the box; Fig. 4 (cases 1-4) and Fig. 6 (100/95/90 % rotor-speed entries) as PNG;
* an envelope study: ``--states`` (default 200) initial states drawn (seeded) from heights 40-120 m, forward
  speed 0-30 m/s, descent 0-5 m/s, rotor speed 90-100 %, level attitude, no pitch rate; the fraction that lands
  safely and, for each failure, its reason (``autorot.planning.repair.failure_reason``: the first limit exceeded
  at touchdown, in the order v_z, v_x, theta, q; a touchdown state outside the box; or the plan's termination:
  left the box, time limit), for the greedy plans and after the planner's rollout repair of those that do not
  land (the same run: a plan with ``repair`` set is a repaired greedy plan), with the repairs' plan times;
* Fig. 3 (convergence history of the value function's solve).

Run: python benchmarks/envelope.py [--value FILE] [--states 200] [--seed 0] [--figures docs]
Writes benchmarks/results/envelope.json.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from autorot.dp import Problem
from autorot.io import default_value, load_value, write_text_atomic
from autorot.planning.cases import CASES, case_state
from autorot.planning.planner import plan
from autorot.planning.repair import failure_reason

ENVELOPE = {"height_m": (40.0, 120.0), "vx_mps": (0.0, 30.0), "vz_mps": (0.0, 5.0), "rotor_pct": (90.0, 100.0)}


def greedy_failure(result) -> str | None:
    """Why the greedy plan (before any repair) did not land; None if it did."""
    return None if result.repair is None else result.repair.greedy_reason


def envelope_states(n: int, seed: int, omega0: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    h = rng.uniform(*ENVELOPE["height_m"], n)
    vx = rng.uniform(*ENVELOPE["vx_mps"], n)
    vz = rng.uniform(*ENVELOPE["vz_mps"], n)
    rot = rng.uniform(*ENVELOPE["rotor_pct"], n) / 100.0
    return np.stack([-h, vx, vz, np.zeros(n), np.zeros(n), rot * omega0], axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", help="value file (default: the default value function)")
    ap.add_argument("--states", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--figures", help="folder for fig3/fig4/fig6 PNG files (needs matplotlib)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "envelope.json"))
    ap.add_argument("--touchdown", choices=("reference", "wheel"), default="reference",
                    help="the problem's height: the reference point's (default) or the lowest wheel's")
    args = ap.parse_args()
    problem = Problem.with_touchdown(args.touchdown)
    vf = load_value(args.value, problem) if args.value else default_value(problem, progress=print)
    policy = vf.policy(problem)
    omega0 = problem.model.vehicle.rotor_speed_nominal
    t0 = time.perf_counter()
    plan(case_state("1", problem.model.vehicle), problem, policy)  # compile the greedy kernel once
    compile_s = time.perf_counter() - t0

    cases = {}
    for name in CASES:
        r = plan(case_state(name, problem.model.vehicle), problem, policy)
        d = r.to_dict()
        keys = ("landed_safely", "touchdown", "min_rotor_pct", "termination", "cost", "plan_time_s")
        cases[name] = {k: d[k] for k in keys} | {"failure": failure_reason(r.trajectory, problem),
                                                     "greedy_failure": greedy_failure(r)}
        td = d["touchdown"] or {}
        print(f"case {name:5s} {'SAFE' if d['landed_safely'] else 'unsafe':6s} {d['termination']:10s} "
              f"v_z {td.get('vz_mps', math.nan):6.2f} v_x {td.get('vx_mps', math.nan):6.2f} "
              f"theta {td.get('theta_deg', math.nan):6.1f} q {td.get('q_degps', math.nan):6.1f} "
              f"min rotor {d['min_rotor_pct']:5.1f} %", file=sys.stderr)  # fmt: skip

    x0s = envelope_states(args.states, args.seed, omega0)
    reasons: Counter[str] = Counter()
    greedy_reasons: Counter[str] = Counter()
    repair_s = []
    rows = []
    try:
        from tqdm import tqdm

        it = tqdm(x0s, desc="envelope", unit="plan", file=sys.stderr)
    except ImportError:  # tqdm is a runtime dependency; this keeps the script usable without it
        it = x0s
    for x0 in it:
        r = plan(x0, problem, policy)
        why = failure_reason(r.trajectory, problem)
        reasons[why or "safe"] += 1
        greedy_reasons[greedy_failure(r) or "safe"] += 1
        if r.repair is not None:
            repair_s.append(r.plan_time_s)
        rows.append({"height_m": float(-x0[0]), "vx_mps": float(x0[1]), "vz_mps": float(x0[2]),
                     "rotor_pct": float(100 * x0[5] / omega0), "landed_safely": r.landed_safely,
                     "failure": why, "greedy_failure": greedy_failure(r),
                     "plan_time_s": r.plan_time_s})  # fmt: skip
    safe = reasons["safe"]
    summary = {
        "value_spec": vf.spec.__dict__ | {"levels": list(vf.spec.levels)},
        "value_status": vf.status,
        "compile_s": compile_s,
        "cases": cases,
        "cases_safe": sum(c["landed_safely"] for c in cases.values()),
        "envelope": ENVELOPE,
        "states": args.states,
        "seed": args.seed,
        "safe_fraction": safe / args.states,
        "failures": {k: v for k, v in reasons.items() if k != "safe"},
        "greedy_safe_fraction": greedy_reasons["safe"] / args.states,
        "greedy_failures": {k: v for k, v in greedy_reasons.items() if k != "safe"},
        "repair_attempts": len(repair_s),
        "repair_plan_time_s_median": float(np.median(repair_s)) if repair_s else None,
        "repair_plan_time_s_max": float(np.max(repair_s)) if repair_s else None,
        "rows": rows,
    }
    print(f"envelope, greedy plans: {greedy_reasons['safe']}/{args.states} land; failures "
          f"{dict(summary['greedy_failures'])}", file=sys.stderr)  # fmt: skip
    print(f"envelope, after the rollout repair: {safe}/{args.states} safe ({100 * safe / args.states:.1f} %); "
          f"failures {dict(summary['failures'])}", file=sys.stderr)  # fmt: skip
    if repair_s:
        print(f"repair attempts {len(repair_s)}: plan time median {np.median(repair_s):.2f} s, max "
              f"{np.max(repair_s):.2f} s", file=sys.stderr)  # fmt: skip
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out, json.dumps(summary, indent=1))
    if args.figures:
        from autorot.plotting import plot_convergence, plot_plans

        folder = Path(args.figures)
        folder.mkdir(parents=True, exist_ok=True)
        four = [plan(case_state(c, problem.model.vehicle), problem, policy) for c in ("1", "2", "3", "4")]
        plot_plans(four, folder / "fig4_cases.png", labels=[f"case {c}" for c in "1234"],
                   title="Fig. 4: FT-DP plans of cases 1-4 (dotted: safe-landing limits)")  # fmt: skip
        six = [plan(case_state(c, problem.model.vehicle), problem, policy) for c in ("6a", "6b", "6c")]
        plot_plans(six, folder / "fig6_rotor_entries.png", labels=["100 %", "95 %", "90 %"],
                   title="Fig. 6: entries at 100/95/90 % rotor speed (90 m, 20 m/s)")  # fmt: skip
        plot_convergence([vf.history], folder / "fig3_convergence.png",
                         labels=[f"N = {','.join(map(str, vf.spec.levels))}, r <= {vf.spec.r_max}"])  # fmt: skip


if __name__ == "__main__":
    main()

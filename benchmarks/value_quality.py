"""What a value function's plans are worth: landings with margin, the envelope, and the cost against IPOPT.

For a value file (default: the packaged one), in one run:

* the eight starts (the paper's cases 1, 2, 3, 4, 6a, 6b, 6c and the 6-DOF start): the greedy plan (no repair)
  and the planner's default (greedy, repaired by rollouts where it does not land): verdict, touchdown state,
  minimum rotor speed, and whether the touchdown keeps a margin inside the limits (``MARGIN``: v_z <= 1.5 m/s,
  |v_x| <= 2.5 m/s, theta <= 10.5 deg, rotor >= 62 %);
* the 200-state envelope of benchmarks/envelope.py (same seeded states): greedy and repaired safe fractions,
  repair times;
* with ``--ipopt``: the direct method (CasADi + IPOPT) on the seven paper cases, both trajectories re-simulated
  and costed by the same J (:func:`autorot.analysis.compare.compare`): the ratio of the summed J.

    python benchmarks/value_quality.py [--value FILE] [--states 200] [--ipopt] [--label NAME]
    python benchmarks/value_quality.py --wind 5 --value value-wind+5.npz   # a member solved for a 5 m/s tailwind

``--wind W`` plans (and flies the starts and the envelope) on the model with a steady along-track wind of W m/s
(tailwind positive; touchdowns judged over the ground); the value file must be solved for it
(benchmarks/studies/wind_family.py --wind W, the default at 5 and -5: the packaged family's members).

Writes benchmarks/results/value_quality[-LABEL].json.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from autorot.io import FAMILY_WINDS, family_member_path, family_member_problem, load_value, write_text_atomic
from autorot.planning.cases import CASES, case_state
from autorot.planning.planner import plan

sys.path.insert(0, str(Path(__file__).parent))
from envelope import envelope_states  # noqa: E402  (the same seeded envelope)
from problem_options import add_problem_option, problem_from  # noqa: E402
from recorded import recorded_path  # noqa: E402

MARGIN = {"vz_mps": 1.5, "vx_mps": 2.5, "theta_deg": 10.5, "rotor_pct": 62.0}
PAPER_CASES = ("1", "2", "3", "4", "6a", "6b", "6c")


def with_margin(touchdown: dict | None, min_rotor_pct: float) -> bool:
    """Whether a touchdown keeps the margin ``MARGIN`` inside the safe-landing limits."""
    if not touchdown:
        return False
    return (touchdown["vz_mps"] <= MARGIN["vz_mps"] and abs(touchdown["vx_mps"]) <= MARGIN["vx_mps"]
            and abs(touchdown["theta_deg"]) <= MARGIN["theta_deg"]
            and min_rotor_pct >= MARGIN["rotor_pct"])  # fmt: skip


def start_row(result) -> dict:
    d = result.to_dict()
    td = d["touchdown"]
    return {"landed_safely": bool(d["landed_safely"]), "with_margin": bool(d["landed_safely"])
            and with_margin(td, d["min_rotor_pct"]), "touchdown": td, "min_rotor_pct": d["min_rotor_pct"],
            "cost": d["cost"], "plan_time_s": d["plan_time_s"], "termination": d["termination"]}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", help="value file (default: the packaged one)")
    ap.add_argument("--states", type=int, default=200, help="envelope states (0: the 8 starts only)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ipopt", action="store_true", help="also the direct method on the seven paper cases")
    ap.add_argument("--label", default="", help="suffix of the JSON file name")
    ap.add_argument("--touchdown", choices=("reference", "wheel"), default="reference",
                    help="the problem's height: the reference point's (default) or the lowest wheel's")
    ap.add_argument("--wind", type=float, default=0.0,
                    help="steady along-track wind, m/s (tailwind positive; default 0: still air)")
    add_problem_option(ap)
    args = ap.parse_args()
    if args.states < 0:
        ap.error(f"--states {args.states}: must be 0 (the 8 starts only) or more")
    problem = family_member_problem(args.wind, 1.0, problem_from(ap, args))
    if args.value is None and args.wind not in FAMILY_WINDS:
        ap.error(f"--wind {args.wind:g}: no packaged member there (members at {FAMILY_WINDS}); give --value FILE")
    path = args.value or str(family_member_path(args.wind))
    vf = load_value(path, problem)
    policy = vf.policy(problem)
    veh = problem.model.vehicle
    plan(case_state("1", veh), problem, policy)  # the kernels' one-time load, outside every timing
    out: dict = {"value": recorded_path(path), "wind_x_mps": args.wind, "grid_shape": list(vf.value.grid.shape),
                 "ranks": list(vf.value.ranks), "margin": MARGIN, "starts": {}}  # fmt: skip
    for name in CASES:
        x0 = case_state(name, veh)
        greedy = start_row(plan(x0, problem, policy, repair_with=None))
        repaired = start_row(plan(x0, problem, policy))
        out["starts"][name] = {"greedy": greedy, "repaired": repaired}
        td = greedy["touchdown"] or {}
        print(f"start {name:5s} greedy {'SAFE' if greedy['landed_safely'] else 'unsafe':6s}"
              f"{' margin' if greedy['with_margin'] else '       '} v_z {td.get('vz_mps', math.nan):5.2f} "
              f"v_x {td.get('vx_mps', math.nan):5.2f} theta {td.get('theta_deg', math.nan):5.1f} "
              f"rotor min {greedy['min_rotor_pct']:5.1f} %  J {greedy['cost']:8.1f} | repaired "
              f"{'SAFE' if repaired['landed_safely'] else 'unsafe'}", file=sys.stderr)  # fmt: skip
    st = out["starts"].values()
    out["starts_greedy_safe"] = sum(s["greedy"]["landed_safely"] for s in st)
    out["starts_greedy_with_margin"] = sum(s["greedy"]["with_margin"] for s in st)
    out["starts_repaired_safe"] = sum(s["repaired"]["landed_safely"] for s in st)

    x0s = envelope_states(args.states, args.seed, veh.rotor_speed_nominal)
    greedy_safe = repaired_safe = 0
    repair_s = []
    greedy_ms = []
    for x0 in tqdm(x0s, desc="envelope", unit="state", file=sys.stderr, disable=not len(x0s)):
        g = plan(x0, problem, policy, repair_with=None)
        greedy_safe += g.landed_safely
        greedy_ms.append(1e3 * g.plan_time_s)
        if g.landed_safely:
            repaired_safe += 1
            continue
        t = time.perf_counter()
        r = plan(x0, problem, policy)
        repair_s.append(time.perf_counter() - t)
        repaired_safe += r.landed_safely
    out.update({"envelope_states": args.states, "envelope_seed": args.seed,
                "envelope_greedy_safe_fraction": greedy_safe / args.states if args.states else None,
                "envelope_repaired_safe_fraction": repaired_safe / args.states if args.states else None,
                "envelope_greedy_plan_ms_median": float(np.median(greedy_ms)) if greedy_ms else None,
                "repair_time_s_median": float(np.median(repair_s)) if repair_s else None,
                "repair_time_s_max": float(np.max(repair_s)) if repair_s else None})  # fmt: skip

    if args.ipopt:
        from autorot.analysis.compare import compare
        from autorot.baselines.direct import DirectSolver

        solver = DirectSolver(problem)
        rows = {}
        for name in PAPER_CASES:
            c = compare(case_state(name, veh), problem, policy, solver=solver).to_dict()
            rows[name] = {"value_cost": c["ftdp"]["cost"], "direct_cost": c["direct"]["cost"],
                          "direct_safe": c["direct"]["landed_safely"], "value_safe": c["ftdp"]["landed_safely"]}
            print(f"case {name:3s} J value {rows[name]['value_cost']:8.1f}  J IPOPT {rows[name]['direct_cost']:8.1f}",
                  file=sys.stderr)  # fmt: skip
        jv = sum(r["value_cost"] for r in rows.values())
        jd = sum(r["direct_cost"] for r in rows.values())
        out.update({"ipopt_cases": rows, "cost_sum_value": jv, "cost_sum_ipopt": jd, "cost_ratio_summed": jv / jd})
    for k, v in out.items():
        if k not in ("starts", "ipopt_cases", "margin"):
            print(f"{k:34s} {v}")
    name = "value_quality" + (f"-{args.label}" if args.label else "") + ".json"
    write_text_atomic(Path(__file__).parent / "results" / name, json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""What knowing the wind is worth to the 3-DOF plans: greedy landings of the 8 starts in a steady wind, planned
with the still-air value function against the value-function family blended at the wind.

Both plan on the model with the wind (the rollout's dynamics are the windy model's); they differ in the value
function the greedy search reads: the packaged (still-air) one, or :meth:`autorot.io.ValueFamily.packaged`'s
blend at the wind (the members at -5, 0 and 5 m/s, benchmarks/studies/wind_family.py). Touchdowns are judged
ground-relative (eq 28), no repair.

    python benchmarks/wind_planning.py [--winds -5,-2.5,0,2.5,5]

Writes benchmarks/results/wind_planning.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from autorot.dp import Problem
from autorot.io import PACKAGED_VALUE, ValueFamily, load_value, write_text_atomic
from autorot.planning.cases import CASES, case_state
from autorot.planning.planner import plan
from autorot.planning.policy import ValuePolicy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--winds", default="-5,-2.5,0,2.5,5", help="steady along-track winds, m/s (tailwind positive)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "wind_planning.json"))
    args = ap.parse_args()
    winds = [float(w) for w in args.winds.split(",")]
    family = ValueFamily.packaged()
    still = load_value(PACKAGED_VALUE, Problem())
    rows = []
    for wind in winds:
        problem = family.problem(wind)
        policies = {"still-air value": ValuePolicy(problem, still.values(), scheme=still.spec.semi_lagrangian()),
                    "family at the wind": family.policy(wind)}  # fmt: skip
        for name, policy in policies.items():
            for case in CASES:
                r = plan(case_state(case, problem.model.vehicle), problem, policy, repair_with=None).to_dict()
                td = r["touchdown"] or {}
                rows.append({"wind_x_mps": wind, "value": name, "case": case, "landed_safely": r["landed_safely"],
                             "touchdown": r["touchdown"], "min_rotor_pct": r["min_rotor_pct"],
                             "termination": r["termination"]})  # fmt: skip
                print(f"wind {wind:+5.1f} {name:18s} {case:5s} {'SAFE' if r['landed_safely'] else 'unsafe':6s} "
                      f"v_x {td.get('vx_mps', float('nan')):5.2f} v_z {td.get('vz_mps', float('nan')):5.2f} "
                      f"rotor min {r['min_rotor_pct']:5.1f} %", file=sys.stderr)  # fmt: skip
    summary = {f"{w:+g} m/s, {name}": sum(r["landed_safely"] for r in rows if r["wind_x_mps"] == w
                                          and r["value"] == name) for w in winds for name in
               ("still-air value", "family at the wind")}  # fmt: skip
    for k, v in summary.items():
        print(f"{k:34s} {v} of {len(CASES)}")
    write_text_atomic(args.out, json.dumps({"safe": summary, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()

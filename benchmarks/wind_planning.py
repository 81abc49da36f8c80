"""What knowing the wind and the mass is worth to the 3-DOF plans: greedy landings of the 8 starts in a steady
wind and at a gross mass, planned with the packaged value function (still air, the vehicle's mass) against the
value-function family blended at the wind and mass.

Both plan on the model with the wind and mass (the rollout's dynamics are that model's); they differ in the value
function the greedy search reads: the packaged one, or :meth:`autorot.io.ValueFamily.packaged`'s blend at the
wind and mass (members at -5, 0 and 5 m/s and 0.9, 1 and 1.1 times the mass, benchmarks/studies/wind_family.py).
Touchdowns are judged ground-relative (eq 28), no repair.

    python benchmarks/wind_planning.py [--winds -5,-2.5,0,2.5,5] [--masses 0.9,1,1.1]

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
    ap.add_argument("--masses", default="0.9,1,1.1", help="gross masses, fractions of the vehicle's")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "wind_planning.json"))
    args = ap.parse_args()
    winds = [float(w) for w in args.winds.split(",")]
    masses = [float(m) for m in args.masses.split(",")]
    family = ValueFamily.packaged()
    still = load_value(PACKAGED_VALUE, Problem())
    names = ("packaged value", "family at the wind and mass")
    rows = []
    for mass in masses:
        for wind in winds:
            problem = family.problem(wind, mass)
            policies = dict(zip(names, (ValuePolicy(problem, still.values(), scheme=still.spec.semi_lagrangian()),
                                        family.policy(wind, mass)), strict=True))  # fmt: skip
            for name, policy in policies.items():
                for case in CASES:
                    r = plan(case_state(case, problem.model.vehicle), problem, policy, repair_with=None).to_dict()
                    td = r["touchdown"] or {}
                    rows.append({"wind_x_mps": wind, "mass_factor": mass, "value": name, "case": case,
                                 "landed_safely": r["landed_safely"], "touchdown": r["touchdown"],
                                 "min_rotor_pct": r["min_rotor_pct"], "termination": r["termination"]})  # fmt: skip
                    print(f"wind {wind:+5.1f} mass {mass:4.2f} {name:27s} {case:5s} "
                          f"{'SAFE' if r['landed_safely'] else 'unsafe':6s} v_x {td.get('vx_mps', float('nan')):5.2f} "
                          f"v_z {td.get('vz_mps', float('nan')):5.2f} rotor min {r['min_rotor_pct']:5.1f} %",
                          file=sys.stderr)  # fmt: skip
    summary = {f"{w:+g} m/s, mass {m:g}, {name}": sum(r["landed_safely"] for r in rows if r["wind_x_mps"] == w
                                                      and r["mass_factor"] == m and r["value"] == name)
               for m in masses for w in winds for name in names}  # fmt: skip
    for k, v in summary.items():
        print(f"{k:48s} {v} of {len(CASES)}")
    write_text_atomic(args.out, json.dumps({"safe": summary, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""The paper's 8 starts flown on the 6-DOF model: under the value function's feedback and/or by the ADRC tracker.

For each start (the seven paper cases and the 6-DOF start of eq 30; ``autorot.planning.cases``): the 6-DOF model
from its power-on level trim at the start's height and speed (the rotor at the start's speed: 95 / 90 % in 6b /
6c), engine failure at t = 0, then either the value function's greedy policy as feedback
(``autorot.track(..., feedback=True)``, what ``autorot track --case C --feedback`` flies) or its plan tracked by
the ADRC tracker (``autorot.track(...)``, ``autorot track --case C``). The verdict: eq 28, |phi| <= 10 deg and the
rotor never below ``--rotor-floor`` (default 60 %, the planning box). One 6-DOF flight takes 10-30 s here.
``--ground-effect`` flies the 6-DOF model with its ground effect (``on``, the default), without it (``off``, the
paper's 6-DOF model, ``autorot track --no-ground-effect``) or both, one after the other, for each start.

Run: python benchmarks/paper_starts_6dof.py [--value FILE] [--flights feedback,tracker] [--cases 1,...]
     [--rotor-floor 60] [--ground-effect on|off|both] [--out FILE]
     (prints a table; writes benchmarks/results/paper_starts_6dof.json)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import autorot
from autorot.planning.cases import CASES

sys.path.insert(0, str(Path(__file__).parent))
from problem_options import add_feedback_option, add_problem_option, feedback_options_from, problem_from  # noqa: E402

FLIGHTS = ("feedback", "tracker")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", help="value-function file (default: the cached one, else the packaged one)")
    ap.add_argument("--flights", default="feedback", help="comma-separated, of: feedback, tracker (default feedback)")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated paper starts (default: all 8)")
    ap.add_argument("--rotor-floor", type=float, default=60.0, help="verdict's rotor floor, %% (default 60)")
    ap.add_argument("--ground-effect", choices=("on", "off", "both"), default="on",
                    help="the 6-DOF model's ground effect: on (default), off (the paper's model) or both")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "paper_starts_6dof.json"))
    ap.add_argument("--touchdown", choices=("reference", "wheel"), default="reference",
                    help="the planning problem's height: the reference point's (default) or the lowest wheel's")
    add_problem_option(ap)
    add_feedback_option(ap)
    args = ap.parse_args()
    options = feedback_options_from(ap, args)
    flights = args.flights.split(",")
    bad = [f for f in flights if f not in FLIGHTS] + [c for c in args.cases.split(",") if c not in CASES]
    if bad:
        ap.error(f"unknown flights or cases: {', '.join(bad)}")
    problem = problem_from(ap, args)
    value = autorot.load_value(args.value, problem=problem)
    settings = {"on": (True,), "off": (False,), "both": (True, False)}[args.ground_effect]
    rows = []
    print(f"{'case':>5} {'flight':>9} {'GE':>3} {'verdict':>7} {'v_z':>5} {'v_xb':>5} {'theta':>6} {'min rotor':>9} "
          f"{'wall':>6}")  # fmt: skip
    for case in args.cases.split(","):
        for flight in flights:
            for ge in settings:
                t0 = time.perf_counter()
                fb = flight == "feedback"
                r = autorot.track(case, value, problem=problem, feedback=fb, rotor_floor=args.rotor_floor / 100.0,
                                  ground_effect=ge, feedback_options=options if fb else None)  # fmt: skip
                d = {"case": case, "flight": flight, "ground_effect": ge, **r.to_dict(),
                     "benchmark_wall_s": time.perf_counter() - t0}  # fmt: skip
                d.pop("feedback", None)
                rows.append(d)
                td = d["touchdown"]
                where = "   no touchdown    " if td is None else (f"{td['vz_mps']:5.2f} {td['vxb_mps']:5.2f} "
                                                                 f"{td['theta_deg']:6.1f}")  # fmt: skip
                verdict = "safe" if d["landed_safely"] else "UNSAFE"
                print(f"{case:>5} {flight:>9} {'on' if ge else 'off':>3} {verdict:>7} {where} "
                      f"{d['min_rotor_pct']:8.1f} % {d['benchmark_wall_s']:5.0f}s", flush=True)  # fmt: skip

    def key(flight: str, ge: bool) -> str:
        return flight if len(settings) == 1 else f"{flight}, ground effect {'on' if ge else 'off'}"

    summary = {key(f, ge): sum(r["landed_safely"] for r in rows if r["flight"] == f and r["ground_effect"] == ge)
               for f in flights for ge in settings}  # fmt: skip
    print("safe: " + ", ".join(f"{f} {n} of {len(args.cases.split(','))}" for f, n in summary.items()))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    record = {"rotor_floor_pct": args.rotor_floor, "feedback_options": dataclasses.asdict(options), "safe": summary,
              "rows": rows}  # fmt: skip
    Path(args.out).write_text(json.dumps(record, indent=1, default=float) + "\n")


if __name__ == "__main__":
    main()

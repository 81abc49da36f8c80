"""Closed-loop landings of the paper's cases on the 6-DOF model: which land, and how well the ADRC tracker follows.

For each case (default 1-4 and the 6-DOF case of eq 30): plan a reference (the direct method, certified on the
3-DOF model, by default; or the FT-DP plan from ``--value FILE``), fly it with the ADRC tracker on the 6-DOF
blade-element model from a power-on trim with engine failure at t = 0 (:func:`autorot.analysis.fly.plan_and_track`),
and report the touchdown against the safe-landing limits (v_z <= 2 m/s, |v_x| <= 3 m/s, |theta| <= 12 deg,
|phi| <= 10 deg, rotor >= 70 %) and the RMS tracking errors (height, earth velocities) before the slow-landing reset.

    python benchmarks/track.py                          # direct-method references, cases 1-4 and 6dof
    python benchmarks/track.py --reference ftdp [--value FILE]   # FT-DP plans (default: the packaged value)
    python benchmarks/track.py --preset 6dof --gains my_gains.toml   # DirectOptions.for_6dof(), another gain set

Prints a table and writes benchmarks/results/track.json (``--out`` to write elsewhere). One process, one case at a
time (about 10-15 s per case: the direct solve, the 6-DOF trim, and ~6 s of flight).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

from autorot.analysis.fly import REFERENCES, plan_and_track
from autorot.dp import Problem
from autorot.io import default_value, load_value, write_text_atomic
from autorot.planning.cases import CASES, case_state
from autorot.sim6dof import HelicopterModel, trim_level_flight
from autorot.tracking.tracker import PAPER_TOUCHDOWN, load_gains


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", choices=REFERENCES, default="direct",
                    help="reference source (default direct)")  # fmt: skip
    ap.add_argument("--value", help="value-function file for --reference ftdp (default: the packaged/cached one)")
    ap.add_argument("--cases", default="1,2,3,4,6dof", help="comma-separated paper cases (default 1,2,3,4,6dof)")
    ap.add_argument(
        "--preset",
        choices=["problem", "6dof"],
        default="problem",
        help="direct-method options: problem (default) or 6dof (DirectOptions.for_6dof())",
    )
    ap.add_argument("--gains", help="tracker gain file (autorot-tracker-gains/1 TOML; default the packaged set)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "track.json"))
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    bad = [c for c in cases if c not in CASES]
    if bad:
        ap.error(f"unknown case(s) {bad}: expected from {', '.join(CASES)}")

    if args.preset != "problem" and args.reference != "direct":
        ap.error("--preset is for --reference direct")
    problem = Problem()
    vehicle = problem.model.vehicle
    gains = load_gains(args.gains) if args.gains else None
    value = None
    if args.reference == "ftdp":  # the given value function, or the default one (as autorot track)
        vf = load_value(args.value, problem) if args.value else default_value(problem)
        value = vf.policy(problem)
    solver = None
    setup = 0.0
    if args.reference == "direct":
        from autorot.baselines.direct import DirectOptions, DirectSolver

        t0 = time.perf_counter()
        solver = DirectSolver(problem, DirectOptions.for_6dof() if args.preset == "6dof" else None)
        setup = time.perf_counter() - t0
    model = HelicopterModel.from_vehicle(vehicle)
    trims: dict[float, object] = {}
    rows = []
    for c in cases:
        x0 = case_state(c, vehicle)
        speed = float(x0[1])
        if speed not in trims:
            trims[speed] = trim_level_flight(model, speed)
        r = plan_and_track(x0, problem, reference=args.reference, value=value, direct_solver=solver, model=model,
                           trim=trims[speed], gains=gains)  # fmt: skip
        d = r.to_dict()
        d["case"] = c
        rows.append(d)
        print(f"case {c} done ({d['plan_time_s']:.1f} s plan, {d['wall_time_s']:.1f} s flight)", file=sys.stderr)

    hdr = (f"{'case':>5} {'ref 3-DOF':>9} {'6-DOF':>6} {'v_xb':>6} {'v_yb':>6} {'v_z':>6} {'phi':>6} {'theta':>6} "
           f"{'rotor':>6} {'min rot':>7} | {'RMS h':>6} {'v_x':>5} {'v_y':>5} {'v_z':>5}")  # fmt: skip
    print(f"reference: {args.reference}; touchdown in m/s, deg, %; RMS errors in m and m/s (tracking mode)")
    print(hdr)
    for d in rows:
        td, e = d["touchdown"], d["rms_tracking_error"]
        tds = ("  no touchdown" if td is None else
               f"{td['vxb_mps']:6.2f} {td['vyb_mps']:6.2f} {td['vz_mps']:6.2f} {td['phi_deg']:6.2f} "
               f"{td['theta_deg']:6.2f} {td['rotor_pct']:6.1f}")  # fmt: skip
        print(f"{d['case']:>5} {'safe' if d['reference_landed_safely'] else 'UNSAFE':>9} "
              f"{'safe' if d['landed_safely'] else 'UNSAFE':>6} {tds} {d['min_rotor_pct']:7.1f} | "
              f"{e['height_m']:6.2f} {e['vx_mps']:5.2f} {e['vy_mps']:5.2f} {e['vz_mps']:5.2f}")  # fmt: skip
    p = PAPER_TOUCHDOWN
    print(f"{'paper':>5} {'(6dof)':>9} {'safe':>6} {p['vxb_mps']:6.2f} {p['vyb_mps']:6.2f} {p['vz_mps']:6.2f} "
          f"{p['phi_deg']:6.2f} {p['theta_deg']:6.2f} {'>=75':>6}")  # fmt: skip
    out = {
        "benchmark": "track",
        "reference": args.reference,
        "value_file": args.value,
        "preset": args.preset,
        "gains_file": args.gains,
        "direct_setup_time_s": setup,
        "paper_6dof_touchdown": PAPER_TOUCHDOWN,
        "safe_limits": {"vz_mps": 2.0, "vx_mps": 3.0, "theta_deg": 12.0, "phi_deg": 10.0, "rotor_pct": 70.0},
        "cases": rows,
        "machine": platform.platform(),
        "python": platform.python_version(),
    }
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(out, indent=2, allow_nan=False) + "\n")
    print(f"wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

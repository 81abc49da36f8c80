"""The last seconds of a paper start planned on the 3-DOF model and flown as value feedback on the 6-DOF.

Prints, every 0.5 s over the last 3 s: the greedy plan's (t, height, v_x, v_z, theta, rotor %) and the
feedback flight's mapped 3-DOF state (the lowest wheel's height) with the policy's controls, and the time of the
slow-landing reset. docs/dp.md ("Finer grids") reads the flare grid's skim from it:

    python benchmarks/studies/flare_skim.py --value value-flare.npz --case 6a
"""

from __future__ import annotations

import argparse

import numpy as np

from autorot.dp import Problem
from autorot.io import PACKAGED_VALUE, load_value
from autorot.planning.cases import CASES, case_state
from autorot.planning.planner import plan
from autorot.tracking.feedback import fly_feedback


def _rows(t: np.ndarray, x: np.ndarray, nominal: float, u: np.ndarray | None = None) -> None:
    for k in np.searchsorted(t, np.arange(max(0.0, t[-1] - 3.0), t[-1] + 1e-9, 0.5)):
        k = min(int(k), len(t) - 1)
        line = (f"  {t[k]:5.2f} s  h {-x[k, 0]:6.2f} m  v_x {x[k, 1]:5.2f}  v_z {x[k, 2]:5.2f} m/s  "
                f"theta {np.degrees(x[k, 3]):5.1f} deg  rotor {100 * x[k, 5] / nominal:5.1f} %")  # fmt: skip
        if u is not None:
            line += f"  collective {np.degrees(u[k, 0]):5.1f}  cyclic {np.degrees(u[k, 1]):5.1f} deg"
        print(line)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", default=str(PACKAGED_VALUE), help="value file (default: the packaged one)")
    ap.add_argument("--case", default="6a", choices=sorted(CASES), help="paper start (default 6a)")
    ap.add_argument("--touchdown", choices=("reference", "wheel"), default="reference",
                    help="the problem's height: the reference point's (default) or the lowest wheel's")
    args = ap.parse_args()
    problem = Problem.with_touchdown(args.touchdown)
    veh = problem.model.vehicle
    policy = load_value(args.value, problem).policy(problem)
    x0 = case_state(args.case, veh)
    greedy = plan(x0, problem, policy, repair_with=None)
    print(f"{args.value}, case {args.case}: the 3-DOF greedy plan, last 3 s ({greedy.trajectory.message})")
    _rows(greedy.trajectory.t, greedy.trajectory.x, veh.rotor_speed_nominal)
    fb = fly_feedback(policy, veh, speed=float(x0[1]), height=-float(x0[0]),
                      rotor_fraction=float(x0[5]) / veh.rotor_speed_nominal)  # fmt: skip
    td = fb.touchdown
    print(f"6-DOF value feedback: reset at {fb.reset_time:.2f} s, touchdown v_xb {td.vxb:.2f} m/s, v_z {td.vz:.2f} m/s,"
          f" theta {np.degrees(td.theta):.1f} deg; the mapped 3-DOF state, last 3 s")  # fmt: skip
    _rows(fb.log.t, fb.log.x3, veh.rotor_speed_nominal, fb.log.u3)


if __name__ == "__main__":
    main()

"""How the value function's greedy plan and the direct method land one start in a steady wind, side by side.

Plans the start on the 3-DOF model with the wind (tailwind positive) and mass, by the packaged value-function
family blended there (no repair) and by the direct method (IPOPT, certified by re-simulation), and prints both
time histories (height, ground speed, descent rate, pitch, pitch rate, rotor speed, collective, cyclic) and
touchdowns. Touchdowns are judged over the ground (eq 28).

    python benchmarks/studies/tailwind_flare.py --case 6a --wind 5 [--mass-factor 1] [--rows 30]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from autorot.baselines.direct import DirectSolver
from autorot.io import ValueFamily
from autorot.planning.cases import CASES, case_state
from autorot.planning.planner import plan


def history(name: str, t: np.ndarray, x: np.ndarray, u: np.ndarray, rows: int, omega0: float) -> None:
    """Print ``rows`` evenly spaced samples of one trajectory (u held over each interval; the last repeated)."""
    u = np.vstack([u, u[-1:]])
    print(f"\n{name}\n   t s    z m  vx m/s  vz m/s  theta deg  q deg/s  rotor %  coll deg  cyc deg")
    for k in np.unique(np.linspace(0, len(t) - 1, rows).round().astype(int)):
        print(f"{t[k]:6.2f} {x[k, 0]:7.2f} {x[k, 1]:7.2f} {x[k, 2]:7.2f} {math.degrees(x[k, 3]):10.1f} "
              f"{math.degrees(x[k, 4]):8.1f} {100 * x[k, 5] / omega0:8.1f} {math.degrees(u[k, 0]):9.1f} "
              f"{math.degrees(u[k, 1]):8.1f}")  # fmt: skip


def touchdown_line(td: dict | None, safe: bool) -> str:
    if not td:
        return "no touchdown"
    return (f"{'SAFE' if safe else 'unsafe'}: t {td['t_s']:.2f} s, v_z {td['vz_mps']:.2f}, v_x {td['vx_mps']:.2f} "
            f"m/s, theta {td['theta_deg']:.1f} deg, rotor {td['rotor_pct']:.1f} %")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=CASES, default="6a")
    ap.add_argument("--wind", type=float, default=5.0, help="steady along-track wind, m/s (tailwind positive)")
    ap.add_argument("--mass-factor", type=float, default=1.0, help="gross mass / the vehicle's")
    ap.add_argument("--rows", type=int, default=30, help="samples printed per trajectory")
    args = ap.parse_args()
    family = ValueFamily.packaged()
    problem = family.problem(args.wind, args.mass_factor)  # refuses a wind or mass outside the family
    veh = problem.model.vehicle
    x0 = case_state(args.case, veh)
    greedy = plan(x0, problem, family.policy(args.wind, args.mass_factor), repair_with=None)
    direct = DirectSolver(problem).solve(x0)
    tr, dt = greedy.trajectory, direct.trajectory
    history("value-function family, greedy (no repair)", tr.t, tr.x, tr.u, args.rows, veh.rotor_speed_nominal)
    history(f"direct method ({direct.status.value}, certified)", dt.t, dt.x, dt.u, args.rows, veh.rotor_speed_nominal)
    print(f"\ncase {args.case}, wind {args.wind:+g} m/s, mass {veh.mass:.0f} kg")
    print(f"  value function: {touchdown_line(greedy.to_dict()['touchdown'], greedy.landed_safely)}, "
          f"min rotor {greedy.to_dict()['min_rotor_pct']:.1f} %")  # fmt: skip
    print(f"  direct method:  {touchdown_line(direct.touchdown, direct.landed_safely)}, "
          f"min rotor {direct.min_rotor_pct:.1f} %")  # fmt: skip


if __name__ == "__main__":
    main()

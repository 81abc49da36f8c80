"""Monte-Carlo sweep of the closed loop (plan, then 6-DOF + ADRC tracker): safe rate, Wilson CI, causes, timing.

    python benchmarks/sweep.py [--runs 200] [--workers 2] [--scheduler tcp://host:8786] [--planner ftdp|scheduled]
                               [--value FILE] [--seed 0] [--replan-rate 10] [--feedback] [--landability]
                               [--no-open-loop] [--rotor-floor 60] [--gains FILE] [--plot sweep.png]
                               [--results DIR] [--touchdown reference|wheel] [--problem FIELD=VALUES]

With --replan-rate and/or --feedback the same runs (the same seed: the same draws) are flown again, replanning at
that rate and/or under the value function's feedback (autorot.tracking.feedback), and compared run by run with
the open-loop flights (--no-open-loop: only those flights). The verdict's rotor floor is --rotor-floor (default
60 %; the planning box ends at 62 %, a reserve); every summary also counts the runs that are safe with the
paper's 70 % floor.

With --landability each draw is also checked for a safe landing from the state the planner is handed
(autorot.analysis.montecarlo.LandabilityCheck: the direct method on the 3-DOF model with the draw's mass and
along-track steady wind, certified by re-simulation), once, in the first flight's workers; every flight's summary
then reports landable, safe / landable (Wilson intervals) and the landable draws it lost. It adds ~3-10 s a draw
(an unlandable one costs its guesses' full iteration budget).

Writes the runs to benchmarks/results/sweep-<planner>[-replan|-feedback].nc and the summary to
benchmarks/results/sweep-<planner>[-replan][-feedback].json (--results: another folder, e.g. for a trial).
A closed-loop run costs ~5 s on one core here (6-DOF trim ~3 s, ~10 s of flight), so 200 runs take ~10 min on
two workers.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from autorot.analysis import montecarlo as mc  # noqa: E402
from autorot.cli import _gains_for, _limits_for, _value_for  # noqa: E402
from autorot.io import write_text_atomic  # noqa: E402
from autorot.model._params import TOUCHDOWN_OPTIONS  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from problem_options import add_feedback_option, add_problem_option, feedback_options_from, problem_from  # noqa: E402


def _summary(res, args, config) -> dict:
    s = res.summary()
    per_run = sorted(o.wall_time for o in res.outcomes)
    strict = sum(o.landed_safely and o.min_rotor_fraction >= 0.70 for o in res.outcomes)
    return {"runs": s.runs, "safe": s.safe, "safe_rate": s.safe_rate, "ci95": list(s.ci95), "failures": s.failures,
            "rotor_floor_pct": args.rotor_floor, "safe_with_70pct_rotor_floor": strict,
            "wall_time_s": res.wall_time_s, "median_run_wall_s": per_run[len(per_run) // 2], "workers": args.workers,
            "scheduler": args.scheduler, "config": config.to_dict(), "config_hash": config.digest,
            "flight": res.flight, **({} if s.landability is None else _landability(res, s.landability))}  # fmt: skip


def _landability(res, la) -> dict:
    """The landability summary, its check's settings and the direct solves' wall times (s; NaN-free ones)."""
    times = sorted(x.solve_time for x in res.landability if x.solve_time == x.solve_time)
    return {**la.to_dict(), "landability_check": res.landability_check,
            "landability_solve_s_median": times[len(times) // 2] if times else None,
            "landability_solve_s_max": times[-1] if times else None}  # fmt: skip


def paired(open_loop, other, name: str = "replan") -> dict:
    """Run-by-run comparison of two sweeps of the same draws: safe in one only, in both, in neither."""
    a = [o.landed_safely for o in open_loop.outcomes]
    b = [o.landed_safely for o in other.outcomes]
    return {"both_safe": sum(x and y for x, y in zip(a, b, strict=True)),
            "open_loop_only": sum(x and not y for x, y in zip(a, b, strict=True)),
            f"{name}_only": sum(y and not x for x, y in zip(a, b, strict=True)),
            "neither": sum(not x and not y for x, y in zip(a, b, strict=True))}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler")
    ap.add_argument("--planner", choices=["ftdp", "scheduled"], default="ftdp")
    ap.add_argument("--value")
    ap.add_argument("--replan-rate", type=float, metavar="HZ",
                    help="also fly the same runs replanning at this rate, and compare run by run")  # fmt: skip
    ap.add_argument("--feedback", action="store_true",
                    help="also fly the same runs under the value function's feedback, and compare them run by "
                    "run")  # fmt: skip
    ap.add_argument("--no-open-loop", action="store_true",
                    help="fly only the --replan-rate and/or --feedback flights, not the tracked plans")  # fmt: skip
    ap.add_argument("--landability", action="store_true",
                    help="also check each draw for a safe landing by the direct method (needs casadi)")  # fmt: skip
    ap.add_argument("--rotor-floor", type=float, default=60.0, metavar="PCT",
                    help="rotor-speed floor of the verdict, %% of nominal (default 60)")  # fmt: skip
    ap.add_argument("--gains", help="tracker gain set (TOML; default: the packaged one)")
    ap.add_argument("--plot")
    ap.add_argument("--results", type=Path, default=Path(__file__).parent / "results",
                    help="folder of the results files (default benchmarks/results)")  # fmt: skip
    ap.add_argument("--touchdown", choices=TOUCHDOWN_OPTIONS, default="reference",
                    help="the planning problem's height: the reference point's (default) or the lowest wheel's")
    add_problem_option(ap)
    add_feedback_option(ap)
    args = ap.parse_args()
    feedback_options = feedback_options_from(ap, args)
    config = mc.SweepConfig(runs=args.runs, seed=args.seed)
    problem = problem_from(ap, args)
    if args.planner == "ftdp":
        planner = mc.FTDPPlanner(problem=problem, value=_value_for(problem, args.value, "sweep")[0])
    else:
        planner = mc.ScheduledPlanner()
    gains = _gains_for(args.gains)
    limits = _limits_for(args.rotor_floor)
    landability = mc.LandabilityCheck(problem=problem, rotor_floor=limits.rotor) if args.landability else None
    if args.feedback and args.planner != "ftdp":
        ap.error("--feedback flies the FT-DP value function (--planner ftdp)")
    if args.no_open_loop and not (args.feedback or args.replan_rate is not None):
        ap.error("--no-open-loop needs --feedback or --replan-rate (a flight to fly)")
    modes: dict[str, dict] = {} if args.no_open_loop else {"open_loop": {}}
    if args.replan_rate is not None:
        modes["replan"] = {"replan_rate_hz": args.replan_rate}
    if args.feedback:
        modes["feedback"] = {"feedback": feedback_options}
    results = args.results
    results.mkdir(parents=True, exist_ok=True)
    stem = f"sweep-{args.planner}"
    out, sweeps = {}, {}
    for mode, kw in modes.items():
        suffix = "" if mode == "open_loop" else f"-{mode}"
        flight = mc.ClosedLoopFlight(planner=planner, gains=gains, limits=limits, **kw)
        first = next(iter(sweeps.values()), None)
        with mc.sweep_executor(args.scheduler, args.workers) as ex:
            res = mc.run_sweep(config, flight, executor=ex, progress=True,
                               landability=landability if first is None else None)  # fmt: skip
        if landability is not None and first is not None:  # the same draws and entries: checked once
            res = res.with_landability(first)
        res.write(results / f"{stem}{suffix}.nc")
        if args.plot:
            from autorot.plotting import plot_sweep

            fig = Path(args.plot)
            plot_sweep(res, fig.with_name(f"{fig.stem}{suffix}{fig.suffix}"))
        sweeps[mode], out[mode] = res, _summary(res, args, config)
        label = {"open_loop": "open loop", "replan": f"replanning ({args.replan_rate} Hz)",
                 "feedback": "value-function feedback"}[mode]  # fmt: skip
        sys.stdout.write(f"{label}: {res.summary().table()}\n  safe with the 70 % rotor floor: "
                         f"{out[mode]['safe_with_70pct_rotor_floor']}; {res.wall_time_s:.0f} s wall\n")  # fmt: skip
    for mode in sweeps:
        if mode != "open_loop" and "open_loop" in sweeps:
            out[f"paired_{mode}"] = paired(sweeps["open_loop"], sweeps[mode], mode)
            sys.stdout.write(f"same runs, open loop vs {mode}: {out[f'paired_{mode}']}\n")
    name = stem + "".join(f"-{m}" for m in modes if m != "open_loop")
    name += "-only" if args.no_open_loop else ""
    single = next(iter(out.values())) if len(out) == 1 else out
    write_text_atomic(results / f"{name}.json", json.dumps(single, indent=1) + "\n")


if __name__ == "__main__":
    main()

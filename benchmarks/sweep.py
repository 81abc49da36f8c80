"""Monte-Carlo sweep of the closed loop (plan, then 6-DOF + ADRC tracker): safe rate, Wilson CI, causes, timing.

    python benchmarks/sweep.py [--runs 200] [--workers 2] [--scheduler tcp://host:8786] [--planner ftdp|scheduled]
                               [--value FILE] [--seed 0] [--replan-rate 10] [--gains FILE] [--plot sweep.png]

With --replan-rate the same runs (the same seed: the same draws) are flown twice, open loop and replanning, and
compared run by run.

Writes the runs to benchmarks/results/sweep-<planner>.nc and the summary to benchmarks/results/sweep-<planner>.json.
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
from autorot.cli import _gains_for, _problem, _value_for  # noqa: E402
from autorot.io import write_text_atomic  # noqa: E402


def _summary(res, args, config) -> dict:
    s = res.summary()
    per_run = sorted(o.wall_time for o in res.outcomes)
    return {"runs": s.runs, "safe": s.safe, "safe_rate": s.safe_rate, "ci95": list(s.ci95), "failures": s.failures,
            "wall_time_s": res.wall_time_s, "median_run_wall_s": per_run[len(per_run) // 2], "workers": args.workers,
            "scheduler": args.scheduler, "config": config.to_dict(), "config_hash": config.digest,
            "flight": res.flight}  # fmt: skip


def paired(open_loop, replan) -> dict:
    """Run-by-run comparison of two sweeps of the same draws: safe in one only, in both, in neither."""
    a = [o.landed_safely for o in open_loop.outcomes]
    b = [o.landed_safely for o in replan.outcomes]
    return {"both_safe": sum(x and y for x, y in zip(a, b, strict=True)),
            "open_loop_only": sum(x and not y for x, y in zip(a, b, strict=True)),
            "replan_only": sum(y and not x for x, y in zip(a, b, strict=True)),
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
    ap.add_argument("--gains", help="tracker gain set (TOML; default: the packaged one)")
    ap.add_argument("--plot")
    args = ap.parse_args()
    config = mc.SweepConfig(runs=args.runs, seed=args.seed)
    if args.planner == "ftdp":
        problem = _problem("s58")
        planner = mc.FTDPPlanner(problem=problem, value=_value_for(problem, args.value))
    else:
        planner = mc.ScheduledPlanner()
    gains = _gains_for(args.gains)
    modes = {"open_loop": None} if args.replan_rate is None else {"open_loop": None, "replan": args.replan_rate}
    results = Path(__file__).parent / "results"
    stem = f"sweep-{args.planner}"
    out, sweeps = {}, {}
    for mode, rate in modes.items():
        flight = mc.ClosedLoopFlight(planner=planner, replan_rate_hz=rate, gains=gains)
        with mc.sweep_executor(args.scheduler, args.workers) as ex:
            res = mc.run_sweep(config, flight, executor=ex, progress=True)
        res.write(results / f"{stem}{'' if rate is None else '-replan'}.nc")
        if args.plot:
            from autorot.plotting import plot_sweep

            fig = Path(args.plot)
            plot_sweep(res, fig if rate is None else fig.with_name(f"{fig.stem}-replan{fig.suffix}"))
        sweeps[mode], out[mode] = res, _summary(res, args, config)
        sys.stdout.write(f"{mode}{'' if rate is None else f' ({rate:g} Hz)'}: {res.summary().table()}\n"
                         f"  {res.wall_time_s:.0f} s wall\n")  # fmt: skip
    if len(sweeps) == 2:
        out["paired"] = paired(sweeps["open_loop"], sweeps["replan"])
        sys.stdout.write(f"same runs, open loop vs replanning: {out['paired']}\n")
    name = stem + ("" if args.replan_rate is None else "-replan")
    write_text_atomic(results / f"{name}.json", json.dumps(out if len(out) > 1 else out["open_loop"], indent=1) + "\n")


if __name__ == "__main__":
    main()

"""A search of the ADRC tracker's gains over the 8 paper starts at once, from the packaged set.

The packaged near-ground gains (``autorot/tracking/gains.toml``) were tuned on one plan (the 6dof start's) and
land 2 of the 8 starts. This study searches the gains that shape the flare and the cushion on all 8 plans at
once: a (1 + lambda) evolution strategy in the logarithms of the parameters (each candidate changes a few of
them by a log-normal factor, clipped to the bounds below; the best candidate replaces the incumbent when it
scores lower). The score of a set, over the 8 starts, is

    (number of unsafe touchdowns) + 0.2 * mean_c min(m_c, 3),

with ``m_c`` the largest of v_z / 2 m/s, |v_xb| / 3 m/s, |theta| / 12 deg, |phi| / 10 deg and 0.60 / (lowest
rotor speed): the touchdown's distance to the verdict (``m_c <= 1`` is safe). The plans are made once (the value
function's planner, as ``autorot track --case C``) and flown on the 6-DOF model with its ground effect.

Every evaluated set is appended to ``--log`` (JSON lines: changes, per-start touchdowns, score), so a stopped
search resumes from its best set. ``--robustness`` then flies the best set with each searched parameter changed
by -5 % and +5 %.

    python benchmarks/studies/tracker_search.py --log tracker_search.jsonl --iterations 30 --workers 2

The best set's changes can be flown again with ``benchmarks/studies/tracker_gains.py --set ...``.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from tracker_gains import with_changes  # noqa: E402

# (field, lower bound, upper bound) in the dataclass's SI units; the start is the packaged value
PARAMETERS = (
    ("slow_landing.forward_deceleration", 1.0, 8.0),
    ("slow_landing.forward_speed", 0.5, 3.0),
    ("slow_landing.deceleration", 2.0, 8.0),
    ("slow_landing.descent_rate", 0.8, 1.95),
    ("slow_landing.floor_deceleration", 2.0, 12.0),
    ("slow_landing.floor_height", 1.5, 10.0),
    ("slow_landing.theta_max", math.radians(6.0), math.radians(13.0)),
    ("slow_landing.envelope_height", 3.0, 20.0),
    ("slow_landing.attitude_rate", math.radians(1.0), math.radians(15.0)),
    ("vxb.ref_r", 3.0, 60.0),
    ("vzb.ref_r", 5.0, 80.0),
    ("vzb.omega_c", 1.5, 3.5),
    ("vxb.omega_c", 0.5, 1.2),
    ("k_z", 0.2, 1.0),
)
LIMITS = {"vz": 2.0, "vx": 3.0, "theta": math.radians(12.0), "phi": math.radians(10.0), "rotor": 0.60}

_WORK: dict = {}


def _field(gains, path: str) -> float:
    obj = gains
    for name in path.split("."):
        obj = getattr(obj, name)
    return float(obj)


def _changes_text(changes: dict[str, float]) -> str:
    return ",".join(f"{k}={v!r}" for k, v in sorted(changes.items()))


def _init(plans: dict) -> None:
    from autorot.dp import Problem
    from autorot.sim6dof import HelicopterModel, ModelConfig

    problem = Problem()
    _WORK["plans"] = plans
    _WORK["vehicle"] = problem.model.vehicle
    _WORK["model"] = HelicopterModel.from_vehicle(problem.model.vehicle, ModelConfig(ground_effect=True))


def _fly(case: str, changes: dict[str, float]) -> dict:
    from autorot.tracking.tracker import SafeLandingLimits, load_gains, track

    trajectory, trim = _WORK["plans"][case]
    gains = with_changes(load_gains(), _changes_text(changes))
    r = track(trajectory, _WORK["vehicle"], gains=gains, model=_WORK["model"], trim=trim,
              safe=SafeLandingLimits(rotor=LIMITS["rotor"]))  # fmt: skip
    td = r.touchdown
    if td is None:
        return {"case": case, "safe": False, "margin": math.inf}
    margin = max(td.vz / LIMITS["vz"], abs(td.vxb) / LIMITS["vx"], abs(td.theta) / LIMITS["theta"],
                 abs(td.phi) / LIMITS["phi"], LIMITS["rotor"] / max(r.min_rotor_pct / 100.0, 1e-6))  # fmt: skip
    return {"case": case, "safe": bool(r.landed_safely), "margin": margin, "vz": td.vz, "vxb": td.vxb,
            "theta_deg": math.degrees(td.theta), "phi_deg": math.degrees(td.phi), "min_rotor_pct": r.min_rotor_pct}


def _plans(cases: list[str]) -> dict:
    import autorot
    from autorot._api import _policy, _state
    from autorot.analysis.fly import plan_reference
    from autorot.dp import Problem
    from autorot.sim6dof import HelicopterModel, ModelConfig, trim_level_flight

    problem = Problem()
    value = _policy(autorot.load_value(), problem)
    model = HelicopterModel.from_vehicle(problem.model.vehicle, ModelConfig(ground_effect=True))
    out = {}
    for case in cases:
        x = _state(case, problem)
        trajectory, _, _ = plan_reference(x, problem, value=value)
        out[case] = (trajectory, trim_level_flight(model, float(x[1])))
    return out


def evaluate(pool: cf.Executor, cases: list[str], changes: dict[str, float]) -> dict:
    rows = list(pool.map(_fly, cases, [changes] * len(cases)))
    unsafe = sum(not r["safe"] for r in rows)
    score = unsafe + 0.2 * float(np.mean([min(r["margin"], 3.0) for r in rows]))
    return {"changes": changes, "safe": len(rows) - unsafe, "score": score, "rows": rows}


def main() -> None:
    from autorot.analysis.montecarlo import worker_context
    from autorot.planning.cases import CASES
    from autorot.tracking.tracker import load_gains

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", required=True, help="JSON-lines record of every evaluated set (resumed)")
    ap.add_argument("--iterations", type=int, default=20, help="search iterations (default 20)")
    ap.add_argument("--candidates", type=int, default=6, help="candidates per iteration (default 6)")
    ap.add_argument("--step", type=float, default=0.25, help="s.d. of the log-normal change (default 0.25)")
    ap.add_argument("--changed", type=int, default=3, help="parameters changed per candidate (default 3)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--robustness", action="store_true", help="fly the best set with each parameter -5 %% / +5 %%")
    args = ap.parse_args()
    for name in ("iterations", "candidates", "changed", "workers"):
        if getattr(args, name) < (0 if name == "iterations" else 1):
            ap.error(f"--{name} {getattr(args, name)}: must be positive")
    if not 0.0 < args.step <= 2.0:
        ap.error(f"--step {args.step}: must be in (0, 2]")
    cases = list(CASES)
    packaged = load_gains()
    start = {p: _field(packaged, p) for p, _, _ in PARAMETERS}
    for p, lo, hi in PARAMETERS:
        if not lo <= start[p] <= hi:
            ap.error(f"packaged {p} = {start[p]:g} is outside the search bounds [{lo:g}, {hi:g}]")
    log = Path(args.log)
    seen = [json.loads(line) for line in log.read_text().splitlines() if line.strip()] if log.is_file() else []
    rng = np.random.default_rng([args.seed, len(seen)])
    t0 = time.perf_counter()
    plans = _plans(cases)
    print(f"plans of {len(cases)} starts in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    with cf.ProcessPoolExecutor(args.workers, mp_context=worker_context(), initializer=_init,
                                initargs=(plans,)) as pool, log.open("a") as out:  # fmt: skip

        def record(changes: dict[str, float], tag: str) -> dict:
            res = evaluate(pool, cases, changes)
            res["tag"] = tag
            out.write(json.dumps(res) + "\n")
            out.flush()
            seen.append(res)
            return res

        best = min(seen, key=lambda r: r["score"]) if seen else record({}, "packaged")
        print(f"start: {best['safe']} safe, score {best['score']:.3f}", file=sys.stderr)
        for it in range(args.iterations):
            base = {**start, **best["changes"]}
            trials = []
            for _ in range(args.candidates):
                cand = dict(best["changes"])
                for k in rng.choice(len(PARAMETERS), size=min(args.changed, len(PARAMETERS)), replace=False):
                    p, lo, hi = PARAMETERS[k]
                    cand[p] = float(min(max(base[p] * math.exp(args.step * rng.standard_normal()), lo), hi))
                trials.append(record(cand, f"iteration {it + 1}"))
            top = min(trials, key=lambda r: r["score"])
            if top["score"] < best["score"]:
                best = top
            print(f"iteration {it + 1}/{args.iterations}: best {best['safe']} safe, score {best['score']:.3f} "
                  f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)  # fmt: skip
        print(f"best: {best['safe']} of {len(cases)} safe, score {best['score']:.3f}")
        print(f"  --set {_changes_text(best['changes'])}")
        for r in best["rows"]:
            print(f"  {r['case']:5s} {'safe' if r['safe'] else 'UNSAFE':6s} margin {r['margin']:.2f}")
        if args.robustness:
            for p, _, _ in PARAMETERS:
                for f in (0.95, 1.05):
                    cand = {**best["changes"], p: {**start, **best["changes"]}[p] * f}
                    res = record(cand, f"robustness {p} x{f}")
                    six = next(r for r in res["rows"] if r["case"] == "6dof")
                    print(f"  {p} x{f}: {res['safe']} safe, 6dof {'safe' if six['safe'] else 'UNSAFE'}")


if __name__ == "__main__":
    main()

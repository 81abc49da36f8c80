"""The landability bound of a finished sweep's draws, from the entry states its file recorded (no flight re-flown).

For every run of a sweep file (``autorot sweep`` / ``benchmarks/sweep.py``), the direct method on the 3-DOF model
with the run's mass and along-track steady wind plans a landing from the state the planner was handed
(:class:`autorot.analysis.montecarlo.LandabilityCheck`, the check of ``sweep --landability``), certified by
re-simulation. The entry is flown with frozen controls, so it is the same for every flight of the same draws (the
tracked plans, the value function's feedback): one bound serves every sweep of that configuration and 6-DOF model.

Each verdict is appended to a checkpoint file (JSON lines) as it is made, so a stopped run resumes where it
stopped. At the end the sweep file is written again with the landability columns added (``--out``, readable by
``benchmarks/sweep_pair.py --landable``), and the counts are printed for the sweep file itself and for each
``--also`` file of the same draws: landable, safe / landable with Wilson intervals, the landable runs lost, and
the same split by the along-track wind (tailwind > 1 m/s, headwind > 1 m/s, between).

    python benchmarks/landability.py benchmarks/results/sweep-r62-feedback.nc --workers 2 \\
        --checkpoint landability.jsonl --out benchmarks/results/landability/sweep-r62-feedback.nc \\
        --also benchmarks/results/sweep-r62.nc

Needs the ``[direct]`` extra (CasADi).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

from autorot.analysis.montecarlo import (
    Landability,
    LandabilityCheck,
    LandabilitySummary,
    RunOutcome,
    SweepConfig,
    draw_run,
    load_sweep,
    worker_context,
)
from autorot.io import atomic_path

sys.path.insert(0, str(Path(__file__).parent))
from sweep_breakdown import bins  # noqa: E402

WIND_CLASSES = ("headwind > 1 m/s", "|wind| <= 1 m/s", "tailwind > 1 m/s")  # sweep_breakdown.bins at -1, 1 m/s


def entry_state(ds, k: int) -> tuple[float, ...]:
    """The 3-DOF entry state (SI) of row ``k`` from the file's edge-unit columns (empty when there is none)."""
    x = (-float(ds["entry_height_m"][k]), float(ds["entry_vx_mps"][k]), float(ds["entry_vz_mps"][k]),
         math.radians(float(ds["entry_theta_deg"][k])), math.radians(float(ds["entry_q_degps"][k])),
         float(ds["entry_rotor_rpm"][k]) * math.pi / 30.0)  # fmt: skip
    return x if all(math.isfinite(v) for v in x) else ()


def _check_one(config: SweepConfig, index: int, entry: tuple[float, ...], cause: str) -> Landability:
    run = draw_run(config, index)
    outcome = RunOutcome(index=index, landed_safely=False, cause=cause, entry_state=entry)
    return LandabilityCheck()(run, outcome)


def _read_checkpoint(path: Path) -> dict[int, Landability]:
    done: dict[int, Landability] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            if line.strip():
                d = json.loads(line)
                d["entry_state"] = tuple(d["entry_state"])
                done[int(d["index"])] = Landability(**d)
    return done


def _summary(name: str, safe: np.ndarray, lands: list[Landability], wind: np.ndarray, index: np.ndarray) -> dict:
    landable = np.array([la.landable for la in lands])
    out = {"file": name, "runs": len(safe), "safe": int(safe.sum()),
           **LandabilitySummary.of(index.tolist(), safe.tolist(), lands).to_dict(), "by_wind": {}}  # fmt: skip
    for label, sel in bins(wind, (-1.0, 1.0), WIND_CLASSES):
        out["by_wind"][label] = {"runs": int(sel.sum()), "safe": int(np.sum(safe & sel)),
                                 "landable": int(np.sum(landable & sel)),
                                 "safe_of_landable": int(np.sum(safe & landable & sel))}  # fmt: skip
    return out


def _print(s: dict) -> None:
    lo, hi = s["safe_of_landable_ci95"] or (math.nan, math.nan)
    print(f"{s['file']}: safe {s['safe']} of {s['runs']}; landable {s['landable']}; safe / landable "
          f"{s['safe_of_landable']} of {s['landable']} ({100 * s['safe_of_landable'] / max(s['landable'], 1):.1f} %, "
          f"Wilson {100 * lo:.1f}-{100 * hi:.1f} %); safe but not found landable {s['safe_not_landable']}")  # fmt: skip
    for label, c in s["by_wind"].items():
        print(f"    {label:18s} runs {c['runs']:3d}  safe {c['safe']:3d}  landable {c['landable']:3d}  "
              f"safe / landable {c['safe_of_landable']:3d}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", help="sweep results file (.nc) whose entry states are judged")
    ap.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    ap.add_argument("--checkpoint", required=True, help="JSON-lines file of the verdicts made so far (resumed)")
    ap.add_argument("--out", help="write the sweep file with the landability columns added here (.nc)")
    ap.add_argument("--also", action="append", default=[], help="another sweep file of the same draws to count")
    ap.add_argument("--json", help="write the counts here")
    ap.add_argument("--only", metavar="A:B", help="judge only runs A <= index < B now (the counts wait for all)")
    args = ap.parse_args()
    if not 1 <= args.workers <= 64:
        ap.error(f"--workers {args.workers}: must be in [1, 64]")
    ds = load_sweep(args.sweep)
    others = [load_sweep(p) for p in args.also]
    for p, o in zip(args.also, others, strict=True):
        if o.attrs["config_hash"] != ds.attrs["config_hash"] or o.sizes["run"] != ds.sizes["run"]:
            ap.error(f"--also {p}: drawn from another sweep configuration than {args.sweep}")
    raw = json.loads(ds.attrs["config"])
    config = SweepConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()})
    index = ds["run"].values.astype(int)
    entries = {int(i): entry_state(ds, k) for k, i in enumerate(index)}
    ckpt = Path(args.checkpoint)
    done = _read_checkpoint(ckpt)
    for i, la in done.items():
        if i in entries and tuple(la.entry_state) != entries[i]:
            ap.error(f"--checkpoint {ckpt}: run {i} was judged from another entry state than {args.sweep}'s")
    todo = [int(i) for i in index if int(i) not in done]
    if args.only:
        try:
            a, b = (int(v) for v in args.only.split(":"))
        except ValueError:
            ap.error(f"--only {args.only!r}: expected A:B, two integers")
        todo = [i for i in todo if a <= i < b]
    print(f"{len(done)} runs judged already, {len(todo)} to go, {args.workers} worker(s)", file=sys.stderr)
    causes = {int(i): str(ds["cause"].values[k]) for k, i in enumerate(index)}
    with cf.ProcessPoolExecutor(args.workers, mp_context=worker_context()) as pool, ckpt.open("a") as log:
        futures = {pool.submit(_check_one, config, i, entries[i], causes[i]): i for i in todo}
        for n, fut in enumerate(cf.as_completed(futures), 1):
            la = fut.result()
            done[la.index] = la
            log.write(json.dumps(asdict(la)) + "\n")
            log.flush()
            print(f"[{n}/{len(todo)}] run {la.index}: {la.status} ({la.solve_time:.0f} s)", file=sys.stderr)
    missing = [int(i) for i in index if int(i) not in done]
    if missing:
        print(f"{len(missing)} runs not judged yet (first {missing[0]}): no counts", file=sys.stderr)
        return
    lands = [done[int(i)] for i in index]
    wind = ds["wind_north_mps"].values
    counts = [_summary(args.sweep, ds["landed_safely"].values.astype(bool), lands, wind, index)]
    counts += [_summary(p, o["landed_safely"].values.astype(bool), lands, wind, index)
               for p, o in zip(args.also, others, strict=True)]  # fmt: skip
    first = counts[0]  # the bound itself: the same for every file
    lo, hi = first["landable_ci95"]
    print(f"landable {first['landable']} of {len(index)} ({100 * first['landable_rate']:.1f} %, Wilson "
          f"{100 * lo:.1f}-{100 * hi:.1f} %); statuses {first['landability_statuses']}")  # fmt: skip
    for s in counts:
        _print(s)
    if args.out:
        out = ds.copy()
        for k, v in {key: [la.columns()[key] for la in lands] for key in lands[0].columns()}.items():
            out[k] = ("run", np.asarray(v, dtype=str if isinstance(v[0], str) else None))
        out.attrs["landability_check"] = json.dumps(LandabilityCheck().describe(), sort_keys=True)
        summary = LandabilitySummary.of(index.tolist(), ds["landed_safely"].values.astype(bool).tolist(), lands)
        out.attrs["landability_summary"] = json.dumps(summary.to_dict(), sort_keys=True)  # as SweepResult writes it
        out.attrs["landable_rate"] = first["landable_rate"]
        with atomic_path(Path(args.out)) as tmp:
            out.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT")
    if args.json:
        with atomic_path(Path(args.json)) as tmp:
            Path(tmp).write_text(json.dumps({"landable": first["landable"], "runs": len(index), "sweeps": counts},
                                            indent=1, default=float) + "\n")  # fmt: skip


if __name__ == "__main__":
    main()

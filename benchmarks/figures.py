"""Redraw the figures in docs/ that need no long run: the paper's Figs. 3, 4 and 6 from the value function, and
the H-V charts from the saved H-V results.

* Fig. 3: the value function's solve history (``ValueFile.history``; for an exact solve, the change between
  its Bellman and fixed-policy sweeps);
* Fig. 4 (cases 1-4) and Fig. 6 (case 6a-6c: 100, 95 and 90 % rotor speed at entry): the planner's landings
  (``autorot.plan``, greedy plan with the rollout repair, as ``autorot plan``), with the controls and limits;
* the H-V charts, redrawn from ``benchmarks/results/hv*.json`` (written by ``benchmarks/hv.py``), named by who
  planned each landing: the value function's planner (its solver read from the value file) or the direct method.

The titles say which solver made the value function (``spec.solver`` of the file: "exact DP" or "FT-DP").

Run: python benchmarks/figures.py [--value FILE] [--out docs]   (needs matplotlib, the [plot] extra)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import autorot

RESULTS = Path(__file__).parent / "results"
SOLVERS = {"exact": "exact DP value", "ft": "FT-DP value"}
HV_FILES = {  # results file -> (figure, how the planner's failed greedy plans were treated)
    "hv.json": ("hv.png", "greedy plans"),
    "hv-repair.json": ("hv-repair.png", "repaired plans"),
    "hv-nearmiss.json": ("hv-nearmiss.png", "near-miss search"),
    "hv-direct.json": ("hv-direct.png", None),
}


def hv_result(path: Path) -> SimpleNamespace:
    """What ``plot_hv`` reads, from a saved H-V result (NaN where the file has null)."""
    from autorot.analysis.hv import Verdict

    d = json.loads(path.read_text(encoding="utf-8"))
    band = lambda xs: np.array([np.nan if x is None else x for x in xs], dtype=float)  # noqa: E731
    return SimpleNamespace(speeds_mps=np.array(d["speeds_mps"]), heights_m=np.array(d["heights_m"]),
                           low_m=band(d["low_boundary_m"]), high_m=band(d["high_boundary_m"]),
                           verdicts=np.array([[Verdict(v) for v in row] for row in d["verdicts"]], dtype=object),
                           knee_speed_mps=d["knee_speed_mps"], delay_s=d["delay_s"])  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--value", help="value-function file (default: the cached one, else the packaged one)")
    ap.add_argument("--out", default="docs", help="folder for the PNG files (default docs)")
    args = ap.parse_args()
    from autorot.plotting import plot_convergence, plot_hv, plot_plans

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    vf = autorot.load_value(args.value)
    source = SOLVERS.get(vf.spec.solver, f"{vf.spec.solver} value")
    levels = ",".join(map(str, vf.spec.levels))
    plot_convergence([vf.history], out / "fig3_convergence.png", labels=[f"{source}, N = {levels}, r <= "
                                                                          f"{vf.spec.r_max}"])  # fmt: skip
    plans = {c: autorot.plan(c, vf) for c in ("1", "2", "3", "4", "6a", "6b", "6c")}
    plot_plans([plans[c] for c in "1234"], out / "fig4_cases.png", labels=[f"case {c}" for c in "1234"],
               title=f"Fig. 4: cases 1-4 planned from the {source}")  # fmt: skip
    plot_plans([plans[c] for c in ("6a", "6b", "6c")], out / "fig6_rotor_entries.png",
               labels=["100 %", "95 %", "90 %"],
               title=f"Fig. 6: entries at 100 / 95 / 90 % rotor speed (90 m, 20 m/s), planned from the {source}")
    written = ["fig3_convergence.png", "fig4_cases.png", "fig6_rotor_entries.png"]
    for name, (png, mode) in HV_FILES.items():
        if (RESULTS / name).is_file():
            result = hv_result(RESULTS / name)
            planner = "direct method (IPOPT)" if mode is None else f"{source}, {mode}"
            plot_hv(result, out / png, title=f"H-V diagram, {result.delay_s:g} s delay: {planner}")
            written.append(png)
    print("wrote " + ", ".join(str(out / w) for w in written))


if __name__ == "__main__":
    main()

"""Where a Monte-Carlo sweep's landings succeed: the safe share by wind along the track, mass, entry delay and gust.

Reads a sweep results file (netCDF, from ``autorot sweep`` or ``benchmarks/sweep.py``; needs xarray) and prints,
for each factor, the runs safe of the runs in each bin. The entry flies north (heading 0), so the wind along the
track is ``wind_north_mps`` (tailwind positive, as ``--wind`` elsewhere).

Run: python benchmarks/sweep_breakdown.py [FILE]   (default benchmarks/results/sweep-ftdp-feedback.nc)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from autorot.analysis.montecarlo import load_sweep

DEFAULT = Path(__file__).parent / "results" / "sweep-ftdp-feedback.nc"


def bins(values: np.ndarray, edges: tuple[float, float], names: tuple[str, str, str]) -> list[tuple[str, np.ndarray]]:
    lo, hi = edges
    return [(names[0], values < lo), (names[1], (values >= lo) & (values <= hi)), (names[2], values > hi)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", nargs="?", default=str(DEFAULT), help=f"sweep results (default {DEFAULT})")
    args = ap.parse_args()
    ds = load_sweep(args.file)
    safe = np.asarray(ds["landed_safely"].values, dtype=bool)
    gust = np.hypot(np.hypot(ds["gust_north_mps"].values, ds["gust_east_mps"].values), ds["gust_down_mps"].values)
    factors = {
        "wind along the track (m/s)": bins(ds["wind_north_mps"].values, (-1.0, 1.0),
                                           ("headwind > 1", "within +-1", "tailwind > 1")),
        "mass (% of nominal)": bins(ds["mass_pct"].values, (-3.0, 3.0), ("lighter than -3", "within +-3",
                                                                        "heavier than +3")),
        "entry delay (s)": bins(ds["delay_s"].values, (0.75, 0.75), ("< 0.75", "= 0.75", "> 0.75")),
        "gust": [("without", gust == 0.0), ("with", gust > 0.0)],
    }  # fmt: skip
    print(f"{args.file}: {int(safe.sum())} of {safe.size} safe")
    for name, groups in factors.items():
        cells = [f"{label}: {int(safe[m].sum())} of {int(m.sum())}" for label, m in groups if m.any()]
        print(f"  {name:<28} " + "; ".join(cells))


if __name__ == "__main__":
    main()

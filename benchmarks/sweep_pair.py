"""Two sweeps of the same draws, run by run: which runs each lands that the other does not, by wind along the track.

Reads two sweep results files (netCDF, from ``autorot sweep`` with the same ``--runs`` and ``--seed``; needs
xarray), checks that their draws are the same, and prints the safe counts, the runs only one of them lands, and
both by the wind along the track (``wind_north_mps``: the entry flies north, tailwind positive):

    autorot sweep --runs 200 --seed 0 --workers 2 --feedback --out still.nc
    autorot sweep --runs 200 --seed 0 --workers 2 --feedback --wind-aware --out wind.nc
    python benchmarks/sweep_pair.py still.nc wind.nc
"""

from __future__ import annotations

import argparse

import numpy as np

from autorot.analysis.montecarlo import load_sweep

DRAWS = ("height_m", "speed_mps", "wind_north_mps", "mass_pct", "delay_s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("first", help="sweep results file (.nc)")
    ap.add_argument("second", help="sweep results file of the same draws (.nc)")
    args = ap.parse_args()
    a, b = load_sweep(args.first), load_sweep(args.second)
    for name in DRAWS:
        if a[name].shape != b[name].shape or not np.array_equal(a[name].values, b[name].values):
            ap.error(f"the two files hold other draws ({name} differs): sweep the same --runs and --seed")
    sa, sb = a["landed_safely"].values.astype(bool), b["landed_safely"].values.astype(bool)
    wind = a["wind_north_mps"].values
    print(f"{args.first}: {sa.sum()} of {sa.size} safe; {args.second}: {sb.sum()} of {sb.size} safe")
    print(f"both {np.sum(sa & sb)}, only the first {np.sum(sa & ~sb)}, only the second {np.sum(~sa & sb)}, "
          f"neither {np.sum(~sa & ~sb)}")
    for label, mask in (("headwind > 1 m/s", wind < -1.0), ("within +-1 m/s", np.abs(wind) <= 1.0),
                        ("tailwind > 1 m/s", wind > 1.0)):  # fmt: skip
        print(f"  {label:18s} {mask.sum():3d} runs: first {np.sum(sa & mask):3d}, second {np.sum(sb & mask):3d} "
              f"(only first {np.sum(sa & ~sb & mask)}, only second {np.sum(~sa & sb & mask)})")


if __name__ == "__main__":
    main()

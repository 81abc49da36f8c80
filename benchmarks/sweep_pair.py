"""Two sweeps of the same draws, run by run: which runs each lands that the other does not, by wind along the track.

Reads two sweep results files (netCDF, from ``autorot sweep`` with the same ``--runs`` and ``--seed``; needs
xarray), checks that their draws are the same, and prints the safe counts, the runs only one of them lands, and
both by the wind along the track (``wind_north_mps``: the entry flies north, tailwind positive):

    autorot sweep --runs 200 --seed 0 --workers 2 --feedback --out still.nc
    autorot sweep --runs 200 --seed 0 --workers 2 --feedback --wind-aware --out wind.nc
    python benchmarks/sweep_pair.py still.nc wind.nc

``--landable FILE``: a sweep file of the first runs of the same draws made with ``--landability``; each file's
safe runs among those the direct method found landable are counted too.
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
    ap.add_argument("--landable", help="sweep results file with the landability of the first runs (.nc)")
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
    if args.landable:
        print_landable(ap, load_sweep(args.landable), (args.first, a, sa), (args.second, b, sb))
    for label, mask in (("headwind > 1 m/s", wind < -1.0), ("within +-1 m/s", np.abs(wind) <= 1.0),
                        ("tailwind > 1 m/s", wind > 1.0)):  # fmt: skip
        print(f"  {label:18s} {mask.sum():3d} runs: first {np.sum(sa & mask):3d}, second {np.sum(sb & mask):3d} "
              f"(only first {np.sum(sa & ~sb & mask)}, only second {np.sum(~sa & sb & mask)})")


def print_landable(ap: argparse.ArgumentParser, land, *sweeps) -> None:
    """Safe runs among the landable ones of ``land`` (the first n draws of each sweep)."""
    if "landable" not in land:
        ap.error("--landable: the file has no landable column (sweep with --landability)")
    ok = land["landable"].values.astype(bool)
    n = ok.size
    for name, sweep, safe in sweeps:
        for draw in DRAWS:
            if sweep[draw].size < n or not np.array_equal(sweep[draw].values[:n], land[draw].values):
                ap.error(f"--landable: {name} holds other draws in its first {n} runs ({draw} differs)")
        print(f"{name}: {np.sum(safe[:n] & ok)} of the {ok.sum()} landable among the first {n} draws safe "
              f"({np.sum(safe[:n] & ~ok)} safe but not found landable)")


if __name__ == "__main__":
    main()

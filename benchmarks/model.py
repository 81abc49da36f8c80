"""The 3-DOF model against the reference values of spec model.md sec. 5 (an independent implementation of the
spec, consistent with the paper's figures): hover induced velocity, collective and power; steady autorotation
descent rates (exact torque and the paper's formula); level-flight pitch. The same values are asserted, with
their tolerances, in tests/model/test_longitudinal.py.

Run: python benchmarks/model.py [--out FILE]   (prints a table; writes benchmarks/results/model.json)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from autorot.model import ModelOptions, ModelParams, loads
from autorot.model.trim import trim_autorotation, trim_level

# quantity, reference (model.md sec. 5), unit
REFERENCES = {
    "hover induced velocity (with kappa)": (10.21, "m/s"),
    "hover collective (0.75 R)": (7.9, "deg"),
    "hover power": (693.0, "kW"),
    "autorotation descent, V = 0.5 m/s": (17.1, "m/s"),
    "autorotation descent, V = 10 m/s": (12.9, "m/s"),
    "autorotation descent, V = 20 m/s": (10.4, "m/s"),
    "autorotation descent, V = 25 m/s": (10.1, "m/s"),
    "autorotation descent, V = 20 m/s, paper torque formula": (12.2, "m/s"),
    "level-flight pitch, V = 10 m/s": (-2.6, "deg"),
    "level-flight pitch, V = 20 m/s": (-3.5, "deg"),
}


def computed() -> dict[str, float]:
    p = ModelParams()
    hover = trim_level(0.0, p)
    out = {
        "hover induced velocity (with kappa)": float(loads(hover.state, hover.control, p).induced_velocity),
        "hover collective (0.75 R)": float(np.degrees(hover.collective)),
        "hover power": hover.power / 1e3,
    }
    for v in (0.5, 10.0, 20.0, 25.0):
        out[f"autorotation descent, V = {v:g} m/s"] = trim_autorotation(v, p).descent_rate
    paper = ModelParams(options=ModelOptions(torque="paper"))
    out["autorotation descent, V = 20 m/s, paper torque formula"] = trim_autorotation(20.0, paper).descent_rate
    for v in (10.0, 20.0):
        out[f"level-flight pitch, V = {v:g} m/s"] = float(np.degrees(trim_level(v, p).theta))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "model.json"))
    args = ap.parse_args()
    values = computed()
    rows = [{"quantity": k, "reference": ref, "autorot": values[k], "unit": unit}
            for k, (ref, unit) in REFERENCES.items()]  # fmt: skip
    print(f"{'quantity':<58} {'reference':>10} {'autorot':>10}")
    for r in rows:
        print(f"{r['quantity']:<58} {r['reference']:>10.2f} {r['autorot']:>10.2f} {r['unit']}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()

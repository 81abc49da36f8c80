"""Reference numbers of the 3-DOF model for the cross-model checks of the 6-DOF simulator.

Two sources, switched by ``USE_3DOF_MODEL``:

* ``MODEL_MD_SECTION_5`` -- "3-DOF reference (model.md sec. 5)": the sanity values of the spec, computed by
  an independent implementation of model.md (hover collective 7.9 deg at 0.75 R, hover main-rotor power
  693 kW; rotor decay after a power cut with the collective frozen: 90 % Omega at 0.69 s and 80 % at 1.55 s
  from hover, 90 % at 0.99 s from 20 m/s level flight).
* the project's own 3-DOF model (``autorot.model``), called directly when ``USE_3DOF_MODEL`` is True and it
  can be imported (trim_level + RK4 with the collective and cyclic frozen).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

USE_3DOF_MODEL = True

MODEL_MD_SECTION_5 = {
    "hover_collective_deg": 7.9,
    "hover_power_kw": 693.0,
    "hover_t90_s": 0.69,
    "hover_t80_s": 1.55,
    "v20_t90_s": 0.99,
}


def crossing_time(t: np.ndarray, frac: np.ndarray, level: float) -> float:
    """First time at which ``frac`` falls to ``level`` (linear interpolation), s; nan if never."""
    below = np.nonzero(frac <= level)[0]
    if below.size == 0 or below[0] == 0:
        return float("nan")
    i = below[0]
    return float(t[i - 1] + (frac[i - 1] - level) / (frac[i - 1] - frac[i]) * (t[i] - t[i - 1]))


@cache
def three_dof_model_reference() -> dict | None:
    """The same quantities computed with ``autorot.model`` (None if it is not available)."""
    if not USE_3DOF_MODEL:
        return None
    try:
        from autorot.model import ModelParams
        from autorot.model.integrate import simulate
        from autorot.model.trim import trim_level
    except ImportError:  # pragma: no cover - the 3-DOF model is part of the project
        return None
    p = ModelParams()
    om0 = p.vehicle.rotor_speed_nominal
    out = {}
    hover = trim_level(0.0, p)
    out["hover_collective_deg"] = math.degrees(hover.collective)
    out["hover_power_kw"] = hover.power / 1e3
    for key, speed in (("hover", 0.0), ("v20", 20.0)):
        tr = trim_level(speed, p)
        t, x, _ = simulate(tr.state, tr.control, 0.005, 3.0, p)
        frac = x[:, 5] / om0
        out[f"{key}_t90_s"] = crossing_time(t, frac, 0.9)
        if key == "hover":
            out["hover_t80_s"] = crossing_time(t, frac, 0.8)
    return out


def references() -> list[tuple[str, dict]]:
    """The reference sets to check against: the spec table and, when available, the 3-DOF model."""
    refs = [("3-DOF reference (model.md sec. 5)", MODEL_MD_SECTION_5)]
    model = three_dof_model_reference()
    if model is not None:
        refs.append(("3-DOF model (autorot.model)", model))
    return refs

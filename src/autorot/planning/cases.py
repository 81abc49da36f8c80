"""The paper's initial states (planner.md sec. 6; paper sec. 5.1 and eq 30)."""

from __future__ import annotations

import math

import numpy as np

from ..vehicle import Vehicle

__all__ = ["CASES", "case_state", "state_from_edge_units"]

# z (m), v_x (m/s), v_z (m/s), theta (deg), q (deg/s), rotor speed (fraction of Omega_0)
CASES: dict[str, tuple[float, float, float, float, float, float]] = {
    "1": (-55.0, 20.0, 0.0, -3.7, 0.0, 1.00),
    "2": (-70.0, 10.0, 0.0, -2.4, 0.0, 1.00),
    "3": (-70.0, 20.0, 0.0, -3.7, 0.0, 1.00),
    "4": (-80.0, 10.0, 0.0, -2.4, 0.0, 1.00),
    "6a": (-90.0, 20.0, 0.0, -3.7, 0.0, 1.00),
    "6b": (-90.0, 20.0, 0.0, -3.7, 0.0, 0.95),
    "6c": (-90.0, 20.0, 0.0, -3.7, 0.0, 0.90),
    "6dof": (-55.0, 20.0, 0.0, -0.7, 0.0, 1.00),  # paper eq 30, the 6-DOF validation start
}


def state_from_edge_units(z_m, vx_mps, vz_mps, theta_deg, q_degps, rotor_rpm) -> np.ndarray:
    """SI state (z, v_x, v_z, theta rad, q rad/s, Omega rad/s) from the units of the command line."""
    return np.array([z_m, vx_mps, vz_mps, math.radians(theta_deg), math.radians(q_degps), rotor_rpm * math.pi / 30])


def case_state(name: str, vehicle: Vehicle) -> np.ndarray:
    """SI initial state of a paper case; ``ValueError`` naming the allowed cases otherwise."""
    if name not in CASES:
        raise ValueError(f"unknown case {name!r}: expected one of {', '.join(CASES)}")
    z, vx, vz, th, q, frac = CASES[name]
    return np.array([z, vx, vz, math.radians(th), math.radians(q), frac * vehicle.rotor_speed_nominal])

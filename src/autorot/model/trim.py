"""Trim of the 3-DOF model: power-on level flight and steady autorotation at a given forward speed.

Level flight solves (collective, cyclic, pitch attitude) so that the translational and pitch accelerations
vanish with the rotor at its nominal speed, the engine supplying the rotor torque (power = Q Omega).
Steady autorotation also frees the descent rate and additionally requires zero rotor torque (Omega' = 0).

Examples
--------
>>> from autorot.model import ModelParams
>>> t = trim_autorotation(20.0, ModelParams())
>>> round(t.descent_rate, 1)
10.4
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.optimize import root

from ._params import ModelParams
from .longitudinal import State, loads, rhs

__all__ = ["TrimError", "TrimResult", "trim", "trim_autorotation", "trim_level"]

TRIM_HEIGHT = 500.0  # m: trims are computed out of ground effect (f_G = 1 - (R/4h)^2 > 0.9998)
_RESIDUAL_TOL = 1e-9  # on accelerations in m/s^2, rad/s^2 (scaled), far below anything physical


class TrimError(RuntimeError):
    """The trim equations have no solution from any of the starting guesses."""


@dataclass(frozen=True, kw_only=True)
class TrimResult:
    """A trimmed flight condition (SI units, radians)."""

    mode: Literal["level", "autorotation"]
    speed: float  # forward speed v_x, m/s
    descent_rate: float  # v_z, m/s (down positive)
    theta: float  # pitch attitude, rad
    collective: float  # theta0 at 0.75 R, rad
    cyclic: float  # theta1s, rad
    power: float  # main-rotor power Q Omega, W (0 in autorotation)
    rotor_speed: float  # Omega, rad/s
    height: float  # m, height at which the trim was computed
    residual: float  # max |scaled acceleration| at the solution

    @property
    def state(self) -> np.ndarray:
        """The trimmed state vector (z, v_x, v_z, theta, q, Omega)."""
        return np.array([-self.height, self.speed, self.descent_rate, self.theta, 0.0, self.rotor_speed])

    @property
    def control(self) -> np.ndarray:
        """The trimmed control vector (theta0, theta1s)."""
        return np.array([self.collective, self.cyclic])


def _accelerations(state: np.ndarray, control: np.ndarray, params: ModelParams) -> np.ndarray:
    d = rhs(state, control, params)
    # scale so that every equation is O(1): m/s^2, rad/s^2 / (1 rad/s^2 ~ 0.1 g-equivalent), rotor rad/s^2
    return np.array([d[State.VX], d[State.VZ], 10.0 * d[State.Q], d[State.OMEGA]])


def _solve(residual, guesses: list[np.ndarray]) -> np.ndarray:
    best = None
    for g in guesses:
        sol = root(residual, g, method="hybr", options={"xtol": 1e-13})
        r = np.max(np.abs(residual(sol.x)))
        if np.all(np.isfinite(sol.x)) and r < _RESIDUAL_TOL:
            return sol.x
        if best is None or r < best[1]:
            best = (sol.x, r)
    raise TrimError(f"no trim found (best residual {best[1]:.2e}); the condition may be outside the envelope")


def _check_speed(speed: float) -> float:
    speed = float(speed)
    if not (math.isfinite(speed) and 0.0 <= speed <= 60.0):
        raise ValueError(f"speed = {speed} m/s: must be within [0, 60] m/s")
    return speed


def trim_level(speed: float, params: ModelParams, *, height: float = TRIM_HEIGHT) -> TrimResult:
    """Power-on level flight at forward speed ``speed`` (m/s) and nominal rotor speed."""
    speed = _check_speed(speed)
    omega = params.vehicle.rotor_speed_nominal

    def state_control(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta0, theta1s, theta = p
        return np.array([-height, speed, 0.0, theta, 0.0, omega]), np.array([theta0, theta1s])

    def residual(p: np.ndarray) -> np.ndarray:
        return _accelerations(*state_control(p), params)[:3]

    guesses = [np.radians([8.0, -0.1 * speed, -0.15 * speed]), np.radians([10.0, -0.3 * speed, -0.3 * speed])]
    sol = _solve(residual, guesses)
    x, u = state_control(sol)
    power = float(loads(x, u, params).torque) * omega
    return TrimResult(
        mode="level", speed=speed, descent_rate=0.0, theta=float(sol[2]), collective=float(sol[0]),
        cyclic=float(sol[1]), power=power, rotor_speed=omega, height=height,
        residual=float(np.max(np.abs(residual(sol)))),
    )  # fmt: skip


def trim_autorotation(speed: float, params: ModelParams, *, height: float = TRIM_HEIGHT) -> TrimResult:
    """Steady power-off descent at forward speed ``speed`` (m/s) with the rotor held at its nominal speed."""
    speed = _check_speed(speed)
    omega = params.vehicle.rotor_speed_nominal

    def state_control(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta0, theta1s, theta, vz = p
        return np.array([-height, speed, vz, theta, 0.0, omega]), np.array([theta0, theta1s])

    def residual(p: np.ndarray) -> np.ndarray:
        return _accelerations(*state_control(p), params)

    guesses = [
        np.array([np.radians(2.0), np.radians(-0.1 * speed), np.radians(-0.1 * speed), 12.0]),
        np.array([np.radians(0.0), 0.0, 0.0, 17.0]),
        np.array([np.radians(4.0), np.radians(-0.3 * speed), np.radians(-0.3 * speed), 9.0]),
    ]
    sol = _solve(residual, guesses)
    return TrimResult(
        mode="autorotation", speed=speed, descent_rate=float(sol[3]), theta=float(sol[2]),
        collective=float(sol[0]), cyclic=float(sol[1]), power=0.0, rotor_speed=omega, height=height,
        residual=float(np.max(np.abs(residual(sol)))),
    )  # fmt: skip


def trim(mode: str, speed: float, params: ModelParams) -> TrimResult:
    """Dispatch on ``mode`` in {"level", "autorotation"}."""
    if mode == "level":
        return trim_level(speed, params)
    if mode == "autorotation":
        return trim_autorotation(speed, params)
    raise ValueError(f"mode = {mode!r}: expected 'level' or 'autorotation'")

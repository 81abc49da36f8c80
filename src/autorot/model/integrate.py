"""Classical fourth-order Runge-Kutta for the 3-DOF model with controls held over each step."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ._params import ModelParams
from .longitudinal import rk4

__all__ = ["rk4_step", "simulate"]


def rk4_step(x: np.ndarray, u: np.ndarray, dt: float, params: ModelParams) -> np.ndarray:
    """One RK4 step of length ``dt`` (s) from states ``x`` (..., 6) with controls ``u`` (..., 2) held
    (:func:`~autorot.model.longitudinal.rk4`, compiled)."""
    return rk4(x, u, dt, params)


def simulate(
    x0: np.ndarray,
    control: np.ndarray | Callable[[float, np.ndarray], np.ndarray],
    dt: float,
    duration: float,
    params: ModelParams,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate from ``x0`` for ``duration`` s with RK4 steps of ``dt`` s.

    ``control`` is a fixed (2,) control or a function ``(t, x) -> u`` evaluated at the start of each step
    (zero-order hold). Returns ``(t, x, u)`` with shapes (n+1,), (n+1, 6), (n, 2). No ground stop: callers that
    need touchdown locate it themselves (the planner does, inside the step).
    """
    if not (dt > 0 and duration >= 0):
        raise ValueError(f"dt = {dt} s and duration = {duration} s must be positive")
    n = int(round(duration / dt))
    xs = np.empty((n + 1, 6))
    us = np.empty((n, 2))
    xs[0] = x0
    fn = control if callable(control) else (lambda t, x: np.asarray(control, dtype=float))
    for i in range(n):
        us[i] = fn(i * dt, xs[i])
        xs[i + 1] = rk4_step(xs[i], us[i], dt, params)
    return np.arange(n + 1) * dt, xs, us

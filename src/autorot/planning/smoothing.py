"""Smooth reference from a preliminary trajectory: cubic Hermite interpolation through sampled points
(planner.md sec. 5; the paper samples 20 points, matching positions and their derivatives)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from ..model import State

__all__ = ["SmoothReference", "smooth_reference"]


@dataclass(frozen=True, kw_only=True)
class SmoothReference:
    """Piecewise-cubic C^1 reference of the earth-frame position: horizontal distance X and z (both m)."""

    knots: np.ndarray  # s, the sample times
    x_spline: CubicHermiteSpline
    z_spline: CubicHermiteSpline

    def position(self, t: np.ndarray) -> np.ndarray:
        """(X, z) at times t, m; shape (..., 2)."""
        return np.stack([self.x_spline(t), self.z_spline(t)], axis=-1)

    def velocity(self, t: np.ndarray) -> np.ndarray:
        """(v_x, v_z) at times t, m/s."""
        return np.stack([self.x_spline(t, 1), self.z_spline(t, 1)], axis=-1)

    def acceleration(self, t: np.ndarray) -> np.ndarray:
        """(a_x, a_z) at times t, m/s^2 (piecewise linear: the second derivative of the cubic pieces)."""
        return np.stack([self.x_spline(t, 2), self.z_spline(t, 2)], axis=-1)


def horizontal_distance(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """X(t) = integral of v_x dt by the trapezoid rule, m (the 3-DOF state carries no horizontal position)."""
    vx = x[:, State.VX]
    return np.concatenate([[0.0], np.cumsum(0.5 * (vx[1:] + vx[:-1]) * np.diff(t))])


def smooth_reference(t: np.ndarray, x: np.ndarray, n_points: int = 20) -> SmoothReference:
    """Fit cubic Hermite splines through ``n_points`` samples (first and last included) of (X, z), with the
    sampled velocities (v_x, v_z) as the derivatives."""
    if n_points < 2:
        raise ValueError(f"n_points = {n_points}: need at least 2")
    if len(t) < 2:
        raise ValueError("the trajectory needs at least two points to be smoothed")
    idx = np.unique(np.round(np.linspace(0, len(t) - 1, min(n_points, len(t)))).astype(int))
    xh = horizontal_distance(t, x)
    knots = t[idx]
    return SmoothReference(
        knots=knots,
        x_spline=CubicHermiteSpline(knots, xh[idx], x[idx, State.VX]),
        z_spline=CubicHermiteSpline(knots, x[idx, State.Z], x[idx, State.VZ]),
    )

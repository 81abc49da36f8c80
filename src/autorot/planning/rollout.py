"""Closed-loop rollout of the 3-DOF model under a feedback policy (planner.md sec. 5).

At each step t_{i-1} -> t_i = t_{i-1} + dt the control u_i = policy(x(t_{i-1})) is held while classical RK4
integrates the (un-normalised) model. The run stops at ground contact, located inside the step by re-integrating
the first part of the step (secant on the step length), or at a time limit, and says which.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..model import ModelParams, State
from ..model.integrate import rk4_step

__all__ = ["Rollout", "Termination", "rollout"]

_TOUCHDOWN_TOL = 1e-9  # m: |z| at the located touchdown


class Termination(enum.Enum):
    """Why a rollout ended."""

    TOUCHDOWN = "touchdown"  # z reached 0 (the ground)
    TIME_LIMIT = "time_limit"  # still airborne at t_max: raise t_max or check the policy
    LEFT_BOX = "left_box"  # left the state box of the value function: the plan is not trustworthy beyond it


@dataclass(frozen=True, kw_only=True)
class Rollout:
    """Times (n,), states (n, 6), held controls (n - 1, 2), and why it stopped."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    termination: Termination
    message: str


def _touchdown_in_step(x0: np.ndarray, u: np.ndarray, dt: float, params: ModelParams) -> tuple[float, np.ndarray]:
    """Step length s in (0, dt] at which an RK4 step from x0 reaches z = 0, and the state there (secant)."""
    a, za = 0.0, x0[State.Z]
    b = dt
    xb = rk4_step(x0, u, b, params)
    zb = xb[State.Z]
    for _ in range(50):
        if abs(zb) <= _TOUCHDOWN_TOL or b == a:
            break
        s = b - zb * (b - a) / (zb - za)
        s = min(max(s, 1e-12), dt)
        xs = rk4_step(x0, u, s, params)
        a, za, b, zb, xb = b, zb, s, xs[State.Z], xs
    return b, xb


def rollout(
    x0: np.ndarray,
    policy: Callable[[np.ndarray], np.ndarray],
    params: ModelParams,
    *,
    dt: float = 0.05,
    t_max: float = 40.0,
    box: tuple[np.ndarray, np.ndarray] | None = None,
) -> Rollout:
    """Fly the 3-DOF model from ``x0`` under ``policy`` (state (6,) -> control (2,)) until touchdown.

    Parameters
    ----------
    dt : float
        Control hold and RK4 step, s (paper: 0.05 s).
    t_max : float
        Time limit, s.
    box : (lo, hi), optional
        State box; leaving it ends the run with ``Termination.LEFT_BOX`` (the ground face z = 0 excepted).
    """
    if not (dt > 0.0 and t_max > 0.0):
        raise ValueError(f"dt = {dt} s and t_max = {t_max} s must be positive")
    x0 = np.asarray(x0, dtype=float)
    if x0[State.Z] > 0.0:
        raise ValueError(f"z = {x0[State.Z]} m: the initial state must be at or above the ground (z <= 0)")
    n_max = int(np.ceil(t_max / dt))
    ts, xs, us = [0.0], [x0], []
    x = x0
    for i in range(n_max):
        u = np.asarray(policy(x), dtype=float)
        x_next = rk4_step(x, u, dt, params)
        if x_next[State.Z] >= 0.0:
            s, x_td = _touchdown_in_step(x, u, dt, params)
            ts.append(i * dt + s)
            xs.append(x_td)
            us.append(u)
            return Rollout(t=np.array(ts), x=np.array(xs), u=np.array(us), termination=Termination.TOUCHDOWN,
                           message=f"touchdown at t = {ts[-1]:.3f} s")  # fmt: skip
        ts.append((i + 1) * dt)
        xs.append(x_next)
        us.append(u)
        x = x_next
        if box is not None and (np.any(x < box[0]) or np.any(x > box[1])):
            bad = int(np.argmax((x < box[0]) | (x > box[1])))
            return Rollout(
                t=np.array(ts),
                x=np.array(xs),
                u=np.array(us),
                termination=Termination.LEFT_BOX,
                message=f"left the state box in {State(bad).name} = {x[bad]:.4g} at t = {ts[-1]:.2f} s",
            )
    return Rollout(
        t=np.array(ts),
        x=np.array(xs),
        u=np.array(us),
        termination=Termination.TIME_LIMIT,
        message=f"still airborne at the time limit t_max = {t_max} s (height {-x[State.Z]:.1f} m)",
    )

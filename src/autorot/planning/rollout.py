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

__all__ = ["Rollout", "Termination", "airborne_run", "ended_run", "rollout", "rollout_batch", "steps_for"]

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
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (6,):
        raise ValueError(f"x0 has shape {x0.shape}: one state of 6 values expected (rollout_batch for several)")
    return rollout_batch(x0[None, :], lambda x: np.asarray(policy(x[0]), dtype=float)[None, :], params, dt=dt,
                         t_max=t_max, box=box)[0]  # fmt: skip


def rollout_batch(
    x0: np.ndarray,
    policy: Callable[[np.ndarray], np.ndarray],
    params: ModelParams,
    *,
    dt: float = 0.05,
    t_max: float = 40.0,
    box: tuple[np.ndarray, np.ndarray] | None = None,
    first: np.ndarray | None = None,
    first_steps: int = 0,
) -> list[Rollout]:
    """:func:`rollout` from each row of ``x0`` (n, 6), in lock step: ``policy`` maps the states still flying
    (k, 6) to their controls (k, 2) in one call, so a batched policy (``ValuePolicy``) is asked once per step.
    Each run is the one :func:`rollout` would fly from its row alone.

    ``first`` (n, 2): SI controls held by each run for its first ``first_steps`` steps instead of the
    policy's (the rollout repair's first moves).
    """
    if not (dt > 0.0 and t_max > 0.0):
        raise ValueError(f"dt = {dt} s and t_max = {t_max} s must be positive")
    x = np.array(x0, dtype=float, ndmin=2)
    n = x.shape[0]
    if x.shape[1] != 6:
        raise ValueError(f"x0 has shape {x.shape}: states of 6 values expected")
    if np.any(x[:, State.Z] > 0.0):
        z = x[np.argmax(x[:, State.Z] > 0.0), State.Z]
        raise ValueError(f"z = {z} m: the initial state must be at or above the ground (z <= 0)")
    held = None if first is None or first_steps <= 0 else np.asarray(first, dtype=float).reshape(n, 2)
    n_max = steps_for(dt, t_max)
    xs = np.empty((n_max + 1, n, 6))
    us = np.empty((n_max, n, 2))
    xs[0] = x
    end: list[Rollout | None] = [None] * n
    active = np.arange(n)
    for i in range(n_max):
        xa = xs[i, active]
        u = held[active] if held is not None and i < first_steps else np.asarray(policy(xa), dtype=float)
        x_next = rk4_step(xa, u, dt, params)
        us[i, active] = u
        xs[i + 1, active] = x_next
        down = x_next[:, State.Z] >= 0.0
        out = np.zeros(len(active), dtype=bool)
        if box is not None:
            out = ~down & np.any((x_next < box[0]) | (x_next > box[1]), axis=1)
        for j in np.flatnonzero(down | out):
            r = int(active[j])
            end[r] = ended_run(xs[: i + 2, r], us[: i + 1, r], dt, params, box)
        active = active[~(down | out)]
        if active.size == 0:
            break
    for r in active:
        end[r] = airborne_run(xs[:, r], us[:, r], dt, t_max)
    return [r for r in end if r is not None]


def steps_for(dt: float, t_max: float) -> int:
    """The number of steps of ``dt`` a rollout may take before its time limit ``t_max``."""
    return int(np.ceil(t_max / dt))


_EDGE_UNITS = (("z", "m", 1.0), ("v_x", "m/s", 1.0), ("v_z", "m/s", 1.0), ("theta", "deg", 180 / np.pi),
               ("q", "deg/s", 180 / np.pi), ("rotor speed", "rpm", 30 / np.pi))  # by State index


def ended_run(xs: np.ndarray, us: np.ndarray, dt: float, params: ModelParams,
              box: tuple[np.ndarray, np.ndarray] | None) -> Rollout:  # fmt: skip
    """The run of states ``xs`` (i + 2, 6) and controls ``us`` (i + 1, 2) whose last step reached the ground
    (touchdown located inside the step) or left ``box``."""
    i = len(us) - 1
    t = dt * np.arange(i + 2)
    x_next = xs[-1]
    if x_next[State.Z] >= 0.0:
        s, x_td = _touchdown_in_step(xs[i], us[i], dt, params)
        t[-1] = i * dt + s
        return Rollout(t=t, x=np.concatenate([xs[: i + 1], x_td[None, :]]), u=us.copy(),
                       termination=Termination.TOUCHDOWN, message=f"touchdown at t = {t[-1]:.3f} s")  # fmt: skip
    assert box is not None, "a run that did not reach the ground ends at the time limit or outside the box"
    bad = int(np.argmax((x_next < box[0]) | (x_next > box[1])))
    name, unit, scale = _EDGE_UNITS[bad]  # the command line's units (rpm, deg), not SI's rad/s
    message = f"left the state box in {name} = {x_next[bad] * scale:.4g} {unit} at t = {t[-1]:.2f} s"
    return Rollout(t=t, x=xs.copy(), u=us.copy(), termination=Termination.LEFT_BOX, message=message)


def airborne_run(xs: np.ndarray, us: np.ndarray, dt: float, t_max: float) -> Rollout:
    """The run of states ``xs`` (n + 1, 6) and controls ``us`` (n, 2) still flying at the time limit."""
    message = f"still airborne at the time limit t_max = {t_max} s (height {-xs[-1, State.Z]:.1f} m)"
    return Rollout(t=dt * np.arange(len(xs)), x=xs.copy(), u=us.copy(), termination=Termination.TIME_LIMIT,
                   message=message)  # fmt: skip

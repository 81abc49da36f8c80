"""Closed-loop replanning: a fresh plan from the current 6-DOF state at a fixed rate (issue 7).

Flying one open-loop plan leaves the tracker to absorb everything the plan did not know: gusts, a different mass,
the 6-DOF rotor's stall and lag dynamics. Replanning closes that loop at the planning level: every ``1 / rate_hz``
seconds of flight, while the tracker is in its tracking mode (above the slow-landing reset), the current 6-DOF state
is mapped to the 3-DOF planning state (:func:`three_dof_state`), the planner is asked for a new landing from it,
and the tracker continues on the new reference from its start (its reference clock restarts at 0; the reference's
tracking differentiators and the observers keep their states, so the switch is bumpless in the commands).

A new plan is adopted only if it ends in a touchdown (a plan that leaves the value function's box or runs out of
time is no landing); otherwise, or if the planner refuses the state (outside the box: one ``ValueError`` line), the
current reference is kept and the refusal counted. What the planner costs is measured and reported
(:class:`ReplanLog`): the FT-DP planner's ~60 ms per greedy plan (README, planner speed) is below the 100 ms of a
10 Hz cycle, so the rate is real-time feasible on this machine. That is the greedy plan alone: the callers
(``plan_and_track``, ``ClosedLoopFlight``) replan with ``FTDPPlanner.greedy()``, without the planner's rollout
repair (~0.6 s median); the flight's first plan, made before the loop closes, is repaired.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..planning import Trajectory
from ..planning.rollout import Termination
from ..sim6dof import HelicopterModel, State

__all__ = ["MIN_RATE_HZ", "ReplanLog", "Replanner", "three_dof_state"]

FloatArray = NDArray[np.float64]

MIN_RATE_HZ = 1.0  # below this a "replan" is a second plan, not a loop
MAX_RATE_HZ = 100.0  # the tracker's own rate (gains.period 0.01 s) bounds it


def three_dof_state(x: FloatArray, model: HelicopterModel, height: str = "reference") -> FloatArray:
    """The 3-DOF planning state (z, v_x, v_z, theta, q, Omega; SI) of a 6-DOF state (what the planner is given).

    z is minus the height of the 3-DOF reference point, or with ``height="wheel"`` of the lowest wheel (the
    planning model's :class:`~autorot.model.ModelOptions` ``touchdown``; :func:`autorot.tracking.tracker.measure`),
    v_x and v_z the earth north and down velocities (the tracker flies the trajectory northwards), theta the
    Euler pitch, q the body pitch rate, Omega the mean blade speed about the shaft (hub speed less the mean lag
    rate: the hub alone dips for ~0.1 s after the failure while the blades, which carry the energy, do not).
    """
    from .tracker import measure  # tracker imports this module

    m = measure(np.asarray(x, dtype=float), model.gear, plan_height=height)
    nb = model.vehicle.n_blades
    lag_rates = x[int(State.BLADES) + 3 * nb : int(State.BLADES) + 4 * nb]
    return np.array([-m.track_height, m.v_earth[0], m.v_earth[2], m.euler[1], m.rates[1],
                     float(x[State.OMEGA]) - float(np.mean(lag_rates))])  # fmt: skip


@dataclass(kw_only=True)
class ReplanLog:
    """What the replanner did in one flight: times of adopted plans, refusals, planner wall time."""

    adopted_t: list[float] = field(default_factory=list)  # flight times (s) of the plans taken as reference
    refused: int = 0  # plans not adopted (the planner refused the state, or the plan did not touch down)
    messages: list[str] = field(default_factory=list)  # the first few refusals' reasons
    planner_s: list[float] = field(default_factory=list)  # wall time of every planner call

    def to_dict(self) -> dict:
        return {"adopted": len(self.adopted_t), "refused": self.refused,
                "planner_ms_median": 1e3 * float(np.median(self.planner_s)) if self.planner_s else None,
                "planner_ms_max": 1e3 * float(np.max(self.planner_s)) if self.planner_s else None,
                "refusals": self.messages}  # fmt: skip


class Replanner:
    """Calls ``planner(x3) -> Trajectory`` every ``1 / rate_hz`` s of flight and hands back adoptable plans.

    Parameters
    ----------
    planner : callable
        From a 3-DOF SI state to a landing :class:`~autorot.planning.Trajectory` (e.g.
        :class:`autorot.analysis.montecarlo.FTDPPlanner`); ``ValueError`` means "no plan from here".
    model : HelicopterModel
        The 6-DOF model flown (for :func:`three_dof_state`).
    rate_hz : float
        Replanning rate, in ``[MIN_RATE_HZ, MAX_RATE_HZ]`` (issue 7 asks for >= 10 Hz).
    floor_height : float
        No replanning below this height of the 3-DOF reference point (m, >= 0): the flare and the cushion
        follow the plan in force there (a committed flare). 0 replans down to the tracker's slow-landing reset.
    """

    def __init__(self, planner: Callable[[FloatArray], Trajectory], model: HelicopterModel, rate_hz: float,
                 floor_height: float = 0.0, height: str = "reference") -> None:  # fmt: skip
        if not callable(planner):
            raise TypeError(f"planner must be callable, got {type(planner).__name__}")
        if not (isinstance(rate_hz, int | float) and math.isfinite(rate_hz) and MIN_RATE_HZ <= rate_hz <= MAX_RATE_HZ):
            raise ValueError(f"replan rate = {rate_hz!r} Hz is outside the allowed range [{MIN_RATE_HZ:g}, "
                             f"{MAX_RATE_HZ:g}] Hz")  # fmt: skip
        if not (isinstance(floor_height, int | float) and math.isfinite(floor_height) and floor_height >= 0.0):
            raise ValueError(f"replan floor height = {floor_height!r} m: must be a finite number >= 0")
        self.planner, self.model, self.rate_hz = planner, model, float(rate_hz)
        self.floor_height = float(floor_height)
        self.height = height  # what the planner's z is the height of (three_dof_state)
        self.period = 1.0 / self.rate_hz
        self.log = ReplanLog()
        self._next_t = self.period  # the flight starts on the initial plan

    def update(self, t: float, x: FloatArray) -> Trajectory | None:
        """A new reference from the 6-DOF state ``x`` at flight time ``t`` if one is due and lands, else None."""
        if t + 1e-9 < self._next_t:
            return None
        self._next_t = (math.floor(t / self.period + 1e-9) + 1) * self.period  # the next multiple of the period
        x3 = three_dof_state(x, self.model, self.height)
        if -x3[0] < self.floor_height:
            return None
        t0 = time.perf_counter()
        try:
            trajectory = self.planner(x3)
        except ValueError as exc:
            self.log.planner_s.append(time.perf_counter() - t0)
            return self._refuse(t, str(exc).split("\n")[0])
        self.log.planner_s.append(time.perf_counter() - t0)
        if trajectory.termination is not Termination.TOUCHDOWN:
            return self._refuse(t, trajectory.message)
        self.log.adopted_t.append(float(t))
        return trajectory

    def _refuse(self, t: float, reason: str) -> None:
        self.log.refused += 1
        if len(self.log.messages) < 5:
            self.log.messages.append(f"t = {t:.2f} s: {reason}")
        return None

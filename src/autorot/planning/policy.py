"""The implicit greedy policy of a value function at any state (planner.md sec. 5; c3sc's controller).

At a state x (off the grid in general) the Bellman objective of the Markov chain is formed on the stencil
x +- h_i e_i, with h_i the grid spacing of the cell containing x, and the values there interpolated from the
function train (multilinear hat basis, clamped to the box); a stencil point beyond a non-ground face of the box
counts as an exit at the problem's exit cost. The control minimising it is found by the same deterministic
search as in the Bellman operator (:func:`autorot.dp.bellman.search_controls`). With a semi-Lagrangian
value function the objective is that scheme's (:func:`autorot.dp.semilag.sl_bellman`) at the state itself; for
the autorotation problem it runs as one compiled kernel per state (:mod:`autorot.planning._fast_policy`, equal
to the numpy path to round-off; ~20x faster per trajectory, benchmarks/plan.py, after which the 2 x 99 drift
evaluations per step dominate), and :meth:`ValuePolicy.rollout` flies the whole greedy closed loop in one
kernel (the step-by-step rollout's trajectory bit for bit); ``compiled=False`` keeps the numpy path.
"""

from __future__ import annotations

import os
import time

import numpy as np

from ..dp.bellman import ControlSearch, CountingDrift, search_controls, slot_values
from ..dp.mca import DEFAULT_MAX_DT, NodeGeometry
from ..dp.problem import Problem
from ..dp.semilag import SemiLagrangian, sl_bellman
from ..dp.transform import TransformedValue
from ..ft import FunctionTrain
from ..model import State
from ..model.integrate import rk4_step
from ._fast_policy import FLYING, CompiledSLPolicy, compiled_policy_supported
from .rollout import Rollout, airborne_run, ended_run, rollout, steps_for

__all__ = ["ValuePolicy", "kernels_cached"]


class ValuePolicy:
    """Feedback ``u = policy(x)`` (SI units, batched over leading axes) from a value function of ``problem``.

    ``scheme`` None: the Markov chain's objective (planner.md sec. 5); a :class:`SemiLagrangian`: that scheme's,
    compiled when ``compiled`` and the problem and value allow it (:func:`compiled_policy_supported`; the
    first call then compiles, seconds, cached on disk), else the numpy reference path. ``reader`` is the
    compiled kernel's way of reading the value (:class:`~autorot.planning._fast_policy.CompiledSLPolicy`).

    ``value`` is the value function v: a :class:`~autorot.dp.transform.TransformedValue` (a train read through
    its transform, as :meth:`autorot.io.ValueFile.values` gives), or a bare :class:`~autorot.ft.FunctionTrain`
    that holds v itself (identity transform). A train from a file holds the file's transform of v (the
    packaged one: ``log(1 + v / 100)``): build the policy with :meth:`autorot.io.ValueFile.policy` instead.
    :attr:`kernel_load_s` is the wall time this constructor spent compiling or loading the kernels (s).
    """

    def __init__(
        self,
        problem: Problem,
        value: FunctionTrain | TransformedValue,
        *,
        search: ControlSearch = ControlSearch(),  # noqa: B008 (frozen)
        max_dt: float = DEFAULT_MAX_DT,
        scheme: SemiLagrangian | None = None,
        compiled: bool = True,
        reader: str = "auto",
    ) -> None:
        t_load = time.perf_counter()
        if value.grid.ndim != 6:
            raise ValueError(f"the value function has {value.grid.ndim} dimensions, the problem 6")
        self.problem, self.value, self.search, self.max_dt = problem, value, search, max_dt
        self.scheme = scheme
        self._fast = None
        if scheme is not None and compiled and compiled_policy_supported(problem, value, search):
            self._fast = CompiledSLPolicy(problem, value, scheme, search, reader=reader)
        self._lower = np.asarray(problem.lower, dtype=float)
        self._upper = np.asarray(problem.upper, dtype=float)
        self.drift_evaluations = 0
        # the rollout's model kernels compile (or load from numba's cache) now, with the policy's, not inside
        # the first timed plan (a fresh clone's first plan otherwise reports ~1.7 s of compilation)
        centre = 0.5 * (np.asarray(problem.state_lower) + np.asarray(problem.state_upper))
        u_mid = problem.denormalize_control(
            0.5 * (np.asarray(problem.control_lower) + np.asarray(problem.control_upper))
        )
        rk4_step(centre, u_mid, 0.05, problem.model)
        self.kernel_load_s = time.perf_counter() - t_load
        self._load_claimed = False

    def claim_kernel_load_s(self) -> float:
        """:attr:`kernel_load_s` the first time it is asked for, 0 after: the one-time cost a first plan reports
        beside its own time (``PlanResult.kernel_load_s``)."""
        if self._load_claimed:
            return 0.0
        self._load_claimed = True
        return self.kernel_load_s

    def _geometry(self, xn: np.ndarray) -> tuple[NodeGeometry, np.ndarray]:
        n, d = xn.shape
        hf = np.empty((n, d))
        for i, nodes in enumerate(self.value.grid.nodes):
            cell = np.clip(np.searchsorted(nodes, xn[:, i], side="right") - 1, 0, len(nodes) - 2)
            hf[:, i] = nodes[cell + 1] - nodes[cell]
        stencil = np.repeat(xn[:, None, :], 2 * d + 1, axis=1)
        for i in range(d):
            stencil[:, 2 * i, i] += hf[:, i]
            stencil[:, 2 * i + 1, i] -= hf[:, i]
        outside = np.any((stencil < self._lower - 1e-12) | (stencil > self._upper + 1e-12), axis=2)
        beyond_ground = stencil[..., 0] >= 0.0  # the ground face is absorbing with psi, held by the train
        exits = outside & ~beyond_ground if self.problem.faces == "absorbing" else np.zeros_like(outside)
        geo = NodeGeometry(indices=np.zeros((n, d), dtype=np.int64), points=xn, neighbours=None, exits=exits,
                           h_forward=hf, h_backward=hf.copy(), absorbing=np.zeros(n, dtype=bool))  # fmt: skip
        return geo, stencil

    def normalized(self, xn: np.ndarray) -> np.ndarray:
        """Greedy normalised controls (n, 2) at normalised states (n, 6), each asked at the nearest state of the
        box (a state outside it, such as a rotor speed between the box's floor and the verdict's,
        :meth:`~autorot.dp.problem.Problem.flight_box`, is clamped into it: the value is never extrapolated)."""
        xn = np.clip(np.atleast_2d(np.asarray(xn, dtype=float)), self._lower, self._upper)
        if self._fast is not None:
            _, u, drifts = self._fast.bellman(xn)
            self.drift_evaluations += drifts
            return u
        if self.scheme is not None:
            _, u, drifts = sl_bellman(self.problem, xn, self.value.evaluate, scheme=self.scheme, search=self.search)
            self.drift_evaluations += drifts
            return u
        geo, stencil = self._geometry(xn)
        v = self.value.evaluate(stencil.reshape(-1, xn.shape[1])).reshape(stencil.shape[:2])
        exit_values = np.asarray(self.problem.exit_cost(xn), dtype=float)
        counter = CountingDrift(self.problem, xn)
        u, _, _ = search_controls(self.problem, geo, slot_values(geo, v, exit_values), self.search, self.max_dt,
                                  counter)  # fmt: skip
        self.drift_evaluations += counter.evaluations
        return u

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Greedy SI controls at SI states (..., 6) -> (..., 2)."""
        x = np.asarray(x, dtype=float)
        u = self.normalized(self.problem.normalize(x.reshape(-1, 6)))
        return self.problem.denormalize_control(u).reshape(*x.shape[:-1], 2)

    def rollout(self, x0: np.ndarray, *, dt: float = 0.05, t_max: float = 40.0,
                box: tuple[np.ndarray, np.ndarray] | None = None) -> Rollout:  # fmt: skip
        """:func:`~autorot.planning.rollout.rollout` of this policy from the SI state ``x0``: in one compiled
        kernel when the policy is compiled (the same trajectory bit for bit, tests/planning), else step by step."""
        x0 = np.asarray(x0, dtype=float)
        if self._fast is None or x0.shape != (6,) or not (x0[State.Z] < 0.0) or not (dt > 0.0 and t_max > 0.0):
            return rollout(x0, self, self.problem.model, dt=dt, t_max=t_max, box=box)
        xs, us, end, drifts = self._fast.fly(x0, dt, steps_for(dt, t_max), box)
        self.drift_evaluations += drifts
        if end == FLYING:
            return airborne_run(xs, us, dt, t_max)
        return ended_run(xs, us, dt, self.problem.model, box)


def kernels_cached() -> bool | None:
    """Whether numba's disk cache holds the planner's compiled kernels (True: loading takes ~1 s; False: the
    next :class:`ValuePolicy` compiles them, ~20 s once); None when numba does not say (another cache layout)."""
    from ..model import longitudinal
    from . import _fast_policy

    kernels = (_fast_policy._greedy_batch, _fast_policy._greedy_batch_parallel, _fast_policy._greedy_rollout,
               longitudinal._rk4_batch)  # fmt: skip
    try:
        return all(os.path.isfile(k._cache._cache_file._index_path) for k in kernels)  # numba's FunctionCache
    except AttributeError:
        return None

"""The exact (full-grid) semi-Lagrangian solve delivered as a function train, for files and the planner.

FT-DP (:func:`autorot.dp.ftsolve.solve_ft`) re-approximates the value by a cross after every sweep; on the
autorotation problem each sweep's approximation error is picked up by the Bellman minimum and summed by the
iteration, and its value is optimistic (docs/studies.md, "FT dynamic programming"). On a grid of a few 10^5 nodes the
value can instead be iterated exactly on every node (:func:`autorot.dp.fullgrid.solve_sl_policy_iteration`,
the same scheme, transform and control search) and compressed once at the end, by TT-SVD to a rank cap
(:meth:`autorot.ft.FunctionTrain.from_full`): the planner, the files and the multigrid then see a function
train as from FT-DP, with one approximation instead of one per sweep. Memory grows with N^6, so this is for the
grids a full sweep can afford (the compiled engine keeps 36-68 bytes per node and candidate control: the landing
grid of :func:`autorot.io.problem_grid` at N = 13, 573,300 nodes, and the flare grid at N = 20, 3.0 M nodes,
benchmarks/engine.py); FT-DP remains the method for finer grids.

Checkpoints: after every outer iteration (a Bellman sweep and its fixed-policy sweeps) the callback receives
the exact iterate as a full-rank train (TT-SVD to round-off), so a resumed solve starts from it unchanged.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from ..ft import FunctionTrain, Grid
from ._engine import DEFAULT_ENGINE_CACHE_BYTES
from .ftsolve import FTIteration, FTResult, FTSettings, FTStatus
from .fullgrid import IterationRecord, Status, solve_sl_policy_iteration
from .problem import ControlProblem

__all__ = ["full_ranks", "solve_exact"]

_STATUS = {Status.CONVERGED: FTStatus.CONVERGED, Status.MAX_ITERATIONS: FTStatus.MAX_ITERATIONS,
           Status.NOT_FINITE: FTStatus.NOT_FINITE, Status.INTERRUPTED: FTStatus.INTERRUPTED}  # fmt: skip


def full_ranks(shape: tuple[int, ...]) -> tuple[int, ...]:
    """The TT ranks of a generic (full-rank) tensor of ``shape``: min(prod of the left, prod of the right sizes).

    >>> full_ranks((13, 10, 10, 9, 7, 7))
    (13, 130, 441, 49, 7)
    """
    sizes = np.asarray(shape, dtype=np.int64)
    return tuple(int(min(np.prod(sizes[: k + 1]), np.prod(sizes[k + 1 :]))) for k in range(len(shape) - 1))


def solve_exact(
    problem: ControlProblem,
    grid: Grid,
    *,
    settings: FTSettings,
    tol: float,
    max_iterations: int,
    policy_sweeps: int,
    initial: FunctionTrain | None = None,
    level: int = 0,
    first_iteration: int = 1,
    callback: Callable[[FTIteration, FunctionTrain], None] | None = None,
    sweep_progress: Callable[[int, int], None] | None = None,
    cache_bytes: int = DEFAULT_ENGINE_CACHE_BYTES,
) -> FTResult:
    """Full-grid semi-Lagrangian modified policy iteration, compressed to ``settings.r_max`` at the end.

    Parameters
    ----------
    problem, grid
        The problem and the grid (its DP coordinates).
    settings : FTSettings
        Its ``scheme`` (semi-Lagrangian), ``transform``, ``search`` and ``r_max`` (the compression's rank cap).
    tol : float
        Stop when a Bellman sweep changes the stored function by at most ``tol`` (relative).
    max_iterations : int
        Bellman sweeps at most (each followed by up to ``policy_sweeps`` fixed-policy sweeps).
    initial : FunctionTrain, optional
        A stored function on ``grid`` to start from (a checkpoint, or the previous level's value prolonged).
    level, first_iteration
        Labels of the history records (as :func:`~autorot.dp.ftsolve.solve_ft`).
    callback : callable, optional
        ``callback(record, iterate)`` once per sweep, after the outer iteration it belongs to has finished,
        with the exact iterate of that outer iteration as a full-rank train.
    sweep_progress : callable, optional
        ``sweep_progress(done_nodes, total_nodes)`` after each block of a Bellman sweep.
    cache_bytes : int
        The compiled engine's budget for kept steps (:class:`~autorot.dp._engine.CompiledSLGrid`).

    Returns
    -------
    FTResult
        ``value`` is the final stored function as a train of rank <= ``settings.r_max``; ``history`` has one
        record per sweep with the full ranks of the grid (the iterates are exact).
    """
    if settings.scheme is None:
        raise ValueError("the exact solve needs the semi-Lagrangian scheme (FTSettings.scheme)")
    if settings.estimator != "single":
        raise ValueError(f"estimator = {settings.estimator!r}: the exact solve has no approximation to de-bias")
    t_start = time.perf_counter()
    transform = settings.transform
    start = None
    if initial is not None:
        if initial.grid != grid:
            raise ValueError("initial is on another grid: prolong it first")
        start = transform.inverse(initial.to_full()) if transform is not None else initial.to_full()
    ranks = full_ranks(grid.shape)
    pending: list[IterationRecord] = []
    history: list[FTIteration] = []
    rms = math.sqrt(grid.size)  # FTIteration's residuals and norms are RMS over the nodes

    def as_ft_record(rec: IterationRecord, norm: float) -> FTIteration:
        return FTIteration(iteration=first_iteration + len(history), level=level, kind=rec.kind,
                           abs_residual=rec.abs_residual / rms, rel_residual=rec.rel_residual,
                           value_norm=norm / rms, ranks=ranks, node_evaluations=rec.node_evaluations,
                           bellman_nodes=rec.node_evaluations if rec.kind == "bellman" else 0,
                           drift_evaluations=rec.drift_evaluations, wall_time_s=rec.wall_time_s)  # fmt: skip

    def on_iterate(stored: np.ndarray) -> None:
        if not pending:
            return
        exact = FunctionTrain.from_full(grid, stored.reshape(grid.shape))
        norm = float(np.linalg.norm(stored))
        for rec in pending:
            history.append(as_ft_record(rec, norm))
            if callback is not None:
                callback(history[-1], exact)
        pending.clear()

    res = solve_sl_policy_iteration(problem, grid, settings.scheme, search=settings.search, transform=transform,
                                    tol=tol, max_iterations=max_iterations, policy_sweeps=policy_sweeps,
                                    initial=start, callback=pending.append, on_iterate=on_iterate,
                                    progress=sweep_progress, cache_bytes=cache_bytes)  # fmt: skip
    value = FunctionTrain.from_full(grid, np.asarray(res.stored).reshape(grid.shape), r_max=settings.r_max)
    return FTResult(status=_STATUS[res.status], value=value, history=tuple(history),
                    problem_digest=getattr(problem, "digest", None), wall_time_s=time.perf_counter() - t_start)

"""The residual route of FT-DP: a coarse exact base, so that the function train only carries a correction.

:func:`coarse_base` solves the problem exactly (:func:`autorot.dp.exact.solve_exact`, every node of a coarse
grid, typically :func:`nested_grid` of the fine one) and reads the stored function on the fine grid by
multilinear interpolation of the coarse nodal values (:class:`TableBase`: 2**d corner values per read, where a
train of the coarse grid's full ranks, ~150, costs a multiple of that per read). With
:attr:`autorot.dp.ftsolve.FTSettings.base` set to it, FT-DP iterates only the correction ``R = w - base`` of
the stored function ``w``, and the rank cap and the rounding act on the correction alone. Measured
(benchmarks/ft_landing.py, docs/dp.md): at a binding rank cap the correction is about as hard to hold as the
value, and the iteration's error compounds as before.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..ft import FunctionTrain, Grid
from .exact import full_ranks, solve_exact
from .ftsolve import FTResult, FTSettings
from .fullgrid import interpolate
from .problem import ControlProblem

__all__ = ["CoarseBase", "TableBase", "coarse_base", "nested_grid"]


@dataclass(frozen=True, eq=False)
class TableBase:
    """Nodal values ``table`` of a coarse grid read on a fine ``grid`` by multilinear interpolation (the base of
    :attr:`autorot.dp.ftsolve.FTSettings.base`): only the coarse grid's array is held, and a read costs 2**d
    corner values whatever the coarse grid's TT ranks."""

    grid: Grid
    coarse_grid: Grid
    table: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.table.shape != self.coarse_grid.shape:
            raise ValueError(f"table shape {self.table.shape} is not the coarse grid's {self.coarse_grid.shape}")
        if not np.all(np.isfinite(self.table)):
            raise ValueError("table holds non-finite values")
        lo, hi = self.grid.lower, self.grid.upper
        if not (np.allclose(self.coarse_grid.lower, lo) and np.allclose(self.coarse_grid.upper, hi)):
            raise ValueError("the coarse grid does not span the grid's box")

    def evaluate(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return interpolate(self.coarse_grid, self.table, points)

    def evaluate_indices(self, indices: NDArray[np.int64]) -> NDArray[np.float64]:
        return interpolate(self.coarse_grid, self.table, self.grid.points(indices))

    def to_train(self) -> FunctionTrain:
        """The base as a train on ``grid`` (the coarse grid's full ranks, prolonged): the same function at every
        fine node, and everywhere when the coarse nodes are among the fine ones (:func:`nested_grid`). Built
        once (each iteration's norm and checkpoint read it)."""
        return self._train

    @cached_property
    def _train(self) -> FunctionTrain:
        return FunctionTrain.from_full(self.coarse_grid, self.table).prolong(self.grid)


def nested_grid(grid: Grid, shape: Sequence[int], keep: Mapping[int, Sequence[float]] | None = None) -> Grid:
    """A coarser grid whose nodes are a subset of ``grid``'s, ``shape[k]`` of them in dimension k: the two ends,
    the nodes nearest the values ``keep[k]`` (e.g. the safe-landing limits), then, one at a time, the middle
    fine node of the gap that skips most fine nodes (so a clustering of the fine nodes is kept). On nested grids
    :meth:`TableBase.to_train` is the coarse interpolant at every point, not only at the fine nodes.

    >>> g = Grid(nodes=(np.linspace(0.0, 1.0, 9), np.linspace(0.0, 1.0, 3)))
    >>> nested_grid(g, (3, 2)).nodes[0].tolist()
    [0.0, 0.5, 1.0]
    """
    if len(shape) != grid.ndim:
        raise ValueError(f"shape {tuple(shape)} has {len(shape)} entries for a {grid.ndim}-D grid")
    nodes = []
    for k, (fine, n) in enumerate(zip(grid.nodes, shape, strict=True)):
        fine = np.asarray(fine, dtype=float)
        if not (isinstance(n, int | np.integer) and 2 <= n <= fine.size):
            raise ValueError(f"shape[{k}] = {n}: must be an integer in [2, {fine.size}]")
        chosen = {0, fine.size - 1} | {int(np.argmin(np.abs(fine - b))) for b in (keep or {}).get(k, ())}
        if len(chosen) > n:
            raise ValueError(f"shape[{k}] = {n}: fewer than the {len(chosen)} ends and kept nodes")
        while len(chosen) < n:  # split the gap that skips most fine nodes (the fine grid's clustering kept)
            sel = np.array(sorted(chosen))
            g = int(np.argmax(np.diff(sel)))
            chosen.add(int((sel[g] + sel[g + 1]) // 2))
        nodes.append(fine[np.array(sorted(chosen))])
    return Grid(nodes=nodes)


@dataclass(frozen=True, kw_only=True)
class CoarseBase:
    """A coarse exact solution read on a fine grid (``base``) and how it was solved."""

    base: TableBase
    coarse: FTResult
    coarse_nodes: int
    wall_time_s: float


def coarse_base(
    problem: ControlProblem,
    grid: Grid,
    coarse_grid: Grid,
    *,
    settings: FTSettings,
    tol: float = 1e-3,
    max_iterations: int = 12,
    policy_sweeps: int = 20,
    cache_bytes: int = 2**30,
) -> CoarseBase:
    """The exact solution on ``coarse_grid`` (same box as ``grid``), read on ``grid`` (:class:`TableBase`).

    Parameters
    ----------
    settings : FTSettings
        The scheme, transform and control search of the fine solve (the coarse solve uses the same).
    tol, max_iterations, policy_sweeps
        The exact solve's stopping rule (:func:`~autorot.dp.exact.solve_exact`).
    cache_bytes : int
        The exact engine's budget for kept steps.
    """
    if coarse_grid.ndim != grid.ndim:
        raise ValueError(f"coarse grid has {coarse_grid.ndim} dimensions, the grid {grid.ndim}")
    if coarse_grid.size >= grid.size:
        raise ValueError(f"coarse grid has {coarse_grid.size} nodes, not fewer than the grid's {grid.size}")
    t0 = time.perf_counter()
    exact_settings = dataclasses.replace(settings, r_max=max(full_ranks(coarse_grid.shape)), base=None, softmin=())
    res = solve_exact(problem, coarse_grid, settings=exact_settings, tol=tol, max_iterations=max_iterations,
                      policy_sweeps=policy_sweeps, cache_bytes=cache_bytes)  # fmt: skip
    base = TableBase(grid=grid, coarse_grid=coarse_grid, table=res.value.to_full())
    return CoarseBase(base=base, coarse=res, coarse_nodes=coarse_grid.size, wall_time_s=time.perf_counter() - t0)

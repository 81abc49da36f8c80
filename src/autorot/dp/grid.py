"""Tensor grids of the Markov chain approximation (uniform or not).

The DP uses the function trains' grid, :class:`autorot.ft.Grid` (re-exported here as ``TensorGrid``), so that
one grid type serves the full-grid oracle and the FT solvers alike. The DP code itself only needs
``grid.nodes`` and ``grid.shape`` (:class:`GridLike`).

Examples
--------
>>> import numpy as np
>>> g = TensorGrid(nodes=([0.0, 1.0, 3.0], [-1.0, 1.0]))
>>> g.shape, g.size
((3, 2), 6)
>>> g.points(np.array([[2, 1]])).tolist()
[[3.0, 1.0]]
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..ft import Grid as TensorGrid

__all__ = ["GridLike", "TensorGrid"]

FloatArray = NDArray[np.float64]


class GridLike(Protocol):
    """What the DP code needs from a grid: per-dimension strictly increasing node arrays."""

    @property
    def nodes(self) -> tuple[FloatArray, ...]: ...

    @property
    def shape(self) -> tuple[int, ...]: ...

"""Tensor grids of the Markov chain approximation (uniform or not).

:class:`TensorGrid` has the same construction and attributes as :class:`autorot.ft.Grid` (``nodes``,
``uniform``, ``shape``, ``points``, ``digest``...), and the DP code only uses ``grid.nodes``, ``grid.shape``
and ``grid.points``, so either grid can be passed; this one keeps :mod:`autorot.dp` independent of
:mod:`autorot.ft` until the function-train solvers are built on it.

Examples
--------
>>> g = TensorGrid(nodes=([0.0, 1.0, 3.0], [-1.0, 1.0]))
>>> g.shape, g.size
((3, 2), 6)
>>> g.points(np.array([[2, 1]])).tolist()
[[3.0, 1.0]]
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["GridLike", "TensorGrid"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class GridLike(Protocol):
    """What the DP code needs from a grid: per-dimension strictly increasing node arrays."""

    @property
    def nodes(self) -> tuple[FloatArray, ...]: ...

    @property
    def shape(self) -> tuple[int, ...]: ...


def _frozen_nodes(values: ArrayLike, dim: int) -> FloatArray:
    a = np.array(values, dtype=np.float64, copy=True)
    if a.ndim != 1 or a.size < 2:
        raise ValueError(f"nodes of dimension {dim} must be a 1-D array of at least 2 values, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"nodes of dimension {dim} must be finite")
    if not np.all(np.diff(a) > 0.0):
        raise ValueError(f"nodes of dimension {dim} must be strictly increasing")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, kw_only=True, eq=False)
class TensorGrid:
    """Tensor product of strictly increasing 1-D node arrays (the box is their hull).

    Parameters
    ----------
    nodes : sequence of 1-D array_like
        Per dimension, the node coordinates (DP units; at least 2 each), copied into read-only float64 arrays.
    """

    nodes: tuple[FloatArray, ...]

    def __post_init__(self) -> None:
        if isinstance(self.nodes, np.ndarray) and self.nodes.ndim == 1:
            raise TypeError("nodes must be a sequence of 1-D arrays, one per dimension, not one array")
        nodes = tuple(_frozen_nodes(a, i) for i, a in enumerate(self.nodes))
        if not nodes:
            raise ValueError("a grid needs at least one dimension")
        object.__setattr__(self, "nodes", nodes)

    @classmethod
    def uniform(cls, *, lower: Sequence[float], upper: Sequence[float], shape: Sequence[int]) -> TensorGrid:
        """Uniform grid with ``shape[i]`` nodes from ``lower[i]`` to ``upper[i]`` (both included)."""
        if not len(lower) == len(upper) == len(shape):
            raise ValueError("lower, upper and shape must have one entry per dimension")
        return cls(nodes=tuple(np.linspace(a, b, int(n)) for a, b, n in zip(lower, upper, shape, strict=True)))

    @property
    def ndim(self) -> int:
        return len(self.nodes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.size for a in self.nodes)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=object))

    @property
    def lower(self) -> FloatArray:
        return np.array([a[0] for a in self.nodes])

    @property
    def upper(self) -> FloatArray:
        return np.array([a[-1] for a in self.nodes])

    @property
    def digest(self) -> str:
        """Hex SHA-256 of the node counts and values (float64 little-endian)."""
        h = hashlib.sha256(np.array(self.shape, dtype="<i8").tobytes())
        for a in self.nodes:
            h.update(a.astype("<f8").tobytes())
        return h.hexdigest()

    def __hash__(self) -> int:
        return int(self.digest[:16], 16)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TensorGrid):
            return NotImplemented
        return self.shape == other.shape and all(
            np.array_equal(a, b) for a, b in zip(self.nodes, other.nodes, strict=True)
        )

    def __repr__(self) -> str:
        return "TensorGrid(" + ", ".join(f"[{a[0]:g}, {a[-1]:g}]x{a.size}" for a in self.nodes) + ")"

    def points(self, indices: ArrayLike) -> FloatArray:
        """Coordinates (B, d) of the nodes with multi-indices ``indices`` (B, d)."""
        idx = np.asarray(indices, dtype=np.int64)
        if idx.ndim != 2 or idx.shape[1] != self.ndim:
            raise ValueError(f"indices must have shape (B, {self.ndim}), got {idx.shape}")
        return np.stack([a[idx[:, i]] for i, a in enumerate(self.nodes)], axis=1).reshape(idx.shape)

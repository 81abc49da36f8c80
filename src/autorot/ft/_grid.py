"""Tensor grids on a box and the piecewise-linear (hat) basis on them.

A :class:`Grid` is a tensor product of strictly increasing 1-D node arrays, uniform or not. The value
function is represented by its values at the nodes; between nodes it is the multilinear interpolant, i.e.
the expansion in the hat functions of the nodes (planner.md §3).

Examples
--------
>>> g = Grid.uniform(lower=(0.0, -1.0), upper=(1.0, 1.0), shape=(3, 5))
>>> g.shape
(3, 5)
>>> g.points(np.array([[2, 0]])).tolist()
[[1.0, -1.0]]
>>> Grid(nodes=([0.0, 1.0, 3.0],)).trapezoid_weights()[0].tolist()
[0.5, 1.5, 1.0]
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Grid", "Stencil"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def _frozen_nodes(values: ArrayLike, dim: int) -> FloatArray:
    """Validated read-only float64 copy of one dimension's nodes."""
    a = np.array(values, dtype=np.float64, copy=True)
    if a.ndim != 1:
        raise ValueError(f"nodes of dimension {dim} must be a 1-D array, got shape {a.shape}")
    if a.size < 2:
        raise ValueError(f"dimension {dim} needs at least 2 nodes (a cell), got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"nodes of dimension {dim} must be finite")
    if not np.all(np.diff(a) > 0.0):
        raise ValueError(f"nodes of dimension {dim} must be strictly increasing")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, kw_only=True)
class Stencil:
    """Multilinear interpolation stencils of a batch of points.

    Attributes
    ----------
    indices : ndarray of int64, shape (B, 2**d, d)
        Grid multi-indices of the corners of the cell holding each (clamped) point.
    weights : ndarray of float64, shape (B, 2**d)
        Hat-function values at the point, non-negative, summing to 1 over the corners, so that
        ``v(x_b) = sum_k weights[b, k] * v[indices[b, k]]``.
    """

    indices: IntArray
    weights: FloatArray

    def __post_init__(self) -> None:
        if self.indices.ndim != 3 or self.weights.shape != self.indices.shape[:2]:
            raise ValueError(
                f"stencil indices (B, K, d) and weights (B, K) disagree: {self.indices.shape}, {self.weights.shape}"
            )


@dataclass(frozen=True, kw_only=True, eq=False)
class Grid:
    """Tensor grid on the box ``[nodes[0][0], nodes[0][-1]] x ... x [nodes[d-1][0], nodes[d-1][-1]]``.

    Parameters
    ----------
    nodes : sequence of 1-D array_like
        Per dimension, the strictly increasing node coordinates (in the caller's units; at least 2 each).
        They are copied into read-only float64 arrays.

    Notes
    -----
    Equality compares the node values exactly; the hash is that of :attr:`digest`, a SHA-256 of the node
    bytes, so it is stable across processes and can be stored in files to recognise the grid.
    """

    nodes: tuple[FloatArray, ...]

    def __post_init__(self) -> None:
        if isinstance(self.nodes, np.ndarray) and self.nodes.ndim == 1:
            raise TypeError("nodes must be a sequence of 1-D arrays, one per dimension, not one array")
        nodes = tuple(_frozen_nodes(a, i) for i, a in enumerate(self.nodes))
        if not nodes:
            raise ValueError("a grid needs at least one dimension")
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "_digest", _digest_of(nodes))

    # --- construction -------------------------------------------------------------------------------
    @classmethod
    def uniform(cls, *, lower: Sequence[float], upper: Sequence[float], shape: Sequence[int]) -> Grid:
        """Uniform grid with ``shape[i]`` nodes from ``lower[i]`` to ``upper[i]`` (both included)."""
        if not len(lower) == len(upper) == len(shape):
            raise ValueError("lower, upper and shape must have one entry per dimension")
        axes = zip(lower, upper, shape, strict=True)
        return cls(nodes=tuple(np.linspace(a, b, int(n)) for a, b, n in axes))

    # --- description --------------------------------------------------------------------------------
    @property
    def ndim(self) -> int:
        """Number of dimensions d."""
        return len(self.nodes)

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of nodes per dimension, ``(N_1, ..., N_d)``."""
        return tuple(a.size for a in self.nodes)

    @property
    def size(self) -> int:
        """Total number of grid nodes (a Python int: it may exceed int64 for large d)."""
        out = 1
        for n in self.shape:
            out *= n
        return out

    @property
    def lower(self) -> FloatArray:
        """Lower corner of the box, shape (d,)."""
        return np.array([a[0] for a in self.nodes])

    @property
    def upper(self) -> FloatArray:
        """Upper corner of the box, shape (d,)."""
        return np.array([a[-1] for a in self.nodes])

    @property
    def digest(self) -> str:
        """Hex SHA-256 of the dimension count, node counts and node values (float64, little-endian)."""
        return self._digest  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return int(self.digest[:16], 16)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Grid):
            return NotImplemented
        return self.shape == other.shape and all(
            np.array_equal(a, b) for a, b in zip(self.nodes, other.nodes, strict=True)
        )

    def __repr__(self) -> str:
        dims = ", ".join(f"[{a[0]:g}, {a[-1]:g}]x{a.size}" for a in self.nodes)
        return f"Grid({dims})"

    # --- points and indices -------------------------------------------------------------------------
    def points(self, indices: ArrayLike) -> FloatArray:
        """Coordinates of grid nodes.

        Parameters
        ----------
        indices : array_like of int, shape (B, d)
            Grid multi-indices, ``0 <= indices[:, i] < N_i``.

        Returns
        -------
        ndarray, shape (B, d)
            Node coordinates.
        """
        idx = self.check_indices(indices)
        return np.stack([a[idx[:, i]] for i, a in enumerate(self.nodes)], axis=1).reshape(idx.shape)

    def check_indices(self, indices: ArrayLike) -> IntArray:
        """Validate a batch of multi-indices and return it as an int64 array of shape (B, d)."""
        idx = np.asarray(indices)
        if idx.ndim != 2 or idx.shape[1] != self.ndim:
            raise ValueError(f"indices must have shape (B, {self.ndim}), got {idx.shape}")
        if idx.size and not np.issubdtype(idx.dtype, np.integer):
            raise TypeError(f"indices must be integers, got dtype {idx.dtype}")
        idx = idx.astype(np.int64, copy=False)
        if idx.size:
            bad = (idx < 0) | (idx >= np.array(self.shape))
            if bad.any():
                b, i = np.argwhere(bad)[0]
                raise IndexError(f"index {idx[b, i]} in dimension {i} (row {b}) is outside [0, {self.shape[i] - 1}]")
        return idx

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point of an (B, d) array lies in the closed box."""
        x = self._check_points(points)
        return np.all((x >= self.lower) & (x <= self.upper), axis=1)

    def clamp(self, points: ArrayLike) -> FloatArray:
        """Project points of shape (B, d) onto the box (coordinate-wise clipping)."""
        return np.clip(self._check_points(points), self.lower, self.upper)

    def locate(self, points: ArrayLike) -> tuple[IntArray, FloatArray]:
        """Cell and local coordinate of each (clamped) point.

        Parameters
        ----------
        points : array_like, shape (B, d)
            Points; each coordinate is first clipped to the box (see :meth:`clamp`).

        Returns
        -------
        cell : ndarray of int64, shape (B, d)
            Left node of the cell along each dimension, ``0 <= cell[:, i] <= N_i - 2``.
        t : ndarray of float64, shape (B, d)
            Local coordinate in [0, 1]: the point is ``(1 - t) * x[cell] + t * x[cell + 1]``.
        """
        x = self.clamp(points)
        cell = np.empty(x.shape, dtype=np.int64)
        t = np.empty(x.shape)
        for i, a in enumerate(self.nodes):
            # 'right' puts a point exactly on an interior node into the cell to its right (t = 0);
            # the clip keeps the upper face in the last cell (t = 1).
            j = np.clip(np.searchsorted(a, x[:, i], side="right") - 1, 0, a.size - 2)
            cell[:, i] = j
            t[:, i] = (x[:, i] - a[j]) / (a[j + 1] - a[j])
        return cell, np.clip(t, 0.0, 1.0)

    def stencil(self, points: ArrayLike) -> Stencil:
        """Multilinear interpolation stencil (2**d corners and weights) of each clamped point.

        Examples
        --------
        >>> g = Grid(nodes=([0.0, 1.0, 3.0],))
        >>> s = g.stencil(np.array([[2.0]]))
        >>> s.indices[0, :, 0].tolist(), s.weights[0].tolist()
        ([1, 2], [0.5, 0.5])
        """
        cell, t = self.locate(points)
        d = self.ndim
        corners = (np.arange(2**d)[:, None] >> np.arange(d)[None, :]) & 1  # (2**d, d) of 0/1
        indices = cell[:, None, :] + corners[None, :, :]
        weights = np.prod(np.where(corners[None, :, :] == 1, t[:, None, :], 1.0 - t[:, None, :]), axis=2)
        return Stencil(indices=indices, weights=weights)

    # --- 1-D operators ------------------------------------------------------------------------------
    def trapezoid_weights(self) -> tuple[FloatArray, ...]:
        """Per dimension, the composite trapezoid weights (units of that coordinate), shape (N_i,).

        They integrate the hat basis exactly: ``w_j = integral of the j-th hat function``.
        """
        out = []
        for a in self.nodes:
            h = np.diff(a)
            w = np.zeros(a.size)
            w[:-1] += 0.5 * h
            w[1:] += 0.5 * h
            out.append(w)
        return tuple(out)

    def mass_matrices(self) -> tuple[FloatArray, ...]:
        """Per dimension, the consistent P1 mass matrix ``M_jk = integral phi_j phi_k``, shape (N_i, N_i)."""
        out = []
        for a in self.nodes:
            h = np.diff(a)
            m = np.zeros((a.size, a.size))
            idx = np.arange(a.size - 1)
            m[idx, idx] += h / 3.0
            m[idx + 1, idx + 1] += h / 3.0
            m[idx, idx + 1] = h / 6.0
            m[idx + 1, idx] = h / 6.0
            out.append(m)
        return tuple(out)

    def interpolation_matrix(self, dim: int, new_nodes: ArrayLike) -> FloatArray:
        """Matrix P, shape (len(new_nodes), N_dim), with ``P @ v`` the linear interpolant of v at new_nodes.

        Raises
        ------
        ValueError
            If a new node lies outside ``[nodes[dim][0], nodes[dim][-1]]`` (no silent extrapolation).
        """
        a = self.nodes[dim]
        y = np.asarray(new_nodes, dtype=np.float64)
        # relative slack for nodes built by linspace on the same box, which may differ in the last bit
        slack = 1e-12 * (a[-1] - a[0])
        if y.ndim != 1 or np.any(y < a[0] - slack) or np.any(y > a[-1] + slack):
            raise ValueError(
                f"new nodes of dimension {dim} must lie in [{a[0]:g}, {a[-1]:g}]; extrapolation is refused"
            )
        y = np.clip(y, a[0], a[-1])
        j = np.clip(np.searchsorted(a, y, side="right") - 1, 0, a.size - 2)
        t = (y - a[j]) / (a[j + 1] - a[j])
        p = np.zeros((y.size, a.size))
        rows = np.arange(y.size)
        p[rows, j] = 1.0 - t
        p[rows, j + 1] += t
        return p

    def _check_points(self, points: ArrayLike) -> FloatArray:
        x = np.asarray(points, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.ndim:
            raise ValueError(f"points must have shape (B, {self.ndim}), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("points must be finite (NaN or inf cannot be located on the grid)")
        return x


def _digest_of(nodes: tuple[FloatArray, ...]) -> str:
    h = hashlib.sha256()
    h.update(np.array([len(nodes)], dtype="<i8").tobytes())
    for a in nodes:
        h.update(np.array([a.size], dtype="<i8").tobytes())
        h.update(a.astype("<f8").tobytes())
    return h.hexdigest()

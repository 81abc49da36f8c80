"""The function train: a tensor train of grid values with the multilinear (hat) basis between nodes.

``v(x) = G_1(x_1) G_2(x_2) ... G_d(x_d)`` where ``G_k(x_k)`` is the ``r_{k-1} x r_k`` matrix obtained by
linear interpolation of the core slices ``cores[k][:, j, :]`` between the nodes of dimension k
(planner.md §3, paper eqs 4-6). At the grid nodes the function train is exactly the tensor train of the
node values.

Examples
--------
>>> import numpy as np
>>> g = Grid.uniform(lower=(0.0, 0.0), upper=(1.0, 2.0), shape=(3, 5))
>>> x, y = np.meshgrid(*g.nodes, indexing="ij")
>>> f = FunctionTrain.from_full(g, x + y)        # rank 2: x * 1 + 1 * y
>>> f.ranks
(2,)
>>> round(float(f.evaluate(np.array([[0.25, 1.5]]))[0]), 12)
1.75
>>> round(float(f.evaluate(np.array([[9.0, -1.0]]))[0]), 12)  # clamped to the box corner (1, 0)
1.0
>>> g2 = (2 * f - f).round(tol=1e-12)
>>> g2.ranks, bool(np.allclose(g2.to_full(), f.to_full()))
((2,), True)
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _linalg as la
from ._grid import Grid
from ._io import FORMAT, FTFileError, read_npz, write_npz_atomic

__all__ = ["FunctionTrain"]

FloatArray = NDArray[np.float64]

# Refuse to build dense tensors larger than this (8 GB of float64) unless asked explicitly.
DEFAULT_MAX_FULL = 2**30


def _frozen_core(core: ArrayLike, k: int) -> FloatArray:
    c = np.array(core, dtype=np.float64, copy=True)
    if c.ndim != 3:
        raise ValueError(f"core {k} must be 3-D (r_prev, N, r_next), got shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError(f"core {k} has non-finite entries")
    c.setflags(write=False)
    return c


@dataclass(frozen=True, kw_only=True, eq=False)
class FunctionTrain:
    """Piecewise-multilinear function on a :class:`Grid` in tensor-train format.

    Parameters
    ----------
    grid : Grid
        The tensor grid; ``grid.shape == (N_1, ..., N_d)``.
    cores : sequence of array_like
        ``d`` cores, core k of shape ``(r_{k-1}, N_k, r_k)`` with ``r_0 = r_d = 1``; copied read-only.

    Notes
    -----
    Two norms are offered and they differ:

    * :meth:`norm` is the Frobenius norm of the grid values, ``sqrt(sum_nodes v^2)`` (no units of the box);
    * :meth:`l2_norm` approximates the L2 norm over the box, ``sqrt(integral v^2 dx)``, by the trapezoid
      rule per dimension (or exactly, for the multilinear interpolant, with ``mass="consistent"``).

    Objects are immutable; arithmetic returns new trains with added ranks, to be :meth:`round`-ed.
    Equality is identity: compare functions with ``(a - b).norm()``.
    """

    grid: Grid
    cores: tuple[FloatArray, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.grid, Grid):
            raise TypeError(f"grid must be a Grid, got {type(self.grid).__name__}")
        cores = tuple(_frozen_core(c, k) for k, c in enumerate(self.cores))
        if len(cores) != self.grid.ndim:
            raise ValueError(f"{len(cores)} cores for a {self.grid.ndim}-D grid")
        prev = 1
        for k, (c, n) in enumerate(zip(cores, self.grid.shape, strict=True)):
            if c.shape[0] != prev or c.shape[1] != n:
                raise ValueError(f"core {k} has shape {c.shape}, expected ({prev}, {n}, r_{k + 1})")
            if c.shape[2] < 1:
                raise ValueError(f"core {k} has a zero rank")
            prev = c.shape[2]
        if prev != 1:
            raise ValueError(f"the last core must end with rank 1, got {prev}")
        object.__setattr__(self, "cores", cores)

    # --- construction -------------------------------------------------------------------------------
    @classmethod
    def constant(cls, grid: Grid, value: float) -> FunctionTrain:
        """Rank-1 train equal to ``value`` everywhere."""
        cores = [np.ones((1, n, 1)) for n in grid.shape]
        cores[0] = cores[0] * float(value)
        return cls(grid=grid, cores=tuple(cores))

    @classmethod
    def from_full(cls, grid: Grid, values: ArrayLike, *, tol: float = 1e-14, r_max: int | None = None) -> FunctionTrain:
        """TT-SVD of the full array of grid values.

        Parameters
        ----------
        grid : Grid
            Grid of the values.
        values : array_like, shape grid.shape
            Values at the nodes.
        tol : float
            Relative Frobenius accuracy of the decomposition (guaranteed when ``r_max`` does not bind).
        r_max : int, optional
            Rank cap.
        """
        a = np.asarray(values, dtype=np.float64)
        if a.shape != grid.shape:
            raise ValueError(f"values have shape {a.shape}, grid has {grid.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("values must be finite")
        return cls(grid=grid, cores=tuple(la.tt_svd(a, tol, _rank_cap(r_max))))

    @classmethod
    def from_function(
        cls,
        grid: Grid,
        fn: Callable[[FloatArray], ArrayLike],
        *,
        tol: float = 1e-14,
        r_max: int | None = None,
    ) -> FunctionTrain:
        """TT-SVD of ``fn(points)`` on every node (small grids only; for large ones use :func:`cross`).

        ``fn`` maps an array of points of shape (B, d) to values of shape (B,).
        """
        idx = np.indices(grid.shape).reshape(grid.ndim, -1).T
        vals = np.asarray(fn(grid.points(idx)), dtype=np.float64).reshape(grid.shape)
        return cls.from_full(grid, vals, tol=tol, r_max=r_max)

    # --- description --------------------------------------------------------------------------------
    @property
    def ndim(self) -> int:
        """Number of dimensions d."""
        return self.grid.ndim

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape ``(N_1, ..., N_d)``."""
        return self.grid.shape

    @property
    def ranks(self) -> tuple[int, ...]:
        """Interior TT ranks ``(r_1, ..., r_{d-1})`` (the boundary ranks r_0 = r_d = 1 are left out)."""
        return tuple(c.shape[2] for c in self.cores[:-1])

    @property
    def max_rank(self) -> int:
        """Largest interior rank (1 for d = 1)."""
        return max(self.ranks, default=1)

    @property
    def size(self) -> int:
        """Number of stored floats, ``sum_k r_{k-1} N_k r_k``."""
        return sum(c.size for c in self.cores)

    @property
    def nbytes(self) -> int:
        """Bytes of the stored floats (8 per float)."""
        return sum(c.nbytes for c in self.cores)

    def __repr__(self) -> str:
        return f"FunctionTrain({self.grid!r}, ranks={self.ranks})"

    # --- evaluation ---------------------------------------------------------------------------------
    def evaluate_indices(self, indices: ArrayLike) -> FloatArray:
        """Values at grid nodes.

        Parameters
        ----------
        indices : array_like of int, shape (B, d)
            Multi-indices, ``0 <= indices[:, k] < N_k``.

        Returns
        -------
        ndarray, shape (B,)
        """
        return la.values_at_indices(self.cores, self.grid.check_indices(indices))

    def evaluate(self, points: ArrayLike) -> FloatArray:
        """Multilinear interpolation at arbitrary points, clamped to the box.

        Parameters
        ----------
        points : array_like, shape (B, d)
            Points in the grid's coordinates. Each coordinate is first clipped to
            ``[nodes[k][0], nodes[k][-1]]``: outside the box the function is continued constantly along
            each outward normal (the value at the nearest point of the box). Callers that must not
            extrapolate check :meth:`Grid.contains` first.

        Returns
        -------
        ndarray, shape (B,)
        """
        cell, t = self.grid.locate(points)
        return la.values_at_cells(self.cores, cell, t)

    def evaluate_with_stencil(self, points: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """Values at points plus, per point, the 2**d corner values and their hat weights.

        Returns
        -------
        values : ndarray, shape (B,)
            ``(weights * corner_values).sum(axis=1)``.
        corner_values : ndarray, shape (B, 2**d)
            Node values at the corners of each point's (clamped) cell.
        weights : ndarray, shape (B, 2**d)
            Hat weights (see :meth:`Grid.stencil`).
        indices : ndarray of int64, shape (B, 2**d, d)
            Grid multi-indices of the corners.
        """
        st = self.grid.stencil(points)
        b, k, d = st.indices.shape
        corner = la.values_at_indices(self.cores, st.indices.reshape(b * k, d)).reshape(b, k)
        return np.einsum("bk,bk->b", st.weights, corner), corner, st.weights, st.indices

    def to_full(self, *, max_elements: int = DEFAULT_MAX_FULL) -> FloatArray:
        """Dense array of all grid values, shape ``grid.shape`` (refused above ``max_elements``)."""
        if self.grid.size > max_elements:
            raise ValueError(
                f"the full tensor has {self.grid.size} elements (> max_elements={max_elements}); "
                "evaluate at indices instead"
            )
        return la.full_tensor(self.cores)

    # --- algebra ------------------------------------------------------------------------------------
    def _same_grid(self, other: FunctionTrain) -> None:
        if not isinstance(other, FunctionTrain):
            raise TypeError(f"expected a FunctionTrain, got {type(other).__name__}")
        if other.grid != self.grid:
            raise ValueError("function trains live on different grids; prolong one first")

    def __add__(self, other: FunctionTrain) -> FunctionTrain:
        if not isinstance(other, FunctionTrain):
            return NotImplemented
        self._same_grid(other)
        return FunctionTrain(grid=self.grid, cores=tuple(la.add(self.cores, other.cores)))

    def __sub__(self, other: FunctionTrain) -> FunctionTrain:
        if not isinstance(other, FunctionTrain):
            return NotImplemented
        return self + (-other)

    def __neg__(self) -> FunctionTrain:
        return self * -1.0

    def __mul__(self, scalar: float) -> FunctionTrain:
        if not isinstance(scalar, int | float | np.floating | np.integer):
            return NotImplemented
        cores = list(self.cores)
        cores[0] = cores[0] * float(scalar)
        return FunctionTrain(grid=self.grid, cores=tuple(cores))

    __rmul__ = __mul__

    def __truediv__(self, scalar: float) -> FunctionTrain:
        if not isinstance(scalar, int | float | np.floating | np.integer):
            return NotImplemented
        return self * (1.0 / float(scalar))

    def inner(self, other: FunctionTrain) -> float:
        """Sum over grid nodes of ``self * other`` (the Euclidean inner product of the grid values)."""
        self._same_grid(other)
        return la.inner(self.cores, other.cores)

    def norm(self) -> float:
        """Frobenius norm of the grid values, ``sqrt(sum_nodes v^2)``, accurate to ~1e-16 of the norm."""
        return la.frobenius_norm(self.cores)

    def l2_norm(self, *, mass: Literal["lumped", "consistent"] = "lumped") -> float:
        """L2 norm over the box, ``sqrt(integral v^2 dx)`` in (value units) x (box volume units)^(1/2).

        Parameters
        ----------
        mass : {"lumped", "consistent"}
            ``"lumped"``: trapezoid rule per dimension, ``sqrt(sum_nodes w_1..w_d v^2)`` with
            :meth:`Grid.trapezoid_weights` -- an O(h^2) approximation, cheapest and monotone.
            ``"consistent"``: the exact integral of the square of the multilinear interpolant,
            ``sqrt(v^T (M_1 x ... x M_d) v)`` with the P1 mass matrices :meth:`Grid.mass_matrices`.
        """
        if mass == "lumped":
            mats = [np.diag(np.sqrt(w)) for w in self.grid.trapezoid_weights()]
        elif mass == "consistent":
            # v^T M v = ||L^T v||^2 with M = L L^T (Cholesky; M is SPD)
            mats = [np.linalg.cholesky(m).T for m in self.grid.mass_matrices()]
        else:
            raise ValueError(f"mass must be 'lumped' or 'consistent', got {mass!r}")
        return la.frobenius_norm(la.node_transform(self.cores, mats))

    def round(self, tol: float = 1e-12, r_max: int | None = None) -> FunctionTrain:
        """TT-SVD truncation.

        Parameters
        ----------
        tol : float
            Relative accuracy in the Frobenius norm of grid values: ``||A - round(A)|| <= tol ||A||``
            whenever ``r_max`` does not bind (the budget is split evenly over the d - 1 interfaces).
        r_max : int, optional
            Rank cap; when it binds the error is the best the cap allows along the sweep, not bounded by tol.
        """
        if tol < 0:
            raise ValueError(f"tol must be >= 0, got {tol}")
        return FunctionTrain(grid=self.grid, cores=tuple(la.round_cores(self.cores, tol, _rank_cap(r_max))))

    def prolong(self, grid: Grid) -> FunctionTrain:
        """The same function on another grid of the same box (ranks kept).

        Each core is multiplied along its node axis by the 1-D linear interpolation matrix from the old
        nodes to the new ones, so the new grid values are exactly this function (the multilinear
        interpolant) at the new nodes. If the new nodes include the old ones, the two trains are the
        same function everywhere.

        Raises
        ------
        ValueError
            If the dimension counts differ or a new node lies outside the box.
        """
        if grid.ndim != self.ndim:
            raise ValueError(f"cannot prolong a {self.ndim}-D train to a {grid.ndim}-D grid")
        mats = [self.grid.interpolation_matrix(k, grid.nodes[k]) for k in range(self.ndim)]
        return FunctionTrain(grid=grid, cores=tuple(la.node_transform(self.cores, mats)))

    # --- files --------------------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, NDArray]:
        """Plain arrays describing the train (format tag, grid nodes and digest, cores); keys start ``ft_``.

        Other code may add keys of its own (e.g. a problem hash) before saving; :meth:`from_arrays`
        ignores keys that do not start with ``ft_``.
        """
        out: dict[str, NDArray] = {
            "ft_format": np.array(FORMAT),
            "ft_ndim": np.array(self.ndim, dtype=np.int64),
            "ft_grid_sha256": np.array(self.grid.digest),
        }
        for k in range(self.ndim):
            out[f"ft_nodes_{k}"] = np.array(self.grid.nodes[k])
            out[f"ft_core_{k}"] = np.array(self.cores[k])
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, NDArray]) -> FunctionTrain:
        """Inverse of :meth:`to_arrays`; raises :class:`FTFileError` on a missing, foreign or bad entry."""
        try:
            fmt = str(arrays["ft_format"])
            if fmt != FORMAT:
                raise FTFileError(f"format {fmt!r} is not {FORMAT!r}")
            d = int(arrays["ft_ndim"])
            grid = Grid(nodes=tuple(arrays[f"ft_nodes_{k}"] for k in range(d)))
            if str(arrays["ft_grid_sha256"]) != grid.digest:
                raise FTFileError("grid digest does not match the stored nodes")
            return cls(grid=grid, cores=tuple(arrays[f"ft_core_{k}"] for k in range(d)))
        except FTFileError:
            raise
        except KeyError as e:
            raise FTFileError(f"missing entry {e.args[0]!r}") from e
        except (ValueError, TypeError) as e:
            raise FTFileError(str(e)) from e

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the train to ``path`` (.npz, atomically: temporary file in the same folder + rename)."""
        return write_npz_atomic(path, self.to_arrays())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> FunctionTrain:
        """Read a train written by :meth:`save`.

        Raises
        ------
        FileNotFoundError
            If the file does not exist.
        FTFileError
            If it is corrupt, truncated, of another format or inconsistent (the message names the file).
        """
        arrays = read_npz(path)
        try:
            return cls.from_arrays(arrays)
        except FTFileError as e:
            raise FTFileError(f"{Path(path)}: {e}") from e


def _rank_cap(r_max: int | None) -> int:
    if r_max is None:
        return 2**62
    if int(r_max) < 1:
        raise ValueError(f"r_max must be >= 1, got {r_max}")
    return int(r_max)


def relative_change(new: FunctionTrain, old: FunctionTrain) -> float:
    """``||new - old|| / ||new||`` in the Frobenius norm of grid values (0 when both vanish)."""
    num = (new - old).norm()
    den = new.norm()
    if den == 0.0:
        return 0.0 if num == 0.0 else math.inf
    return num / den

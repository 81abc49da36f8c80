"""Rank-adaptive, rank-capped TT-cross approximation of a batched black box on grid indices.

The black box ``fn(I) -> values`` is sampled on the fibres ``left pivots x all nodes of dimension k x right
pivots``; alternating left-to-right and right-to-left half-sweeps replace the pivots by maximum-volume rows
(Oseledets & Tyrtyshnikov 2010; maxvol of Goreinov et al. 2010). Rank adaptation follows the
truncate-and-kick idea of Savostyanov's rank-adaptive cross (and teneva's ``dr_min``/``dr_max``): at each
interface the sampled fibre matrix is truncated by SVD to its numerical rank, then a few extra pivots are
added -- ``dr_max`` when every direction is significant (the rank is saturated), ``dr_min`` otherwise -- but
never more than ``r_max`` (a hard cap). See :func:`cross`.

Examples
--------
>>> import numpy as np
>>> g = Grid.uniform(lower=(0.0,) * 4, upper=(1.0,) * 4, shape=(6,) * 4)
>>> def fn(idx):                      # exp(x1 + ... + x4) + x1 x2 x3 x4: rank 2
...     x = g.points(idx)
...     return np.exp(x.sum(axis=1)) + x.prod(axis=1)
>>> res = cross(fn, g, r_max=5, tol=1e-12)
>>> res.status.name, res.train.ranks
('CONVERGED', (2, 2, 2))
>>> idx = np.array([[1, 2, 3, 4], [5, 0, 5, 0]])
>>> bool(np.allclose(res.train.evaluate_indices(idx), fn(idx), rtol=1e-12, atol=0))
True
>>> res.n_evaluations < g.size      # far fewer than the 1296 nodes
True
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from itertools import repeat
from typing import Literal

import numpy as np
import teneva
from numpy.typing import ArrayLike, NDArray

from ._grid import Grid
from ._linalg import truncation_rank
from ._train import FunctionTrain, relative_change

__all__ = ["CrossPivots", "CrossResult", "CrossStatus", "cross"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BlackBox = Callable[[IntArray], ArrayLike]
Direction = Literal["ltr", "rtl"]

# Out-of-sample check: at most this many of the nodes first sampled in a half-sweep (evenly strided, so no
# random numbers are drawn) are compared with the previous approximation.
SAMPLE_CHECK = 2000

# Default fibre truncation as a fraction of the rounding's per-interface budget (see cross, rank_tol).
RANK_TOL_FRACTION = 0.1

# maxvol parameters (teneva's defaults): stop swapping rows once no coefficient exceeds 1.05 in modulus.
MAXVOL_TAU = 1.05
MAXVOL_ITERS = 100


class CrossStatus(enum.Enum):
    """Why a cross stopped; :attr:`message` says what to do about it."""

    CONVERGED = "converged"
    RANK_LIMITED = "rank_limited"
    MAX_SWEEPS = "max_sweeps"
    STALLED = "stalled"

    @property
    def message(self) -> str:
        """Human-readable explanation with the remedy."""
        return _MESSAGES[self]


_MESSAGES = {
    CrossStatus.CONVERGED: (
        "converged: the relative change between the last two half-sweeps is <= tol (and, where the rank "
        "cap binds, so is the out-of-sample error estimate)"
    ),
    CrossStatus.RANK_LIMITED: (
        "rank-limited: the rank cap r_max binds and either the change between half-sweeps stopped "
        "decreasing above tol or the pivots settled with an out-of-sample error above tol; increase r_max, "
        "or loosen tol to the accuracy this rank allows (see error_estimate)"
    ),
    CrossStatus.MAX_SWEEPS: (
        "not converged within max_sweeps: increase max_sweeps, or r_max if the rank is capped, or loosen tol"
    ),
    CrossStatus.STALLED: (
        "stalled: a whole sweep needed no new evaluation yet changed the result by more than tol "
        "(the pivots cycle); increase r_max or dr_max, or loosen tol"
    ),
}


def _frozen_index_array(a: ArrayLike, name: str, cols: int) -> IntArray:
    out = np.array(a, dtype=np.int64, copy=True)
    if out.ndim != 2 or out.shape[1] != cols or out.shape[0] < 1:
        raise ValueError(f"{name} must have shape (r, {cols}) with r >= 1, got {out.shape}")
    if np.unique(out, axis=0).shape[0] != out.shape[0]:
        raise ValueError(f"{name} has repeated rows; pivots must be distinct")
    out.setflags(write=False)
    return out


@dataclass(frozen=True, kw_only=True, eq=False)
class CrossPivots:
    """Pivot (interpolation) multi-index sets of a TT-cross, for a warm start.

    Attributes
    ----------
    grid_shape : tuple of int
        Shape of the grid the indices refer to.
    left : tuple of ndarray of int64
        ``left[k - 1]``, shape (r_k, k), for k = 1..d-1: multi-indices over dimensions 0..k-1.
    right : tuple of ndarray of int64
        ``right[k - 1]``, shape (r_k', d - k), for k = 1..d-1: multi-indices over dimensions k..d-1.
    next_direction : {"ltr", "rtl"}
        The half-sweep a warm start begins with: ``"ltr"`` uses :attr:`right` (fresher after a
        right-to-left half-sweep), ``"rtl"`` uses :attr:`left`.
    """

    grid_shape: tuple[int, ...]
    left: tuple[IntArray, ...]
    right: tuple[IntArray, ...]
    next_direction: Direction

    def __post_init__(self) -> None:
        shape = tuple(int(n) for n in self.grid_shape)
        d = len(shape)
        if len(self.left) != d - 1 or len(self.right) != d - 1:
            raise ValueError(f"a {d}-D grid needs {d - 1} left and right pivot sets")
        if self.next_direction not in ("ltr", "rtl"):
            raise ValueError(f"next_direction must be 'ltr' or 'rtl', got {self.next_direction!r}")
        n = np.array(shape)
        left = tuple(_frozen_index_array(a, f"left[{k}]", k + 1) for k, a in enumerate(self.left))
        right = tuple(_frozen_index_array(a, f"right[{k}]", d - k - 1) for k, a in enumerate(self.right))
        for k in range(d - 1):
            if np.any(left[k] < 0) or np.any(left[k] >= n[: k + 1]):
                raise ValueError(f"left[{k}] has indices outside the grid {shape}")
            if np.any(right[k] < 0) or np.any(right[k] >= n[k + 1 :]):
                raise ValueError(f"right[{k}] has indices outside the grid {shape}")
        object.__setattr__(self, "grid_shape", shape)
        object.__setattr__(self, "left", left)
        object.__setattr__(self, "right", right)

    @property
    def ranks(self) -> tuple[int, ...]:
        """Sizes of the pivot sets the next warm start uses, one per interior interface."""
        sets = self.right if self.next_direction == "ltr" else self.left
        return tuple(a.shape[0] for a in sets)


@dataclass(frozen=True, kw_only=True, eq=False)
class CrossResult:
    """Outcome of :func:`cross`.

    Attributes
    ----------
    train : FunctionTrain
        The approximation, rounded with ``round_tol`` (ranks <= r_max).
    status : CrossStatus
        Why the iteration stopped.
    pivots : CrossPivots
        Pivot sets at the end, to warm start the next call (pass the result or this as ``start``).
    n_evaluations : int
        Distinct grid nodes the black box was asked for (each at most once per call).
    cache_hits : int
        Node values the cross needed again and took from the per-call cache.
    half_sweeps : int
        Half-sweeps done (one sweep = left-to-right + right-to-left).
    rel_changes : tuple of float
        Relative Frobenius change of the (unrounded) approximation after each half-sweep but the first.
    sample_errors : tuple of float
        Aligned with ``rel_changes``: relative RMS error of the previous half-sweep's approximation on (up
        to 2000 of) the nodes first sampled in this half-sweep -- an out-of-sample error estimate; NaN when
        a half-sweep sampled no new node. A small ``rel_change`` only says the pivots settled; a large
        sample error then says the rank (cap) is too small for the requested accuracy.
    cross_ranks : tuple of int
        Interior ranks of the last half-sweep's approximation, before rounding.
    rank_capped : bool
        Whether r_max bound at some interface in the last half-sweep (all r_max sampled directions
        were significant): the result may be rank-limited, and raising r_max may improve it.
    black_box_time_s : float
        Wall time spent inside ``fn`` (s).
    wall_time_s : float
        Wall time of the whole call (s).
    backend : str
        ``"own"`` or ``"teneva"``.
    """

    train: FunctionTrain
    status: CrossStatus
    pivots: CrossPivots
    n_evaluations: int
    cache_hits: int
    half_sweeps: int
    rel_changes: tuple[float, ...]
    sample_errors: tuple[float, ...]
    cross_ranks: tuple[int, ...]
    rank_capped: bool
    black_box_time_s: float
    wall_time_s: float
    backend: str

    def __post_init__(self) -> None:
        if not isinstance(self.train, FunctionTrain):
            raise TypeError("train must be a FunctionTrain")
        if self.n_evaluations < 0 or self.cache_hits < 0 or self.half_sweeps < 0:
            raise ValueError("counts must be non-negative")

    @property
    def converged(self) -> bool:
        """True when :attr:`status` is CONVERGED."""
        return self.status is CrossStatus.CONVERGED

    @property
    def ranks(self) -> tuple[int, ...]:
        """Interior ranks of the rounded :attr:`train`."""
        return self.train.ranks

    @property
    def sweeps(self) -> float:
        """Full sweeps done (half-sweeps / 2)."""
        return self.half_sweeps / 2

    @property
    def rel_change(self) -> float:
        """Last relative change (inf if only one half-sweep was done)."""
        return self.rel_changes[-1] if self.rel_changes else math.inf

    @property
    def error_estimate(self) -> float:
        """Last finite entry of :attr:`sample_errors` (NaN if there is none)."""
        finite = [e for e in self.sample_errors if math.isfinite(e)]
        return finite[-1] if finite else math.nan

    @property
    def message(self) -> str:
        """The status message."""
        return self.status.message


# --- the per-call cache of node values ------------------------------------------------------------------
class _CachedBlackBox:
    """Asks ``fn`` only for nodes not seen before in this call; keys are C-order flat indices (int64)."""

    def __init__(self, fn: BlackBox, grid: Grid) -> None:
        if grid.size >= 2**63:
            raise ValueError(f"the grid has {grid.size} nodes; flat int64 node keys need fewer than 2**63")
        self._fn = fn
        self._shape = grid.shape
        strides = np.ones(grid.ndim, dtype=np.int64)
        for k in range(grid.ndim - 2, -1, -1):
            strides[k] = strides[k + 1] * grid.shape[k + 1]
        self._strides = strides
        self._values: dict[int, float] = {}
        self._new: list[tuple[IntArray, FloatArray]] = []
        self.n_evaluations = 0
        self.cache_hits = 0
        self.fn_time = 0.0

    def fibre(self, k: int, left: IntArray, right: IntArray) -> FloatArray:
        """Values on ``left x range(N_k) x right``, shape (len(left), N_k, len(right))."""
        s = self._strides
        n = self._shape[k]
        kl = left @ s[:k]
        kr = right @ s[k + 1 :]
        keys = (kl[:, None, None] + (np.arange(n, dtype=np.int64) * s[k])[None, :, None] + kr).ravel()
        vals = self._lookup(keys)
        miss = np.flatnonzero(np.isnan(vals))
        if miss.size:
            a, j, b = np.unravel_index(miss, (left.shape[0], n, right.shape[0]))
            points = np.concatenate([left[a], j[:, None], right[b]], axis=1)
            self._store(keys, vals, miss, points)
        self.cache_hits += keys.size - miss.size
        return vals.reshape(left.shape[0], n, right.shape[0])

    def values(self, indices: ArrayLike) -> FloatArray:
        """Values at arbitrary multi-indices (B, d) (the teneva backend's entry point)."""
        idx = np.asarray(indices, dtype=np.int64)
        keys = idx @ self._strides
        # teneva may repeat an index within one batch; evaluate each distinct node once
        uniq, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        vals = self._lookup(uniq)
        miss = np.flatnonzero(np.isnan(vals))
        if miss.size:
            self._store(uniq, vals, miss, idx[first[miss]])
        self.cache_hits += keys.size - miss.size
        return vals[inverse]

    def _lookup(self, keys: IntArray) -> FloatArray:
        # NaN marks a miss: the black box is required to return finite values, so NaN never gets cached
        get = self._values.get
        vals = np.fromiter(map(get, keys.tolist(), repeat(math.nan)), dtype=np.float64, count=keys.size)
        return vals

    def _store(self, keys: IntArray, vals: FloatArray, miss: IntArray, points: IntArray) -> None:
        y = self._call(np.ascontiguousarray(points))
        vals[miss] = y
        self._values.update(zip(keys[miss].tolist(), y.tolist(), strict=True))

    def _call(self, points: IntArray) -> FloatArray:
        points.setflags(write=False)
        t0 = time.perf_counter()
        out = self._fn(points)
        self.fn_time += time.perf_counter() - t0
        y = np.asarray(out, dtype=np.float64)
        if y.shape != (points.shape[0],):
            raise ValueError(f"fn returned shape {y.shape} for {points.shape[0]} indices; expected 1-D")
        bad = np.flatnonzero(~np.isfinite(y))
        if bad.size:
            i = bad[0]
            raise ValueError(
                f"fn returned {y[i]} at grid index {points[i].tolist()}; the black box must return finite values"
            )
        self.n_evaluations += points.shape[0]
        self._new.append((points, y))
        return y

    def take_new(self) -> tuple[IntArray, FloatArray]:
        """Nodes first evaluated since the last call, and their values."""
        if not self._new:
            return np.zeros((0, len(self._shape)), dtype=np.int64), np.zeros(0)
        points = np.concatenate([p for p, _ in self._new])
        values = np.concatenate([v for _, v in self._new])
        self._new.clear()
        return points, values


def _sample_error(prev: FunctionTrain, points: IntArray, values: FloatArray) -> float:
    """Relative RMS error of ``prev`` on (a strided subset of) freshly sampled nodes; NaN if none."""
    if values.size == 0:
        return math.nan
    pick = slice(None, None, max(1, values.size // SAMPLE_CHECK))
    y = values[pick]
    err = float(np.linalg.norm(prev.evaluate_indices(points[pick]) - y))
    den = float(np.linalg.norm(y))
    if den == 0.0:
        return 0.0 if err == 0.0 else math.inf
    return err / den


# --- pivot selection on one interface ---------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class _Adapt:
    r_max: int
    rank_tol: float
    dr_min: int
    dr_max: int
    kick: Literal["maxvol", "random"]


def _coefficients(u: FloatArray, rows: IntArray) -> FloatArray:
    """B with ``u = B u[rows]`` (least squares when rows outnumber columns) and B = I on the pivot rows."""
    b = u @ np.linalg.pinv(u[rows])
    b[rows] = np.eye(rows.size)
    return b


def _select_rows(
    mat: FloatArray, cap: int, adapt: _Adapt, rng: np.random.Generator
) -> tuple[IntArray, FloatArray, bool]:
    """New pivot rows of a sampled fibre matrix (m x r) and the interpolation coefficients (m x len(rows)).

    Returns ``(rows, B, capped)`` with ``mat ~= B @ mat[rows]`` and ``capped`` true when r_max bound.
    """
    m, r = mat.shape
    u, s, _ = np.linalg.svd(mat, full_matrices=False)
    full = min(m, r)
    rho = truncation_rank(s, adapt.rank_tol * float(np.linalg.norm(s)), full)
    saturated = rho == full
    want = rho + (adapt.dr_max if saturated else adapt.dr_min)
    target = min(want, cap, m)
    capped = saturated and rho >= adapt.r_max
    rho = min(rho, target)
    basis = u[:, :rho]
    if m == rho:
        return np.arange(m, dtype=np.int64), np.eye(m), capped
    extra = target - rho
    if extra == 0:
        rows, b = teneva.maxvol(basis, MAXVOL_TAU, MAXVOL_ITERS)
    elif adapt.kick == "maxvol":
        # greedy rectangular maxvol: the added rows are those worst represented by the current pivots
        rows, b = teneva.maxvol_rect(basis, 1.0, extra, extra, MAXVOL_TAU, MAXVOL_ITERS)
    else:
        rows, _ = teneva.maxvol(basis, MAXVOL_TAU, MAXVOL_ITERS)
        pool = np.setdiff1d(np.arange(m), rows)
        rows = np.concatenate([rows, rng.choice(pool, size=extra, replace=False)])
        b = _coefficients(basis, rows)
    rows = np.asarray(rows, dtype=np.int64)
    _, first = np.unique(rows, return_index=True)
    if first.size < rows.size:
        # greedy maxvol_rect can re-pick a row when the remaining rows are exactly zero; drop repeats
        rows = rows[np.sort(first)]
        b = _coefficients(basis, rows)
    return rows, b, capped


# --- the own backend --------------------------------------------------------------------------------------
@dataclass(kw_only=True)
class _State:
    """Mutable sweep state: ``left[k]`` (r, k) and ``right[k]`` (r, d - k) for k = 0..d; ends are empty."""

    left: list[IntArray]
    right: list[IntArray]


def _empty_index() -> IntArray:
    return np.zeros((1, 0), dtype=np.int64)


def _interface_caps(shape: tuple[int, ...], r_max: int) -> list[int]:
    """cap[k] for interface k = 0..d: r_max, or the smaller of the unfolding dimensions."""
    d = len(shape)
    caps = [1] * (d + 1)
    for k in range(1, d):
        caps[k] = min(r_max, math.prod(shape[:k]), math.prod(shape[k:]))
    return caps


def _half_sweep_ltr(
    box: _CachedBlackBox, st: _State, caps: list[int], adapt: _Adapt, rng: np.random.Generator
) -> tuple[list[FloatArray], bool]:
    d = len(st.left) - 1
    cores: list[FloatArray] = []
    capped = False
    for k in range(d):
        z = box.fibre(k, st.left[k], st.right[k + 1])
        if k == d - 1:
            cores.append(z)
            break
        r1, n, r2 = z.shape
        rows, b, cap_hit = _select_rows(z.reshape(r1 * n, r2), caps[k + 1], adapt, rng)
        capped |= cap_hit
        cores.append(b.reshape(r1, n, rows.size))
        st.left[k + 1] = np.concatenate([st.left[k][rows // n], (rows % n)[:, None]], axis=1)
    return cores, capped


def _half_sweep_rtl(
    box: _CachedBlackBox, st: _State, caps: list[int], adapt: _Adapt, rng: np.random.Generator
) -> tuple[list[FloatArray], bool]:
    d = len(st.left) - 1
    cores: list[FloatArray] = [np.empty(0)] * d
    capped = False
    for k in range(d - 1, -1, -1):
        z = box.fibre(k, st.left[k], st.right[k + 1])
        if k == 0:
            cores[0] = z
            break
        r1, n, r2 = z.shape
        rows, b, cap_hit = _select_rows(z.reshape(r1, n * r2).T, caps[k], adapt, rng)
        capped |= cap_hit
        cores[k] = b.T.reshape(rows.size, n, r2)
        st.right[k] = np.concatenate([(rows // r2)[:, None], st.right[k + 1][rows % r2]], axis=1)
    return cores, capped


def _random_right_pivots(shape: tuple[int, ...], caps: list[int], r: int, rng: np.random.Generator) -> _State:
    """Nested random right pivot sets of size min(r, cap), built from the last dimension backwards."""
    d = len(shape)
    right = [_empty_index() for _ in range(d + 1)]
    for k in range(d - 1, 0, -1):
        pool = shape[k] * right[k + 1].shape[0]
        rows = np.sort(rng.choice(pool, size=min(r, caps[k], pool), replace=False)).astype(np.int64)
        r2 = right[k + 1].shape[0]
        right[k] = np.concatenate([(rows // r2)[:, None], right[k + 1][rows % r2]], axis=1)
    return _State(left=[_empty_index() for _ in range(d + 1)], right=right)


def _right_pivots_of_train(train: FunctionTrain) -> _State:
    """Right pivots by maxvol on the right interfaces of an existing train (no black-box calls).

    The right-to-left QR + maxvol pass of teneva's pre-iteration: rows of the right unfoldings with the
    largest volume are the best interpolation points for the function the train represents.
    """
    d = train.ndim
    right = [_empty_index() for _ in range(d + 1)]
    carry = np.ones((1, 1))
    for k in range(d - 1, 0, -1):
        g = np.tensordot(train.cores[k], carry, axes=(2, 0))  # (r1, n, r2')
        r1, n, r2 = g.shape
        q, rr = np.linalg.qr(g.reshape(r1, n * r2).T)  # (n r2, q)
        if q.shape[0] <= q.shape[1]:
            rows = np.arange(q.shape[0], dtype=np.int64)
        else:
            rows = np.asarray(teneva.maxvol(q, MAXVOL_TAU, MAXVOL_ITERS)[0], dtype=np.int64)
        carry = (q[rows] @ rr).T
        right[k] = np.concatenate([(rows // r2)[:, None], right[k + 1][rows % r2]], axis=1)
    return _State(left=[_empty_index() for _ in range(d + 1)], right=right)


def _state_of_pivots(p: CrossPivots, caps: list[int]) -> tuple[_State, Direction]:
    d = len(p.grid_shape)
    left = [_empty_index(), *(np.array(a[: caps[k + 1]]) for k, a in enumerate(p.left)), _empty_index()]
    right = [_empty_index(), *(np.array(a[: caps[k + 1]]) for k, a in enumerate(p.right)), _empty_index()]
    assert len(left) == len(right) == d + 1
    return _State(left=left, right=right), p.next_direction


def _run_own(
    box: _CachedBlackBox,
    grid: Grid,
    st: _State,
    direction: Direction,
    *,
    caps: list[int],
    adapt: _Adapt,
    tol: float,
    max_sweeps: int,
    patience: int | None,
    rng: np.random.Generator,
    check_samples: int = 0,
) -> tuple[FunctionTrain, CrossStatus, CrossPivots, int, list[float], list[float], bool]:
    changes: list[float] = []
    errors: list[float] = []
    prev: FunctionTrain | None = None
    new_evals: list[int] = []
    status = CrossStatus.MAX_SWEEPS
    train: FunctionTrain | None = None
    capped = False
    kicks = 0
    h = 0
    while h < 2 * max_sweeps:
        before = box.n_evaluations
        sweep = _half_sweep_ltr if direction == "ltr" else _half_sweep_rtl
        cores, capped = sweep(box, st, caps, adapt, rng)
        train = FunctionTrain(grid=grid, cores=tuple(cores))
        new_evals.append(box.n_evaluations - before)
        h += 1
        direction = "rtl" if direction == "ltr" else "ltr"
        if grid.ndim == 1:  # one fibre is the whole tensor
            status = CrossStatus.CONVERGED
            break
        fresh = box.take_new()
        if prev is not None:
            changes.append(relative_change(train, prev))
            errors.append(_sample_error(prev, *fresh))
            if changes[-1] <= tol:
                if check_samples and kicks < MAX_KICKS:
                    # Settled pivots reproduce themselves whatever the accuracy: check the train on random
                    # nodes and, if it misses, kick the worst of them into the pivot sets and sweep on.
                    points, err, worst = _random_check(box, train, grid, check_samples, rng)
                    errors.append(err)
                    if err > tol and _kick(st, direction, points[worst[: max(adapt.dr_max, 1)]], caps):
                        kicks += 1
                        prev = train
                        continue
                status = _settled_status(capped, errors, tol)
                break
            if capped and _stagnated(changes, patience):
                status = CrossStatus.RANK_LIMITED
                break
            if len(new_evals) >= 2 and new_evals[-1] == 0 and new_evals[-2] == 0:
                status = CrossStatus.STALLED
                break
        prev = train
    assert train is not None
    pivots = CrossPivots(
        grid_shape=grid.shape,
        left=tuple(st.left[1:-1]),
        right=tuple(st.right[1:-1]),
        next_direction=direction,
    )
    return train, status, pivots, h, changes, errors, capped


MAX_KICKS = 8  # random-check kicks per cross call


def _random_check(
    box: _CachedBlackBox, train: FunctionTrain, grid: Grid, n: int, rng: np.random.Generator
) -> tuple[IntArray, float, IntArray]:
    """Relative RMS error of ``train`` at ``n`` random nodes (through the cache), and those nodes, worst first."""
    points = np.stack([rng.integers(0, s, size=min(n, grid.size)) for s in grid.shape], axis=1).astype(np.int64)
    points = np.unique(points, axis=0)
    y = box.values(points)
    e = train.evaluate_indices(points) - y
    den = float(np.linalg.norm(y))
    err = float(np.linalg.norm(e)) / den if den > 0 else (0.0 if not np.any(e) else math.inf)
    return points, err, np.argsort(-np.abs(e), kind="stable")


def _kick(st: _State, direction: Direction, points: IntArray, caps: list[int]) -> bool:
    """Add ``points`` to the pivot sets the next half-sweep samples through (right sets before a
    left-to-right sweep, left sets before a right-to-left one), within the caps. True if anything was added."""
    d = len(st.left) - 1
    sets = st.right if direction == "ltr" else st.left
    added = False
    for k in range(1, d):
        cur = sets[k]
        rows = points[:, k:] if direction == "ltr" else points[:, :k]
        extra = [r for r in rows if not np.any(np.all(cur == r, axis=1))]
        room = caps[k] - cur.shape[0]
        if room > 0 and extra:
            sets[k] = np.concatenate([cur, np.unique(np.array(extra), axis=0)[:room]])
            added = True
    return added


def _settled_status(capped: bool, errors: list[float], tol: float) -> CrossStatus:
    """Status once the approximation stopped changing.

    Settled pivots make consecutive half-sweeps identical whatever the accuracy; at a binding rank cap the
    cross cannot add pivots to explore, so it settles even when the rank is too small. Then the
    out-of-sample error decides: above tol the result is rank-limited, not converged.
    """
    finite = [e for e in errors if math.isfinite(e)]
    if capped and finite and finite[-1] > tol:
        return CrossStatus.RANK_LIMITED
    return CrossStatus.CONVERGED


def _stagnated(changes: list[float], patience: int | None) -> bool:
    """The last ``patience`` changes are all no better than the best one before them."""
    if patience is None or len(changes) <= patience:
        return False
    return min(changes[-patience:]) >= min(changes[:-patience])


# --- the teneva backend -----------------------------------------------------------------------------------
def _run_teneva(
    box: _CachedBlackBox,
    grid: Grid,
    start: FunctionTrain | None,
    *,
    r_max: int,
    r_start: int,
    dr_min: int,
    dr_max: int,
    tol: float,
    max_sweeps: int,
    rng: np.random.Generator,
) -> tuple[FunctionTrain, CrossStatus, CrossPivots, int, list[float], list[float], bool]:
    """teneva.cross one sweep at a time, choosing dr so that ranks cannot pass r_max.

    teneva's cross has no rank cap: each half-sweep may add dr_max to every rank. One sweep adds at most
    2 dr, so ``dr = (r_max - max rank) // 2`` keeps the hard cap; with dr = 0 it is a fixed-rank cross.
    The price: the largest rank may stop one below r_max.
    Each call re-derives its pivots from the previous train by teneva's maxvol pre-iteration (no
    black-box calls), and our cache serves repeated nodes across calls.
    """
    if start is not None:
        y = [np.array(c) for c in start.round(0.0, r_max).cores]
    else:
        y = teneva.rand(list(grid.shape), min(r_start, r_max), seed=rng)
    changes: list[float] = []
    errors: list[float] = []
    prev: FunctionTrain | None = None
    status = CrossStatus.MAX_SWEEPS
    captured: dict[str, list] = {}

    def keep_pivots(_y: list, _info: dict, opts: dict) -> None:
        captured["Ir"], captured["Ic"] = opts["Ir"], opts["Ic"]

    train: FunctionTrain | None = None
    sweeps = 0
    capped = False
    while sweeps < max_sweeps:
        sweeps += 1
        dr = max(0, min(dr_max, (r_max - max(teneva.ranks(y))) // 2))
        before = box.n_evaluations
        info: dict = {}  # teneva's default info={} is shared between calls; always pass a fresh one
        y = teneva.cross(box.values, y, nswp=1, dr_min=min(dr_min, dr), dr_max=dr, info=info, cb=keep_pivots)
        train = FunctionTrain(grid=grid, cores=tuple(y))
        capped = train.max_rank >= r_max
        fresh = box.take_new()
        if prev is not None:
            changes.append(relative_change(train, prev))
            errors.append(_sample_error(prev, *fresh))
            if changes[-1] <= tol:
                status = _settled_status(capped, errors, tol)
                break
            if box.n_evaluations == before:
                status = CrossStatus.STALLED
                break
        prev = train
    assert train is not None
    d = grid.ndim
    left = tuple(_distinct_rows(captured["Ir"][k]) for k in range(1, d))
    right = tuple(_distinct_rows(captured["Ic"][k]) for k in range(1, d))
    pivots = CrossPivots(grid_shape=grid.shape, left=left, right=right, next_direction="ltr")
    return train, status, pivots, 2 * sweeps, changes, errors, capped


def _distinct_rows(a: ArrayLike) -> IntArray:
    a = np.asarray(a, dtype=np.int64)
    _, first = np.unique(a, axis=0, return_index=True)
    return a[np.sort(first)]


# --- the public entry point -------------------------------------------------------------------------------
def cross(
    fn: BlackBox,
    grid: Grid,
    *,
    r_max: int = 15,
    tol: float = 1e-8,
    round_tol: float | None = None,
    max_sweeps: int = 10,
    patience: int | None = 2,
    start: CrossResult | CrossPivots | FunctionTrain | None = None,
    r_start: int = 2,
    dr_min: int = 1,
    dr_max: int = 2,
    kick: Literal["maxvol", "random"] = "maxvol",
    rank_tol: float | None = None,
    rng: np.random.Generator | int = 0,
    backend: Literal["own", "teneva"] = "own",
    check_samples: int = 200,
) -> CrossResult:
    """Function train of a black box on grid nodes by rank-adaptive TT-cross with a hard rank cap.

    Parameters
    ----------
    fn : callable
        ``fn(I) -> values``: ``I`` is a read-only int64 array (B, d) of grid multi-indices (use
        :meth:`Grid.points` for coordinates); it returns B finite floats. Within one call it is never asked
        twice for the same node.
    grid : Grid
        The tensor grid (fewer than 2**63 nodes).
    r_max : int
        Hard rank cap: no interior rank, of the result or of any intermediate approximation, exceeds it.
    tol : float
        Target relative accuracy. Stop when the relative Frobenius change of the approximation between
        consecutive half-sweeps is ``<= tol`` -- CONVERGED, or RANK_LIMITED if r_max binds and the
        out-of-sample error estimate exceeds tol (pivots can settle at a too-small rank).
    round_tol : float, optional
        Relative tolerance of the TT-SVD rounding applied to the result; defaults to ``tol``.
    max_sweeps : int
        At most this many full sweeps (2 * max_sweeps half-sweeps).
    patience : int or None
        Stop with status RANK_LIMITED when r_max binds and the last ``patience`` half-sweep changes are no
        smaller than the best earlier one: at a binding cap the pivots keep moving at the level of the
        approximation error, and more sweeps do not reduce it. None disables this test (own backend only).
    start : CrossResult, CrossPivots or FunctionTrain, optional
        Warm start. A previous result (or its pivots) on the same grid shape reuses its pivot sets and
        ranks; a FunctionTrain (e.g. the previous value function, or one prolonged to this grid) gives
        pivots by maxvol on its right interfaces. None: random nested pivots of size ``r_start``.
    r_start : int
        Initial rank of a cold start.
    dr_min, dr_max : int
        Rank adaptation: after truncating each sampled fibre matrix to its numerical rank rho (relative
        tolerance ``rank_tol``), ``rho + dr_max`` pivots are kept when every sampled direction was
        significant (the rank is saturated, so it may be larger) and ``rho + dr_min`` otherwise, always
        capped by r_max. ``dr_min = dr_max = 0`` gives a non-growing cross.
    kick : {"maxvol", "random"}
        How the extra pivots are chosen: greedy rectangular maxvol (rows worst represented by the
        current pivots) or uniformly at random from ``rng``.
    rank_tol : float, optional
        Relative truncation tolerance of the fibre matrices; defaults to ``0.1 * round_tol / sqrt(d - 1)``:
        a tenth of the final rounding's per-interface budget. (With the full budget the error on the
        benchmark's smooth 6-D function came out 3-5 times ``tol``, since a local truncation is amplified
        by the interpolation; with a tenth, about 1.4 times ``tol``, for 0.8-2x the evaluations.)
    rng : numpy.random.Generator or int
        Source of all randomness (cold-start pivots, random kicks); an int seeds a new generator. With the
        same inputs and seed the result is bit-for-bit identical.
    check_samples : int
        Own backend: when the approximation stops changing, evaluate it at this many random nodes; if the
        relative error there exceeds ``tol``, add the worst of them to the pivot sets and continue (at most
        MAX_KICKS times). Settled pivots reproduce themselves whatever the accuracy, so without this check a
        warm start from a low-rank train can "converge" at too small a rank. 0 disables it.
    backend : {"own", "teneva"}
        ``"own"``: the cross described here. ``"teneva"``: ``teneva.cross`` run one sweep at a time with
        ``dr`` limited so the cap holds (``kick`` and ``rank_tol`` do not apply; a warm start uses the
        start's function train, not its pivots).

    Returns
    -------
    CrossResult
        With ``status`` CONVERGED, RANK_LIMITED, MAX_SWEEPS or STALLED (a whole sweep without a new node
        and no convergence); :attr:`CrossStatus.message` says what to change.
    """
    _check_params(r_max, tol, max_sweeps, patience, r_start, dr_min, dr_max, kick, backend)
    t0 = time.perf_counter()
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    round_tol = tol if round_tol is None else float(round_tol)
    if round_tol < 0:
        raise ValueError(f"round_tol must be >= 0, got {round_tol}")
    d = grid.ndim
    if rank_tol is None:
        rank_tol = RANK_TOL_FRACTION * round_tol / math.sqrt(max(d - 1, 1))
    box = _CachedBlackBox(fn, grid)
    caps = _interface_caps(grid.shape, r_max)
    if backend == "teneva":
        if d < 2:
            raise ValueError("the teneva backend needs d >= 2")
        start_train = _start_train(start, grid)
        out = _run_teneva(
            box, grid, start_train, r_max=r_max, r_start=r_start, dr_min=dr_min, dr_max=dr_max,
            tol=tol, max_sweeps=max_sweeps, rng=gen,
        )  # fmt: skip
    else:
        st, direction = _start_state(start, grid, caps, r_start, r_max, gen)
        adapt = _Adapt(r_max=r_max, rank_tol=float(rank_tol), dr_min=dr_min, dr_max=dr_max, kick=kick)
        out = _run_own(
            box, grid, st, direction, caps=caps, adapt=adapt, tol=tol, max_sweeps=max_sweeps,
            patience=patience, rng=gen, check_samples=check_samples,
        )  # fmt: skip
    train, status, pivots, half_sweeps, changes, errors, capped = out
    return CrossResult(
        train=train.round(round_tol, r_max),
        status=status,
        pivots=pivots,
        n_evaluations=box.n_evaluations,
        cache_hits=box.cache_hits,
        half_sweeps=half_sweeps,
        rel_changes=tuple(changes),
        sample_errors=tuple(errors),
        cross_ranks=train.ranks,
        rank_capped=capped,
        black_box_time_s=box.fn_time,
        wall_time_s=time.perf_counter() - t0,
        backend=backend,
    )


def _check_params(
    r_max: int,
    tol: float,
    max_sweeps: int,
    patience: int | None,
    r_start: int,
    dr_min: int,
    dr_max: int,
    kick: str,
    backend: str,
) -> None:
    if int(r_max) < 1:
        raise ValueError(f"r_max must be >= 1, got {r_max}")
    if not tol > 0:
        raise ValueError(f"tol must be > 0, got {tol}")
    if patience is not None and int(patience) < 1:
        raise ValueError(f"patience must be >= 1 or None, got {patience}")
    if int(max_sweeps) < 1:
        raise ValueError(f"max_sweeps must be >= 1, got {max_sweeps}")
    if int(r_start) < 1:
        raise ValueError(f"r_start must be >= 1, got {r_start}")
    if not 0 <= dr_min <= dr_max:
        raise ValueError(f"need 0 <= dr_min <= dr_max, got dr_min={dr_min}, dr_max={dr_max}")
    if kick not in ("maxvol", "random"):
        raise ValueError(f"kick must be 'maxvol' or 'random', got {kick!r}")
    if backend not in ("own", "teneva"):
        raise ValueError(f"backend must be 'own' or 'teneva', got {backend!r}")


def _start_train(start: CrossResult | CrossPivots | FunctionTrain | None, grid: Grid) -> FunctionTrain | None:
    if start is None:
        return None
    if isinstance(start, CrossResult):
        start = start.train
    if isinstance(start, CrossPivots):
        raise ValueError("the teneva backend warm-starts from a FunctionTrain or CrossResult, not pivots")
    if not isinstance(start, FunctionTrain):
        raise TypeError(f"start must be a CrossResult, CrossPivots or FunctionTrain: {type(start).__name__}")
    if start.grid.shape != grid.shape:
        raise ValueError(f"start train has grid shape {start.grid.shape}, the cross runs on {grid.shape}")
    return start


def _start_state(
    start: CrossResult | CrossPivots | FunctionTrain | None,
    grid: Grid,
    caps: list[int],
    r_start: int,
    r_max: int,
    rng: np.random.Generator,
) -> tuple[_State, Direction]:
    if start is None:
        return _random_right_pivots(grid.shape, caps, r_start, rng), "ltr"
    if isinstance(start, CrossResult):
        start = start.pivots
    if isinstance(start, CrossPivots):
        if start.grid_shape != grid.shape:
            raise ValueError(
                f"pivots of a grid of shape {start.grid_shape} cannot warm start a cross on {grid.shape}; "
                "warm start from the (prolonged) FunctionTrain instead"
            )
        return _state_of_pivots(start, caps)
    if isinstance(start, FunctionTrain):
        if start.grid.shape != grid.shape:
            raise ValueError(
                f"start train has grid shape {start.grid.shape}, the cross runs on {grid.shape}; prolong it first"
            )
        return _right_pivots_of_train(start.round(0.0, r_max)), "ltr"
    raise TypeError(f"start must be a CrossResult, CrossPivots or FunctionTrain, got {type(start).__name__}")

"""The full-grid semi-Lagrangian iteration, compiled: what does not change between sweeps is computed once.

:func:`autorot.dp.fullgrid.solve_sl_policy_iteration` sweeps the Bellman operator
(:func:`~autorot.dp.semilag.sl_bellman`) and the fixed-policy operator over every node. In numpy each sweep
integrates one step of the model for every node and candidate control (99 candidates, two drift evaluations
each with Heun, each drift an inflow solve), although the step from a node under a control does not depend on
the value: only the value read at its end does. This engine keeps the value-independent part of each
candidate's objective, the *stencil* (:func:`autorot.dp._kernels._stencil`): the cell its step ends in and the
fractions in it, the stage cost of the step and its discount (or the whole cost when the step ends on the
ground or a face). A candidate whose stencil is kept costs one multilinear read (64 corners) instead of two
inflow solves.

- The coarse candidates of :class:`~autorot.dp.bellman.ControlSearch` are the same at every sweep: their
  stencils are computed in the first sweep and read ever after.
- A zoom level's candidates depend on the level's window (centred on the best candidate so far), which stops
  moving once the policy settles: each node keeps its last window and the stencils in it, recomputed only
  where the window moved.
- The chosen candidate's stencil is the frozen policy's: the fixed-policy sweeps and the next Bellman sweep's
  incumbent only read it (no drift at all).
- Whole levels are kept while they fit ``cache_bytes`` (coarse first); a level that does not fit is computed
  on every sweep, as in numpy. In single precision the kept fractions, costs and discounts are float32 (36
  instead of 68 bytes a step, ~1e-7 relative in an objective); "auto" keeps double where every level fits.
- The nodes are shared among numba's threads (``numba.set_num_threads``); every node's search is the serial
  code, so results do not depend on the thread count.

With float64 fractions the values are the numpy path's to round-off (the same candidates, tie rules and
objective; the reads are the same multilinear function summed in another order): tests/dp/test_engine.py.
Only the autorotation :class:`~autorot.dp.problem.Problem` with a single-start search is compiled
(:func:`engine_supported`); other problems use the numpy path.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np
from numpy.typing import NDArray

from ..ft import Grid
from ._kernels import (
    _I_COARSE,
    _I_HEUN,
    _I_LOG,
    _I_REUSE,
    _I_ZOOMS,
    _JIT,
    _ULOWER,
    _UUPPER,
    _VALUE_SCALE,
    _inverse,
    _parameters,
    _raise_for,
    _state_stage,
    _stencil,
    _stencil_value,
)
from .bellman import ControlSearch, coincident_candidate
from .problem import Problem
from .semilag import SemiLagrangian
from .transform import ValueTransform

__all__ = ["DEFAULT_ENGINE_CACHE_BYTES", "PRECISIONS", "CompiledSLGrid", "engine_supported", "level_bytes",
           "stencil_bytes"]

FloatArray = NDArray[np.float64]
# kept steps: every level of the 3.0 M-node flare grid in single precision (10.2 GB; 24 GB machine measured on)
DEFAULT_ENGINE_CACHE_BYTES = 10 * 2**30
PROGRESS_BLOCK = 65536  # nodes per call of the sweep kernel (a progress report after each)
PRECISIONS = ("auto", "double", "single")
_UNSET = -2  # base of a stencil not computed yet (-1: the step ends on the ground or a face)


def engine_supported(problem: object, grid: object, search: ControlSearch) -> bool:
    """Whether :class:`CompiledSLGrid` serves this solve: the autorotation Problem on a 6-D grid, one start."""
    return (isinstance(problem, Problem) and isinstance(grid, Grid) and grid.ndim == 6
            and isinstance(search, ControlSearch) and search.starts == 1)  # fmt: skip


def stencil_bytes(precision: str = "double") -> int:
    """Bytes of one kept step: an int32 cell, 6 fractions, the cost and the discount (float64 or float32)."""
    return 4 + 8 * _dtype(precision).itemsize


def _dtype(precision: str) -> np.dtype:
    return np.dtype(np.float32 if precision == "single" else np.float64)


class CompiledSLGrid:
    """The nodes of a full-grid semi-Lagrangian solve, its kept stencils and the frozen policy.

    Parameters
    ----------
    problem : Problem
    grid : Grid
        The grid in DP coordinates (its nodes, C order).
    scheme : SemiLagrangian
    search : ControlSearch
        One start (``starts == 1``).
    transform : ValueTransform or None
        What the iteration stores (``None``: v itself).
    cache_bytes : int
        Budget for kept steps; whole levels are kept in the order coarse, zoom 1, zoom 2, ... while they fit.
    precision : {"auto", "double", "single"}
        How the kept steps are stored (see the module docstring); "auto": double if every level fits the
        budget in double, else single. The chosen one is :attr:`precision`.
    points : float array (nodes, 6), optional
        The grid's nodes in C order, if the caller has them already (else computed from ``grid``).
    """

    def __init__(self, problem: Problem, grid: Grid, scheme: SemiLagrangian, search: ControlSearch,
                 transform: ValueTransform | None, *, cache_bytes: int = DEFAULT_ENGINE_CACHE_BYTES,
                 precision: str = "auto", points: FloatArray | None = None) -> None:  # fmt: skip
        if not engine_supported(problem, grid, search):
            raise TypeError("CompiledSLGrid needs the autorotation Problem, a 6-D Grid and a one-start ControlSearch")
        if cache_bytes < 0:
            raise ValueError(f"cache_bytes = {cache_bytes}: must be >= 0")
        if precision not in PRECISIONS:
            raise ValueError(f"precision = {precision!r}: expected one of {', '.join(PRECISIONS)}")
        if transform is not None and transform.kind not in ("identity", "log"):
            raise ValueError(f"transform kind {transform.kind!r}: the engine knows 'identity' and 'log'")
        self.grid, self.shape = grid, tuple(int(n) for n in grid.shape)
        self._f, self._i = _parameters(problem, scheme, search, transform, dense=True)
        self._p = np.ascontiguousarray(problem.model.vector, dtype=np.float64)
        self._nodes = np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=float) for a in grid.nodes]))
        self._node_start = np.cumsum([0] + [len(a) for a in grid.nodes]).astype(np.int64)
        self._strides = np.array([math.prod(self.shape[k + 1 :]) for k in range(6)], dtype=np.int64)
        if points is None:
            points = grid.points(np.stack(np.unravel_index(np.arange(grid.size), self.shape), axis=1))
        absorbing = np.asarray(problem.absorbing(points), dtype=bool)
        self.active = np.flatnonzero(~absorbing)
        self.absorbing = np.flatnonzero(absorbing)
        self._xs = np.ascontiguousarray(points[self.active])
        ground_v = np.asarray(problem.terminal_cost(points[absorbing]), dtype=float)
        self._ground_w = ground_v if transform is None else transform.forward(ground_v)
        del points
        lo, hi = np.asarray(problem.control_lower, dtype=float), np.asarray(problem.control_upper, dtype=float)
        self._coarse = np.ascontiguousarray(search.coarse_controls(lo, hi))
        self._zoom_t = np.linspace(0.0, 1.0, search.zoom)
        n = self.active.size
        if precision == "auto":
            fits = len(_kept_levels(n, search, "double", cache_bytes)) == 1 + search.zooms
            precision = "double" if fits else "single"
        self.precision = precision
        kept = _kept_levels(n, search, precision, cache_bytes)
        frac_dtype = _dtype(precision)
        self.kept_levels = tuple(kept)
        self._coarse_kept = 0 in kept
        nz_kept = sum(1 for level in kept if level > 0)
        nc = self._coarse.shape[0] if self._coarse_kept else 0
        kz = search.zoom**2
        self._c = _stencils(n if self._coarse_kept else 0, nc, frac_dtype)
        self._z = _stencils(nz_kept * n, kz, frac_dtype)
        self._zkey = np.full((nz_kept * n, 4), np.nan)
        self._z_levels = nz_kept
        self._pol = _stencils(n, 1, np.float64)
        self._pol_u = np.full((n, 2), np.nan)

    @property
    def nbytes(self) -> int:
        """Bytes of the kept stencils, the policy and the node points."""
        arrays = [*self._c, *self._z, self._zkey, *self._pol, self._pol_u, self._xs, self.active]
        return int(sum(a.nbytes for a in arrays))

    def _table(self, stored: FloatArray) -> FloatArray:
        return np.ascontiguousarray(stored, dtype=np.float64).reshape(-1)

    def bellman(self, stored: FloatArray, incumbent: bool = True,
                progress: Callable[[int, int], None] | None = None) -> tuple[FloatArray, FloatArray, int]:  # fmt: skip
        """One Bellman sweep: the new stored values (flat), the greedy controls (nodes, 2; NaN on the ground)
        and the drift evaluations made. With ``incumbent`` each node's last greedy control is offered first and
        wins ties (:func:`~autorot.dp.bellman.minimise_over_controls`); the greedy controls become the frozen
        policy of :meth:`policy`. ``progress(done, total)`` after each block of nodes."""
        table = self._table(stored)
        n = self.active.size
        out_w = np.empty(n)
        status = np.zeros(n, dtype=np.int64)
        drifts = np.zeros(n, dtype=np.int64)
        for start in range(0, n, PROGRESS_BLOCK):
            stop = min(start + PROGRESS_BLOCK, n)
            _bellman_sweep(start, stop, self._xs, table, out_w, status, drifts, self._p, self._f, self._i,
                           self._nodes, self._node_start, self._strides, self._coarse, self._zoom_t, self._coarse_kept,
                           self._z_levels, *self._c, *self._z, self._zkey, *self._pol, self._pol_u,
                           1 if incumbent else 0)  # fmt: skip
            if progress is not None:
                progress(stop, n)
        _check(status)
        new = np.empty(table.size)
        new[self.active] = out_w
        new[self.absorbing] = self._ground_w
        controls = np.full((table.size, 2), np.nan)
        controls[self.active] = self._pol_u
        return new, controls, int(drifts.sum())

    def policy(self, stored: FloatArray) -> FloatArray:
        """One sweep of the frozen policy of the last :meth:`bellman` (reads only: no drift evaluations)."""
        if not np.all(np.isfinite(self._pol_u)):
            raise RuntimeError("CompiledSLGrid.policy before a Bellman sweep froze a policy")
        table = self._table(stored)
        out_w = np.empty(self.active.size)
        _policy_sweep(table, out_w, self._f, self._i, self._strides, *self._pol)
        new = np.empty(table.size)
        new[self.active] = out_w
        new[self.absorbing] = self._ground_w
        return new


def level_bytes(search: ControlSearch, ncontrol: int, precision: str = "double") -> list[int]:
    """Bytes per node of each search level's kept steps, coarse first (a zoom level also keeps its window)."""
    sizes = [search.coarse**ncontrol] + [search.zoom**ncontrol] * search.zooms
    return [k * stencil_bytes(precision) + (0 if level == 0 else 4 * 8) for level, k in enumerate(sizes)]


def _kept_levels(n: int, search: ControlSearch, precision: str, cache_bytes: int) -> list[int]:
    """The search levels whose steps at ``n`` nodes fit ``cache_bytes``, in order (coarse first)."""
    kept, budget = [], cache_bytes
    for level, per_node in enumerate(level_bytes(search, 2, precision)):
        if n * per_node > budget:
            break
        kept.append(level)
        budget -= n * per_node
    return kept


def _stencils(rows: int, k: int, dtype: np.dtype) -> tuple[np.ndarray, ...]:
    """(base int32, fractions, a, decay) for ``rows`` x ``k`` candidates, all unset."""
    return (np.full((rows, k), _UNSET, dtype=np.int32), np.zeros((rows, k, 6), dtype=dtype),
            np.zeros((rows, k), dtype=dtype), np.zeros((rows, k), dtype=dtype))  # fmt: skip


def _check(status: NDArray[np.int64]) -> None:
    bad = np.flatnonzero(status)
    if bad.size:
        _raise_for(np.array([int(np.bitwise_or.reduce(status[bad])), bad.size], dtype=np.int64))


# ----------------------------------------------------------------------------------------------------------
# compiled sweeps
# ----------------------------------------------------------------------------------------------------------
@numba.njit(**_JIT)
def _forward(v, f, i):  # pragma: no cover - compiled
    """``ValueTransform.forward``."""
    if i[_I_LOG]:
        return np.log1p(np.maximum(v, 0.0) / f[_VALUE_SCALE])
    return v


@numba.njit(**_JIT)
def _objective_of(a, decay, base, frac, table, strides, f, i):  # pragma: no cover - compiled
    """The objective of a candidate from its stencil: ``a`` on the ground or a face, else
    ``a + decay * inverse(read)`` (:func:`autorot.dp._kernels._objective`'s arithmetic)."""
    if base < 0:
        return a
    return a + decay * _inverse(_stencil_value(base, frac, table, strides), f, i)


@numba.njit(**_JIT)
def _candidate(x, u0, u1, g_state, p, f, i, nodes, node_start, strides, w, frac, kb, kf, ka, kd, row, col
               ):  # fmt: skip  # pragma: no cover - compiled
    """The stencil of one candidate into the kept arrays at ``[row, col]``; returns its status bits."""
    a, decay, base, bad = _stencil(x, u0, u1, g_state, p, f, i, nodes, node_start, strides, w, frac)
    kb[row, col], ka[row, col], kd[row, col] = base, a, decay
    for k in range(6):
        kf[row, col, k] = frac[k]
    return bad


@numba.njit(**_JIT)
def _copy_stencil(kb, kf, ka, kd, row, col, sb, sf, sa, sd, srow, scol):  # pragma: no cover - compiled
    """The kept step at ``[srow, scol]`` of (sb, sf, sa, sd) into ``[row, col]`` of (kb, kf, ka, kd)."""
    kb[row, col], ka[row, col], kd[row, col] = sb[srow, scol], sa[srow, scol], sd[srow, scol]
    for k in range(6):
        kf[row, col, k] = sf[srow, scol, k]


@numba.njit(parallel=True, **_JIT)
def _bellman_sweep(start, stop, xs, table, out_w, status, drifts, p, f, i, nodes, node_start, strides, coarse, zoom_t,
                   coarse_kept, z_levels, cb, cf, ca, cd, zb, zf, za, zd, zkey, pb, pf, pa, pd, pu, use_incumbent
                   ):  # fmt: skip  # pragma: no cover - compiled
    """``sl_bellman`` at every active node (see the module docstring); the greedy controls and their stencils
    into the policy arrays (pb, pf, pa, pd, pu)."""
    n = xs.shape[0]
    nc = coarse.shape[0]
    nz = zoom_t.shape[0]
    kz = nz * nz
    side = i[_I_COARSE]
    zooms = i[_I_ZOOMS]
    per = 2 if i[_I_HEUN] else 1
    lo0, lo1, hi0, hi1 = f[_ULOWER], f[_ULOWER + 1], f[_UUPPER], f[_UUPPER + 1]
    for r in numba.prange(start, stop):
        x = xs[r]
        w = np.empty((4, 6))
        frac = np.empty(6)
        bf = np.empty(6)  # the best candidate's stencil so far
        lf = np.empty(6)  # the best of the current zoom level
        # scratch stencils for levels that are not kept: two rows, alternating by level (coarse: row 0), so that
        # a zoom level can copy its previous level's points
        sb = np.empty((2, kz if kz > nc else nc), dtype=np.int32)
        sf = np.empty((2, sb.shape[1], 6), dtype=cf.dtype)
        sa = np.empty((2, sb.shape[1]), dtype=ca.dtype)
        sd = np.empty((2, sb.shape[1]), dtype=cd.dtype)
        g_state = _state_stage(x, p, f, i)
        bad = 0
        made = 0
        have = False
        bq, bu0, bu1, ba, bd, bb = np.inf, 0.0, 0.0, 0.0, 0.0, -1
        if use_incumbent and np.isfinite(pu[r, 0]) and np.isfinite(pu[r, 1]):
            bq = _objective_of(pa[r, 0], pd[r, 0], pb[r, 0], pf[r, 0], table, strides, f, i)
            bu0, bu1, ba, bd, bb = pu[r, 0], pu[r, 1], pa[r, 0], pd[r, 0], pb[r, 0]
            for k in range(6):
                bf[k] = pf[r, 0, k]
            have = True
        # the coarse grid (the incumbent first: it wins ties)
        for k in range(nc):
            if coarse_kept:
                kb, kf, ka, kd, row = cb, cf, ca, cd, r
            else:
                kb, kf, ka, kd, row = sb, sf, sa, sd, 0
            if not coarse_kept or kb[row, k] == _UNSET:
                bad |= _candidate(x, coarse[k, 0], coarse[k, 1], g_state, p, f, i, nodes, node_start, strides,
                                  w, frac, kb, kf, ka, kd, row, k)  # fmt: skip
                made += 1
            q = _objective_of(ka[row, k], kd[row, k], kb[row, k], kf[row, k], table, strides, f, i)
            if not have or q < bq:
                bq, bu0, bu1, ba, bd, bb = q, coarse[k, 0], coarse[k, 1], ka[row, k], kd[row, k], kb[row, k]
                for j in range(6):
                    bf[j] = kf[row, k, j]
                have = True
        # the zooms around the best so far; the previous level (its window, points a side, where its steps are)
        wd0, wd1 = (hi0 - lo0) / (side - 1), (hi1 - lo1) / (side - 1)
        pa0, pc0, pa1, pc1, pn = lo0, hi0, lo1, hi1, side
        if coarse_kept:
            pkb, pkf, pka, pkd, prow = cb, cf, ca, cd, r
        else:
            pkb, pkf, pka, pkd, prow = sb, sf, sa, sd, 0
        for level in range(zooms):
            a0, c0 = max(bu0 - wd0, lo0), min(bu0 + wd0, hi0)
            a1, c1 = max(bu1 - wd1, lo1), min(bu1 + wd1, hi1)
            kept = level < z_levels
            zr = level * n + r
            hit = False
            if kept:
                hit = zkey[zr, 0] == a0 and zkey[zr, 1] == c0 and zkey[zr, 2] == a1 and zkey[zr, 3] == c1
                kb, kf, ka, kd, row = zb, zf, za, zd, zr
            else:
                kb, kf, ka, kd, row = sb, sf, sa, sd, (level + 1) % 2
            lq, lk, la, ld, lb = np.inf, -1, 0.0, 0.0, -1
            for k in range(kz):
                if not hit:
                    v0, v1 = a0 + (c0 - a0) * zoom_t[k // nz], a1 + (c1 - a1) * zoom_t[k % nz]
                    src = coincident_candidate(v0, v1, pa0, pc0, pa1, pc1, pn) if i[_I_REUSE] else -1
                    if src >= 0:  # a point of the previous level: its step
                        _copy_stencil(kb, kf, ka, kd, row, k, pkb, pkf, pka, pkd, prow, src)
                    else:
                        bad |= _candidate(x, v0, v1, g_state, p, f, i, nodes, node_start, strides, w, frac, kb, kf,
                                          ka, kd, row, k)  # fmt: skip
                        made += 1
                q = _objective_of(ka[row, k], kd[row, k], kb[row, k], kf[row, k], table, strides, f, i)
                if lk < 0 or q < lq:
                    lq, lk, la, ld, lb = q, k, ka[row, k], kd[row, k], kb[row, k]
                    for j in range(6):
                        lf[j] = kf[row, k, j]
            if kept and not hit:
                zkey[zr, 0], zkey[zr, 1], zkey[zr, 2], zkey[zr, 3] = a0, c0, a1, c1
            pa0, pc0, pa1, pc1, pn = a0, c0, a1, c1, nz
            pkb, pkf, pka, pkd, prow = kb, kf, ka, kd, row
            if lq < bq:  # the start is the centre of its window: this only decides exact ties
                bu0 = a0 + (c0 - a0) * zoom_t[lk // nz]
                bu1 = a1 + (c1 - a1) * zoom_t[lk % nz]
                bq, ba, bd, bb = lq, la, ld, lb
                for j in range(6):
                    bf[j] = lf[j]
            wd0, wd1 = (c0 - a0) / (nz - 1), (c1 - a1) / (nz - 1)
        out_w[r] = _forward(bq, f, i)
        pu[r, 0], pu[r, 1] = bu0, bu1
        pa[r, 0], pd[r, 0], pb[r, 0] = ba, bd, bb
        for j in range(6):
            pf[r, 0, j] = bf[j]
        status[r] = bad
        drifts[r] = made * per


@numba.njit(parallel=True, **_JIT)
def _policy_sweep(table, out_w, f, i, strides, pb, pf, pa, pd):  # pragma: no cover - compiled
    """``sl_fixed_policy`` at every active node from the frozen policy's stencils."""
    for r in numba.prange(out_w.shape[0]):
        out_w[r] = _forward(_objective_of(pa[r, 0], pd[r, 0], pb[r, 0], pf[r, 0], table, strides, f, i), f, i)

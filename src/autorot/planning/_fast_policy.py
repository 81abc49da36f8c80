"""The greedy control of the semi-Lagrangian scheme at single states, compiled (the planner's hot loop).

:func:`autorot.dp.semilag.sl_bellman` is the reference: vectorised numpy over a batch of states, ~10 numpy
calls per search level, which at one state per 0.05 s planner step costs milliseconds of interpreter overhead
per step. Here the same computation runs as one numba kernel per state: the same candidates of
:class:`~autorot.dp.bellman.ControlSearch` (coarse grid, zooms, ``starts`` distinct local minima) with the same
tie rules (first of equal minima, a zoom only leaves its centre for a strictly better candidate), the same
step of :func:`~autorot.dp.semilag.sl_step` (adaptive length, Heun or Euler, first ground or face crossing on
the straight line of the step) and the same objective of :func:`~autorot.dp.semilag.sl_q_values`.

Nothing is typed twice: the dynamics are the model's ``derivative_into`` and ``rk4_into`` (numba functions of
:mod:`autorot.model.longitudinal` with ``ModelParams.vector``),
the costs the ``register_jitable`` forms of :mod:`autorot.dp.problem` that the Problem methods also call. What
is written here is the glue the numpy path spells with array operations: the normalisation of eq 18, the step
and crossing of ``sl_step``, the multilinear function-train read (``FunctionTrain.evaluate``: clamp to the box,
cell by binary search on the non-uniform nodes, blend the two core slices, multiply; or, on grids of at most
``DENSE_MAX_NODES`` nodes, the same function read from the train's full tensor) and the transform's inverse.
The tests check it against the numpy path at random states (tests/planning/test_fast_policy.py).

Compilation happens when a :class:`CompiledSLPolicy` is built (cached on disk, ``cache=True``), so that a
plan's reported time is the plan's; numba re-validates the cache against
this file only, so the guard below also hashes the modules whose functions it inlines.
"""

from __future__ import annotations

import posixpath
from pathlib import Path

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _jitcache
from ..dp import _kernels
from ..dp._kernels import (
    _BAD_INFLOW,
    _BAD_ROTOR,
    _I_COARSE,
    _I_EXCEEDANCE,
    _I_HEUN,
    _I_REUSE,
    _I_STARTS,
    _I_ZOOMS,
    _JIT,
    _LOWER,
    _ULOWER,
    _UPPER,
    _USCALE,
    _UUPPER,
    _XSCALE,
    DENSE_MAX_NODES,
    _dense_arrays,
    _dense_value,  # noqa: F401 (the planner's reader, tested through this module)
    _objective,
    _parameters,
    _raise_for,
    _state_stage,
    _terminal,
    _train_arrays,
)
from ..dp.bellman import ControlSearch, coincident_candidate
from ..dp.problem import Problem
from ..dp.semilag import SemiLagrangian
from ..dp.transform import TransformedValue
from ..ft import FunctionTrain
from ..model.longitudinal import rk4_into

__all__ = ["COMPILED_SOURCES", "DENSE_MAX_NODES", "DOWN", "FLYING", "OUT", "READERS", "CompiledSLPolicy",
           "compiled_policy_supported"]

FloatArray = NDArray[np.float64]

# this module's compiled code inlines these (relative to this package): a change in any of them recompiles it
COMPILED_SOURCES = ("_fast_policy.py", *(posixpath.normpath(f"../dp/{name}") for name in _kernels.COMPILED_SOURCES))
_jitcache.refresh(Path(__file__).parent, COMPILED_SOURCES)

# how the kernel reads the value: "dense" interpolates the train's full tensor of node values (the same
# multilinear function as the hat-basis train, ~64 reads instead of sum_k r_{k-1} r_k multiply-adds: at the
# packaged value's ranks ~100x fewer operations per read), "train" contracts the cores, "auto" is dense up to
# DENSE_MAX_NODES nodes (8 bytes each: 134 MB; the packaged value's 573,300 nodes take 4.6 MB)
READERS = ("auto", "dense", "train")
PARALLEL_MIN_STATES = 4  # batches this large share the states among numba's threads (the repair, the H-V diagram)

# how a compiled rollout ended (rollout.Termination): airborne at the step limit, on the ground, out of the box
FLYING, DOWN, OUT = 0, 1, 2


def compiled_policy_supported(problem: object, value: object, search: ControlSearch) -> bool:
    """Whether :class:`CompiledSLPolicy` can serve this problem and value (else the numpy path is used).

    The kernel knows the autorotation :class:`~autorot.dp.problem.Problem` (two controls, its model and cost
    forms) and values that are a :class:`~autorot.ft.FunctionTrain` or a
    :class:`~autorot.dp.transform.TransformedValue` of one; other :class:`~autorot.dp.problem.ControlProblem`
    implementations (the toys) and value callables go through :func:`~autorot.dp.semilag.sl_bellman`.
    """
    train = value.train if isinstance(value, TransformedValue) else value
    return (
        isinstance(problem, Problem)
        and isinstance(train, FunctionTrain)
        and train.grid.ndim == 6
        and isinstance(search, ControlSearch)
    )


class CompiledSLPolicy:
    """Greedy semi-Lagrangian control (DP units) of a value function at states, one compiled kernel per state.

    Parameters
    ----------
    problem : Problem
    value : FunctionTrain or TransformedValue
        The value function (a transformed train is read through its transform's inverse).
    scheme : SemiLagrangian
    search : ControlSearch
    reader : {"auto", "dense", "train"}
        How the value is read at the end of each candidate step (see :data:`READERS`): the two readers give the
        same function to round-off (tests/planning/test_fast_policy.py); "auto" is dense when the grid has at
        most :data:`DENSE_MAX_NODES` nodes. The chosen one is :attr:`reader`.

    Threads: a batch of :data:`PARALLEL_MIN_STATES` or more states shares its states among numba's threads; a
    single state (a plan's step, a feedback call) shares each search level's candidates among them when numba
    has more than one (``numba.set_num_threads``, ``NUMBA_NUM_THREADS``). Either way the results are the serial
    kernel's bit for bit (tests/planning/test_fast_policy.py).

    Examples
    --------
    >>> import numpy as np
    >>> from autorot.dp import Problem
    >>> from autorot.dp.semilag import SemiLagrangian, sl_bellman
    >>> from autorot.ft import FunctionTrain, Grid
    >>> p = Problem()
    >>> v = FunctionTrain.constant(Grid(nodes=[np.linspace(a, b, 3) for a, b in zip(p.lower, p.upper)]), 500.0)
    >>> fast = CompiledSLPolicy(p, v, SemiLagrangian())
    >>> x = 0.5 * (p.lower + p.upper)[None]
    >>> q, u, drifts = fast.bellman(x)
    >>> q_ref, u_ref, drifts_ref = sl_bellman(p, x, v.evaluate)
    >>> bool(np.allclose(q, q_ref, rtol=1e-12)), bool(np.array_equal(u, u_ref)), drifts < drifts_ref
    (True, True, True)

    (The numpy path evaluates all 99 candidates; the kernel integrates a zoom point on the previous level's
    grid once, :class:`~autorot.dp.bellman.ControlSearch`'s ``reuse``.)
    """

    def __init__(
        self,
        problem: Problem,
        value: FunctionTrain | TransformedValue,
        scheme: SemiLagrangian,
        search: ControlSearch = ControlSearch(),  # noqa: B008 (frozen)
        reader: str = "auto",
    ) -> None:
        if reader not in READERS:
            raise ValueError(f"reader = {reader!r}: expected one of {', '.join(READERS)}")
        if not compiled_policy_supported(problem, value, search):
            raise TypeError("CompiledSLPolicy needs a Problem, a 6-D FunctionTrain (or TransformedValue) and a "
                            "ControlSearch")  # fmt: skip
        if not isinstance(scheme, SemiLagrangian):
            raise TypeError(f"scheme = {scheme!r}: expected a SemiLagrangian")
        transform = value.transform if isinstance(value, TransformedValue) else None
        train = value.train if isinstance(value, TransformedValue) else value
        self.problem, self.scheme, self.search = problem, scheme, search
        self._p = np.ascontiguousarray(problem.model.vector, dtype=np.float64)
        grid = train.grid
        self._nodes = np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=float) for a in grid.nodes]))
        self._node_start = np.cumsum([0] + [len(a) for a in grid.nodes]).astype(np.int64)
        self.reader = _chosen_reader(reader, grid.size)
        self._fpar, self._ipar = _parameters(problem, scheme, search, transform, dense=self.reader == "dense")
        # the value's three arrays, read by the kernel as the flag _I_DENSE says: a train's (cores, core offsets,
        # ranks) or a dense tensor's (node values, strides, unit ranks)
        self._cores, self._core_start, self._ranks = (_dense_arrays if self.reader == "dense" else _train_arrays)(train)
        lo = np.asarray(problem.control_lower, dtype=float)
        hi = np.asarray(problem.control_upper, dtype=float)
        self._coarse = np.ascontiguousarray(search.coarse_controls(lo, hi))
        self._zoom_t = np.linspace(0.0, 1.0, search.zoom)  # the fractions of ControlSearch.zoom_controls
        self._tables = (self._p, self._fpar, self._ipar, self._nodes, self._node_start, self._cores,
                        self._core_start, self._ranks, self._coarse, self._zoom_t)  # fmt: skip
        # compile (or load from numba's cache) both kernels now, not inside a timed plan
        self.bellman(np.empty((0, 6)))
        _greedy_batch_parallel(np.empty((0, 6)), *self._tables, np.empty(0), np.empty((0, 2)),
                               np.zeros(2, dtype=np.int64))  # fmt: skip
        self.fly(0.5 * (problem.state_lower + problem.state_upper), 0.05, 0, None)

    def bellman(self, xn: FloatArray) -> tuple[FloatArray, FloatArray, int]:
        """``(values (n,), controls (n, 2), drift evaluations)`` at normalised states (n, 6), as ``sl_bellman``.

        On the ground (x1 >= 0) the value is psi and the control NaN.
        """
        x = np.ascontiguousarray(np.atleast_2d(np.asarray(xn, dtype=float)))
        if x.ndim != 2 or x.shape[1] != 6:
            raise ValueError(f"states must have shape (n, 6), got {x.shape}")
        if np.any(x[:, 5] <= 0.0):  # as the model's rhs (the kernel calls its numba core, not the checks)
            raise ValueError("rotor speed Omega must be positive")
        n = x.shape[0]
        out_v, out_u = np.empty(n), np.empty((n, 2))
        status = np.zeros(2, dtype=np.int64)
        if n >= PARALLEL_MIN_STATES:
            drifts = _greedy_batch_parallel(x, *self._tables, out_v, out_u, status)
        else:
            drifts = _greedy_batch(x, *self._tables, out_v, out_u, status, _candidates_in_parallel())
        _raise_for(status)
        return out_v, out_u, int(drifts)

    def controls(self, xn: FloatArray) -> FloatArray:
        """Greedy normalised controls (n, 2) at normalised states (n, 6)."""
        return self.bellman(xn)[1]

    def fly(self, x0: FloatArray, dt: float, steps: int, box: tuple[FloatArray, FloatArray] | None
            ) -> tuple[FloatArray, FloatArray, int, int]:  # fmt: skip
        """Greedy closed loop from the SI state ``x0`` in one kernel (``rollout``'s loop, the same bits): states
        (k + 1, 6) and SI controls (k, 2) of the k steps of ``dt`` flown, how it ended (:data:`FLYING` after
        ``steps`` steps, :data:`DOWN`, :data:`OUT` of the SI ``box``), and the drift evaluations."""
        x0 = np.array(x0, dtype=float)
        if x0.shape != (6,) or not np.all(np.isfinite(x0)) or x0[5] <= 0.0 or x0[0] >= 0.0:
            raise ValueError(f"x0 = {x0}: one finite airborne state (z < 0) with a positive rotor speed expected")
        lo, hi = (np.full(6, -np.inf), np.full(6, np.inf)) if box is None else box
        xs, us = np.empty((steps + 1, 6)), np.empty((steps, 2))
        status = np.zeros(2, dtype=np.int64)
        # fresh writable copies: a read-only box (the problem's) would be another numba signature, compiled
        # inside the first timed plan instead of at construction
        k, end, drifts = _greedy_rollout(x0, steps, float(dt), np.array(lo, dtype=float), np.array(hi, dtype=float),
                                         *self._tables, xs, us, status, _candidates_in_parallel())  # fmt: skip
        _raise_for(status)
        return xs[: k + 1], us[:k], int(end), int(drifts)


def _candidates_in_parallel() -> int:
    """1 when numba has more than one thread: a single state's search then shares each level's candidates
    among them (a batch of states shares the states instead)."""
    return int(numba.get_num_threads() > 1)


def _chosen_reader(reader: str, nodes: int) -> str:
    """``"auto"``: dense up to :data:`DENSE_MAX_NODES` grid nodes, else the train."""
    if reader == "auto":
        return "dense" if nodes <= DENSE_MAX_NODES else "train"
    if reader == "dense" and nodes > DENSE_MAX_NODES:
        raise ValueError(f"reader = 'dense': the grid has {nodes} nodes, more than DENSE_MAX_NODES = {DENSE_MAX_NODES}")
    return reader


# ----------------------------------------------------------------------------------------------------------
# compiled kernels
# ----------------------------------------------------------------------------------------------------------
@numba.njit(parallel=True, **_JIT)
def _level(x, u0s, u1s, n, q, bads, g_state, p, f, i, nodes, node_start, cores, core_start, ranks, w, par
           ):  # fmt: skip  # pragma: no cover - compiled
    """The objectives ``q[:n]`` of the candidates ``(u0s[k], u1s[k])`` of one search level; returns their status
    bits. ``par`` 1: the candidates are shared among numba's threads, each with its own scratch rows (the same
    arithmetic per candidate as serially); 0: one loop on the caller's thread with ``w``."""
    if par:
        for k in numba.prange(n):
            wk = np.empty_like(w)
            q[k], bads[k] = _objective(x, u0s[k], u1s[k], g_state, p, f, i, nodes, node_start, cores, core_start,
                                       ranks, wk)  # fmt: skip
    else:
        for k in range(n):
            q[k], bads[k] = _objective(x, u0s[k], u1s[k], g_state, p, f, i, nodes, node_start, cores, core_start,
                                       ranks, w)  # fmt: skip
    status = 0
    for k in range(n):
        status |= int(bads[k])
    return status


@numba.njit(**_JIT)
def _first_min(q, n):  # pragma: no cover - compiled
    """np.argmin over q[:n]: the first minimum, or the first NaN if there is one."""
    best = 0
    for k in range(1, n):
        if np.isnan(q[best]):
            break
        if np.isnan(q[k]) or q[k] < q[best]:
            best = k
    return best


@numba.njit(**_JIT)
def _before(a, b):  # pragma: no cover - compiled
    """Order of a stable ascending sort with NaN last (np.argsort): a strictly before b."""
    if np.isnan(a):
        return False
    return np.isnan(b) or a < b


@numba.njit(**_JIT)
def _greedy(x, p, f, i, nodes, node_start, cores, core_start, ranks, coarse, zoom_t, w, best, par
            ):  # fmt: skip  # pragma: no cover - compiled
    """Coarse grid, starts, zooms (bellman._search at one state). Returns (u0, u1, q, candidates, status).

    ``par`` 1 evaluates each level's candidates on numba's threads (:func:`_level`; the same values, and the
    minimum is then taken serially, so the result is the serial search's bit for bit)."""
    nc = coarse.shape[0]
    side = i[_I_COARSE]  # points per control dimension; nc = side^2
    nz = zoom_t.shape[0]
    zooms, starts = i[_I_ZOOMS], i[_I_STARTS]
    g_state = _state_stage(x, p, f, i)
    q0 = best[0]
    status = _level(x, coarse[:, 0], coarse[:, 1], nc, q0, best[11], g_state, p, f, i, nodes, node_start, cores,
                    core_start, ranks, w, par)  # fmt: skip
    n_start = min(starts, nc)
    bu0, bu1, bq, wd0, wd1 = best[1], best[2], best[3], best[4], best[5]
    if starts == 1:
        k = _first_min(q0, nc)
        bu0[0], bu1[0], bq[0] = coarse[k, 0], coarse[k, 1], q0[k]
    else:
        # the coarse grid's local minima (<= all 8 neighbours; ties count), best first, by a stable selection
        key = best[6]
        for a in range(side):
            for b in range(side):
                v = q0[a * side + b]
                ok = True
                for da in range(-1, 2):
                    for db in range(-1, 2):
                        aa, bb = a + da, b + db
                        if (da != 0 or db != 0) and 0 <= aa < side and 0 <= bb < side:
                            ok = ok and v <= q0[aa * side + bb]
                        elif da != 0 or db != 0:
                            ok = ok and v <= np.inf
                key[a * side + b] = v if ok else np.inf
        taken = best[7]
        for k in range(nc):
            taken[k] = 0.0
        for s in range(n_start):
            pick = -1
            for k in range(nc):
                if taken[k] == 0.0 and (pick < 0 or _before(key[k], key[pick])):
                    pick = k
            taken[pick] = 1.0
            bu0[s], bu1[s], bq[s] = coarse[pick, 0], coarse[pick, 1], q0[pick]
    lo0, lo1 = f[_ULOWER], f[_ULOWER + 1]
    hi0, hi1 = f[_UUPPER], f[_UUPPER + 1]
    for s in range(n_start):
        wd0[s] = (hi0 - lo0) / (side - 1)
        wd1[s] = (hi1 - lo1) / (side - 1)
    qz, zu0, zu1 = best[8], best[9], best[10]
    # the candidates a zoom level integrates (not on its previous level's grid: ControlSearch.reuse), their
    # objectives, and each candidate's point on the previous level (-1: none); per start, the previous level's
    # objectives and its window (a0, c0, a1, c1, points a side)
    cu0, cu1, qc, src = best[12], best[13], best[14], best[15]
    kz = nz * nz
    qprev = np.empty((n_start, max(nc, kz)))
    pwin = np.empty((n_start, 5))
    for s in range(n_start):
        qprev[s, :nc] = q0[:nc]
        pwin[s, 0], pwin[s, 1], pwin[s, 2], pwin[s, 3], pwin[s, 4] = lo0, hi0, lo1, hi1, side
    made = nc
    for _zoom_level in range(zooms):
        for s in range(n_start):
            a0 = np.maximum(bu0[s] - wd0[s], lo0)
            c0 = np.minimum(bu0[s] + wd0[s], hi0)
            a1 = np.maximum(bu1[s] - wd1[s], lo1)
            c1 = np.minimum(bu1[s] + wd1[s], hi1)
            pn = int(pwin[s, 4])
            new = 0
            for a in range(nz):
                for b in range(nz):
                    kk = a * nz + b
                    zu0[kk] = a0 + (c0 - a0) * zoom_t[a]
                    zu1[kk] = a1 + (c1 - a1) * zoom_t[b]
                    src[kk] = -1.0
                    if i[_I_REUSE]:
                        src[kk] = coincident_candidate(zu0[kk], zu1[kk], pwin[s, 0], pwin[s, 1], pwin[s, 2],
                                                       pwin[s, 3], pn)  # fmt: skip
                    if src[kk] < 0.0:
                        cu0[new], cu1[new] = zu0[kk], zu1[kk]
                        new += 1
            status |= _level(x, cu0, cu1, new, qc, best[11], g_state, p, f, i, nodes, node_start, cores,
                             core_start, ranks, w, par)  # fmt: skip
            made += new
            j = 0
            for kk in range(kz):
                if src[kk] >= 0.0:
                    qz[kk] = qprev[s, int(src[kk])]
                else:
                    qz[kk] = qc[j]
                    j += 1
            for kk in range(kz):
                qprev[s, kk] = qz[kk]
            pwin[s, 0], pwin[s, 1], pwin[s, 2], pwin[s, 3], pwin[s, 4] = a0, c0, a1, c1, nz
            k = _first_min(qz, nz * nz)
            if qz[k] < bq[s]:  # the start is the centre of its window: this only decides exact ties
                bu0[s] = a0 + (c0 - a0) * zoom_t[k // nz]
                bu1[s] = a1 + (c1 - a1) * zoom_t[k % nz]
                bq[s] = qz[k]
            wd0[s] = (c0 - a0) / (nz - 1)
            wd1[s] = (c1 - a1) / (nz - 1)
    k = _first_min(bq, n_start)
    return bu0[k], bu1[k], bq[k], made, status


@numba.njit(**_JIT)
def _scratch(ranks, coarse, zoom_t, i):  # pragma: no cover - compiled
    """The per-state work arrays of :func:`_greedy` (the objective's rows and the search's candidates)."""
    rmax = 1
    for k in range(ranks.shape[0]):
        rmax = max(rmax, ranks[k])
    width = max(coarse.shape[0], zoom_t.shape[0] * zoom_t.shape[0], i[_I_STARTS])
    return np.empty((6, max(rmax, 6))), np.empty((16, width))


@numba.njit(**_JIT)
def _greedy_row(r, xs, p, f, i, nodes, node_start, cores, core_start, ranks, coarse, zoom_t, w, best, out_v,
                out_u, par):  # fmt: skip  # pragma: no cover - compiled
    """State r of a batch into ``out_v[r]``, ``out_u[r]`` (psi and NaN controls on the ground). Returns
    (candidates searched, status bits)."""
    x = xs[r]
    if x[0] >= 0.0:  # Problem.absorbing: the ground
        out_v[r] = _terminal(x, f, i[_I_EXCEEDANCE])
        out_u[r, 0], out_u[r, 1] = np.nan, np.nan
        return 0, 0
    u0, u1, q, k, bad = _greedy(x, p, f, i, nodes, node_start, cores, core_start, ranks, coarse, zoom_t, w, best,
                                par)  # fmt: skip
    out_v[r], out_u[r, 0], out_u[r, 1] = q, u0, u1
    return k, bad


@numba.njit(**_JIT)
def _batch_result(cand, bad_of, status, i):  # pragma: no cover - compiled
    """The status bits and bad-state count into ``status``; returns the drift evaluations of the batch."""
    bad_states = 0
    for r in range(bad_of.shape[0]):
        if bad_of[r]:
            status[0] |= bad_of[r]
            bad_states += 1
    status[1] = bad_states
    return cand.sum() * (2 if i[_I_HEUN] else 1)


@numba.njit(**_JIT)
def _greedy_batch(xs, p, f, i, nodes, node_start, cores, core_start, ranks, coarse, zoom_t, out_v, out_u,
                  status, par):  # fmt: skip  # pragma: no cover - compiled
    """``sl_bellman`` at states xs (n, 6): psi and NaN controls on the ground. Returns the drift evaluations.

    ``par`` 1: each state's candidates are evaluated on numba's threads (:func:`_level`)."""
    n = xs.shape[0]
    cand = np.zeros(n, dtype=np.int64)
    bad_of = np.zeros(n, dtype=np.int64)
    w, best = _scratch(ranks, coarse, zoom_t, i)
    for r in range(n):
        cand[r], bad_of[r] = _greedy_row(r, xs, p, f, i, nodes, node_start, cores, core_start, ranks, coarse, zoom_t,
                                         w, best, out_v, out_u, par)  # fmt: skip
    return _batch_result(cand, bad_of, status, i)


@numba.njit(parallel=True, **_JIT)
def _greedy_batch_parallel(xs, p, f, i, nodes, node_start, cores, core_start, ranks, coarse, zoom_t, out_v, out_u,
                           status):  # fmt: skip  # pragma: no cover - compiled
    """:func:`_greedy_batch` with the states shared among numba's threads (each state's search is the same
    serial code, with its own work arrays, so the results are the serial kernel's bit for bit)."""
    n = xs.shape[0]
    cand = np.zeros(n, dtype=np.int64)
    bad_of = np.zeros(n, dtype=np.int64)
    for r in numba.prange(n):
        w, best = _scratch(ranks, coarse, zoom_t, i)
        cand[r], bad_of[r] = _greedy_row(r, xs, p, f, i, nodes, node_start, cores, core_start, ranks, coarse, zoom_t,
                                         w, best, out_v, out_u, 0)  # fmt: skip
    return _batch_result(cand, bad_of, status, i)


@numba.njit(**_JIT)
def _greedy_rollout(x0, steps, dt, box_lo, box_hi, p, f, i, nodes, node_start, cores, core_start, ranks, coarse,
                    zoom_t, xs, us, status, par):  # fmt: skip  # pragma: no cover - compiled
    """``rollout`` under the greedy control, in SI units: at each step the greedy control of the normalised
    state (eq 18, as ``Problem.normalize``, clamped into the value's box) is held over one classical RK4 step
    (the model's ``rk4_into``), until the ground (z >= 0), a state outside ``box_lo``/``box_hi`` (SI), a failed
    inflow solve, or ``steps`` steps; ``par`` as in :func:`_greedy`. Fills ``xs`` (steps + 1, 6) and ``us``
    (steps, 2); returns (steps flown, FLYING / DOWN / OUT, drift evaluations of the searches)."""
    s, cs = f[_XSCALE : _XSCALE + 6], f[_USCALE : _USCALE + 2]
    w, best = _scratch(ranks, coarse, zoom_t, i)
    work = np.empty((5, 6))
    xn = np.empty(6)
    xs[0] = x0
    drifts = 0
    per = 2 if i[_I_HEUN] else 1
    for k in range(steps):
        for j in range(6):  # the policy is asked at the nearest state of the value's box (ValuePolicy.normalized)
            xn[j] = min(max(xs[k, j] * s[j], f[_LOWER + j]), f[_UPPER + j])
        u0, u1, _, cand, bad = _greedy(xn, p, f, i, nodes, node_start, cores, core_start, ranks, coarse, zoom_t, w,
                                       best, par)  # fmt: skip
        drifts += cand * per
        status[0] |= bad
        us[k, 0], us[k, 1] = u0 / cs[0], u1 / cs[1]
        rk = rk4_into(xs[k], us[k, 0], us[k, 1], dt, p, xs[k + 1], work)
        status[0] |= (_BAD_INFLOW if rk & 1 else 0) | (_BAD_ROTOR if rk & 2 else 0)
        if status[0] != 0:
            return k + 1, FLYING, drifts
        if xs[k + 1, 0] >= 0.0:
            return k + 1, DOWN, drifts
        for j in range(6):
            if xs[k + 1, j] < box_lo[j] or xs[k + 1, j] > box_hi[j]:
                return k + 1, OUT, drifts
    return steps, FLYING, drifts

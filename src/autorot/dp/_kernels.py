"""The compiled pieces of the semi-Lagrangian scheme at one state: drift, step, costs, value reads.

One definition, used by the planner's greedy search (:mod:`autorot.planning._fast_policy`) and by the full-grid
engine (:mod:`autorot.dp._engine`): the numpy reference is :func:`autorot.dp.semilag.sl_step` and
:func:`~autorot.dp.semilag.sl_q_values`; the tests check both kernels against it
(tests/planning/test_fast_policy.py, tests/dp/test_engine.py).

Nothing is typed twice: the dynamics are the model's ``derivative_into`` (a numba function of
:mod:`autorot.model.longitudinal` with ``ModelParams.vector``), the costs the ``register_jitable`` forms of
:mod:`autorot.dp.problem` that the Problem methods also call. What is written here is the glue the numpy path
spells with array operations: the normalisation of eq 18, the step and crossing of ``sl_step``, the multilinear
read of a function train (``FunctionTrain.evaluate``: clamp to the box, cell by binary search on the non-uniform
nodes, blend the two core slices, multiply; or the same function read from the train's full tensor of node
values) and the transform's inverse.

numba re-validates its cache against this file only, so the importing packages hash this file and the modules
whose functions it inlines (:data:`COMPILED_SOURCES`).
"""

from __future__ import annotations

from pathlib import Path

import numba
import numpy as np
from numpy.typing import NDArray

from .. import _jitcache
from ..ft import FunctionTrain
from ..model import COMPILED_SOURCES as _MODEL_SOURCES
from ..model.longitudinal import control_scale, derivative_from_into, derivative_into, state_scale
from .bellman import ControlSearch
from .mca import exit_faces
from .problem import (
    Problem,
    exceedance_form,
    face_penalty_form,
    safe_landing_form,
    stage_cost_form,
    terminal_weight_form,
    wheel_depth_penalty_form,
)
from .semilag import CONTINUE, FACE, GROUND, SemiLagrangian, absorbing_face

FloatArray = NDArray[np.float64]

# the compiled code of this module and of the engine inlines these (relative to this package)
COMPILED_SOURCES = (
    "_kernels.py",
    "_engine.py",
    "bellman.py",
    "problem.py",
    "semilag.py",
    *(f"../model/{name}" for name in _MODEL_SOURCES),
)
_jitcache.refresh(Path(__file__).parent, COMPILED_SOURCES)

# layout of the float parameter vector (problem, scheme, transform): offsets of named blocks
_LOWER, _UPPER, _ULOWER, _UUPPER, _XSCALE, _USCALE = 0, 6, 12, 14, 16, 22
_STAGE_W, _TERM_W, _LIMITS, _AIM = 24, 32, 37, 41
_GLIDE, _GROUND_TOL, _UNSAFE, _FACE_COST, _FACE_LAYER, _BETA, _EXIT_SURCHARGE = 45, 46, 47, 48, 49, 50, 55
_DT, _DT_MIN, _GROUND_STEPS, _VALUE_SCALE = 51, 52, 53, 54
_BEYOND = 56  # Problem.beyond_limit_slope
_WHEEL_DEPTH_COST = 57  # Problem.wheel_depth_cost
_N_FLOAT = 58
# layout of the integer parameter vector
_I_EXCEEDANCE, _I_FACES, _I_HEUN, _I_LOG, _I_COARSE, _I_ZOOMS, _I_STARTS = 0, 1, 2, 3, 4, 5, 6
_I_FACE_DIM, _I_FACE_SIDE = 7, 8  # the absorbing face (semilag.absorbing_face); side 0: none
_I_EXITS = 9  # 12 flags, 2 k + (0: upper, 1: lower face of dimension k): the exits (mca.exit_faces)
_I_DENSE = 21  # 1: the value's arrays are a dense tensor of node values (see CompiledSLPolicy), 0: a train
_I_COLD_INFLOW = 22  # 1: every drift solves the thrust balance cold (the reference path), 0: warm-started
_I_REUSE = 23  # ControlSearch.reuse: a zoom candidate on the previous level's grid takes that point's objective
_N_INT = 24
_FACES_CODE = {"absorbing": 0, "clamped": 1, "soft": 2}

# how many node values a dense read may take (8 bytes each: 134 MB)
DENSE_MAX_NODES = 2**24

# status bits returned by the kernel (the numpy path raises at the same conditions)
_BAD_INFLOW, _BAD_POINT, _BAD_ROTOR = 1, 2, 4

_JIT = {"cache": True, "error_model": "numpy"}  # IEEE division (inf, nan) as in the numpy path



def _train_arrays(train: FunctionTrain) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64]]:
    """(cores, core offsets, ranks): the cores with the node axis first, (N_k, r_{k-1}, r_k), concatenated."""
    flat = [np.ascontiguousarray(np.moveaxis(np.asarray(c, dtype=float), 1, 0)).reshape(-1) for c in train.cores]
    offsets = np.cumsum([0] + [f.size for f in flat]).astype(np.int64)
    ranks = np.array([1] + [c.shape[2] for c in train.cores], dtype=np.int64)
    return np.ascontiguousarray(np.concatenate(flat)), offsets, ranks


def _dense_arrays(train: FunctionTrain) -> tuple[FloatArray, NDArray[np.int64], NDArray[np.int64]]:
    """(node values in C order, strides in elements, unit ranks): the train's full tensor, read multilinearly."""
    full = np.ascontiguousarray(train.to_full(max_elements=DENSE_MAX_NODES), dtype=float)
    strides = np.array([s // full.itemsize for s in full.strides], dtype=np.int64)
    return full.reshape(-1), strides, np.ones(train.ndim + 1, dtype=np.int64)


def _parameters(problem: Problem, scheme: SemiLagrangian, search: ControlSearch, transform, *, dense: bool
                ) -> tuple:  # fmt: skip
    f = np.full(_N_FLOAT, np.nan)
    f[_LOWER : _LOWER + 6] = problem.lower
    f[_UPPER : _UPPER + 6] = problem.upper
    f[_ULOWER : _ULOWER + 2] = problem.control_lower
    f[_UUPPER : _UUPPER + 2] = problem.control_upper
    f[_XSCALE : _XSCALE + 6] = state_scale(problem.model)
    f[_USCALE : _USCALE + 2] = control_scale(problem.model)
    f[_STAGE_W : _STAGE_W + 8] = problem.stage_weights
    f[_TERM_W : _TERM_W + 5] = problem.terminal_weights
    f[_LIMITS : _LIMITS + 4] = problem._landing_limits_normalized
    f[_AIM : _AIM + 4] = problem._landing_aim_normalized
    f[_GLIDE] = problem.x2_glide
    f[_GROUND_TOL] = problem.ground_tolerance_normalized
    f[_UNSAFE] = problem.unsafe_landing_cost
    f[_BEYOND] = problem.beyond_limit_slope
    f[_WHEEL_DEPTH_COST] = problem.wheel_depth_cost
    f[_FACE_COST] = problem.face_cost
    f[_FACE_LAYER] = problem.face_layer
    f[_BETA] = problem.discount
    f[_EXIT_SURCHARGE] = problem.exit_surcharge
    f[_DT], f[_DT_MIN], f[_GROUND_STEPS] = scheme.dt, scheme.dt_min, scheme.ground_steps
    log = transform is not None and transform.kind == "log"
    if transform is not None and transform.kind not in ("identity", "log"):
        raise ValueError(f"transform kind {transform.kind!r}: the compiled policy knows 'identity' and 'log'")
    f[_VALUE_SCALE] = transform.scale if log else 1.0
    assert not np.any(np.isnan(f)), "a slot of the parameter layout is not filled"
    i = np.zeros(_N_INT, dtype=np.int64)
    i[_I_EXCEEDANCE] = problem.landing_penalty == "exceedance"
    i[_I_FACES] = _FACES_CODE[problem.faces]
    i[_I_HEUN] = scheme.integrator == "heun"
    i[_I_LOG] = log
    i[_I_COARSE] = search.coarse
    i[_I_ZOOMS] = search.zooms
    i[_I_STARTS] = search.starts
    i[_I_REUSE] = search.reuse
    face = absorbing_face(problem)
    if face is not None:
        i[_I_FACE_DIM], i[_I_FACE_SIDE] = face
    for dim, side in exit_faces(problem):
        i[_I_EXITS + 2 * dim + (0 if side > 0 else 1)] = 1
    i[_I_DENSE] = dense
    return f, i


def _raise_for(status: NDArray[np.int64]) -> None:
    if status[0] & _BAD_ROTOR:
        raise ValueError("rotor speed Omega must be positive")
    if status[0] & _BAD_INFLOW:
        raise FloatingPointError(f"inflow solve failed to converge for {status[1]} state(s)")
    if status[0] & _BAD_POINT:
        raise ValueError("points must be finite (NaN or inf cannot be located on the grid)")



# ----------------------------------------------------------------------------------------------------------
# compiled kernels
# ----------------------------------------------------------------------------------------------------------
@numba.njit(**_JIT)
def _drift(xn, u0, u1, p, f, out, tau_start, f_start, cold):  # pragma: no cover - compiled
    """``Problem.drift``: eq 8 in eq 18 units (x / s -> rhs -> * s), the thrust balance warm-started from
    (``tau_start``, ``f_start``) (``derivative_from_into``; NaN: none) or, with ``cold``, solved cold
    (``derivative_into``, the reference). Returns (True if the inflow solve failed, tau, f_momentum)."""
    s = f[_XSCALE : _XSCALE + 6]
    for k in range(6):
        out[k] = xn[k] / s[k]  # the SI state, in place: the derivative reads it all before it writes
    c0, c1 = u0 / f[_USCALE], u1 / f[_USCALE + 1]
    if cold:
        bad, tau, f_mom = derivative_into(out, c0, c1, p, out), np.nan, -1.0
    else:
        bad, tau, f_mom = derivative_from_into(out, c0, c1, p, out, tau_start, f_start)
    for k in range(6):
        out[k] *= s[k]
    return bad, tau, f_mom


@numba.njit(**_JIT)
def _terminal(x, f, exceedance):  # pragma: no cover - compiled
    """``Problem.terminal_cost`` at one normalised state."""
    if exceedance:
        return f[_UNSAFE] * exceedance_form(x, f[_AIM : _AIM + 4], f[_LIMITS : _LIMITS + 4], f[_BEYOND])
    if safe_landing_form(x, f[_LIMITS : _LIMITS + 4], f[_GROUND_TOL]):
        return 0.0
    return terminal_weight_form(x, f[_TERM_W : _TERM_W + 5], f[_GLIDE]) + f[_UNSAFE]


@numba.njit(**_JIT)
def _cell(xk, nodes, a0, n):  # pragma: no cover - compiled
    """Cell j and fraction t in [0, 1] of coordinate ``xk`` on the n nodes at ``nodes[a0:]`` (clamped to them)."""
    xk = np.minimum(np.maximum(xk, nodes[a0]), nodes[a0 + n - 1])  # Grid.clamp
    lo, hi = 0, n  # searchsorted(side="right"): the first node > xk
    while lo < hi:
        mid = (lo + hi) // 2
        if nodes[a0 + mid] <= xk:
            lo = mid + 1
        else:
            hi = mid
    j = min(max(lo - 1, 0), n - 2)
    t = (xk - nodes[a0 + j]) / (nodes[a0 + j + 1] - nodes[a0 + j])
    return j, np.minimum(np.maximum(t, 0.0), 1.0)


@numba.njit(**_JIT)
def _train_value(pt, nodes, node_start, cores, core_start, ranks, q, qn):  # pragma: no cover - compiled
    """``FunctionTrain.evaluate`` at one point: locate the cells (:func:`_cell`), blend slices, multiply."""
    d = node_start.shape[0] - 1
    q[0] = 1.0
    for k in range(d):
        j, t = _cell(pt[k], nodes, node_start[k], node_start[k + 1] - node_start[k])
        r0, r1 = ranks[k], ranks[k + 1]
        c0 = core_start[k] + j * r0 * r1  # slice j; slice j + 1 follows at + r0 r1
        for b in range(r1):
            acc = 0.0
            for a in range(r0):
                g = (1.0 - t) * cores[c0 + a * r1 + b] + t * cores[c0 + r0 * r1 + a * r1 + b]
                acc += q[a] * g
            qn[b] = acc
        for b in range(r1):
            q[b] = qn[b]
    return q[0]


@numba.njit(**_JIT)
def _locate(pt, nodes, node_start, strides, frac):  # pragma: no cover - compiled
    """The cell of a point in a dense table: its first corner's offset, and the fractions into ``frac`` (d,)."""
    base = 0
    for k in range(node_start.shape[0] - 1):
        j, t = _cell(pt[k], nodes, node_start[k], node_start[k + 1] - node_start[k])
        base += j * strides[k]
        frac[k] = t
    return base


@numba.njit(**_JIT)
def _dense_value(pt, nodes, node_start, values, strides, frac):  # pragma: no cover - compiled
    """Multilinear interpolation of node values at one point: the same function as the train's hat-basis read.

    The cell of each coordinate (:func:`_locate`, with :func:`_cell` as :func:`_train_value`); then the 2^d
    corners of the cell, weighted by the products of (1 - t_k) and t_k. ``frac`` is scratch of length d.
    """
    return _stencil_value(_locate(pt, nodes, node_start, strides, frac), frac, values, strides)


@numba.njit(**_JIT)
def _step(x, u0, u1, p, f, i, w):  # pragma: no cover - compiled
    """``sl_step`` for one state and control: the end of the step into ``w[3, :6]``; returns (event, duration,
    status bits). ``w`` is scratch (rows: b0, b1, predictor, end). Heun's predictor stage warm-starts its thrust
    balance from the first stage's solution at the same control (``_drift``)."""
    b0, b1, pred, xe = w[0, :6], w[1, :6], w[2, :6], w[3, :6]
    cold = i[_I_COLD_INFLOW] != 0
    failed, tau, f_mom = _drift(x, u0, u1, p, f, b0, np.nan, -1.0, cold)
    bad = _BAD_INFLOW if failed else 0
    lower, upper = f[_LOWER : _LOWER + 6], f[_UPPER : _UPPER + 6]
    dim, side = i[_I_FACE_DIM], i[_I_FACE_SIDE]
    # semilag._step_length: shorter steps near the absorbing face (the ground)
    if side == 0:
        dt = f[_DT]
    else:
        wall = upper[dim] if side > 0 else lower[dim]
        approach = np.maximum(side * b0[dim], 1e-12)
        to_face = side * (wall - x[dim]) / approach
        dt = np.minimum(np.maximum(to_face / f[_GROUND_STEPS], f[_DT_MIN]), f[_DT])
    if i[_I_HEUN]:
        for k in range(6):
            pred[k] = np.minimum(np.maximum(x[k] + dt * b0[k], lower[k]), upper[k])
        if _drift(pred, u0, u1, p, f, b1, tau, f_mom, cold)[0]:
            bad |= _BAD_INFLOW
        for k in range(6):
            xe[k] = x[k] + 0.5 * dt * (b0[k] + b1[k])
    else:
        for k in range(6):
            xe[k] = x[k] + dt * b0[k]
    # semilag.sl_step: the fraction of the step at which each coordinate leaves the box (0: on a face moving out)
    ground, others = np.inf, np.inf
    for k in range(6):
        delta = xe[k] - x[k]
        f_hi = np.maximum((upper[k] - x[k]) / delta if xe[k] > upper[k] else np.inf, 0.0)
        f_lo = np.maximum((lower[k] - x[k]) / delta if xe[k] < lower[k] else np.inf, 0.0)
        if side != 0 and k == dim:  # the absorbing face is not an exit
            if side > 0:
                ground, f_hi = f_hi, np.inf
            else:
                ground, f_lo = f_lo, np.inf
        if i[_I_EXITS + 2 * k]:  # the other faces clamp (the projection below)
            others = np.minimum(others, f_hi)
        if i[_I_EXITS + 2 * k + 1]:
            others = np.minimum(others, f_lo)
    first = np.minimum(ground, others)
    if not np.isfinite(first):
        event, s = CONTINUE, 1.0
    elif ground <= others:
        event, s = GROUND, first
    else:
        event, s = FACE, first
    for k in range(6):
        e = x[k] + s * (xe[k] - x[k])
        if event == GROUND and k == dim:  # exactly on the absorbing face
            e = upper[dim] if side > 0 else lower[dim]
        xe[k] = np.minimum(np.maximum(e, lower[k]), upper[k])
    if event == CONTINUE:
        for k in range(6):
            if not np.isfinite(xe[k]):
                bad |= _BAD_POINT
    return event, s * dt, bad


@numba.njit(**_JIT)
def _end_cost(event, xe, f, i):  # pragma: no cover - compiled
    """What a step that ends on the ground (psi) or on an exit face (``Problem.exit_cost``) costs there."""
    if event == GROUND:
        return _terminal(xe, f, i[_I_EXCEEDANCE])
    return _terminal(xe, f, i[_I_EXCEEDANCE]) + f[_EXIT_SURCHARGE]


@numba.njit(**_JIT)
def _stage(x, u0, u1, g_state, f):  # pragma: no cover - compiled
    """The stage cost rate g(x, u); ``g_state`` is its state-only part (:func:`_state_stage`)."""
    return stage_cost_form(x, (u0, u1), f[_STAGE_W : _STAGE_W + 8]) + g_state


@numba.njit(**_JIT)
def _state_stage(x, p, f, i):  # pragma: no cover - compiled
    """The state-only part of the stage cost rate: the soft faces' penalty and the wheel's depth (else 0)."""
    g = 0.0
    if i[_I_FACES] == 2:
        g = face_penalty_form(x, f[_LOWER : _LOWER + 6], f[_UPPER : _UPPER + 6], f[_FACE_LAYER], f[_FACE_COST])
    if f[_WHEEL_DEPTH_COST] > 0.0:
        g = g + wheel_depth_penalty_form(x, f[_XSCALE : _XSCALE + 6], p, f[_WHEEL_DEPTH_COST])
    return g


@numba.njit(**_JIT)
def _inverse(after, f, i):  # pragma: no cover - compiled
    """``ValueTransform.inverse`` of a stored value."""
    if i[_I_LOG]:
        return f[_VALUE_SCALE] * np.expm1(after)
    return after


@numba.njit(**_JIT)
def _objective(x, u0, u1, g_state, p, f, i, nodes, node_start, cores, core_start, ranks, w):  # pragma: no cover
    """``sl_q_values`` for one state and control: step, first crossing, what follows, discounted sum.

    ``g_state`` is the state-only part of the stage cost (the soft faces' penalty, else 0). ``w`` is scratch
    (rows: b0, b1, predictor, end, train buffers). Returns (objective, status bits).
    """
    event, duration, bad = _step(x, u0, u1, p, f, i, w)
    xe, q, qn = w[3, :6], w[4], w[5]
    if event == CONTINUE:
        if bad & _BAD_POINT:
            after = np.nan
        else:
            if i[_I_DENSE]:
                after = _dense_value(xe, nodes, node_start, cores, core_start, qn)
            else:
                after = _train_value(xe, nodes, node_start, cores, core_start, ranks, q, qn)
            after = _inverse(after, f, i)
    else:
        after = _end_cost(event, xe, f, i)
    g = _stage(x, u0, u1, g_state, f)
    return g * duration + np.exp(-f[_BETA] * duration) * after, bad


@numba.njit(**_JIT)
def _stencil(x, u0, u1, g_state, p, f, i, nodes, node_start, strides, w, frac):  # pragma: no cover - compiled
    """The value-independent part of :func:`_objective` on a dense grid: ``(a, decay, base, status bits)`` with
    the objective ``a + decay * inverse(sum_corners weight * values[base + offset])``, the cell's fractions in
    ``frac`` (6,); base -1 (and decay 0) when the step ends on the ground or a face, whose cost is in ``a``.
    The same arithmetic as :func:`_objective` with the dense reader: the same bits."""
    event, duration, bad = _step(x, u0, u1, p, f, i, w)
    xe = w[3, :6]
    g = _stage(x, u0, u1, g_state, f)
    decay = np.exp(-f[_BETA] * duration)
    if event != CONTINUE:
        return g * duration + decay * _end_cost(event, xe, f, i), 0.0, -1, bad
    if bad & _BAD_POINT:
        return np.nan, 0.0, -1, bad
    return g * duration, decay, _locate(xe, nodes, node_start, strides, frac), bad


@numba.njit(**_JIT)
def _stencil_value(base, frac, values, strides):  # pragma: no cover - compiled
    """The corner sum of :func:`_dense_value` for a cell already located (``base``, ``frac``; d = len(strides))."""
    d = strides.shape[0]
    acc = 0.0
    for corner in range(1 << d):
        weight, offset = 1.0, base
        for k in range(d):
            if (corner >> k) & 1:
                weight *= frac[k]
                offset += strides[k]
            else:
                weight *= 1.0 - frac[k]
        if weight != 0.0:
            acc += weight * values[offset]
    return acc

"""Tensor-train linear algebra on lists of cores of shape (r_{k-1}, N_k, r_k); no grid, no validation.

These are the kernels behind :class:`~autorot.ft.FunctionTrain`. Cores are C-ordered: the matrix unfolding
``core.reshape(r1 * n, r2)`` has row ``a * n + j``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Cores = list[FloatArray]

# Batch size for element evaluation: keeps the gathered (B, r, r) slices near 2**13 * 15**2 * 8 B = 15 MB.
EVAL_CHUNK = 8192


def truncation_rank(s: FloatArray, delta: float, r_max: int) -> int:
    """Smallest rank ``k >= 1`` whose discarded singular values ``s[k:]`` have 2-norm ``<= delta``, capped."""
    tail = np.sqrt(np.cumsum(s[::-1] ** 2)[::-1])  # tail[k] = ||s[k:]||
    keep = int(np.count_nonzero(tail > delta))
    return max(1, min(keep, int(r_max)))


def left_orthogonalize(cores: Sequence[FloatArray]) -> Cores:
    """Cores 0..d-2 made left-orthonormal by QR sweeps; the last core carries the whole norm."""
    out = [np.array(c, dtype=np.float64) for c in cores]
    for k in range(len(out) - 1):
        r1, n, r2 = out[k].shape
        q, r = np.linalg.qr(out[k].reshape(r1 * n, r2))
        out[k] = q.reshape(r1, n, q.shape[1])
        out[k + 1] = np.tensordot(r, out[k + 1], axes=(1, 0))
    return out


def right_orthogonalize(cores: Sequence[FloatArray]) -> Cores:
    """Cores 1..d-1 made right-orthonormal by QR sweeps; the first core carries the whole norm."""
    out = [np.array(c, dtype=np.float64) for c in cores]
    for k in range(len(out) - 1, 0, -1):
        r1, n, r2 = out[k].shape
        q, r = np.linalg.qr(out[k].reshape(r1, n * r2).T)
        out[k] = q.T.reshape(q.shape[1], n, r2)
        out[k - 1] = np.tensordot(out[k - 1], r.T, axes=(2, 0))
    return out


def frobenius_norm(cores: Sequence[FloatArray]) -> float:
    """Frobenius norm via orthogonalization: absolute accuracy ~ eps * norm, even for a near-zero difference.

    The Gram-contraction alternative sqrt(<A, A>) loses half the digits when A is a difference of
    nearly equal trains, which is exactly what convergence checks compute.
    """
    return float(np.linalg.norm(left_orthogonalize(cores)[-1]))


def inner(a: Sequence[FloatArray], b: Sequence[FloatArray]) -> float:
    """Sum over all grid nodes of ``a * b`` by left-to-right contraction, O(d N r^3)."""
    w = np.ones((1, 1))
    for ga, gb in zip(a, b, strict=True):
        t = np.tensordot(w, ga, axes=(0, 0))  # (rb, n, ra')
        w = np.tensordot(t, gb, axes=((0, 1), (0, 1)))  # (ra', rb')
    return float(w[0, 0])


def round_cores(cores: Sequence[FloatArray], tol: float, r_max: int) -> Cores:
    """TT-SVD rounding (Oseledets 2011, Alg. 2): relative Frobenius error <= tol unless r_max binds.

    Right-orthogonalize, then truncate each left unfolding by SVD with the error budget split evenly
    over the d - 1 interfaces (``delta = tol / sqrt(d - 1) * ||A||``).
    """
    d = len(cores)
    out = right_orthogonalize(cores)
    if d == 1:
        return out
    delta = tol / math.sqrt(d - 1) * float(np.linalg.norm(out[0]))
    for k in range(d - 1):
        r1, n, r2 = out[k].shape
        u, s, vt = np.linalg.svd(out[k].reshape(r1 * n, r2), full_matrices=False)
        rank = truncation_rank(s, delta, r_max)
        out[k] = u[:, :rank].reshape(r1, n, rank)
        out[k + 1] = np.tensordot(s[:rank, None] * vt[:rank], out[k + 1], axes=(1, 0))
    return out


def tt_svd(full: FloatArray, tol: float, r_max: int) -> Cores:
    """TT-SVD of a full tensor (Oseledets 2011, Alg. 1) with relative Frobenius error <= tol."""
    shape = full.shape
    d = len(shape)
    if d == 1:
        return [full.reshape(1, shape[0], 1).astype(np.float64)]
    delta = tol / math.sqrt(d - 1) * float(np.linalg.norm(full))
    cores: Cores = []
    rest = np.asarray(full, dtype=np.float64).reshape(1, -1)
    r1 = 1
    for k in range(d - 1):
        mat = rest.reshape(r1 * shape[k], -1)
        u, s, vt = np.linalg.svd(mat, full_matrices=False)
        rank = truncation_rank(s, delta, r_max)
        cores.append(u[:, :rank].reshape(r1, shape[k], rank))
        rest = s[:rank, None] * vt[:rank]
        r1 = rank
    cores.append(rest.reshape(r1, shape[-1], 1))
    return cores


def full_tensor(cores: Sequence[FloatArray]) -> FloatArray:
    """All grid values, shape (N_1, ..., N_d), by sequential matrix products."""
    shape = tuple(c.shape[1] for c in cores)
    acc = cores[0].reshape(shape[0], -1)
    for c in cores[1:]:
        r1, n, r2 = c.shape
        acc = (acc @ c.reshape(r1, n * r2)).reshape(-1, r2)
    return acc.reshape(shape)


def add(a: Sequence[FloatArray], b: Sequence[FloatArray]) -> Cores:
    """Cores of a + b: first cores side by side, last ones stacked, block-diagonal in between."""
    d = len(a)
    if d == 1:
        return [a[0] + b[0]]
    out: Cores = [np.concatenate([a[0], b[0]], axis=2)]
    for k in range(1, d - 1):
        ra1, n, ra2 = a[k].shape
        rb1, _, rb2 = b[k].shape
        c = np.zeros((ra1 + rb1, n, ra2 + rb2))
        c[:ra1, :, :ra2] = a[k]
        c[ra1:, :, ra2:] = b[k]
        out.append(c)
    out.append(np.concatenate([a[-1], b[-1]], axis=0))
    return out


def node_transform(cores: Sequence[FloatArray], mats: Sequence[FloatArray]) -> Cores:
    """Apply a matrix along each core's node axis: ``out[k][a, i, b] = sum_j mats[k][i, j] c[a, j, b]``."""
    return [np.einsum("ij,ajb->aib", m, c) for m, c in zip(mats, cores, strict=True)]


def _transposed(cores: Sequence[FloatArray]) -> list[FloatArray]:
    # node axis first, so a fancy index gathers contiguous (B, r1, r2) blocks
    return [np.ascontiguousarray(np.moveaxis(c, 1, 0)) for c in cores]


def values_at_indices(cores: Sequence[FloatArray], idx: NDArray[np.int64]) -> FloatArray:
    """Values at multi-indices ``idx`` (B, d): a batched product of the selected core slices."""
    ct = _transposed(cores)
    out = np.empty(idx.shape[0])
    for s in range(0, idx.shape[0], EVAL_CHUNK):
        rows = idx[s : s + EVAL_CHUNK]
        q = ct[0][rows[:, 0], 0, :]  # (b, r1)
        for k in range(1, len(ct)):
            q = np.matmul(q[:, None, :], ct[k][rows[:, k]])[:, 0, :]
        out[s : s + EVAL_CHUNK] = q[:, 0]
    return out


def values_at_cells(cores: Sequence[FloatArray], cell: NDArray[np.int64], t: FloatArray) -> FloatArray:
    """Multilinear interpolation: per dimension, blend the two core slices of the cell, then multiply.

    Cost is 2 d gathers per point instead of the 2**d corner values of the stencil.
    """
    ct = _transposed(cores)
    out = np.empty(cell.shape[0])
    for s in range(0, cell.shape[0], EVAL_CHUNK):
        j = cell[s : s + EVAL_CHUNK]
        w = t[s : s + EVAL_CHUNK]
        q = None
        for k in range(len(ct)):
            wk = w[:, k, None, None]
            g = (1.0 - wk) * ct[k][j[:, k]] + wk * ct[k][j[:, k] + 1]  # (b, r1, r2)
            q = g[:, 0, :] if q is None else np.matmul(q[:, None, :], g)[:, 0, :]
        assert q is not None
        out[s : s + EVAL_CHUNK] = q[:, 0]
    return out

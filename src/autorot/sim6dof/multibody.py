"""Floating-base multibody dynamics of a kinematic tree with revolute joints (compiled).

The helicopter is a tree: the fuselage is the floating base (body 0, a 6-DOF "free joint"); the rotor
hub (body 1) turns about the shaft; each blade hangs from the hub by a flap hinge and a lag hinge
(two revolute joints with a massless link between them). Every body, every blade included, is
integrated with its full nonlinear Newton-Euler equations: no small-angle assumption and no disc
averaging (spec tracking_and_sixdof.md B.2).

Algorithms: R. Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008 -- spatial (6-D)
vectors ``(angular; linear)`` in body coordinates, the recursive Newton-Euler algorithm (RNEA,
Table 5.1) for the bias forces ``C(q, q_dot, f_ext)`` and the composite-rigid-body algorithm (CRBA,
Table 6.2) for the joint-space inertia ``H(q)``; the equations of motion are ``H q_ddot + C = tau``.
The generalised speeds are the base spatial velocity in base coordinates ``(p, q, r, u, v, w)``
followed by the joint rates; the base "acceleration" is the component derivative of that vector
(Featherstone sec. 9.2: for body coordinates it equals the spatial acceleration, so the base obeys
``m (v_dot + omega x v) = F`` of :mod:`autorot.sim6dof.rigid_body`).

A tree is described by arrays (``parent``, joint ``axis`` in child coordinates, fixed parent->joint
transform ``(XT_E, XT_r)`` and spatial inertia per body); body ``i >= 1`` owns generalised
coordinate ``6 + i - 1``. A Plucker transform is stored as ``(E, r)``: ``E`` maps parent coordinates
to child coordinates and ``r`` is the child origin in parent coordinates.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "spatial_inertia",
    "rotation_about",
    "tree_transforms",
    "rnea_bias",
    "crba",
    "cholesky_solve",
    "tree_kinetic_energy",
    "tree_momentum",
]


@njit(cache=True)
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit(cache=True)
def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix R (child axes in parent coordinates) of a right-hand turn ``angle`` about ``axis``."""
    x, y, z = axis[0], axis[1], axis[2]
    c = math.cos(angle)
    s = math.sin(angle)
    t = 1.0 - c
    r = np.empty((3, 3))
    r[0, 0] = c + x * x * t
    r[0, 1] = x * y * t - z * s
    r[0, 2] = x * z * t + y * s
    r[1, 0] = y * x * t + z * s
    r[1, 1] = c + y * y * t
    r[1, 2] = y * z * t - x * s
    r[2, 0] = z * x * t - y * s
    r[2, 1] = z * y * t + x * s
    r[2, 2] = c + z * z * t
    return r


def spatial_inertia(mass: float, com: np.ndarray, inertia_com: np.ndarray) -> np.ndarray:
    """6x6 spatial inertia about the body origin (Featherstone eq. 2.63).

    Parameters
    ----------
    mass : float
        kg.
    com : array_like, shape (3,)
        Centre of mass in body coordinates, m.
    inertia_com : array_like, shape (3, 3)
        Rotational inertia about the centre of mass, body axes, kg m^2.
    """
    c = np.asarray(com, dtype=np.float64)
    cx = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
    out = np.zeros((6, 6))
    out[:3, :3] = np.asarray(inertia_com) + mass * cx @ cx.T
    out[:3, 3:] = mass * cx
    out[3:, :3] = mass * cx.T
    out[3:, 3:] = mass * np.eye(3)
    return out


@njit(cache=True)
def _xm(e, r, m):
    """Plucker transform of a motion vector (parent -> child)."""
    w = m[:3]
    v = m[3:] - _cross(r, w)
    out = np.empty(6)
    out[:3] = e @ w
    out[3:] = e @ v
    return out


@njit(cache=True)
def _xft(e, r, f):
    """Transpose transform of a force vector (child -> parent)."""
    fp = e.T @ f[3:]
    n = e.T @ f[:3] + _cross(r, fp)
    out = np.empty(6)
    out[:3] = n
    out[3:] = fp
    return out


@njit(cache=True)
def _crm(v, m):
    """``v x m`` for motion vectors."""
    out = np.empty(6)
    out[:3] = _cross(v[:3], m[:3])
    out[3:] = _cross(v[:3], m[3:]) + _cross(v[3:], m[:3])
    return out


@njit(cache=True)
def _crf(v, f):
    """``v x* f`` for a force vector."""
    out = np.empty(6)
    out[:3] = _cross(v[:3], f[:3]) + _cross(v[3:], f[3:])
    out[3:] = _cross(v[:3], f[3:])
    return out


@njit(cache=True)
def _xmat(e, r):
    """6x6 Plucker matrix of ``(E, r)``: ``[[E, 0], [-E r~, E]]``."""
    x = np.zeros((6, 6))
    rx = np.zeros((3, 3))
    rx[0, 1] = -r[2]
    rx[0, 2] = r[1]
    rx[1, 0] = r[2]
    rx[1, 2] = -r[0]
    rx[2, 0] = -r[1]
    rx[2, 1] = r[0]
    x[:3, :3] = e
    x[3:, 3:] = e
    x[3:, :3] = -(e @ rx)
    return x


@njit(cache=True)
def tree_transforms(qj, parent, axis, xt_e, xt_r):
    """Parent->child transforms ``(E_i, r_i)`` for joint angles ``qj`` (body ``i`` uses ``qj[i-1]``)."""
    nb = parent.shape[0]
    e = np.empty((nb, 3, 3))
    r = np.empty((nb, 3))
    e[0] = np.eye(3)
    r[0] = 0.0
    for i in range(1, nb):
        ej = rotation_about(axis[i], qj[i - 1]).T
        e[i] = ej @ xt_e[i]
        r[i] = xt_r[i]
    return e, r


@njit(cache=True)
def tree_velocities(v0, qdj, parent, axis, e, r):
    """Spatial velocities of all bodies (own coordinates) from the base velocity and joint rates."""
    nb = parent.shape[0]
    v = np.empty((nb, 6))
    v[0] = v0
    for i in range(1, nb):
        s = np.zeros(6)
        s[:3] = axis[i] * qdj[i - 1]
        v[i] = _xm(e[i], r[i], v[parent[i]]) + s
    return v


@njit(cache=True)
def rnea_bias(v, qdj, parent, axis, e, r, inertia, fext):
    """Bias forces ``C`` (RNEA with zero accelerations) including external spatial forces ``fext``.

    Parameters
    ----------
    v : (nb, 6) body spatial velocities (from :func:`tree_velocities`).
    qdj : (nb-1,) joint rates, rad/s.
    fext : (nb, 6) external spatial force on each body, at its origin, in its coordinates.

    Returns
    -------
    numpy.ndarray, shape (6 + nb - 1,)
        ``C`` such that ``H q_ddot + C = tau``.
    """
    nb = parent.shape[0]
    a = np.zeros((nb, 6))
    f = np.empty((nb, 6))
    for i in range(nb):
        if i > 0:
            s = np.zeros(6)
            s[:3] = axis[i] * qdj[i - 1]
            a[i] = _xm(e[i], r[i], a[parent[i]]) + _crm(v[i], s)
        iv = inertia[i] @ v[i]
        f[i] = inertia[i] @ a[i] + _crf(v[i], iv) - fext[i]
    c = np.empty(6 + nb - 1)
    for i in range(nb - 1, 0, -1):
        c[6 + i - 1] = axis[i] @ f[i][:3]
        f[parent[i]] += _xft(e[i], r[i], f[i])
    c[:6] = f[0]
    return c


@njit(cache=True)
def crba(parent, axis, e, r, inertia):
    """Joint-space inertia matrix ``H`` (6 + nb - 1 square) of the floating-base tree (CRBA)."""
    nb = parent.shape[0]
    n = 6 + nb - 1
    h = np.zeros((n, n))
    ic = inertia.copy()
    xs = np.empty((nb, 6, 6))
    for i in range(1, nb):
        xs[i] = _xmat(e[i], r[i])
    for i in range(nb - 1, 0, -1):
        ic[parent[i]] += xs[i].T @ ic[i] @ xs[i]
    h[:6, :6] = ic[0]
    for i in range(1, nb):
        s = np.zeros(6)
        s[:3] = axis[i]
        fv = ic[i] @ s
        di = 6 + i - 1
        h[di, di] = s @ fv
        j = i
        while parent[j] != 0:
            fv = xs[j].T @ fv
            j = parent[j]
            dj = 6 + j - 1
            sj = np.zeros(6)
            sj[:3] = axis[j]
            h[di, dj] = sj @ fv
            h[dj, di] = h[di, dj]
        fv = xs[j].T @ fv
        for k in range(6):
            h[di, k] = fv[k]
            h[k, di] = fv[k]
    return h


@njit(cache=True)
def cholesky_solve(a, b):
    """Solve ``a x = b`` for symmetric positive-definite ``a`` (small, dense; no pivoting needed)."""
    n = a.shape[0]
    lo = np.zeros((n, n))
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= lo[j, k] * lo[j, k]
        if s <= 0.0:
            s = 1e-300  # not positive definite: let the NaN guard of the caller see the blow-up
        lo[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            t = a[i, j]
            for k in range(j):
                t -= lo[i, k] * lo[j, k]
            lo[i, j] = t / lo[j, j]
    y = np.empty(n)
    for i in range(n):
        t = b[i]
        for k in range(i):
            t -= lo[i, k] * y[k]
        y[i] = t / lo[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        t = y[i]
        for k in range(i + 1, n):
            t -= lo[k, i] * x[k]
        x[i] = t / lo[i, i]
    return x


@njit(cache=True)
def tree_kinetic_energy(v, inertia):
    """Total kinetic energy ``sum 1/2 v_i^T I_i v_i`` (J)."""
    t = 0.0
    for i in range(v.shape[0]):
        t += 0.5 * v[i] @ (inertia[i] @ v[i])
    return t


@njit(cache=True)
def tree_momentum(v, parent, e, r, inertia):
    """Total spatial momentum ``(angular about the base origin; linear)`` in base coordinates."""
    nb = parent.shape[0]
    h = np.empty((nb, 6))
    for i in range(nb):
        h[i] = inertia[i] @ v[i]
    for i in range(nb - 1, 0, -1):
        h[parent[i]] += _xft(e[i], r[i], h[i])
    return h[0].copy()


@njit(cache=True)
def body_to_base(i, parent, e, r):
    """Rotation (body ``i`` coordinates -> base coordinates) and body ``i`` origin in base coordinates."""
    rot = np.eye(3)
    pos = np.zeros(3)
    j = i
    while j != 0:
        # child j coordinates -> parent coordinates: v_p = E_j^T v_j, origin offset r_j
        pos = e[j].T @ pos + r[j]
        rot = e[j].T @ rot
        j = parent[j]
    return rot, pos

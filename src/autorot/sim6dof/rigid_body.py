"""Rigid-body kinematics and Newton-Euler dynamics (quaternion attitude, body axes).

Conventions (spec model.md sec. 1 extended to 6-DOF): earth axes x north/forward, y east/right,
**z down**; body axes x forward, y right, z down. The attitude quaternion ``q = (q0, q1, q2, q3)``
(scalar first) rotates body components into earth components, ``v_e = C(q) v_b``. Euler angles are
the aerospace 3-2-1 sequence (yaw psi, pitch theta, roll phi). Body velocity ``(u, v, w)`` and rates
``(p, q, r)`` are body-axis components.

The Newton-Euler equations of one rigid body about its centre of mass (Padfield, *Helicopter Flight
Dynamics*, 2nd ed., sec. 3.2; Stevens & Lewis, *Aircraft Control and Simulation*, sec. 1.7)::

    m (v_dot + omega x v) = F,     J omega_dot + omega x J omega = M,
    x_dot_e = C(q) v,              q_dot = 1/2 q (x) (0, omega).

The helicopter itself is integrated by :mod:`autorot.sim6dof.multibody` (fuselage + hub + blades);
its floating base obeys exactly these equations, which :func:`rigid_body_derivative` provides on
its own so that the two can be tested against each other.

Examples
--------
>>> import numpy as np
>>> q = quat_from_euler(0.1, -0.05, 0.3)
>>> [round(float(a), 12) for a in euler_from_quat(q)]
[0.1, -0.05, 0.3]
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "quat_to_dcm",
    "quat_from_euler",
    "euler_from_quat",
    "quat_derivative",
    "quat_normalize",
    "rigid_body_derivative",
    "rigid_body_energy",
    "rigid_body_momentum",
]


@njit(cache=True)
def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """Direction-cosine matrix C (body -> earth components) of a unit quaternion ``q`` (scalar first)."""
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    c = np.empty((3, 3))
    c[0, 0] = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    c[0, 1] = 2.0 * (q1 * q2 - q0 * q3)
    c[0, 2] = 2.0 * (q1 * q3 + q0 * q2)
    c[1, 0] = 2.0 * (q1 * q2 + q0 * q3)
    c[1, 1] = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    c[1, 2] = 2.0 * (q2 * q3 - q0 * q1)
    c[2, 0] = 2.0 * (q1 * q3 - q0 * q2)
    c[2, 1] = 2.0 * (q2 * q3 + q0 * q1)
    c[2, 2] = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
    return c


@njit(cache=True)
def quat_derivative(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``q_dot = 1/2 q (x) (0, omega)`` for body rates ``omega`` (rad/s)."""
    p, qq, r = omega[0], omega[1], omega[2]
    d = np.empty(4)
    d[0] = 0.5 * (-q[1] * p - q[2] * qq - q[3] * r)
    d[1] = 0.5 * (q[0] * p + q[2] * r - q[3] * qq)
    d[2] = 0.5 * (q[0] * qq + q[3] * p - q[1] * r)
    d[3] = 0.5 * (q[0] * r + q[1] * qq - q[2] * p)
    return d


@njit(cache=True)
def quat_normalize(q: np.ndarray) -> np.ndarray:
    """``q / |q|`` (the sign is kept: ``q`` and ``-q`` are the same attitude, and flipping it inside
    an integrator stage would reverse the direction of ``q_dot``)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return q / n


def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Quaternion of the 3-2-1 Euler angles (roll ``phi``, pitch ``theta``, yaw ``psi``, rad)."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def euler_from_quat(q: np.ndarray) -> tuple[float, float, float]:
    """3-2-1 Euler angles ``(phi, theta, psi)`` (rad) of a unit quaternion."""
    q0, q1, q2, q3 = (float(v) for v in q)
    phi = math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    s = max(-1.0, min(1.0, 2.0 * (q0 * q2 - q3 * q1)))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    return phi, theta, psi


def rigid_body_derivative(
    x: np.ndarray, force: np.ndarray, moment: np.ndarray, mass: float, inertia: np.ndarray
) -> np.ndarray:
    """Time derivative of the 13-element rigid-body state, vectorised over leading axes.

    Parameters
    ----------
    x : numpy.ndarray, shape (..., 13)
        ``(x, y, z)`` earth position of the centre of mass, m; quaternion (4); ``(u, v, w)`` body
        velocity, m/s; ``(p, q, r)`` body rates, rad/s.
    force, moment : numpy.ndarray, shape (..., 3)
        Applied force (N) and moment about the centre of mass (N m), body axes.
    mass : float
        Mass, kg.
    inertia : numpy.ndarray, shape (3, 3)
        Inertia tensor about the centre of mass, body axes, kg m^2.

    Returns
    -------
    numpy.ndarray, shape (..., 13)
    """
    x = np.asarray(x, dtype=np.float64)
    q = x[..., 3:7]
    v = x[..., 7:10]
    w = x[..., 10:13]
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    c = np.stack(
        [
            np.stack([q0**2 + q1**2 - q2**2 - q3**2, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)], -1),
            np.stack([2 * (q1 * q2 + q0 * q3), q0**2 - q1**2 + q2**2 - q3**2, 2 * (q2 * q3 - q0 * q1)], -1),
            np.stack([2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0**2 - q1**2 - q2**2 + q3**2], -1),
        ],
        -2,
    )
    out = np.empty_like(x)
    out[..., 0:3] = np.einsum("...ij,...j->...i", c, v)
    p, qq, r = w[..., 0], w[..., 1], w[..., 2]
    out[..., 3] = 0.5 * (-q1 * p - q2 * qq - q3 * r)
    out[..., 4] = 0.5 * (q0 * p + q2 * r - q3 * qq)
    out[..., 5] = 0.5 * (q0 * qq + q3 * p - q1 * r)
    out[..., 6] = 0.5 * (q0 * r + q1 * qq - q2 * p)
    out[..., 7:10] = np.asarray(force) / mass - np.cross(w, v)
    jw = np.einsum("ij,...j->...i", inertia, w)
    out[..., 10:13] = np.linalg.solve(inertia, (np.asarray(moment) - np.cross(w, jw))[..., None])[..., 0]
    return out


def rigid_body_energy(x: np.ndarray, mass: float, inertia: np.ndarray) -> np.ndarray:
    """Kinetic energy ``1/2 m |v|^2 + 1/2 omega^T J omega`` (J), vectorised over leading axes."""
    v = x[..., 7:10]
    w = x[..., 10:13]
    return 0.5 * mass * np.sum(v * v, -1) + 0.5 * np.einsum("...i,ij,...j->...", w, inertia, w)


def rigid_body_momentum(x: np.ndarray, mass: float, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear momentum and angular momentum about the earth origin, earth axes (kg m/s, kg m^2/s)."""
    x = np.atleast_2d(x)
    lin = np.empty((x.shape[0], 3))
    ang = np.empty((x.shape[0], 3))
    for k in range(x.shape[0]):
        c = quat_to_dcm(np.ascontiguousarray(x[k, 3:7]))
        lin[k] = mass * c @ x[k, 7:10]
        ang[k] = c @ (inertia @ x[k, 10:13]) + np.cross(x[k, 0:3], lin[k])
    return lin, ang

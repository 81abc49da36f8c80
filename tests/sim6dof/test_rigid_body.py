"""Rigid-body dynamics on its own: conservation laws with no forces, kinematics, and the multibody base."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from autorot.sim6dof.multibody import (
    cholesky_solve,
    crba,
    rnea_bias,
    spatial_inertia,
    tree_transforms,
    tree_velocities,
)
from autorot.sim6dof.rigid_body import (
    euler_from_quat,
    quat_from_euler,
    quat_to_dcm,
    rigid_body_derivative,
    rigid_body_energy,
    rigid_body_momentum,
)

MASS = 4500.0
# S-58 inertias (paper Table 1) plus a product of inertia, so that the body is fully asymmetric
J = np.array([[16265.0, 0.0, 1500.0], [0.0, 48796.0, 0.0], [1500.0, 0.0, 48796.0 * 0.8]])


def rk4(x, dt, n, force=None, moment=None):
    force = np.zeros(3) if force is None else force
    moment = np.zeros(3) if moment is None else moment
    for _ in range(n):
        k1 = rigid_body_derivative(x, force, moment, MASS, J)
        k2 = rigid_body_derivative(x + 0.5 * dt * k1, force, moment, MASS, J)
        k3 = rigid_body_derivative(x + 0.5 * dt * k2, force, moment, MASS, J)
        k4 = rigid_body_derivative(x + dt * k3, force, moment, MASS, J)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        x[3:7] /= np.linalg.norm(x[3:7])
    return x


def tumbling_state():
    x = np.zeros(13)
    x[0:3] = (5.0, -2.0, -100.0)
    x[3:7] = quat_from_euler(0.3, -0.2, 1.0)
    x[7:10] = (20.0, 1.0, -3.0)
    x[10:13] = (0.8, -0.3, 1.2)  # near the intermediate axis: a genuinely tumbling motion
    return x


def test_torque_free_body_conserves_energy_and_momentum():
    x0 = tumbling_state()
    x1 = rk4(x0, 2e-3, 1000)
    e0, e1 = rigid_body_energy(x0, MASS, J), rigid_body_energy(x1, MASS, J)
    l0, h0 = rigid_body_momentum(x0, MASS, J)
    l1, h1 = rigid_body_momentum(x1, MASS, J)
    # RK4 at 2 ms over 2 s (~1.5 tumbling periods): the local error is ~1e-12; allow 1e-9 relative
    assert abs(e1 - e0) / e0 < 1e-9
    np.testing.assert_allclose(l1, l0, rtol=1e-10)
    np.testing.assert_allclose(h1, h0, rtol=1e-9, atol=1e-9 * np.abs(h0).max())
    # the body did tumble (the test is not trivial)
    assert np.linalg.norm(x1[10:13] - x0[10:13]) > 0.1


def test_rk4_converges_at_fourth_order():
    # Richardson: differences of successive halvings shrink by 2^4
    x0 = tumbling_state()
    xs = [rk4(x0, dt, round(1.0 / dt)) for dt in (0.04, 0.02, 0.01)]
    d1 = np.abs(xs[0] - xs[1]).max()
    d2 = np.abs(xs[1] - xs[2]).max()
    assert math.log2(d1 / d2) == pytest.approx(4.0, abs=0.3)


def test_constant_force_gives_uniform_acceleration():
    x0 = np.zeros(13)
    x0[3] = 1.0
    f = np.array([0.0, 0.0, MASS * 9.80665])
    x1 = rk4(x0, 0.01, 100, force=f)
    assert x1[2] == pytest.approx(0.5 * 9.80665, rel=1e-12)
    assert x1[9] == pytest.approx(9.80665, rel=1e-12)


@given(st.floats(-3.0, 3.0), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_euler_quaternion_round_trip(phi, theta, psi):
    q = quat_from_euler(phi, theta, psi)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-14)
    p2, t2, s2 = euler_from_quat(q)
    q2 = quat_from_euler(p2, t2, s2)
    # the same rotation (q and -q are equal attitudes)
    np.testing.assert_allclose(quat_to_dcm(q2), quat_to_dcm(q), atol=1e-12)


def test_dcm_is_the_321_rotation():
    phi, theta, psi = 0.1, -0.2, 0.3
    c = quat_to_dcm(quat_from_euler(phi, theta, psi))
    rz = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
    ry = np.array([[math.cos(theta), 0, math.sin(theta)], [0, 1, 0], [-math.sin(theta), 0, math.cos(theta)]])
    rx = np.array([[1, 0, 0], [0, math.cos(phi), -math.sin(phi)], [0, math.sin(phi), math.cos(phi)]])
    np.testing.assert_allclose(c, rz @ ry @ rx, atol=1e-15)


def test_floating_base_of_the_multibody_equals_newton_euler(rng):
    # a one-body tree: RNEA + CRBA must reproduce m(v_dot + w x v) = F, J w_dot + w x J w = M exactly
    com = np.array([0.3, -0.1, 0.2])
    inertia = spatial_inertia(MASS, com, J)[None]
    parent = np.array([-1])
    axis = np.zeros((1, 3))
    e, r = tree_transforms(np.zeros(0), parent, axis, np.eye(3)[None], np.zeros((1, 3)))
    for _ in range(20):
        w = rng.normal(size=3)
        v = rng.normal(size=3) * 10
        f = rng.normal(size=3) * 1e4
        mo = rng.normal(size=3) * 1e4
        vel = tree_velocities(np.concatenate([w, v]), np.zeros(0), parent, axis, e, r)
        fext = np.concatenate([mo, f])[None]
        c = rnea_bias(vel, np.zeros(0), parent, axis, e, r, inertia, fext)
        h = crba(parent, axis, e, r, inertia)
        acc = cholesky_solve(h, -c)
        # reference: Newton-Euler about the centre of mass, then transferred to the body origin
        v_c = v + np.cross(w, com)
        m_c = mo - np.cross(com, f)
        w_dot = np.linalg.solve(J, m_c - np.cross(w, J @ w))
        vc_dot = f / MASS - np.cross(w, v_c)  # body-axis derivative of the CoM velocity
        v_dot = vc_dot - np.cross(w_dot, com)
        np.testing.assert_allclose(acc[:3], w_dot, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(acc[3:], v_dot, rtol=1e-10, atol=1e-12)
        # the same through the vectorised 13-state rigid body about the CoM
        xs = np.zeros(13)
        xs[3] = 1.0
        xs[7:10] = v_c
        xs[10:13] = w
        d = rigid_body_derivative(xs, f, m_c, MASS, J)
        np.testing.assert_allclose(d[10:13], w_dot, rtol=1e-10)
        np.testing.assert_allclose(d[7:10], vc_dot, rtol=1e-10)

"""Tail rotor, fuselage and tails on their own."""

import math

import numpy as np
import pytest

from autorot.sim6dof import HelicopterModel
from autorot.sim6dof.airframe import airframe_loads, gear_points, plate_coefficients
from autorot.sim6dof.helicopter import Param
from autorot.sim6dof.tail_rotor import tail_rotor_loads


def tr_loads(model, v_hub, pedal, v_tr, omega=None):
    p = model.params
    f = model.airfoil
    om = p[Param.TR_GEAR] * model.vehicle.rotor_speed_nominal if omega is None else omega
    return tail_rotor_loads(
        np.asarray(v_hub, dtype=float),
        om,
        pedal,
        v_tr,
        p[Param.RHO],
        p[Param.A_SOUND],
        p[Param.TR_R],
        p[Param.TR_CHORD],
        p[Param.TR_NB],
        p[Param.TR_TWIST],
        p[Param.TIP_LOSS],
        model.tr_r,
        model.tr_dr,
        model.tr_cos,
        model.tr_sin,
        f.step,
        f.cl,
        f.cd,
        f.compressibility_params,
        p[Param.V_FLOOR],
    )


def test_tail_rotor_hover_thrust_and_momentum_inflow(model):
    # hover (no hub motion): integrate the uniform inflow to steady state; then v = sqrt(T / (2 rho A_TR))
    v = 5.0
    for _ in range(4000):
        _, thrust, torque, vdot = tr_loads(model, (0.0, 0.0, 0.0), math.radians(10.0), v)
        v += 1e-4 * vdot
    p = model.params
    area = math.pi * p[Param.TR_R] ** 2
    assert v == pytest.approx(math.sqrt(thrust / (2 * p[Param.RHO] * area)), rel=1e-6)
    assert thrust > 0 and torque > 0  # positive pedal pushes the tail to starboard and absorbs power


def test_tail_rotor_matches_a_direct_blade_element_sum(model):
    # exactness in hover: every azimuth station sees the same U_T = Omega r, U_P = v
    p = model.params
    om = p[Param.TR_GEAR] * model.vehicle.rotor_speed_nominal
    pedal, v = math.radians(8.0), 6.0
    force, thrust, torque, _ = tr_loads(model, (0.0, 0.0, 0.0), pedal, v)
    r = model.tr_r
    ut = om * r
    phi = np.arctan2(v, ut)
    alpha = pedal + p[Param.TR_TWIST] * (r / p[Param.TR_R] - 0.75) - phi
    cl, cd = model.airfoil.coefficients(alpha, np.hypot(ut, v) / model.vehicle.speed_of_sound)
    q = 0.5 * p[Param.RHO] * p[Param.TR_CHORD] * model.tr_dr * (ut**2 + v**2)
    lift_on = (r <= p[Param.TIP_LOSS] * p[Param.TR_R]).astype(float)
    t_ref = p[Param.TR_NB] * np.sum(q * (cl * lift_on * np.cos(phi) - cd * np.sin(phi)))
    q_ref = p[Param.TR_NB] * np.sum(q * (cl * lift_on * np.sin(phi) + cd * np.cos(phi)) * r)
    assert thrust == pytest.approx(t_ref, rel=1e-12)
    assert torque == pytest.approx(q_ref, rel=1e-12)
    np.testing.assert_allclose(force[[0, 2]], 0.0, atol=1e-9 * thrust)  # in-plane forces cancel in hover


def test_tail_rotor_scales_with_rotor_speed_squared(model):
    p = model.params
    om = p[Param.TR_GEAR] * model.vehicle.rotor_speed_nominal
    # no inflow, no Mach effect: the loads scale exactly with Omega^2
    no_mach = HelicopterModel.from_vehicle(model.vehicle, type(model.config)(compressibility=False))
    _, t1, q1, _ = tr_loads(no_mach, (0, 0, 0), 0.1, 0.0, om)
    _, t2, q2, _ = tr_loads(no_mach, (0, 0, 0), 0.1, 0.0, 0.5 * om)
    assert t2 / t1 == pytest.approx(0.25, rel=1e-12)
    assert q2 / q1 == pytest.approx(0.25, rel=1e-12)


def af_loads(model, vb, wb=(0.0, 0.0, 0.0)):
    p = model.params
    ht = np.array([p[Param.HT_X], p[Param.HT_Y], p[Param.HT_Z]])
    vt = np.array([p[Param.VT_X], p[Param.VT_Y], p[Param.VT_Z]])
    return airframe_loads(
        np.asarray(vb, dtype=float),
        np.asarray(wb, dtype=float),
        p[Param.RHO],
        p[Param.F_AREA],
        p[Param.S_LIFT],
        p[Param.S_SIDE],
        p[Param.HT_AREA],
        p[Param.HT_SLOPE],
        ht,
        p[Param.VT_AREA],
        p[Param.VT_SLOPE],
        vt,
        p[Param.TAIL_CD0],
    )


def test_fuselage_drag_is_the_flat_plate_area(model, vehicle):
    # straight flight at zero incidence: drag = q f + the tails' zero-lift drag, along -x only
    v = 30.0
    f, mo = af_loads(model, (v, 0.0, 0.0))
    q = 0.5 * vehicle.air_density * v * v
    assert -f[0] == pytest.approx(
        q * (vehicle.flat_plate_area + vehicle.tail_surface_drag * (vehicle.htail_area + vehicle.vtail_area)), rel=1e-12
    )
    np.testing.assert_allclose(f[1:], 0.0, atol=1e-9)


def test_vertical_descent_is_pure_drag(model, vehicle):
    f, mo = af_loads(model, (0.0, 0.0, 15.0))  # alpha_F = 90 deg
    q = 0.5 * vehicle.air_density * 15.0**2
    # the stabiliser meets the flow at 90 deg (C_D = C_D0 + 2); the flow runs along the fin's span (no force)
    tails = (2.0 + vehicle.tail_surface_drag) * vehicle.htail_area
    assert -f[2] == pytest.approx(q * (vehicle.flat_plate_area + tails), rel=1e-9)
    np.testing.assert_allclose(f[:2], 0.0, atol=1e-9)


def test_flat_plate_law():
    a = 3.73
    eps = 1e-7
    cl_p, _ = plate_coefficients(eps, a, 0.01)
    assert cl_p / eps == pytest.approx(a, rel=1e-6)  # small-angle slope a_H (paper Table 1)
    cl90, cd90 = plate_coefficients(math.pi / 2, a, 0.01)
    assert abs(cl90) < 1e-12 and cd90 == pytest.approx(2.01, rel=1e-12)  # C_N = 2 at 90 deg (Hoerner)
    for alpha in np.linspace(-math.pi, math.pi, 73):
        cl, cd = plate_coefficients(alpha, a, 0.01)
        cl_n, cd_n = plate_coefficients(-alpha, a, 0.01)
        assert cl_n == pytest.approx(-cl, abs=1e-12) and cd_n == pytest.approx(cd, abs=1e-12)
        assert cd >= 0.01 - 1e-12 and abs(cl) < 1.3


def test_tails_damp_pitch_and_yaw(model):
    # a nose-up rate makes the tail plane meet the air from below... and pushes the nose back down
    _, m_q = af_loads(model, (30.0, 0.0, 0.0), (0.0, 0.2, 0.0))
    _, m_0 = af_loads(model, (30.0, 0.0, 0.0))
    assert m_q[1] - m_0[1] < 0
    _, m_r = af_loads(model, (30.0, 0.0, 0.0), (0.0, 0.0, 0.2))
    assert m_r[2] - m_0[2] < 0
    # and the fin weathercocks: sideslip to starboard (v > 0) yaws the nose to starboard (N > 0)
    _, m_b = af_loads(model, (30.0, 3.0, 0.0))
    assert m_b[2] > 0


def test_gear_points_put_the_hub_at_z0(vehicle):
    g = gear_points(vehicle)
    hub_z = -vehicle.hub_height_above_cg
    assert g[0, 2] - hub_z == pytest.approx(vehicle.hub_height_on_ground)  # paper Table 1: z0 = 4.36 m
    assert g[0, 1] == -g[1, 1] and g[2, 0] < 0

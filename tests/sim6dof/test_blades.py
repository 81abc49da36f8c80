"""Main-rotor blade elements on their own, and the flap response in steady forward flight (model.md eq 15)."""

import math

import numpy as np
import pytest

from autorot.sim6dof import Mode, State, initial_state
from autorot.sim6dof.blades import blade_loads, element_layout
from autorot.sim6dof.dynamics import rk4_step


def test_element_layout_equal_area_and_tip_loss(vehicle):
    rr, e = vehicle.rotor_radius, vehicle.hinge_offset
    x, dx, lift = element_layout(rr, e, vehicle.blade_root_cutout, 0.97, 12)
    rb = np.concatenate([[vehicle.blade_root_cutout], vehicle.blade_root_cutout + np.cumsum(dx)])
    assert rb[-1] == pytest.approx(rr)
    assert rb[-2] == pytest.approx(0.97 * rr)  # an element boundary at B R: the tip element carries no lift
    areas = np.diff(rb[:-1] ** 2)
    np.testing.assert_allclose(areas, areas[0], rtol=1e-12)
    np.testing.assert_array_equal(lift, [1.0] * 11 + [0.0])
    assert np.all((x + e > rb[:-1]) & (x + e < rb[1:]))
    with pytest.raises(ValueError, match="at least 10"):
        element_layout(rr, e, vehicle.blade_root_cutout, 0.97, 8)


def test_blade_loads_in_pure_rotation_match_a_direct_sum(model, vehicle):
    # exactness: unflapped blade along x_S (psi = 0), rotating at Omega in still air, no inflow, no twist:
    # every element sees U_T = Omega r, U_P = 0, alpha = theta; thrust and torque are direct sums
    om, th = vehicle.rotor_speed_nominal, math.radians(6.0)
    e = vehicle.hinge_offset
    v_b = np.array([0.0, 0.0, om, 0.0, om * e, 0.0])  # spatial velocity of the hinge frame
    f = model.airfoil
    fext, sums = blade_loads(
        np.eye(3),
        np.array([e, 0.0, 0.0]),
        v_b,
        0.0,
        th,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        vehicle.air_density,
        vehicle.speed_of_sound,
        vehicle.rotor_radius,
        e,
        vehicle.blade_chord,
        0.0,
        model.ex,
        model.edx,
        model.elift,
        f.step,
        f.cl,
        f.cd,
        f.compressibility_params,
    )
    r = e + model.ex
    ut = om * r
    cl, cd = f.coefficients(np.full_like(r, th), ut / vehicle.speed_of_sound)
    q = 0.5 * vehicle.air_density * vehicle.blade_chord * model.edx * ut**2
    assert sums[0] == pytest.approx(np.sum(q * cl * model.elift), rel=1e-12)
    assert sums[3] == pytest.approx(np.sum(q * cd * r), rel=1e-12)
    assert fext[5] == pytest.approx(sums[0], rel=1e-12)  # blade z = shaft z here
    assert fext[1] == pytest.approx(-np.sum(q * cl * model.elift * model.ex), rel=1e-12)  # flap moment


def test_reverse_flow_lift_direction(model, vehicle):
    # a blade element moving backwards through the air (U_T < 0) at positive pitch sees the flow from
    # its trailing edge at alpha = theta - 180 deg: the table's reverse-flow lift pushes it down
    e = vehicle.hinge_offset
    v_b = np.array([0.0, 0.0, 0.0, 0.0, -50.0, 0.0])  # translating along -y_B, no rotation
    f = model.airfoil
    _, sums = blade_loads(
        np.eye(3),
        np.array([e, 0.0, 0.0]),
        v_b,
        0.0,
        math.radians(8.0),
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        vehicle.air_density,
        vehicle.speed_of_sound,
        vehicle.rotor_radius,
        e,
        vehicle.blade_chord,
        0.0,
        model.ex,
        model.edx,
        model.elift,
        f.step,
        f.cl,
        f.cd,
        f.compressibility_params,
    )
    cl_rev, _ = f.coefficients(math.radians(8.0 - 180.0), 50.0 / vehicle.speed_of_sound)
    assert cl_rev > 0  # cl(-172 deg) > 0 ...
    assert sums[0] < 0  # ... and with U_T < 0 the lift points down (towards -z)
    assert sums[4] == pytest.approx(math.radians(8.0 - 180.0), abs=1e-12)


def flap_harmonics(model, trim):
    """Periodic flap of blade 1 over one revolution in the trimmed wind-tunnel condition (out of ground
    effect, as the trim: the state placed 1000 m up, f_G = 1 - 5e-6)."""
    m = model.args()
    x = initial_state(model, trim, 1000.0)
    spr = round(2 * math.pi / (model.vehicle.rotor_speed_nominal * trim.dt))
    beta, psi = [], []
    for _ in range(spr):
        beta.append(x[model.layout.beta][0])
        psi.append(x[State.PSI])
        x, _ = rk4_step(x, trim.controls, trim.dt, int(Mode.BODY_FIXED), m)
    b, p = np.array(beta), np.array(psi)
    return float(b.mean()), float(2 * np.mean(b * np.cos(p))), x


def quasi_steady_flap(vehicle, lock, x, u):
    """model.md eq 15 (B from the vehicle file) at the 6-DOF trim's mu, lambda, theta_0 and theta_1s."""
    tip = vehicle.tip_speed_nominal
    mu = x[State.U] / tip  # zero shaft tilt: the hub plane is the body x-y plane
    lam = x[State.INFLOW_0] / tip - x[State.W] / tip  # model.md eq 16
    th0, th1s, tw, b = u[0], u[2], vehicle.blade_twist, vehicle.tip_loss
    beta0 = lock / 8 * (
        (th0 - 0.75 * tw) * (1 + mu**2) * b**4
        + 0.8 * tw * (1 + 5 / 6 * mu**2) * b**5
        - 4 / 3 * (lam - mu * th1s) * b**3
    ) - 1.5 * vehicle.gravity / (vehicle.rotor_speed_nominal**2 * vehicle.rotor_radius)
    beta1c = -8 / 3 * mu * (th0 - 0.75 * (lam - mu * th1s)) / (1 - 0.5 * mu**2) - th1s
    return beta0, beta1c


@pytest.mark.parametrize("speed", [10.0, 20.0])
def test_flap_response_matches_quasi_steady_theory(model, vehicle, trims, speed):
    # spec B validation: the periodic flap response in steady forward flight matches the quasi-steady
    # beta_0, beta_1c of model.md eq 15 within 15 %. Eq 15 is evaluated at the 6-DOF's own trim
    # (mu, lambda, theta_0, theta_1s) with the Lock number of its blade about the flap hinge,
    # gamma = rho a c R^4 / I_beta (I_beta = I_R/N_b - 2 e S_b - e^2 m_b, the inertia the blade flaps with).
    # The 15 % covers what eq 15 leaves out: hinge offset, root cut-out, the Mach-dependent nonlinear
    # lift, the non-uniform (Pitt-Peters) inflow and higher harmonics.
    tr = trims(speed)
    b0, b1c, _ = flap_harmonics(model, tr)
    q0, q1c = quasi_steady_flap(vehicle, model.lock_number, tr.state, tr.controls)
    assert b0 == pytest.approx(q0, rel=0.15)
    assert b1c == pytest.approx(q1c, rel=0.15)
    assert b1c < 0  # the disc flaps back relative to the shaft at these speeds (model.md sign: > 0 forward)


def test_trimmed_state_is_periodic(model, trims):
    # the trim returns a state at the start of a revolution that repeats after one revolution
    tr = trims(20.0)
    _, _, x1 = flap_harmonics(model, tr)
    x0 = tr.state
    lay = model.layout
    for sl, tol in ((lay.beta, 2e-4), (lay.zeta, 2e-4), (lay.beta_dot, 5e-3), (lay.zeta_dot, 5e-3)):
        np.testing.assert_allclose(x1[sl], x0[sl], atol=tol)
    np.testing.assert_allclose(
        x1[State.INFLOW_0 : State.INFLOW_TR + 1], x0[State.INFLOW_0 : State.INFLOW_TR + 1], atol=2e-3
    )

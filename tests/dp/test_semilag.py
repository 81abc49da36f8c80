"""The semi-Lagrangian scheme: its step, its crossings, exact and convergent values on known problems."""

import math

import numpy as np
import pytest

from autorot.dp import ControlSearch, Problem
from autorot.dp.ftsolve import FTSettings, solve_ft
from autorot.dp.semilag import CONTINUE, FACE, GROUND, SemiLagrangian, sl_bellman, sl_fixed_policy, sl_step
from autorot.dp.toys import DoubleIntegrator, MinimumTime1D
from autorot.dp.transform import TransformedValue, ValueTransform
from autorot.ft import Grid


class ConstantDrift:
    """2-D box [-1, 0] x [-1, 1] with b = (1, 0.5 u); the upper face of x1 is absorbing (a 'ground')."""

    lower = np.array([-1.0, -1.0])
    upper = np.array([0.0, 1.0])
    control_lower = np.array([-1.0])
    control_upper = np.array([1.0])
    discount = 0.0
    absorbing_face = (0, 1)

    def __init__(self, faces="absorbing"):
        self.faces = faces

    def drift(self, xn, un):
        x, u = np.broadcast_arrays(np.asarray(xn, float)[..., :1], np.asarray(un, float))
        return np.concatenate([np.ones_like(x), 0.5 * u], axis=-1)

    def stage_cost(self, xn, un):
        return np.ones(np.broadcast_shapes(np.shape(xn)[:-1], np.shape(un)[:-1]))

    def terminal_cost(self, xn):
        return 10.0 + np.asarray(xn, float)[..., 1]  # depends on where the ground is met

    def exit_cost(self, xn):
        return np.full(np.shape(xn)[:-1], 100.0)

    def absorbing(self, xn):
        return np.asarray(xn, float)[..., 0] >= 0.0


def test_step_is_the_flow_of_a_constant_drift_and_finds_the_ground_inside_it():
    p = ConstantDrift()
    scheme = SemiLagrangian(dt=0.25, dt_min=0.25, integrator="euler")
    x = np.array([[[-0.6, 0.0]], [[-0.1, 0.0]]])
    st = sl_step(p, x, np.array([[[1.0]], [[1.0]]]), scheme)
    assert st.event.tolist() == [[CONTINUE], [GROUND]]
    np.testing.assert_allclose(st.end[0, 0], [-0.35, 0.125], rtol=0, atol=1e-15)  # the exact flow
    # the ground at x1 = 0 is met after 0.1 s, at x2 = 0.05: exactly (the flow is linear)
    assert st.duration[1, 0] == pytest.approx(0.1, abs=1e-15)
    np.testing.assert_allclose(st.end[1, 0], [0.0, 0.05], atol=1e-15)


def test_a_face_crossing_is_an_exit_when_absorbing_and_a_projection_when_clamped():
    x = np.array([[[-0.6, 0.95]]])
    u = np.array([[[1.0]]])
    scheme = SemiLagrangian(dt=0.25, dt_min=0.25, integrator="euler")
    st = sl_step(ConstantDrift("absorbing"), x, u, scheme)
    assert st.event[0, 0] == FACE and st.duration[0, 0] == pytest.approx(0.1, abs=1e-14)
    st = sl_step(ConstantDrift("clamped"), x, u, scheme)
    assert st.event[0, 0] == CONTINUE and st.end[0, 0, 1] == 1.0 and st.duration[0, 0] == 0.25


def test_heun_step_on_a_linear_drift_is_the_second_order_taylor_polynomial():
    # dx/dt = -x: Heun's step is x (1 - dt + dt^2/2) exactly, Euler's x (1 - dt); they differ by x dt^2/2 = 0.01
    class Decay(ConstantDrift):
        lower, upper = np.array([-10.0, -10.0]), np.array([10.0, 10.0])
        absorbing_face = None

        def drift(self, xn, un):
            return -np.asarray(xn, float) + 0.0 * np.asarray(un, float)

    p, x, u, dt = Decay("clamped"), np.array([[[0.5, -2.0]]]), np.zeros((1, 1, 1)), 0.2
    heun = sl_step(p, x, u, SemiLagrangian(dt=dt, dt_min=dt)).end[0, 0]
    euler = sl_step(p, x, u, SemiLagrangian(dt=dt, dt_min=dt, integrator="euler")).end[0, 0]
    np.testing.assert_allclose(heun, x[0, 0] * (1 - dt + dt * dt / 2), rtol=0, atol=1e-15)
    np.testing.assert_allclose(euler, x[0, 0] * (1 - dt), rtol=0, atol=1e-15)
    # local error against the exact flow e^{-dt}: dt^3/6 for Heun, dt^2/2 for Euler
    exact = x[0, 0] * math.exp(-dt)
    assert np.abs(heun - exact) == pytest.approx(np.abs(x[0, 0]) * dt**3 / 6, rel=0.06)  # next term: -dt/4
    assert np.abs(euler - exact) == pytest.approx(np.abs(x[0, 0]) * dt**2 / 2, rel=0.15)  # next term: -dt/3


def test_heun_integrates_a_rotation_to_second_order():
    class Rotation(ConstantDrift):
        lower, upper = np.array([-10.0, -10.0]), np.array([10.0, 10.0])
        absorbing_face = None

        def drift(self, xn, un):
            x = np.asarray(xn, float)
            return np.stack([x[..., 1], -x[..., 0]], axis=-1) + 0.0 * np.asarray(un, float)

    p = Rotation("clamped")
    x = np.array([[[1.0, 0.0]]])
    for dt in (0.1, 0.05):
        st = sl_step(p, x, np.zeros((1, 1, 1)), SemiLagrangian(dt=dt, dt_min=dt))
        exact = np.array([math.cos(dt), -math.sin(dt)])
        # local error of a second-order step: |x_h - x| ~ dt^3 / 6 (here |R - Heun| = dt^3/6 + O(dt^4))
        assert np.linalg.norm(st.end[0, 0] - exact) == pytest.approx(dt**3 / 6, rel=0.1)


def test_minimum_time_is_exact_on_any_grid():
    # V = x / c is linear, so its multilinear interpolation is exact and the scheme reproduces it to round-off
    p = MinimumTime1D(length=2.0, speed=1.5)
    grid = Grid(nodes=[np.array([0.0, 0.1, 0.35, 0.9, 1.2, 2.0])])
    settings = FTSettings(r_max=1, scheme=SemiLagrangian(dt=0.3, dt_min=0.05), search=ControlSearch(coarse=5, zooms=0))
    res = solve_ft(p, grid, method="value_iteration", tol=1e-14, max_iterations=40, settings=settings)
    pts = np.linspace(0.0, 2.0, 41)[:, None]
    np.testing.assert_allclose(res.value.evaluate(pts), p.exact_value(pts), atol=1e-12)


def test_double_integrator_minimum_time_converges_with_the_grid_and_step():
    p = DoubleIntegrator()
    errors = []
    for n, dt in ((9, 0.2), (17, 0.1)):
        grid = Grid(nodes=[np.linspace(0.0, 2.0, n), np.linspace(-2.0, 2.0, n)])
        settings = FTSettings(
            r_max=n,
            cross_tol=1e-12,
            cross_sweeps=2,
            scheme=SemiLagrangian(dt=dt, dt_min=dt),
            search=ControlSearch(coarse=3, zooms=0),
        )
        res = solve_ft(p, grid, method="value_iteration", tol=1e-10, max_iterations=200, settings=settings)
        # compare where the optimal path stays in the box and away from the wall's jump (x1 >= 0.5)
        x1, x2 = np.meshgrid(np.linspace(0.5, 1.0, 6), np.linspace(-1.0, 0.5, 7), indexing="ij")
        pts = np.stack([x1.ravel(), x2.ravel()], axis=1)
        errors.append(np.max(np.abs(res.value.evaluate(pts) - p.exact_value(pts))))
    # first order in (h, dt) refined together: measured 0.131 -> 0.066 (-> 0.033 at N = 33, dt = 0.05 s)
    assert errors[1] < 0.07
    assert errors[0] / errors[1] > 1.7


def test_bellman_at_points_matches_a_brute_force_search_and_the_fixed_policy_operator():
    p = ConstantDrift("absorbing")
    values = lambda pts: pts[:, 0] ** 2 + pts[:, 1]  # noqa: E731 (any smooth function will do)
    scheme = SemiLagrangian(dt=0.25, dt_min=0.05)
    x = np.array([[-0.8, 0.3], [-0.05, -0.5], [0.0, 0.2]])
    v, u, _ = sl_bellman(p, x, values, scheme=scheme, search=ControlSearch(coarse=21, zooms=0))
    fine = np.linspace(-1.0, 1.0, 2001)[None, :, None]
    from autorot.dp.semilag import sl_q_values

    brute = sl_q_values(p, x[:2], np.broadcast_to(fine, (2, 2001, 1)), values, scheme).min(axis=1)
    np.testing.assert_allclose(v[:2], brute, rtol=0, atol=1e-6)  # q is linear in u here: the grid corner wins
    assert v[2] == p.terminal_cost(x[2]) and np.all(np.isnan(u[2]))  # on the ground the value is psi
    np.testing.assert_allclose(sl_fixed_policy(p, x, u, values, scheme=scheme), v, rtol=1e-14)


def test_log_transform_round_trip_and_transformed_value_reads_the_value():
    t = ValueTransform(kind="log", scale=50.0)
    v = np.array([0.0, 1e-3, 10.0, 5e4])
    np.testing.assert_allclose(t.inverse(t.forward(v)), v, rtol=1e-13, atol=1e-15)
    assert ValueTransform().forward(3.0) == 3.0
    grid = Grid(nodes=[np.linspace(0.0, 1.0, 3)])
    from autorot.ft import FunctionTrain

    train = FunctionTrain.from_full(grid, t.forward(np.array([0.0, 10.0, 100.0])))
    tv = TransformedValue(train, t)
    np.testing.assert_allclose(tv.evaluate_indices(np.array([[0], [1], [2]])), [0.0, 10.0, 100.0], rtol=1e-12)
    with pytest.raises(ValueError, match="kind"):
        ValueTransform(kind="sqrt")


def test_exceedance_terminal_cost_is_zero_inside_the_aim_continuous_and_linear_outside():
    p = Problem(landing_penalty="exceedance", unsafe_landing_cost=1000.0)
    omega = p.model.vehicle.rotor_speed_nominal

    def psi(vz, vx=0.0, theta=0.0, q=0.0):
        return float(p.terminal_cost(p.normalize(np.array([0.0, vx, vz, theta, q, omega]))))

    assert psi(1.5, 2.5, math.radians(10.0), math.radians(8.0)) == 0.0  # the aim itself
    assert psi(-3.0) == 0.0  # a climbing contact is not a hard landing
    assert psi(2.0) == pytest.approx(250.0, rel=1e-12)  # 0.5 m/s over the aim, per 2 m/s limit
    assert psi(3.5) - psi(2.5) == pytest.approx(500.0, rel=1e-12)  # linear
    assert psi(1.5, vx=-3.5) == pytest.approx(1000.0 / 3.0, rel=1e-12)  # |v_x| 1 m/s over the aim, per 3 m/s limit
    with pytest.raises(ValueError, match="landing_aim"):
        Problem(landing_aim=(2.5, 2.5, 0.1, 0.1))


def test_soft_faces_penalise_only_the_layers_inside_the_non_ground_faces():
    p = Problem(faces="soft", face_cost=2000.0, face_layer=0.1)
    mid = 0.5 * (p.lower + p.upper)
    mid[0] = -0.5
    assert float(p.face_penalty(mid)) == 0.0
    on_ground = mid.copy()
    on_ground[0] = 0.0
    assert float(p.face_penalty(on_ground)) == 0.0  # the ground is not a face to keep away from
    for k in range(1, 6):
        x = mid.copy()
        x[k] = p.upper[k]
        assert float(p.face_penalty(x)) == pytest.approx(2000.0, rel=1e-12)
        x[k] = p.upper[k] - 0.05 * (p.upper[k] - p.lower[k])  # half-way into the layer
        assert float(p.face_penalty(x)) == pytest.approx(500.0, rel=1e-9)
    top = mid.copy()
    top[0] = p.lower[0]
    assert float(p.face_penalty(top)) == pytest.approx(2000.0, rel=1e-12)
    u = np.zeros(2)
    clamped = Problem(faces="clamped")
    assert float(p.stage_cost(top, u)) == pytest.approx(float(clamped.stage_cost(top, u)) + 2000.0, rel=1e-12)


def test_scheme_settings_defaults_bounds_and_event_codes():
    s = SemiLagrangian()
    # the documented defaults (planner.md sec. 7: 0.25 s on a full grid)
    assert (s.dt, s.dt_min, s.ground_steps, s.integrator) == (0.25, 0.05, 3.0, "heun")
    assert s.drift_evaluations() == 2 and SemiLagrangian(integrator="euler").drift_evaluations() == 1
    SemiLagrangian(dt=0.1, dt_min=0.1, ground_steps=1.0)  # the closed ends of the ranges are allowed
    bad = [
        ({"dt": 0.0}, r"dt = 0.0 s: must be finite and > 0"),
        ({"dt": math.inf}, r"dt = inf s"),
        ({"dt_min": 0.0}, r"dt_min = 0.0 s: must be in \(0, dt = 0.25\]"),
        ({"dt": 0.1, "dt_min": 0.2}, r"dt_min = 0.2 s"),
        ({"ground_steps": 0.99}, r"ground_steps = 0.99: must be >= 1"),
        ({"ground_steps": math.inf}, r"ground_steps = inf"),
        ({"integrator": "rk4"}, r"integrator = 'rk4'"),
    ]
    for kwargs, message in bad:
        with pytest.raises(ValueError, match=message):
            SemiLagrangian(**kwargs)
    assert len({CONTINUE, GROUND, FACE}) == 3  # the step's events are told apart

"""The semi-Lagrangian scheme: its step, its crossings, exact and convergent values on known problems."""

import dataclasses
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


def test_beyond_limit_slope_steepens_the_exceedance_past_each_limit_only():
    p = Problem(unsafe_landing_cost=1000.0, beyond_limit_slope=10.0)
    base = Problem(unsafe_landing_cost=1000.0)
    omega = p.model.vehicle.rotor_speed_nominal

    def psi(problem, vz, vx=0.0, theta=0.0, q=0.0):
        return float(problem.terminal_cost(problem.normalize(np.array([0.0, vx, vz, theta, q, omega]))))

    for args in ((1.9,), (1.5, 2.9), (1.0, 0.0, math.radians(11.9)), (1.0, 0.0, 0.0, math.radians(9.9))):
        assert psi(p, *args) == psi(base, *args)  # inside the limits: the default's cost
    assert psi(p, 2.5) == pytest.approx(500.0 + 10.0 * 250.0, rel=1e-12)  # 0.5 m/s past the 2 m/s limit
    assert psi(p, 1.5, vx=-3.6) - psi(base, 1.5, vx=-3.6) == pytest.approx(10.0 * 200.0, rel=1e-12)
    assert psi(p, 1.5, theta=math.radians(13.2)) == pytest.approx(1000.0 * (3.2 + 10.0 * 1.2) / 12.0, rel=1e-12)
    assert Problem(beyond_limit_slope=0.0).digest == Problem().digest  # the default: files of before still fit
    assert p.digest != base.digest
    with pytest.raises(ValueError, match="beyond_limit_slope"):
        Problem(beyond_limit_slope=-1.0)


def test_wheel_depth_cost_charges_the_lowest_wheel_below_the_ground_only():
    """With the reference point's height, a nose-up state near the ground puts the tail wheel below it:
    D(24 deg) = 3.02 m (wheel_offset's docstring, from the S-58's gear), so at 1 m the depth is 2.02 m."""
    from autorot.model.longitudinal import wheel_offset

    p, base = Problem(wheel_depth_cost=100.0), Problem()
    omega = p.model.vehicle.rotor_speed_nominal
    u = np.zeros(2)

    def extra(problem, height, theta_deg):
        x = problem.normalize(np.array([-height, 10.0, 1.0, math.radians(theta_deg), 0.0, omega]))
        return float(problem.stage_cost(x, u) - base.stage_cost(base.normalize(problem.denormalize(x)), u))

    d24 = float(wheel_offset(math.radians(24.0), p.model.vector))
    assert d24 == pytest.approx(3.02, abs=0.01)
    assert extra(p, 1.0, 24.0) == pytest.approx(100.0 * (d24 - 1.0) ** 2, rel=1e-9)
    assert extra(p, 3.5, 24.0) == 0.0 and extra(p, 0.5, 0.0) == 0.0  # the wheels above the ground
    wheel = Problem.with_touchdown("wheel", wheel_depth_cost=100.0)  # z is the lowest wheel's: never below
    x = wheel.normalize(np.array([-0.2, 10.0, 1.0, math.radians(30.0), 0.0, omega]))
    assert float(wheel.stage_cost(x, u) - Problem.with_touchdown("wheel").stage_cost(x, u)) == 0.0
    assert Problem(wheel_depth_cost=0.0).digest == base.digest
    with pytest.raises(ValueError, match="wheel_depth_cost"):
        Problem(wheel_depth_cost=-1.0)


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


# ---------------------------------------------------------------- the settings as an API
def test_scheme_settings_are_keyword_only_immutable_and_refused_with_one_full_line():
    # immutable: sl_bellman's default SemiLagrangian() is one object shared by every call
    s = SemiLagrangian()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.dt = 0.1
    assert SemiLagrangian(dt=0.1, dt_min=0.1) == SemiLagrangian(dt=0.1, dt_min=0.1)
    assert hash(SemiLagrangian(dt=0.1, dt_min=0.1)) == hash(SemiLagrangian(dt=0.1, dt_min=0.1))
    with pytest.raises(TypeError):
        SemiLagrangian(0.1)  # keyword-only: SemiLagrangian(0.1, 0.05) would silently swap meanings
    full = [
        ({"dt": -1.0}, r"^SemiLagrangian\.dt = -1\.0 s: must be finite and > 0$"),
        ({"dt_min": 0.3}, r"^SemiLagrangian\.dt_min = 0\.3 s: must be in \(0, dt = 0\.25\]$"),
        ({"ground_steps": 0.5}, r"^SemiLagrangian\.ground_steps = 0\.5: must be >= 1$"),
        ({"integrator": "rk4"}, r"^SemiLagrangian\.integrator = 'rk4': expected 'heun' or 'euler'$"),
    ]
    for kwargs, message in full:
        with pytest.raises(ValueError, match=message):
            SemiLagrangian(**kwargs)


# ---------------------------------------------------------------- the step: its length and its crossings
class FastDrift(ConstantDrift):
    """ConstantDrift with the height moving at ``speed`` (not 1, so that speed and 1/speed differ)."""

    def __init__(self, faces="absorbing", speed=2.0):
        super().__init__(faces)
        self.speed = speed

    def drift(self, xn, un):
        b = super().drift(xn, un)
        return b * np.array([self.speed, 1.0])


def test_step_near_the_ground_is_the_time_to_ground_over_ground_steps_clipped_to_dt_min_dt():
    # time to ground at speed 0.5 from height h: 2 h; the step is 2 h / 4, clipped to [0.02, 0.2]
    p = FastDrift("clamped", speed=0.5)
    scheme = SemiLagrangian(dt=0.2, dt_min=0.02, ground_steps=4.0, integrator="euler")
    heights = np.array([0.9, 0.3, 0.1, 0.02, 0.004])
    x = np.stack([-heights, np.zeros(5)], axis=-1)[:, None, :]
    st = sl_step(p, x, np.zeros((5, 1, 1)), scheme)
    step = np.array([0.2, 0.15, 0.05, 0.02, 0.02])  # 0.45 clipped to dt, 0.15, 0.05, 0.01 and 0.002 to dt_min
    # the lowest reaches the ground inside its dt_min step, after 2 h = 0.008 s
    np.testing.assert_allclose(st.duration[:, 0], [0.2, 0.15, 0.05, 0.02, 0.008], rtol=1e-12)
    assert st.event[:, 0].tolist() == [CONTINUE, CONTINUE, CONTINUE, CONTINUE, GROUND]
    np.testing.assert_allclose(st.end[:4, 0, 0], -heights[:4] + 0.5 * step[:4], rtol=1e-12)
    # a problem without an absorbing face always takes dt, for every (state, control) pair of the batch
    nof = FastDrift("clamped", speed=0.5)
    nof.absorbing_face = None
    st = sl_step(nof, np.zeros((2, 1, 2)) - 0.5, np.zeros((2, 3, 1)), scheme)
    assert st.duration.shape == (2, 3) and np.all(st.duration == 0.2)
    np.testing.assert_allclose(st.end[..., 0], -0.5 + 0.5 * 0.2, rtol=1e-12)


def test_lower_faces_are_exits_too_and_the_ground_wins_a_tie():
    scheme = SemiLagrangian(dt=0.25, dt_min=0.25, integrator="euler")
    p = ConstantDrift("absorbing")
    # x2 = -0.95 moving down at 0.5: it meets the lower face x2 = -1 after 0.1 s, at x1 = -0.5
    st = sl_step(p, np.array([[[-0.6, -0.95]]]), np.array([[[-1.0]]]), scheme)
    assert st.event[0, 0] == FACE and st.duration[0, 0] == pytest.approx(0.1, rel=1e-12)
    np.testing.assert_allclose(st.end[0, 0], [-0.5, -1.0], rtol=1e-12)
    # ground and exit face met at the same instant, 0.125 s (binary fractions: an exact tie): a landing, judged
    # by the terminal cost
    st = sl_step(p, np.array([[[-0.125, 0.9375]]]), np.array([[[1.0]]]), scheme)
    assert st.event[0, 0] == GROUND and st.duration[0, 0] == 0.125
    np.testing.assert_array_equal(st.end[0, 0], [0.0, 1.0])


class LowerGround(ConstantDrift):
    """The mirror problem: height x1 in [0, 1] falling at 1, the ground the *lower* face x1 = 0; x2 in [0.5, 2]."""

    lower = np.array([0.0, 0.5])
    upper = np.array([1.0, 2.0])
    absorbing_face = (0, -1)

    def drift(self, xn, un):
        return -super().drift(xn, un)

    def absorbing(self, xn):
        return np.asarray(xn, float)[..., 0] <= 0.0


def test_the_crossing_lies_exactly_on_the_ground_whichever_face_it_is(rng):
    scheme = SemiLagrangian(dt=0.25, dt_min=0.25, integrator="euler")
    h = rng.uniform(0.001, 0.2, 200)
    u = np.full((200, 1, 1), 0.3)
    # ground as the upper face of x1 (x1 = 0 from below, above x2's upper bound -0.2, so that no other bound
    # stands in for it) at speed 1.3: x + (0 - x) / delta * delta is a round-off away from 0 for most heights,
    # the step must still end on the ground itself
    p = FastDrift("clamped", speed=1.3)
    p.upper = np.array([0.0, -0.2])
    st = sl_step(p, np.stack([-h, np.full(200, -0.5)], axis=-1)[:, None, :], u, scheme)
    assert np.all(st.event == GROUND) and np.all(st.end[:, 0, 0] == 0.0)
    np.testing.assert_allclose(st.duration[:, 0], h / 1.3, rtol=1e-12)
    np.testing.assert_allclose(st.end[:, 0, 1], -0.5 + 0.5 * 0.3 * h / 1.3, rtol=1e-12)
    # the mirror problem: the ground is the lower face x1 = 0; x2 stays where the flow takes it
    q = LowerGround("clamped")
    st = sl_step(q, np.stack([h, np.ones(200)], axis=-1)[:, None, :], u, scheme)
    assert np.all(st.event == GROUND) and np.all(st.end[:, 0, 0] == 0.0)
    np.testing.assert_allclose(st.end[:, 0, 1], 1.0 - 0.5 * 0.3 * h, rtol=1e-12)


# ---------------------------------------------------------------- the Bellman objective and operator
class Discounted(ConstantDrift):
    """ConstantDrift with a discount and a stage cost that depends on the state and the control."""

    discount = 0.7

    def stage_cost(self, xn, un):
        return 2.0 + np.asarray(xn, float)[..., 1] + np.asarray(un, float)[..., 0] ** 2


def test_q_value_is_stage_cost_times_duration_plus_the_discounted_value_after():
    from autorot.dp.semilag import sl_q_values

    p = Discounted("absorbing")
    scheme = SemiLagrangian(dt=0.25, dt_min=0.25, integrator="euler")
    values = lambda pts: 3.0 + pts[:, 0] - 2.0 * pts[:, 1]  # noqa: E731
    x = np.array([[-0.6, 0.2], [-0.1, 0.0], [-0.6, 0.95]])
    u = np.array([[[0.4]], [[1.0]], [[1.0]]])
    q = sl_q_values(p, x, u, values, scheme)[:, 0]
    # continues for 0.25 s to (-0.35, 0.25): g = 2 + 0.2 + 0.16
    g, s = 2.36, 0.25
    assert q[0] == pytest.approx(g * s + math.exp(-0.7 * s) * (3.0 - 0.35 - 0.5), rel=1e-12)
    # lands after 0.1 s at x2 = 0.05: psi = 10.05
    assert q[1] == pytest.approx(3.0 * 0.1 + math.exp(-0.7 * 0.1) * 10.05, rel=1e-12)
    # leaves through x2 = 1 after 0.1 s: exit cost 100
    assert q[2] == pytest.approx((2.0 + 0.95 + 1.0) * 0.1 + math.exp(-0.7 * 0.1) * 100.0, rel=1e-12)


class Counting(ConstantDrift):
    """ConstantDrift that counts the (state, control) pairs its drift is evaluated at."""

    def __init__(self, faces="absorbing"):
        super().__init__(faces)
        self.pairs = 0

    def drift(self, xn, un):
        b = super().drift(xn, un)
        self.pairs += int(np.prod(b.shape[:-1]))
        return b


@pytest.mark.parametrize("integrator", ["heun", "euler"])
def test_bellman_reports_the_drift_evaluations_it_made_and_none_on_the_ground(integrator):
    scheme = SemiLagrangian(dt=0.25, dt_min=0.05, integrator=integrator)
    values = lambda pts: pts[:, 0] ** 2 + pts[:, 1]  # noqa: E731
    # three points off the ground in 2-D (n != d), one on it
    x = np.array([[-0.8, 0.3], [-0.5, -0.2], [-0.05, -0.5], [0.0, 0.1]])
    for search in (ControlSearch(coarse=5, zooms=0), ControlSearch(coarse=4, zoom=3, zooms=2)):
        p = Counting()
        v, u, calls = sl_bellman(p, x, values, scheme=scheme, search=search)
        assert calls == p.pairs > 0
        assert v.shape == (4,) and u.shape == (4, 1) and np.all(np.isfinite(u[:3])) and np.isnan(u[3, 0])
    # a single point off the ground is solved, not returned as psi
    p = Counting()
    v1, u1, calls = sl_bellman(p, x[:1], values, scheme=scheme, search=ControlSearch(coarse=5, zooms=0))
    assert calls == p.pairs == 5 * (2 if integrator == "heun" else 1)
    assert v1[0] == pytest.approx(v[0], rel=1e-12) and v1[0] != p.terminal_cost(x[0])
    # only ground points: their psi, and no drift evaluated
    p = Counting()
    v, u, calls = sl_bellman(p, x[3:], values, scheme=scheme)
    assert calls == 0 == p.pairs and v[0] == p.terminal_cost(x[3]) and np.isnan(u[0, 0])


def test_bellman_incumbent_wins_a_tie():
    # drift and costs independent of the control: every control gives the same q, so the incumbent is kept
    class Indifferent(ConstantDrift):
        def drift(self, xn, un):
            return super().drift(xn, 0.0 * np.asarray(un, float))

    values = lambda pts: pts[:, 0] + pts[:, 1]  # noqa: E731
    x = np.array([[-0.8, 0.3], [-0.5, -0.2], [-0.6, 0.0]])
    incumbent = np.array([[0.37], [np.nan], [-0.81]])
    search = ControlSearch(coarse=5, zooms=0)
    v, u, _ = sl_bellman(Indifferent(), x, values, search=search, incumbent=incumbent)
    assert u[0, 0] == 0.37 and u[2, 0] == -0.81
    assert -1.0 <= u[1, 0] <= 1.0  # no incumbent: a grid control
    v0, _, _ = sl_bellman(Indifferent(), x, values, search=search)
    np.testing.assert_allclose(v, v0, rtol=1e-14)

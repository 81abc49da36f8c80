"""Steady wind and mass in the 3-DOF model: a steady wind is a change of frame (exact), still air is the model
as it was before the wind entries (bit for bit, and the same digests), the mass enters the force balance."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from autorot.dp import Problem
from autorot.model import ModelOptions, ModelParams, State, induced_velocity, loads, rhs
from autorot.model.longitudinal import rk4
from autorot.model.trim import trim_autorotation, trim_level

P = ModelParams()
OM0 = P.vehicle.rotor_speed_nominal
BOX_LO = np.array([-120.0, -5.0, -5.0, np.radians(-30), -0.5, 0.6 * OM0])
BOX_HI = np.array([0.0, 30.0, 25.0, np.radians(30), 0.5, 1.15 * OM0])
U_LO, U_HI = np.radians([-2.0, -10.0]), np.radians([16.0, 10.0])
# rhs of 64 seeded box states for each torque option, written by the model before it had wind entries
# (git commit 57be225; default_rng(21), the box above, x then u drawn as here)
STILL_AIR = Path(__file__).parent / "data" / "still_air_rhs.npz"


def box_samples(rng, n):
    return rng.uniform(BOX_LO, BOX_HI, (n, 6)), rng.uniform(U_LO, U_HI, (n, 2))


# ---------------------------------------------------------------- still air is the model as it was
@pytest.mark.parametrize("torque", ["exact", "paper", "energy"])
def test_still_air_rhs_is_the_model_before_the_wind_bit_for_bit(torque):
    ref = np.load(STILL_AIR, allow_pickle=False)
    rng = np.random.default_rng(21)
    x, u = box_samples(rng, 64)
    np.testing.assert_array_equal(x, ref["x"])  # the states of the file, redrawn
    for wind in ({}, {"wind_x": 0.0, "wind_z": 0.0}, {"wind_x": -0.0, "wind_z": -0.0}):
        params = ModelParams(options=ModelOptions(torque=torque), **wind)
        np.testing.assert_array_equal(rhs(ref["x"], ref["u"], params), ref[f"xdot_{torque}"])


def test_still_air_digests_are_unchanged_and_a_wind_changes_them():
    # the digest of the default model and of the problem with the 60 % rotor box before the wind entries (commit
    # 57be225), and of the default problem (its 62 % rotor box): the packaged value function is checked against it
    assert ModelParams().digest == "b902f7bc5026815320343dbd2be27b19356490a80f947441b5e648aa8c3f3c37"
    old_box = Problem(rotor_speed_range=(0.6, 1.15))
    assert old_box.digest == "03080eaaed7fc35cff7adccceaa91e00e30a681ab94a1469865bbc4a19dd8538"
    assert Problem().digest == "b18a7221a3ddd6e528aeff8e8a5eea07ea4f73750c3a187240fcf82170f76785"
    assert Problem(model=ModelParams(wind_x=-0.0, wind_z=0.0)).digest == Problem().digest
    digests = {ModelParams(wind_x=w).digest for w in (-3.0, 3.0)} | {ModelParams(wind_z=1.0).digest}
    assert len(digests) == 3 and ModelParams().digest not in digests
    assert ModelParams(wind_x=2.0) == ModelParams(wind_x=2.0) != ModelParams(wind_x=2.5)


def test_a_wind_is_kept_as_a_float_and_minus_zero_as_zero():
    # one wind, one vector, one digest: the integer 2 is the float 2.0, and -0.0 (equal to 0.0 but with other
    # bytes) is stored as 0.0 in a windy model too, where the wind entries enter the digest
    assert type(ModelParams(wind_x=2).wind_x) is float and type(ModelParams(wind_z=-1).wind_z) is float
    assert ModelParams(wind_x=2, wind_z=-1).digest == ModelParams(wind_x=2.0, wind_z=-1.0).digest
    assert ModelParams(wind_x=3.0, wind_z=-0.0).digest == ModelParams(wind_x=3.0, wind_z=0.0).digest
    assert ModelParams(wind_x=-0.0, wind_z=1.0).digest == ModelParams(wind_x=0.0, wind_z=1.0).digest


# ---------------------------------------------------------------- a steady wind is a change of frame
@pytest.mark.parametrize(("wx", "wz"), [(5.0, 0.0), (-7.5, 0.0), (3.0, -1.5), (-4.0, 2.0)])
def test_steady_wind_is_a_change_of_frame_exactly(rng, wx, wz):
    """Flying at ground velocity (V_x, V_z) in wind (W_x, W_z) meets the air at (V_x - W_x, V_z - W_z): every
    force, moment and torque, hence every acceleration, equals that of still air at that velocity. Exact:
    the model subtracts the wind once, the same float operation as the still-air input's."""
    x, u = box_samples(rng, 500)
    windy = ModelParams(wind_x=wx, wind_z=wz)
    x_air = x.copy()
    x_air[:, State.VX] -= wx
    x_air[:, State.VZ] -= wz
    d_wind, d_still = rhs(x, u, windy), rhs(x_air, u, P)
    np.testing.assert_array_equal(d_wind[:, 1:], d_still[:, 1:])
    np.testing.assert_array_equal(d_wind[:, State.Z], x[:, State.VZ])  # the kinematics stay ground-relative
    lw, ls = loads(x, u, windy), loads(x_air, u, P)
    for f in dataclasses.fields(lw):
        np.testing.assert_array_equal(getattr(lw, f.name), getattr(ls, f.name), err_msg=f.name)


def test_compiled_rk4_in_wind_is_the_numpy_expression_bit_for_bit(rng):
    x, u = box_samples(rng, 50)
    x[:, State.Z] = -60.0
    windy = ModelParams(wind_x=-4.0, wind_z=0.5)
    dt = 0.05
    k1 = rhs(x, u, windy)
    k2 = rhs(x + 0.5 * dt * k1, u, windy)
    k3 = rhs(x + 0.5 * dt * k2, u, windy)
    k4 = rhs(x + dt * k3, u, windy)
    np.testing.assert_array_equal(rk4(x, u, dt, windy), x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


def test_a_wind_changes_the_loads_where_still_air_would_not():
    # hovering over the ground in a 10 m/s headwind is 10 m/s forward flight: drag pushes the aircraft back
    x = np.array([-60.0, 0.0, 0.0, 0.0, 0.0, OM0])
    ld = loads(x, np.radians([8.0, 0.0]), ModelParams(wind_x=-10.0))
    assert float(ld.drag) == pytest.approx(0.5 * 1.225 * 3.55 * 100.0, rel=1e-12)  # D_F = rho f V^2 / 2, V = 10
    assert float(ld.advance_ratio) == pytest.approx(10.0 / (OM0 * P.vehicle.rotor_radius), rel=1e-12)


# ---------------------------------------------------------------- headwind: less ground speed for the same flight
@pytest.mark.parametrize("wind", [-5.0, 4.0])
def test_steady_autorotation_in_wind_is_the_still_air_one_at_the_air_speed(wind):
    """Steady autorotation at ground speed V in a wind W is still-air autorotation at air speed V - W: the
    same descent rate, attitude and controls. So the minimum-descent air speed (~25 m/s, model.md sec. 5) is
    flown at 20 m/s over the ground in a 5 m/s headwind."""
    windy = ModelParams(wind_x=wind)
    for air_speed in (15.0, 25.0):
        a, b = trim_autorotation(air_speed + wind, windy), trim_autorotation(air_speed, P)
        # root-finder tolerance: residuals below 1e-9 on accelerations of O(1)
        assert a.descent_rate == pytest.approx(b.descent_rate, abs=1e-7)
        assert a.theta == pytest.approx(b.theta, abs=1e-8)
        assert a.collective == pytest.approx(b.collective, abs=1e-8)
        assert a.cyclic == pytest.approx(b.cyclic, abs=1e-8)


def test_headwind_lowers_the_steady_descent_at_low_ground_speed():
    """Over the landing spot (ground speed 0.5 m/s) a headwind supplies the air speed that translational
    lift needs: the steady autorotative descent falls from 17.1 m/s (still air, model.md sec. 5) to 12.9 m/s
    in a 9.5 m/s headwind (the still-air value at 10 m/s)."""
    still = trim_autorotation(0.5, P).descent_rate
    windy = trim_autorotation(0.5, ModelParams(wind_x=-9.5)).descent_rate
    assert still == pytest.approx(17.1, abs=0.4)
    assert windy == pytest.approx(12.9, abs=0.4)
    rates = [trim_autorotation(0.5, ModelParams(wind_x=-w)).descent_rate for w in (0.0, 3.0, 6.0, 9.5)]
    assert np.all(np.diff(rates) < 0.0)


def test_headwind_lowers_the_hover_power_over_the_ground():
    # holding station in a 10 m/s headwind is flying at 10 m/s air speed: less induced power than hover
    hover = trim_level(0.0, P).power
    station = trim_level(0.0, ModelParams(wind_x=-10.0)).power
    assert station == pytest.approx(trim_level(10.0, P).power, rel=1e-7)
    assert station < 0.85 * hover


# ---------------------------------------------------------------- mass
@pytest.mark.parametrize("factor", [0.9, 1.0, 1.1])
def test_hover_thrust_balance_scales_with_the_mass(factor):
    """In hover the rotor carries the weight: the vertical component of T and H equals m g, and the ideal
    induced velocity is momentum theory's sqrt(T / (2 rho A)) (f_I = 1 at zero inflow velocity)."""
    v = P.vehicle
    params = ModelParams(vehicle=dataclasses.replace(v, mass=factor * v.mass))
    t = trim_level(0.0, params)
    ld = loads(t.state, t.control, params)
    lift = float(ld.thrust) * np.cos(t.theta) - float(ld.h_force) * np.sin(t.theta)
    assert lift == pytest.approx(factor * v.mass * v.gravity, rel=1e-9)  # trim residual 1e-9 m/s^2
    nu_h = np.sqrt(float(ld.thrust) / (2.0 * v.air_density * v.disc_area))
    assert float(induced_velocity(t.state, t.control, params)) == pytest.approx(nu_h, rel=1e-10)
    base = trim_level(0.0, P)
    if factor > 1.0:
        assert t.collective > base.collective and t.power > base.power
    if factor < 1.0:
        assert t.collective < base.collective and t.power < base.power


def test_a_mass_change_flows_through_to_the_acceleration():
    # the same state and controls (hover trim of the nominal mass) at 10 % more mass: the loads do not depend
    # on the mass, so the net vertical force m0 g now accelerates 1.1 m0: v_z' = g (1 - 1/1.1)
    v = P.vehicle
    t = trim_level(0.0, P)
    heavy = ModelParams(vehicle=dataclasses.replace(v, mass=1.1 * v.mass))
    d = rhs(t.state, t.control, heavy)
    assert d[State.VZ] == pytest.approx(v.gravity * (1.0 - 1.0 / 1.1), rel=1e-8)
    assert heavy.digest != P.digest


# ---------------------------------------------------------------- input
@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [({"wind_x": 25.5}, r"wind_x = 25.5 m/s: must be a number in \[-25, 25\] m/s"),
     ({"wind_x": float("nan")}, "wind_x = nan m/s"),
     ({"wind_x": True}, "wind_x = True"),
     ({"wind_x": "3"}, "wind_x = '3'"),
     ({"wind_z": -10.5}, r"wind_z = -10.5 m/s: must be a number in \[-10, 10\] m/s \(vertical, downdraft positive\)")],
)  # fmt: skip
def test_bad_wind_is_one_line_naming_the_value_and_the_range(kwargs, needle):
    with pytest.raises(ValueError, match=needle) as exc:
        ModelParams(**kwargs)
    assert "\n" not in str(exc.value)


# ---------------------------------------------------------------- the compiled planner kernels see the wind
def test_compiled_greedy_search_in_wind_equals_the_numpy_path(rng):
    """The planner's compiled semi-Lagrangian search (planning._fast_policy, built on the model's numba
    functions and the parameter vector) equals the numpy reference sl_bellman on a problem in a headwind with
    8 % more mass (tolerance 1e-10 relative as in tests/planning/test_fast_policy.py: the train contraction's
    summation order), and differs from the still-air search."""
    from autorot.dp.semilag import SemiLagrangian, sl_bellman
    from autorot.ft import FunctionTrain, Grid
    from autorot.planning._fast_policy import CompiledSLPolicy

    heavy = dataclasses.replace(P.vehicle, mass=1.08 * P.vehicle.mass)
    windy, still = Problem(model=ModelParams(vehicle=heavy, wind_x=-4.0)), Problem()
    lo, hi = np.asarray(still.lower), np.asarray(still.upper)
    grid = Grid(nodes=[np.linspace(a, b, 5) for a, b in zip(lo, hi, strict=True)])
    r = [1, 3, 3, 3, 3, 3, 1]
    train = FunctionTrain(grid=grid, cores=[rng.uniform(0.2, 1.0, (r[k], 5, r[k + 1])) for k in range(6)])
    x = rng.uniform(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo), (60, 6))
    scheme = SemiLagrangian()
    q_ref, _, _ = sl_bellman(windy, x, train.evaluate, scheme=scheme)
    q, _, _ = CompiledSLPolicy(windy, train, scheme).bellman(x)
    np.testing.assert_allclose(q, q_ref, rtol=1e-10, atol=0.0)
    q_still, _, _ = CompiledSLPolicy(still, train, scheme).bellman(x)
    assert np.max(np.abs(q_still - q) / np.abs(q)) > 1e-3

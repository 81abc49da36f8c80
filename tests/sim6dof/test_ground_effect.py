"""Ground effect in the 6-DOF inflow (spec B.7): Cheeseman & Bennett's correction, the option that switches it
off, and agreement with the 3-DOF planning model in ground effect.

Reference: I. C. Cheeseman and W. E. Bennett, "The effect of the ground on a helicopter rotor in forward flight",
ARC R&M 3021 (1955). In hover the image rotor lowers the induced velocity at the same thrust by
``f_G = 1 - (R/(4z))^2`` (z: hub height), and the thrust at constant power (induced velocity held) rises by
``T/T_inf = 1/f_G``. The numbers below are that published formula evaluated by hand at the heights named.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from autorot._ground_effect import cheeseman_bennett_factor
from autorot.sim6dof import HelicopterModel, Mode, ModelConfig, Output, State, initial_state, trim_level_flight
from autorot.sim6dof.dynamics import integrate, rhs
from autorot.sim6dof.inflow import ground_effect_inflow
from autorot.sim6dof.rigid_body import quat_normalize, quat_to_dcm
from autorot.sim6dof.trim import level_flight_state

R = 8.53  # m, S-58 rotor radius
Z0 = 4.36  # m, hub height with the wheels on the ground (paper Table 1), the guard of f_G

# Cheeseman & Bennett, thrust ratio at constant power T/T_inf = 1/(1 - (R/4z)^2), at z/R = 0.6 ... 3
CB_THRUST_RATIO = {0.6: 1.210084, 0.75: 1.125000, 1.0: 1.066667, 1.5: 1.028571, 2.0: 1.015873, 3.0: 1.006993}


def hub_height(x, vehicle):
    """Height of the rotor hub above the ground z = 0 from the state's position and attitude, m (independent of
    the simulator's own computation)."""
    c = quat_to_dcm(quat_normalize(np.ascontiguousarray(x[State.Q0 : State.Q3 + 1])))
    r_hub = np.array([-vehicle.hub_aft_of_cg, 0.0, -vehicle.hub_height_above_cg])
    return -(x[State.Z] + (c @ r_hub)[2])


def cb_factor(h):
    """The Cheeseman-Bennett hover factor written out here (the test's own oracle), h >= z0."""
    return 1.0 - (R / (4.0 * h)) ** 2


@pytest.fixture(scope="module")
def model_off(vehicle):
    return HelicopterModel.from_vehicle(vehicle, ModelConfig(ground_effect=False))


@pytest.fixture(scope="module")
def hover_ige(model):
    """Power-on hover trims of the 6-DOF model with the lowest wheel 0.5 m and 3 m above the ground (~3 s each)."""
    return {hw: trim_level_flight(model, 0.0, height_m=hw) for hw in (0.5, 3.0)}


# ------------------------------------------------------------------------------------------------------------
# the factor itself
# ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("z_over_r", sorted(CB_THRUST_RATIO))
def test_factor_gives_the_published_thrust_ratio(z_over_r):
    # the compiled path the blades use: v0 -> f_G v0; 1/f_G is Cheeseman & Bennett's T/T_inf at constant power.
    # 1e-5: the table's 7 digits; a coefficient 10 % off moves the ratio by >= 1.4e-3 (at z/R = 3: 7e-4)
    v_eff, f_g = ground_effect_inflow(10.0, z_over_r * R, R, Z0, 1.0)
    assert v_eff == pytest.approx(10.0 * f_g, rel=1e-15)
    assert 1.0 / f_g == pytest.approx(CB_THRUST_RATIO[z_over_r], rel=1e-6)


def test_off_is_exactly_one():
    for h in (-50.0, 0.0, 1.0, Z0, 5.0, 1e3, 1e9):
        v_eff, f_g = ground_effect_inflow(10.2, h, R, Z0, 0.0)
        assert f_g == 1.0 and v_eff == 10.2


@given(st.floats(-1e4, 1e8), st.floats(-1e4, 1e8))
def test_factor_is_finite_bounded_and_monotone_everywhere(h1, h2):
    lo = cb_factor(Z0)
    f1 = ground_effect_inflow(1.0, h1, R, Z0, 1.0)[1]
    f2 = ground_effect_inflow(1.0, h2, R, Z0, 1.0)[1]
    assert math.isfinite(f1) and lo <= f1 <= 1.0
    if h1 <= h2:
        assert f1 <= f2
    if h1 <= Z0:  # held at the on-ground value below the wheels' contact (never the singularity at R/4)
        assert f1 == pytest.approx(lo, rel=1e-15)


def test_factor_is_continuous_at_the_guard_and_tends_to_one():
    lo = ground_effect_inflow(1.0, Z0, R, Z0, 1.0)[1]
    assert lo == pytest.approx(0.7608, abs=1e-4)  # model.md sec. 3: f_G = 0.761 at touchdown
    slope = 2.0 * (R / 4.0) ** 2 / Z0**3  # d f_G / dh at z0
    for eps in (1e-3, 1e-6, 1e-9):
        assert ground_effect_inflow(1.0, Z0 + eps, R, Z0, 1.0)[1] - lo == pytest.approx(slope * eps, rel=1e-2)
        assert ground_effect_inflow(1.0, Z0 - eps, R, Z0, 1.0)[1] == lo
    for h, tol in ((100.0 * R, 1e-5), (1e4 * R, 1e-9)):
        assert 0.0 < 1.0 - ground_effect_inflow(1.0, h, R, Z0, 1.0)[1] < tol


def test_one_definition_with_the_3dof_model(vehicle):
    # until the 3-DOF model calls autorot._ground_effect itself, its eq 12 must be the same function bit for bit
    from autorot.model import ModelOptions, ModelParams
    from autorot.model.rotor import ground_effect_factor

    assert (vehicle.rotor_radius, vehicle.hub_height_on_ground) == (R, Z0)

    z = np.linspace(-200.0, 3.0, 2001)  # 3-DOF z = -height of the wheels; > 0 is below the ground
    for on in (True, False):
        p = ModelParams(options=ModelOptions(ground_effect=on)).vector
        np.testing.assert_array_equal(
            ground_effect_factor(z, p), cheeseman_bennett_factor(R, Z0 - z, Z0, 1.0 if on else 0.0)
        )


# ------------------------------------------------------------------------------------------------------------
# the option
# ------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", ["yes", 1, None, 1.0])
def test_option_is_validated(bad):
    with pytest.raises(ValueError, match=r"ground_effect = .*expected True or False"):
        ModelConfig(ground_effect=bad)


def test_vehicle_whose_hub_sits_below_r_over_4_is_refused(vehicle):
    low = dataclasses.replace(vehicle, hub_height_on_ground=0.2 * vehicle.rotor_radius)
    with pytest.raises(ValueError, match="hub_height_on_ground = .* must exceed R/4"):
        HelicopterModel.from_vehicle(low)
    HelicopterModel.from_vehicle(low, ModelConfig(ground_effect=False))  # the paper's setting needs no z0


@pytest.mark.parametrize("bad", [-1.0, 0.0, float("nan"), "3"])
def test_trim_height_is_validated(model, bad):
    with pytest.raises(ValueError, match="height_m = "):
        trim_level_flight(model, 0.0, height_m=bad)


def _pin_state(model):
    x = level_flight_state(model, 10.0, 0.01, -0.03)
    x[State.Z] = 0.0
    c = quat_to_dcm(quat_normalize(np.ascontiguousarray(x[State.Q0 : State.Q3 + 1])))
    x[State.Z] = -2.0 - float(np.max(model.gear @ c[2, :]))  # lowest wheel 2 m up: deep in ground effect
    return x, np.array([math.radians(7.0), 0.01, -0.02, math.radians(9.0)])


def test_option_off_reproduces_the_model_without_ground_effect(model, model_off):
    # pinned from the simulator before ground effect existed (the same state and controls, engine off):
    # main-rotor thrust and torque, the inflow derivatives, the lambda_0 mass flow and the wake skew
    x, u = _pin_state(model)
    xd, out = rhs(x, u, int(Mode.ENGINE_OFF), model_off.args())
    assert out[Output.THRUST] == pytest.approx(3.8348012295951252e04, rel=1e-12)
    assert out[Output.ROTOR_TORQUE] == pytest.approx(2.3497630869551220e04, rel=1e-12)
    assert out[Output.V_EFF] == pytest.approx(1.0199586950879768e01, rel=1e-12)
    assert out[Output.CHI] == pytest.approx(7.6039179933116141e-01, rel=1e-12)
    np.testing.assert_allclose(
        xd[State.INFLOW_0 : State.INFLOW_C + 1], [-1.1187057313760681e01, -8.9283129367045326e00,
                                                  8.0366858139270064e01], rtol=1e-12)  # fmt: skip
    assert out[Output.GROUND_EFFECT] == 1.0
    # without ground effect nothing depends on the height: the same state 2 km up gives the same derivative
    x_high = x.copy()
    x_high[State.Z] -= 2000.0
    xd_high, out_high = rhs(x_high, u, int(Mode.ENGINE_OFF), model_off.args())
    np.testing.assert_array_equal(xd_high, xd)
    np.testing.assert_array_equal(out_high, out)
    # with it (the default) the same state is in ground effect: less inflow, more thrust
    xd_on, out_on = rhs(x, u, int(Mode.ENGINE_OFF), model.args())
    assert out_on[Output.GROUND_EFFECT] == pytest.approx(cb_factor(hub_height(x, model.vehicle)), rel=1e-12)
    assert out_on[Output.THRUST] > 1.1 * out[Output.THRUST]


# ------------------------------------------------------------------------------------------------------------
# the 6-DOF model in ground effect
# ------------------------------------------------------------------------------------------------------------
def test_factor_follows_the_hub_height_and_stays_finite_to_below_the_ground(model, vehicle, trims):
    tr = trims(0.0)
    fs = []
    for hw in (-2.0, -0.5, 0.0, 0.2, 0.5, 1.0, 3.0, 10.0, 30.0, 1000.0):
        x = initial_state(model, tr, hw)
        xd, out = rhs(x, tr.controls, int(Mode.ENGINE_OFF), model.args())
        assert np.all(np.isfinite(xd)) and np.all(np.isfinite(out))
        h = hub_height(x, vehicle)
        assert out[Output.GROUND_EFFECT] == pytest.approx(cb_factor(max(h, Z0)), rel=1e-12), hw
        fs.append(out[Output.GROUND_EFFECT])
    assert np.all(np.diff(fs) >= 0.0) and fs[-1] > 1.0 - 1e-5


@pytest.mark.parametrize("hw", [0.5, 3.0])
def test_hover_inflow_in_ground_effect_is_cheeseman_bennett(hover_ige, trims, vehicle, hw):
    # steady hover at the same thrust (the weight): the induced velocity the blades see is f_G times the one out
    # of ground effect, f_G from the hub's height; thrust per unit induced power rises by 1/f_G (Cheeseman &
    # Bennett's T/T_inf). Measured at hw 0.5 m (hub 4.96 m): ratio 0.81498 against 0.81491. 5e-4: the two trims'
    # thrusts differ by 2e-4 (v0 ~ sqrt(T)) and each trim's tolerance; a coefficient 10 % off is a 2-4 % error
    tr, oge = hover_ige[hw], trims(0.0)
    assert tr.converged and tr.height_m == hw
    f_g = cb_factor(hub_height(tr.state, vehicle))
    assert tr.outputs[Output.GROUND_EFFECT] == pytest.approx(f_g, rel=1e-9)
    v_ige = tr.outputs[Output.GROUND_EFFECT] * tr.state[State.INFLOW_0]
    v_oge = oge.state[State.INFLOW_0]
    t_ige, t_oge = tr.outputs[Output.THRUST], oge.outputs[Output.THRUST]
    assert t_ige == pytest.approx(t_oge, rel=1e-3)
    assert v_ige / v_oge == pytest.approx(f_g, rel=5e-4)
    assert (t_ige / (t_ige * v_ige)) / (t_oge / (t_oge * v_oge)) == pytest.approx(1.0 / f_g, rel=5e-4)
    # and the uniform state itself is the momentum (VRS-corrected) inflow of that thrust, as out of ground effect
    nu_h = math.sqrt(t_ige / (2 * vehicle.air_density * vehicle.disc_area))
    assert tr.state[State.INFLOW_0] == pytest.approx(vehicle.induced_power_factor * nu_h, rel=2e-3)


@pytest.mark.parametrize("hw", [0.5, 3.0])
def test_hover_in_ground_effect_agrees_with_the_3dof_model(hover_ige, trims, vehicle, hw):
    # the same state in both models: hover at nominal rotor speed with the hub at the same height (the 3-DOF's
    # hub is z0 above its wheels). Measured (6-DOF vs 3-DOF): hw 0.5 m, induced velocity 8.3140 vs 8.3162 m/s,
    # power saved 84.0 vs 83.3 kW; hw 3 m: 9.3686 vs 9.3715 m/s, 37.1 vs 36.8 kW.
    # Tolerances: induced velocity 2e-3 (the models' hover thrusts differ by 7e-4, v ~ sqrt(T)); its ratio to
    # the out-of-ground-effect value 5e-4; the power saved 2 % (the induced part is the same in both, the profile
    # part follows a collective change through different section data, model.md sec. 4 vs the NACA 0012 table).
    from autorot.model import ModelParams
    from autorot.model.longitudinal import loads
    from autorot.model.trim import trim_level

    tr, oge = hover_ige[hw], trims(0.0)
    h = hub_height(tr.state, vehicle)
    p = ModelParams()
    t3, t3_oge = trim_level(0.0, p, height=h - vehicle.hub_height_on_ground), trim_level(0.0, p)
    nu3 = float(loads(t3.state, t3.control, p).induced_velocity)
    nu3_oge = float(loads(t3_oge.state, t3_oge.control, p).induced_velocity)
    v6 = tr.outputs[Output.GROUND_EFFECT] * tr.state[State.INFLOW_0]
    assert v6 == pytest.approx(nu3, rel=2e-3)
    assert v6 / oge.state[State.INFLOW_0] == pytest.approx(nu3 / nu3_oge, rel=5e-4)
    saved6 = oge.main_rotor_power - tr.main_rotor_power
    saved3 = t3_oge.power - t3.power
    assert saved6 == pytest.approx(saved3, rel=0.02)
    assert saved6 == pytest.approx((1.0 - cb_factor(h)) * oge.outputs[Output.THRUST] * oge.state[State.INFLOW_0],
                                   rel=0.05)  # fmt: skip


def test_cushion_at_fixed_collective(model, trims, vehicle):
    # the out-of-ground-effect hover controls held with the wheels 0.5 m up (rotor governed, body held): the
    # inflow settles lower and the thrust rises. The 3-DOF model at the same state and controls gives +14.6 %,
    # the 6-DOF +15.6 % (measured); 10 %: the rise scales with the section lift slope (6.0 /rad in the NACA 0012
    # table, 5.73 /rad in the 3-DOF, model.md sec. 4). Without ground effect the rise is 0.
    from autorot.model import ModelParams
    from autorot.model.longitudinal import loads
    from autorot.model.trim import trim_level

    oge = trims(0.0)
    spr = round(2 * math.pi / (vehicle.rotor_speed_nominal * oge.dt))
    x = initial_state(model, oge, 0.5)
    x, _ = integrate(x, oge.controls, oge.dt, 20 * spr, int(Mode.BODY_FIXED), model.args())
    _, avg = integrate(x, oge.controls, oge.dt, spr, int(Mode.BODY_FIXED), model.args())
    rise6 = avg[Output.THRUST] / oge.outputs[Output.THRUST] - 1.0
    p = ModelParams()
    t3 = trim_level(0.0, p)
    x3 = t3.state.copy()
    x3[0] = -(hub_height(x, vehicle) - vehicle.hub_height_on_ground)
    rise3 = float(loads(x3, t3.control, p).thrust / loads(t3.state, t3.control, p).thrust) - 1.0
    assert rise6 == pytest.approx(rise3, rel=0.10)
    assert rise6 > 0.12


# ------------------------------------------------------------------------------------------------------------
# the option through the API and the command line
# ------------------------------------------------------------------------------------------------------------
def test_power_cut_near_the_ground_lands_later_with_the_cushion():
    # out-of-ground-effect hover trim, wheels 1.5 m up, engine cut, controls frozen: with ground effect the
    # thrust first exceeds the weight and the aircraft touches down later than without (measured: 2.00 s
    # against 1.55 s, touchdown v_z 2.44 against 2.55 m/s; f_G 0.872 at the start, 0.776 at touchdown)
    import autorot

    on = autorot.simulate(0.0, 4.0, height_m=1.5)
    off = autorot.simulate(0.0, 4.0, height_m=1.5, ground_effect=False)
    assert off.history.touchdown is not None and on.history.touchdown is not None
    assert on.history.touchdown.t > off.history.touchdown.t + 0.2
    assert np.all(off.history.outputs[:, Output.GROUND_EFFECT] == 1.0)
    assert np.all(on.history.outputs[:, Output.GROUND_EFFECT] < 0.88)
    with pytest.raises(ValueError, match="ground_effect = 'off': expected True or False"):
        autorot.simulate(0.0, 1.0, ground_effect="off")


def test_cli_flag(capsys):
    import json

    from autorot.cli import main

    assert main(["sim", "--speed", "20", "--duration", "0.2", "--no-ground-effect"]) == 0
    assert "no ground effect" in capsys.readouterr().out
    assert main(["sim", "--speed", "20", "--duration", "0.2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["touchdown"] is None


class _Reached(Exception):
    pass


@pytest.mark.parametrize("off", [False, True])
def test_track_flies_the_model_it_is_asked_for(monkeypatch, off):
    # autorot.track and `autorot track` hand the flight a 6-DOF model with or without ground effect (the flight
    # itself is stood in for: what is checked is the plumbing, before any slow work)
    import autorot
    import autorot.analysis.fly
    from autorot.cli import main

    seen = []

    def stand_in(*args, model=None, **kwargs):
        seen.append(model.config.ground_effect)
        raise _Reached

    monkeypatch.setattr(autorot.analysis.fly, "plan_and_track", stand_in)
    with pytest.raises(_Reached):
        autorot.track("6dof", reference="direct", ground_effect=not off)
    with pytest.raises(_Reached):
        main(["track", "--case", "6dof", "--reference", "direct", *(["--no-ground-effect"] if off else [])])
    assert seen == [not off, not off]

"""Simulator, power-cut runs from trim (cross-model rotor decay), touchdown, files and robustness."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_3dof import crossing_time, references

from autorot.sim6dof import (
    ControlSchedule,
    Mode,
    SimConfig,
    SimStatus,
    Simulator,
    State,
    initial_state,
    run_open_loop,
    trim_level_flight,
)
from autorot.sim6dof.dynamics import rhs


@pytest.fixture(scope="module")
def power_cuts(model, trims):
    """Rotor decay after an engine failure with all controls frozen, from hover and from 20 m/s."""
    sim = Simulator(model)
    out = {}
    for key, speed in (("hover", 0.0), ("v20", 20.0)):
        tr = trims(speed)
        x0 = initial_state(model, tr, 1000.0)
        out[key] = sim.run(x0, lambda t, x, u, _u=tr.controls: _u, 2.5, u0=tr.controls)
    return out


@pytest.mark.parametrize("label,ref", references())
def test_rotor_decay_after_power_cut_within_20_percent_of_3dof(power_cuts, label, ref):
    # spec B validation: the rotor-speed decay after a power cut with frozen controls within 20 % of the
    # 3-DOF model's (model.md sec. 5: 90 % Omega at 0.69 s and 80 % at 1.55 s from hover, 90 % at 0.99 s
    # from 20 m/s). The decay rate is compared through these crossing times (rate = 10 % / t_90).
    # The 6-DOF adds the hub/drive inertia (+7 %) and the tail-rotor drive torque (+6 %) to the 3-DOF's
    # I_R Omega_dot = -Q; they roughly cancel.
    h = power_cuts["hover"]
    t90 = crossing_time(h.t, h.rotor_fraction, 0.9)
    t80 = crossing_time(h.t, h.rotor_fraction, 0.8)
    assert t90 == pytest.approx(ref["hover_t90_s"], rel=0.20), label
    assert t80 == pytest.approx(ref["hover_t80_s"], rel=0.20), label
    f = power_cuts["v20"]
    assert crossing_time(f.t, f.rotor_fraction, 0.9) == pytest.approx(ref["v20_t90_s"], rel=0.20), label


def test_engine_failure_state_starts_from_trim(power_cuts, model):
    h = power_cuts["hover"]
    assert h.status is SimStatus.COMPLETED
    # right after the cut the aircraft is still in trim: it has not moved, the rotor is at 100 %
    assert h.rotor_fraction[0] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(h.x[0, State.U : State.R + 1], 0.0, atol=1e-9)
    # the rotor decelerates and the aircraft starts to sink. The hub speed first dips by ~4 % in 0.1 s
    # (the light hub falls back against the lag hinges once the drive torque is gone) while the blades,
    # which carry the rotor's inertia, slow down smoothly; after ~0.3 s the two decay together
    blades = h.blade_speed_fraction
    i03 = np.searchsorted(h.t, 0.3)
    assert 0.94 < h.rotor_fraction[i03 // 3] < blades[i03 // 3] - 0.01 and blades[i03 // 3] > 0.98
    assert np.all(np.diff(h.rotor_fraction[i03:]) < 0) and np.all(np.diff(blades[i03:]) < 0)
    np.testing.assert_allclose(h.rotor_fraction[i03:], blades[i03:], atol=5e-3)
    assert h.earth_velocity[-1, 2] > 1.0


def test_touchdown_ends_the_run(model, trims):
    tr = trims(0.0)
    sim = Simulator(model)
    x0 = initial_state(model, tr, 3.0)
    hist = sim.run(x0, lambda t, x, u, _u=tr.controls: _u, 10.0, u0=tr.controls)
    assert hist.status is SimStatus.TOUCHDOWN
    td = hist.touchdown
    assert td is not None and 1.0 < td.t < 5.0
    assert hist.t[-1] == pytest.approx(td.t)
    assert abs(hist.height[-1]) < 1e-3  # located inside the step
    assert td.vz > 0.5 and td.rotor_fraction < 1.0
    d = td.to_dict()
    assert set(d) == {"t_s", "vxb_mps", "vyb_mps", "vz_mps", "phi_deg", "theta_deg", "rotor_pct"}


def test_run_open_loop_contract(vehicle, tmp_path):
    res = run_open_loop(vehicle, 20.0, 0.5, "frozen")
    d = res.to_dict()
    assert set(d) == {
        "speed_mps",
        "duration_s",
        "final_state",
        "touchdown",
        "min_rotor_pct",
        "sim_time_s",
        "wall_time_s",
    }
    json.dumps(d)  # the CLI prints it as one JSON object
    assert d["touchdown"] is None and d["sim_time_s"] == pytest.approx(0.5)
    assert 90.0 < d["min_rotor_pct"] < 100.0
    assert d["final_state"]["height_m"] < 1000.0
    path = res.to_csv(tmp_path / "run.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == "# format: autorot-sim6dof/1" and "hash" in lines[1]
    names = lines[3].split(",")
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=4)
    assert data.shape == (res.history.t.size, len(names))
    assert data[-1, names.index("t_s")] == pytest.approx(0.5)
    assert data[0, names.index("rotor_pct")] == pytest.approx(100.0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"speed_mps": 70.0}, "outside the trim range"),
        ({"speed_mps": float("nan")}, "outside the trim range"),
        ({"duration_s": 0.0}, "duration"),
        ({"height_m": -5.0}, "height"),
        ({"controls": "wiggle"}, "controls"),
    ],
)
def test_run_open_loop_rejects_bad_input(vehicle, kwargs, match):
    args = {"speed_mps": 10.0, "duration_s": 1.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        run_open_loop(vehicle, args.pop("speed_mps"), args.pop("duration_s"), **args)


def test_azimuth_step_limit():
    with pytest.raises(ValueError, match="azimuth"):
        SimConfig(azimuth_step_deg=6.0)


def test_schedule_and_governed_rotor(model, trims):
    tr = trims(10.0)
    sim = Simulator(model, SimConfig(record_every=4))
    x0 = initial_state(model, tr, 500.0)
    sched = ControlSchedule(times=(0.0, 0.5), values=((0, 0, 0, 0), (-math.radians(3.0), 0, 0, 0)))
    hist = sim.run(x0, lambda t, x, u, _s=sched, _u=tr.controls: _s(t, x, _u), 1.0, u0=tr.controls, mode=Mode.ENGINE_ON)
    assert hist.rotor_fraction == pytest.approx(1.0, abs=1e-9)  # the governor holds Omega
    assert math.degrees(hist.u[-1, 0] - tr.controls[0]) == pytest.approx(-3.0)
    assert hist.earth_velocity[-1, 2] > 0.5  # less collective: it sinks
    assert hist.t.size == (math.ceil(1.0 / sim.dt) - 1) // 4 + 2  # every 4th step and the end point


@settings(max_examples=300)
@given(
    st.floats(-80.0, 80.0),
    st.floats(-30.0, 30.0),
    st.floats(-40.0, 40.0),  # u, v, w
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),  # p, q, r
    st.floats(5.0, 30.0),
    st.floats(-0.5, 0.5),
    st.floats(-0.3, 0.3),  # Omega, beta, zeta
    st.floats(-20.0, 30.0),
    st.floats(-0.2, 0.4),
    st.sampled_from([0, 1, 2]),  # v0, collective, mode
)
def test_right_hand_side_is_finite_everywhere_in_the_state_box(model, u, v, w, p, q, r, om, beta, zeta, v0, coll, mode):
    # property: no NaN anywhere in the autorotation state box (house rule 9): stalled, reverse flow,
    # vortex ring, windmill brake, low rotor speed, large flapping
    lay = model.layout
    x = np.zeros(lay.size)
    x[State.Q0 : State.Q3 + 1] = (0.9, 0.1, -0.3, 0.2)
    x[State.U : State.R + 1] = (u, v, w, p, q, r)
    x[State.OMEGA] = om
    x[State.INFLOW_0] = v0
    x[lay.beta] = beta
    x[lay.zeta] = zeta
    x[lay.beta_dot] = -beta
    xd, out = rhs(x, np.array([coll, 0.05, -0.05, 0.1]), mode, model.args())
    assert np.all(np.isfinite(xd)) and np.all(np.isfinite(out))


@pytest.mark.slow
@pytest.mark.parametrize("speed", [0.0, 10.0, 20.0, 30.0, 40.0])
def test_no_nan_through_a_10_s_power_off_descent(model, trims, speed):
    # spec issue 5: robust over the autorotation envelope -- from trim at 0-40 m/s through a 10 s power-off
    # descent, both with all controls frozen and with the collective lowered 6 deg over 1 s (the pilot's
    # entry into autorotation), the state stays finite
    tr = trims(speed) if speed in (0.0, 10.0, 20.0) else trim_level_flight(model, speed)
    assert tr.converged
    sim = Simulator(model)
    x0 = initial_state(model, tr, 3000.0)
    sched = ControlSchedule(times=(0.0, 1.0), values=((0, 0, 0, 0), (-math.radians(6.0), 0, 0, 0)))
    lowest = {}
    for name, ctrl in (
        ("frozen", lambda t, x, u, _u=tr.controls: _u),
        ("lowered", lambda t, x, u, _s=sched, _u=tr.controls: _s(t, x, _u)),
    ):
        hist = sim.run(x0, ctrl, 10.0, u0=tr.controls)
        assert hist.status is SimStatus.COMPLETED, (speed, name, hist.status)
        assert np.all(np.isfinite(hist.x)) and np.all(np.isfinite(hist.outputs))
        assert hist.t[-1] == pytest.approx(10.0)
        lowest[name] = float(np.min(hist.rotor_fraction))
    # lowering the collective is what saves the rotor speed
    assert lowest["lowered"] > lowest["frozen"]


@pytest.mark.parametrize("speed", [0.0, 20.0])
def test_trim_is_held_and_controls_act_with_the_right_sign(model, trims, speed):
    # the governed aircraft released at its trim stays there; a 1 deg step of each control gives the
    # classical first response (Padfield ch. 2): collective -> climb and nose-right yaw (torque reaction
    # of the counter-clockwise rotor); theta_1c > 0 -> roll left; theta_1s > 0 (aft) -> pitch up;
    # pedal -> nose left
    tr = trims(speed)
    sim = Simulator(model)
    x0 = initial_state(model, tr, 500.0)
    hold = sim.run(x0, lambda t, x, u, _u=tr.controls: _u, 2.0, u0=tr.controls, mode=Mode.ENGINE_ON)
    assert np.max(np.abs(np.degrees(hold.x[:, State.P : State.R + 1]))) < 0.05
    assert np.max(np.abs(hold.earth_velocity[:, 2])) < 0.02
    resp = {}
    for k in range(4):
        du = np.zeros(4)
        du[k] = math.radians(1.0)
        h = sim.run(x0, lambda t, x, u, _u=tr.controls + du: _u, 0.3, u0=tr.controls, mode=Mode.ENGINE_ON)
        resp[k] = (np.degrees(h.x[-1, State.P : State.R + 1]), h.earth_velocity[-1, 2])
    (_, _, r), vz = resp[0]
    assert vz < -0.3 and r > 0.2
    assert resp[1][0][0] < -1.0
    assert resp[2][0][1] > 0.5
    assert resp[3][0][2] < -0.5

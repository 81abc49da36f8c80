"""Rollout stopping rules, touchdown location inside the step, and the Hermite reference."""

import numpy as np
import pytest

from autorot.model import ModelParams, State
from autorot.model.integrate import rk4_step
from autorot.model.trim import trim_autorotation
from autorot.planning import Termination, rollout, trajectory_from_rollout

P = ModelParams()


def _autorotation_start(height):
    t = trim_autorotation(20.0, P)
    x0 = t.state.copy()
    x0[State.Z] = -height
    return x0, t.control


def test_touchdown_is_located_inside_the_step():
    x0, u = _autorotation_start(30.0)
    r = rollout(x0, lambda x: u, P, dt=0.05)
    assert r.termination is Termination.TOUCHDOWN
    assert r.x[-1, State.Z] == pytest.approx(0.0, abs=1e-8)
    assert 0.0 < r.t[-1] - r.t[-2] <= 0.05 + 1e-12
    # steady descent at ~10.4 m/s from 30 m (ground effect slows it slightly near the end)
    assert r.t[-1] == pytest.approx(30.0 / 10.4, rel=0.1)
    # the located state is the RK4 solution over the partial step
    assert np.allclose(r.x[-1], rk4_step(r.x[-2], r.u[-1], r.t[-1] - r.t[-2], P), atol=1e-9)


def test_time_limit_and_box_exit_are_reported():
    x0, u = _autorotation_start(100.0)
    r = rollout(x0, lambda x: u, P, dt=0.05, t_max=1.0)
    assert r.termination is Termination.TIME_LIMIT and "time limit" in r.message
    lo = np.array([-120.0, 19.9, -5.0, -0.6, -0.5, 0.0])
    hi = np.array([0.0, 30.0, 25.0, 0.6, 0.5, 100.0])
    r = rollout(x0, lambda x: u + np.radians([0.0, -3.0]), P, box=(lo, hi))
    assert r.termination is Termination.LEFT_BOX and ("VX" in r.message or "THETA" in r.message)


def test_hermite_reference_interpolates_the_knots_with_their_derivatives():
    x0, u = _autorotation_start(40.0)
    traj = trajectory_from_rollout(rollout(x0, lambda x: u + np.radians([0.5, 0.2]), P), n_points=20)
    ref = traj.reference
    assert len(ref.knots) == 20 and ref.knots[0] == 0.0 and ref.knots[-1] == traj.t[-1]
    k = np.searchsorted(traj.t, ref.knots)
    assert np.allclose(ref.position(ref.knots)[:, 1], traj.x[k, State.Z], atol=1e-12)
    assert np.allclose(ref.velocity(ref.knots)[:, 1], traj.x[k, State.VZ], atol=1e-12)
    # between knots the reference stays close to the rollout (smooth flight, 20 knots over ~4 s)
    assert np.max(np.abs(ref.position(traj.t)[:, 1] - traj.x[:, State.Z])) < 0.5


def test_csv_has_units_in_the_header_and_round_trips():
    x0, u = _autorotation_start(20.0)
    traj = trajectory_from_rollout(rollout(x0, lambda x: u, P))
    text = traj.to_csv_text()
    lines = text.splitlines()
    assert lines[0].startswith("# autorot trajectory; termination: touchdown")
    header = lines[1].split(",")
    assert header[:3] == ["t_s", "x_m", "z_m"] and "rotor_rpm" in header
    data = np.loadtxt(text.splitlines()[2:], delimiter=",")
    assert data.shape == (len(traj.t), len(header))
    assert np.allclose(data[:, header.index("rotor_rpm")], traj.x[:, State.OMEGA] * 60 / (2 * np.pi), rtol=1e-8)


def test_rejects_bad_arguments():
    x0, u = _autorotation_start(20.0)
    with pytest.raises(ValueError, match="dt"):
        rollout(x0, lambda x: u, P, dt=0.0)
    x0[State.Z] = 1.0
    with pytest.raises(ValueError, match="above the ground"):
        rollout(x0, lambda x: u, P)

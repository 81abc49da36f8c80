"""Rollout stopping rules, touchdown location inside the step, and the Hermite reference."""

import numpy as np
import pytest

from autorot.model import ModelParams, State
from autorot.model.integrate import rk4_step
from autorot.model.trim import trim_autorotation
from autorot.planning import Termination, rollout, trajectory_from_rollout
from autorot.planning.rollout import rollout_batch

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
    assert r.termination is Termination.LEFT_BOX and ("v_x = " in r.message or "theta = " in r.message)


def _feedback(x):
    """A state feedback (batched): collective up as the height goes, cyclic against the pitch."""
    x = np.asarray(x)
    return np.stack([np.radians(2.0) + 0.02 * (10.0 + x[..., State.Z]).clip(-10, 0) * -1.0,
                     -0.5 * x[..., State.THETA]], axis=-1)  # fmt: skip


def test_lock_step_batch_is_the_single_rollout_row_by_row():
    """Touchdown, box exit and time limit in one batch, each run bit for bit the single rollout's."""
    starts = [_autorotation_start(h)[0] for h in (30.0, 12.0, 80.0)]
    starts[1][State.THETA] = 0.55  # leaves the pitch box below
    lo = np.array([-120.0, -5.0, -5.0, -0.6, -0.5, 0.0])
    hi = np.array([0.0, 30.0, 25.0, 0.6, 0.5, 100.0])
    runs = rollout_batch(np.array(starts), _feedback, P, dt=0.05, t_max=5.0, box=(lo, hi))
    assert [r.termination for r in runs] != [runs[0].termination] * 3  # not all the same ending
    for x0, r in zip(starts, runs, strict=True):
        one = rollout(x0, lambda x: _feedback(x[None])[0], P, dt=0.05, t_max=5.0, box=(lo, hi))
        assert one.termination is r.termination and one.message == r.message
        assert np.array_equal(one.t, r.t) and np.array_equal(one.x, r.x) and np.array_equal(one.u, r.u)
    # held first moves: the first steps use them, then the policy
    held = np.radians([[10.0, 0.0], [0.0, 2.0], [5.0, -1.0]])
    runs = rollout_batch(np.array(starts), _feedback, P, dt=0.05, t_max=5.0, first=held, first_steps=3)
    for r, h in zip(runs, held, strict=True):
        k = min(3, len(r.u))
        assert np.array_equal(r.u[:k], np.broadcast_to(h, (k, 2)))
        assert len(r.u) <= 3 or np.allclose(r.u[3], _feedback(r.x[3][None])[0], rtol=0, atol=0)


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

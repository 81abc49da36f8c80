"""Wind in the 6-DOF simulator (the small additive change made for the sweeps): Galilean invariance."""

import numpy as np
import pytest

from autorot.sim6dof import (
    FrozenControls,
    HelicopterModel,
    ModelConfig,
    Simulator,
    State,
    initial_state,
    trim_level_flight,
)
from autorot.sim6dof.helicopter import Param
from autorot.sim6dof.rigid_body import quat_to_dcm


@pytest.mark.parametrize("ground_effect,w", [(True, (3.0, -2.0, 0.0)), (False, (3.0, -2.0, 0.5))])
def test_steady_wind_is_a_galilean_change_of_frame(vehicle, ground_effect, w):
    """Aerodynamics see only the air-relative velocity, gravity and inertia are frame-invariant: a run in a
    uniform steady wind W started with the still-air run's air-relative velocity is that run translated by
    W t, with body velocities shifted by C^T W, to round-off (an independent consequence of the equations).
    The ground is not moved with the air: with ground effect the invariance holds for a horizontal wind (the
    height, and so the ground-effect factor, is the same in both runs), a vertical one needs it off."""
    model = HelicopterModel.from_vehicle(vehicle, ModelConfig(ground_effect=ground_effect))
    trim = trim_level_flight(model, 20.0)
    x0 = initial_state(model, trim, 50.0)
    w = np.array(w)
    c = quat_to_dcm(np.ascontiguousarray(x0[State.Q0 : State.Q3 + 1]))
    x0w = x0.copy()
    x0w[State.U : State.W + 1] += c.T @ w
    ctl = FrozenControls(u=tuple(float(u) for u in trim.controls))
    sim = Simulator(model)
    still = sim.run(x0, ctl, 1.0)
    windy = sim.run(x0w, ctl, 1.0, wind=lambda t: w)
    np.testing.assert_array_equal(still.t, windy.t)
    pos = windy.x[:, State.X : State.Z + 1] - still.x[:, State.X : State.Z + 1]
    # 1e-9 m: ~290 RK4 steps of round-off on positions of ~20 m (measured 4e-12)
    np.testing.assert_allclose(pos, still.t[:, None] * w, atol=1e-9)
    rest = np.r_[State.Q0 : State.Q3 + 1, State.P : State.R + 1, State.OMEGA, int(State.BLADES) : windy.x.shape[1]]
    np.testing.assert_allclose(windy.x[:, rest], still.x[:, rest], atol=1e-9)
    ve = np.array([quat_to_dcm(np.ascontiguousarray(x[State.Q0 : State.Q3 + 1])) @ x[State.U : State.W + 1]
                   for x in windy.x]) - still.earth_velocity  # fmt: skip
    np.testing.assert_allclose(ve, np.broadcast_to(w, ve.shape), atol=1e-9)


def test_zero_wind_is_still_air(model):
    trim = trim_level_flight(model, 10.0)
    x0 = initial_state(model, trim, 30.0)
    ctl = FrozenControls(u=tuple(float(u) for u in trim.controls))
    sim = Simulator(model)
    a = sim.run(x0, ctl, 0.2)
    b = sim.run(x0, ctl, 0.2, wind=lambda t: (0.0, 0.0, 0.0))
    np.testing.assert_array_equal(a.x, b.x)  # bit for bit: the wind enters as an exact zero shift
    assert np.all(model.params[Param.WIND_N : Param.WIND_D + 1] == 0.0)  # the model's own parameters stay still-air

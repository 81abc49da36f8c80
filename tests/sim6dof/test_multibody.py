"""The whole helicopter tree (fuselage + hub + 4 flapping and lagging blades) with no aerodynamics."""

import numpy as np
import pytest

from autorot.sim6dof import HelicopterModel, ModelConfig, State
from autorot.sim6dof.dynamics import _joint_vectors, mechanics, rk4_step
from autorot.sim6dof.multibody import crba, tree_kinetic_energy, tree_transforms, tree_velocities
from autorot.sim6dof.rigid_body import quat_from_euler


def free_model(vehicle, gravity):
    return HelicopterModel.from_vehicle(vehicle, ModelConfig(aerodynamics=False, gravity=gravity, lag_damper=False))


def spinning_state(model, rng):
    lay = model.layout
    x = np.zeros(lay.size)
    x[State.Q0 : State.Q3 + 1] = quat_from_euler(0.2, -0.1, 0.5)
    x[State.U : State.W + 1] = (10.0, -3.0, 2.0)
    x[State.P : State.R + 1] = (0.3, -0.2, 0.4)
    x[State.OMEGA] = 25.0
    x[lay.beta] = rng.uniform(-0.1, 0.2, lay.n_blades)
    x[lay.zeta] = rng.uniform(-0.1, 0.1, lay.n_blades)
    x[lay.beta_dot] = rng.uniform(-1.0, 1.0, lay.n_blades)
    x[lay.zeta_dot] = rng.uniform(-1.0, 1.0, lay.n_blades)
    return x


def fly(model, x, dt, duration):
    m = model.args()
    u = np.zeros(4)
    for _ in range(round(duration / dt)):
        x, _ = rk4_step(x, u, dt, 0, m)
    return x


def test_no_forces_conserves_energy_and_momentum(vehicle, rng):
    # spec issue 5: "rigid-body dynamics conserving energy and momentum with no forces" -- here for the
    # full 15-DOF tree: a spinning rotor with flapping and lagging blades on a tumbling fuselage
    model = free_model(vehicle, gravity=False)
    m = model.args()
    x0 = spinning_state(model, rng)
    ke0, _, mom0 = mechanics(x0, m)
    errs = []
    for dt in (2e-3, 1e-3):
        x1 = fly(model, x0, dt, 1.0)
        ke1, _, mom1 = mechanics(x1, m)
        # RK4 is not symplectic: a small O(dt^4) drift, ~4e-9 relative at 2 ms over 1 s
        assert abs(ke1 - ke0) / ke0 < 1e-8
        errs.append(np.abs(mom1 - mom0).max() / np.abs(mom0).max())
    # RK4: the momentum error shrinks at fourth order (ratio 16 for a halved step)
    assert errs[1] < 2e-8
    assert errs[0] / errs[1] == pytest.approx(16.0, rel=0.3)


def test_gravity_only_conserves_total_energy_and_horizontal_momentum(vehicle, rng):
    model = free_model(vehicle, gravity=True)
    m = model.args()
    x0 = spinning_state(model, rng)
    ke0, pe0, mom0 = mechanics(x0, m)
    x1 = fly(model, x0, 1e-3, 1.0)
    ke1, pe1, mom1 = mechanics(x1, m)
    assert abs((ke1 + pe1) - (ke0 + pe0)) / ke0 < 1e-9
    np.testing.assert_allclose(mom1[3:5], mom0[3:5], atol=1e-6 * np.abs(mom0[3:]).max())
    # the vertical momentum grows by the impulse of the weight, m g t (exact for a uniform field)
    assert mom1[5] - mom0[5] == pytest.approx(vehicle.mass * vehicle.gravity * 1.0, rel=1e-9)


def test_mass_matrix_is_the_kinetic_energy(vehicle, rng):
    # exactness: 1/2 qd^T H qd equals the sum of the body kinetic energies for any configuration
    model = free_model(vehicle, gravity=False)
    for _ in range(5):
        x = spinning_state(model, rng)
        qj, qdj = _joint_vectors(x, model.layout.n_blades)
        e, r = tree_transforms(qj, model.parent, model.axis, model.xt_e, model.xt_r)
        v0 = np.concatenate([x[State.P : State.R + 1], x[State.U : State.W + 1]])
        vel = tree_velocities(v0, qdj, model.parent, model.axis, e, r)
        h = crba(model.parent, model.axis, e, r, model.inertia)
        qd = np.concatenate([v0, qdj])
        assert 0.5 * qd @ h @ qd == pytest.approx(tree_kinetic_energy(vel, model.inertia), rel=1e-12)
        np.testing.assert_allclose(h, h.T, atol=1e-9)
        assert np.all(np.linalg.eigvalsh(h) > 0)


def test_total_mass_and_rotor_inertia_match_the_vehicle(vehicle):
    model = free_model(vehicle, gravity=False)
    x = np.zeros(model.layout.size)
    x[State.Q0] = 1.0
    qj, _ = _joint_vectors(x, model.layout.n_blades)
    e, r = tree_transforms(qj, model.parent, model.axis, model.xt_e, model.xt_r)
    h = crba(model.parent, model.axis, e, r, model.inertia)
    np.testing.assert_allclose(np.diag(h)[3:6], vehicle.mass, rtol=1e-12)
    # unconed, unlagged rotor about the shaft: I_R (blades) + the hub/drive inertia
    assert h[6, 6] == pytest.approx(
        vehicle.rotor_inertia
        + vehicle.hub_drive_inertia
        + vehicle.n_blades * vehicle.blade_mass * vehicle.blade_chord**2 / 12,
        rel=1e-12,
    )
    # the aircraft CG is at the body origin (the linear-angular coupling block vanishes)
    np.testing.assert_allclose(h[3:6, 0:3], 0.0, atol=1e-9)

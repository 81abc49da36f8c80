"""The blade-loading limit of the 3-DOF rotor (``ModelOptions.blade_loading_max``): a stall limit on eq 13's C_T.

References: the 6-DOF blade-element rotor's stall-limited steady thrust at v_x 4.5, v_z 6.7 m/s (peaks 2.28, 1.82,
1.38, 1.10 g at 100, 90, 80, 70 % rotor speed, measured on the 6-DOF model: autorot.tracking.tracker, "Known
limit"), and the unlimited model itself below the limit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from autorot.model import ModelOptions, ModelParams
from autorot.model.longitudinal import induced_velocity, loads, rhs

LIMITED = ModelParams(options=ModelOptions(blade_loading_max=0.13))
PLAIN = ModelParams()


def _states(rng, n, omega0):
    lo = np.array([-60.0, -5.0, -5.0, math.radians(-30), -0.4, 0.6 * omega0])
    hi = np.array([-0.5, 30.0, 20.0, math.radians(30), 0.4, 1.15 * omega0])
    return lo + (hi - lo) * rng.random((n, 6))


def test_the_limit_holds_c_t_and_leaves_the_model_alone_below_it(rng):
    omega0 = PLAIN.vehicle.rotor_speed_nominal
    x = _states(rng, 3000, omega0)
    u = np.column_stack([rng.uniform(math.radians(-2), math.radians(16), 3000),
                         rng.uniform(math.radians(-10), math.radians(10), 3000)])  # fmt: skip
    a, b = loads(x, u, PLAIN), loads(x, u, LIMITED)
    sigma = PLAIN.vehicle.solidity
    assert np.all(np.isfinite(b.c_t)) and np.max(b.c_t / sigma) <= 0.13 + 1e-12
    below = a.c_t / sigma < 0.125  # the unlimited root lies below the limit: the limited model has the same root
    assert below.mean() > 0.5 and (~below).sum() > 50
    np.testing.assert_allclose(b.c_t[below], a.c_t[below], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(rhs(x[below], u[below], LIMITED), rhs(x[below], u[below], PLAIN), rtol=1e-9,
                               atol=1e-9)  # fmt: skip
    # where the limit holds, less thrust than eq 13, and the thrust balance is met at the limit
    over = a.c_t / sigma > 0.135
    assert np.all(b.c_t[over] < a.c_t[over])
    np.testing.assert_allclose(b.c_t[over] / sigma, 0.13, rtol=1e-9)
    assert np.all(np.isfinite(induced_velocity(x, u, LIMITED)))


@pytest.mark.parametrize(("rotor", "g_6dof"), [(1.0, 2.28), (0.9, 1.82), (0.8, 1.38), (0.7, 1.10)])
def test_full_collective_thrust_is_the_6dof_rotors_stall_peak(rotor, g_6dof):
    # at the 6-DOF study's flight condition the limited thrust at 16 deg collective is the 6-DOF's peak within
    # 6 % (eq 13 unlimited: 24-31 % more)
    v = PLAIN.vehicle
    x = np.array([-5.0, 4.5, 6.7, math.radians(10.0), 0.0, rotor * v.rotor_speed_nominal])
    u = np.array([math.radians(16.0), 0.0])
    weight = v.mass * v.gravity
    limited = float(loads(x, u, LIMITED).thrust) / weight
    plain = float(loads(x, u, PLAIN).thrust) / weight
    assert limited == pytest.approx(g_6dof, rel=0.06)
    assert plain > 1.2 * g_6dof


def test_the_option_is_validated_and_enters_the_digest_only_when_set():
    assert ModelParams(options=ModelOptions(blade_loading_max=None)).digest == PLAIN.digest
    assert LIMITED.digest != PLAIN.digest
    wheel = ModelParams(options=ModelOptions(touchdown="wheel"))
    assert ModelParams(options=ModelOptions(touchdown="wheel", blade_loading_max=0.13)).digest != wheel.digest
    for bad in (0.0, 0.8, float("nan"), True, "0.13"):
        with pytest.raises(ValueError, match="blade_loading_max = .*: must be None .* in \\[0.05, 0.5\\]"):
            ModelOptions(blade_loading_max=bad)


def test_the_casadi_model_has_the_limit_too():
    ca = pytest.importorskip("casadi")
    from autorot.baselines._casadi_model import casadi_dynamics
    from autorot.model.longitudinal import inflow_solution

    f = casadi_dynamics(LIMITED)
    v = PLAIN.vehicle
    x = np.array([-5.0, 4.5, 6.7, math.radians(10.0), 0.0, 0.9 * v.rotor_speed_nominal])
    for deg in (8.0, 16.0):
        u = np.array([math.radians(deg), 0.0])
        z = np.asarray(inflow_solution(x, u, LIMITED), dtype=float).reshape(-1)[[0, 2]]  # tau, f_momentum
        xdot, res = (np.asarray(ca.DM(a)).reshape(-1) for a in f(x, u, z))
        np.testing.assert_allclose(res, 0.0, atol=1e-8)
        np.testing.assert_allclose(xdot, rhs(x, u, LIMITED), rtol=1e-9, atol=1e-9)

"""One source of equations: the CasADi model equals the numpy/numba one to 1e-10 on 1000 random box states."""

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

from autorot.baselines._casadi_model import casadi_dynamics  # noqa: E402
from autorot.model import ModelOptions, ModelParams, rhs  # noqa: E402
from autorot.model.longitudinal import inflow_solution  # noqa: E402


@pytest.mark.parametrize("torque", ["exact", "paper", "energy"])
def test_casadi_rhs_equals_numpy_rhs(rng, torque):
    params = ModelParams(options=ModelOptions(torque=torque))
    om0 = params.vehicle.rotor_speed_nominal
    lo = np.array([-120.0, -5.0, -5.0, np.radians(-30), -0.5, 0.6 * om0])
    hi = np.array([0.0, 30.0, 25.0, np.radians(30), 0.5, 1.15 * om0])
    x = rng.uniform(lo, hi, (1000, 6))
    u = rng.uniform(np.radians([-2.0, -10.0]), np.radians([16.0, 10.0]), (1000, 2))
    sol = inflow_solution(x, u, params)
    f = casadi_dynamics(params).map(1000)
    xdot, residual = f(x.T, u.T, sol[:, [0, 2]].T)
    xdot, residual = np.asarray(xdot).T, np.asarray(residual).T
    ref = rhs(x, u, params)
    scale = np.maximum(np.abs(ref), 1.0)
    assert np.max(np.abs(xdot - ref) / scale) < 1e-10
    # the numpy solution satisfies the CasADi residuals (thrust balance to ~1e-12 in C_T units)
    assert np.max(np.abs(residual[:, 0])) < 1e-10
    outside = np.isfinite(sol[:, 2])
    assert np.max(np.abs(residual[outside, 1])) < 1e-10

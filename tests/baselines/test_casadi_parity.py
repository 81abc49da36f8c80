"""One source of equations: the CasADi model equals the numpy/numba one to 1e-10 on 1000 random box states, in
still air and with a steady wind and another mass, whether those are baked into the graph or NLP parameters,
and with the lowest-wheel touchdown; the transcription with a wind and mass equals the model, and a solver built
once serves every wind and mass."""

import dataclasses
import math

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

from autorot.baselines._casadi_model import casadi_dynamics, environment_values  # noqa: E402
from autorot.baselines._guess import Guess  # noqa: E402
from autorot.baselines._transcription import N_STAGES  # noqa: E402
from autorot.baselines.direct import DirectOptions, DirectSolver, DirectStatus, certify  # noqa: E402
from autorot.dp import Problem  # noqa: E402
from autorot.model import ModelOptions, ModelParams, State, rhs  # noqa: E402
from autorot.model.integrate import rk4_step  # noqa: E402
from autorot.model.longitudinal import inflow_solution  # noqa: E402
from autorot.model.trim import trim_autorotation  # noqa: E402

STILL = ModelParams()
# a 4 m/s headwind with a 1 m/s updraft, 8 % over the nominal mass
WINDY = ModelParams(vehicle=dataclasses.replace(STILL.vehicle, mass=1.08 * STILL.vehicle.mass), wind_x=-4.0,
                    wind_z=-1.0)  # fmt: skip
CASE_1 = np.array([-55.0, 20.0, 0.0, math.radians(-3.7), 0.0, STILL.vehicle.rotor_speed_nominal])


def _box(rng, params):
    om0 = params.vehicle.rotor_speed_nominal
    lo = np.array([-120.0, -5.0, -5.0, np.radians(-30), -0.5, 0.6 * om0])
    hi = np.array([0.0, 30.0, 25.0, np.radians(30), 0.5, 1.15 * om0])
    return rng.uniform(lo, hi, (1000, 6)), rng.uniform(np.radians([-2.0, -10.0]), np.radians([16.0, 10.0]), (1000, 2))


def _check_parity(xdot, residual, x, u, sol, params):
    xdot, residual = np.asarray(xdot).T, np.asarray(residual).T
    ref = rhs(x, u, params)
    scale = np.maximum(np.abs(ref), 1.0)
    assert np.max(np.abs(xdot - ref) / scale) < 1e-10
    # the numpy solution satisfies the CasADi residuals (thrust balance to ~1e-12 in C_T units)
    assert np.max(np.abs(residual[:, 0])) < 1e-10
    outside = np.isfinite(sol[:, 2])
    assert np.max(np.abs(residual[outside, 1])) < 1e-10


@pytest.mark.parametrize("torque", ["exact", "paper", "energy"])
@pytest.mark.parametrize("air", ["still", "windy"])
def test_casadi_rhs_equals_numpy_rhs(rng, torque, air):
    base = WINDY if air == "windy" else STILL
    params = dataclasses.replace(base, options=ModelOptions(torque=torque))
    x, u = _box(rng, params)
    sol = inflow_solution(x, u, params)
    f = casadi_dynamics(params).map(1000)
    _check_parity(*f(x.T, u.T, sol[:, [0, 2]].T), x, u, sol, params)


def test_casadi_rhs_equals_numpy_rhs_with_the_lowest_wheel_touchdown(rng):
    params = ModelParams(options=ModelOptions(touchdown="wheel"))
    x, u = _box(rng, params)
    x[:300, 0] = rng.uniform(-8.0, 0.0, 300)  # in ground effect, where the wheel offset moves the rotor
    sol = inflow_solution(x, u, params)
    f = casadi_dynamics(params).map(1000)
    _check_parity(*f(x.T, u.T, sol[:, [0, 2]].T), x, u, sol, params)


def test_casadi_rhs_with_the_environment_as_symbols_equals_numpy_rhs(rng):
    # the graph of the still-air model with mass and wind as inputs, evaluated at the windy model's values
    x, u = _box(rng, WINDY)
    sol = inflow_solution(x, u, WINDY)
    f = casadi_dynamics(STILL, environment=True).map(1000)
    env = np.repeat(environment_values(WINDY)[:, None], 1000, axis=1)
    _check_parity(*f(x.T, u.T, sol[:, [0, 2]].T, env), x, u, sol, WINDY)
    np.testing.assert_array_equal(environment_values(WINDY), [1.08 * STILL.vehicle.mass, -4.0, -1.0])


@pytest.fixture(scope="module")
def small_solver() -> DirectSolver:
    return DirectSolver(Problem(), DirectOptions(intervals=20), mass_and_wind=True)


def test_transcription_with_wind_and_mass_equals_the_model(small_solver):
    """A trajectory integrated on the windy, heavy model (RK4 with the NLP's step) has zero defects and inflow
    residuals in the NLP of the still-air solver given that model's mass and wind, and not without them."""
    s = small_solver
    n, total = s.options.intervals, 3.0
    trim = trim_autorotation(20.0, WINDY)
    t = np.linspace(0.0, total, n + 1)
    u = trim.control + np.column_stack([np.radians(2.0) * np.sin(t[:-1]), np.radians(1.5) * np.cos(2 * t[:-1])])
    x = [CASE_1]
    for k in range(n):
        x.append(rk4_step(x[-1], u[k], total / n, WINDY))
    guess = Guess(final_time=total, x=np.array(x), u=u, label="integrated")
    w = s.decision_vector(guess, clip=False, model=WINDY)
    n_def = (6 * (N_STAGES - 1) + 6) * n
    c = s.constraint_values(w, CASE_1, model=WINDY)[: n_def + 2 * N_STAGES * n]
    assert np.max(np.abs(c)) < 1e-9  # normalised states and scaled residuals O(1): round-off
    still = s.constraint_values(w, CASE_1)[:n_def]
    assert np.max(np.abs(still)) > 1e-3  # the same trajectory is not a solution in still air


def test_one_solver_serves_any_wind_and_mass(small_solver):
    """The still-air solver given the windy model's mass and wind as parameters is the NLP of a solver built for
    that model (constraints and objective equal at its solution: measured bit for bit, asserted to 1e-12), and
    its landing is certified safe on the windy model. The derivative graphs of the two differ in round-off, so
    IPOPT may take another path to another local optimum (seen from this start): the landings are not compared."""
    windy_solver = DirectSolver(Problem(model=WINDY), small_solver.options)
    a = small_solver.solve(CASE_1, model=WINDY)
    assert a.status is DirectStatus.SOLVED, (a.status.message, a.solver_status)
    g = Guess(final_time=float(a.trajectory.t[-1]), x=a.trajectory.x, u=a.trajectory.u, label="solution")
    w = small_solver.decision_vector(g, clip=False, model=WINDY)
    np.testing.assert_allclose(small_solver.constraint_values(w, CASE_1, model=WINDY),
                               windy_solver.constraint_values(w, CASE_1), rtol=0.0, atol=1e-12)  # fmt: skip
    assert small_solver.objective_value(w, CASE_1, model=WINDY) == pytest.approx(
        windy_solver.objective_value(w, CASE_1), rel=1e-12
    )
    td = a.certificate.touchdown
    assert abs(td[State.Z]) <= 1e-6 and td[State.VZ] <= 2.0 and abs(td[State.VX]) <= 3.0  # ground-relative
    # the same controls flown in still air at the nominal mass give another flight
    still = certify(CASE_1, float(a.trajectory.t[-1]), a.trajectory.u, small_solver.problem, small_solver.options)
    assert abs(still.trajectory.t[-1] - a.certificate.trajectory.t[-1]) > 0.05


def test_a_model_that_differs_in_more_than_mass_and_wind_is_refused(small_solver):
    with pytest.raises(ValueError, match="build it with mass_and_wind=True"):
        DirectSolver(Problem(), DirectOptions(intervals=8)).solve(CASE_1, model=WINDY)
    other = dataclasses.replace(STILL.vehicle, flat_plate_area=4.0)
    with pytest.raises(ValueError, match=r"model differs from the solver's in flat_plate \(4 against 3.55\)") as exc:
        small_solver.solve(CASE_1, model=ModelParams(vehicle=other))
    assert "\n" not in str(exc.value)

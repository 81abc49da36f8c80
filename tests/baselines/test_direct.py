"""The direct method (CasADi + IPOPT): certified landing from paper case 1, transcription = model, validation.

Tolerances: the transcription tests are exactness tests (the NLP's constraints at a model-integrated guess are
round-off, 1e-9 on O(1) normalised quantities); the certificate tests judge the re-simulated touchdown against
the problem's true limits (planner.md §1, eqs 21, 28) and the NLP's margined ones within what RK4 at h ~ 0.15 s
against 0.01 s allows (measured 1e-4 m/s away from the vortex-ring edge, 0.05 where the inflow has several
roots, see DirectSolver notes).
"""

import dataclasses
import math
import re

import numpy as np
import pytest

ca = pytest.importorskip("casadi")

from autorot.baselines._guess import COLD_VARIANTS, Guess, cold_guess  # noqa: E402
from autorot.baselines._transcription import FMOM_PIN_WIDTH, N_STAGES  # noqa: E402
from autorot.baselines.direct import (  # noqa: E402
    DirectOptions,
    DirectResult,
    DirectSolver,
    DirectStatus,
    SolverUnavailableError,
    certify,
    snopt_status,
)
from autorot.dp import Problem  # noqa: E402
from autorot.model import State  # noqa: E402
from autorot.model.integrate import rk4_step  # noqa: E402
from autorot.model.longitudinal import induced_velocity_inputs, inflow_solution  # noqa: E402
from autorot.model.rotor import momentum_weight, vrs_metric  # noqa: E402
from autorot.model.trim import trim_autorotation  # noqa: E402

RPM = 2.0 * math.pi / 60.0
# paper case 1 (planner.md §6): z -55 m, v_x 20 m/s, v_z 0, theta -3.7 deg, q 0, 235 rpm
CASE_1 = np.array([-55.0, 20.0, 0.0, math.radians(-3.7), 0.0, 235.0 * RPM])
PROBLEM = Problem()


@pytest.fixture(scope="module")
def solver() -> DirectSolver:
    return DirectSolver()


@pytest.fixture(scope="module")
def case1(solver) -> DirectResult:
    return solver.solve(CASE_1)


# ---------------------------------------------------------------------------------------------------------------
# certificate: the solution flown open loop on the numpy model
# ---------------------------------------------------------------------------------------------------------------
def test_case1_lands_safely_when_resimulated(case1, solver):
    r = case1
    assert r.status is DirectStatus.SOLVED, (r.status.message, r.solver_status)
    cert = r.certificate
    assert cert.landed and cert.landed_safely and r.landed_safely
    assert cert.step <= solver.options.certificate_step + 1e-12
    td = cert.touchdown
    p = solver.problem
    # the true limits of eqs 21, 28 (Problem), judged on the re-simulation
    assert td[State.Z] == pytest.approx(0.0, abs=1e-6)
    assert 0.0 <= td[State.VZ] <= p.landing_vz_max
    assert abs(td[State.VX]) <= p.landing_vx_max
    assert abs(td[State.THETA]) <= p.landing_theta_max
    assert abs(td[State.Q]) <= p.landing_q_max
    # ... and the margined ones the NLP imposed, within the RK4 difference h ~ 0.15 s vs 0.01 s
    o = solver.options
    assert td[State.VZ] <= o.touchdown_vz_max + 0.05 and abs(td[State.VX]) <= o.touchdown_vx_max + 0.05
    assert abs(td[State.THETA]) <= o.touchdown_theta_max + math.radians(0.2)
    assert abs(td[State.Q]) <= o.touchdown_q_max + math.radians(0.2)
    # the path constraints hold along the re-simulation (slack: the motion within one interval)
    assert cert.path_ok, cert.path_violation
    x = cert.trajectory.x
    om0 = p.model.vehicle.rotor_speed_nominal
    assert np.all(x[:-1, State.VZ] >= -0.2) and np.all(x[:, State.VZ] <= o.descent_rate_max + 0.2)
    assert np.max(np.abs(x[:, State.THETA])) <= o.pitch_limit + math.radians(0.3)
    assert np.max(np.abs(x[:, State.Q])) <= o.pitch_rate_limit + 0.005
    assert np.min(x[:, State.OMEGA]) / om0 >= o.rotor_speed_min - 0.01
    # the first ground contact is the touchdown at the NLP's final time (descent corridor, §8 pitfall 1)
    assert abs(cert.final_time_error) < 0.05
    assert np.all(x[:-1, State.Z] < 0.0)
    # and the NLP's own final node agrees with the re-simulation
    np.testing.assert_allclose(r.trajectory.x[-1, 1:5], td[1:5], atol=0.05)


def test_case1_result_fields(case1):
    r = case1
    assert r.solver == "ipopt" and r.solver_status == "Solve_Succeeded"
    assert r.setup_time_s > 0 and r.solve_time_s > 0 and r.iterations > 0 and r.guesses_needed >= 1
    assert r.touchdown["t_s"] == pytest.approx(r.certificate.trajectory.t[-1])
    assert r.touchdown["vz_mps"] == pytest.approx(r.certificate.touchdown[State.VZ])
    assert r.min_rotor_pct == pytest.approx(100.0 * r.certificate.min_rotor_speed)
    # the certified cost less its terminal term is the discounted stage-cost integral, which the NLP's objective
    # approximates by RK4 quadrature on its own grid (equal to the RK4 accuracy). psi is 0 at the NLP's final
    # node (inside the margins); on the re-simulation it is 0 for the step penalty of eq 20 on a safe landing,
    # but with landing_penalty="exceedance" the touchdown's drift just past the margins (~0.02 m/s) costs > 0.
    flown = r.certificate.trajectory
    psi = math.exp(-PROBLEM.discount * flown.t[-1]) * float(PROBLEM.terminal_cost(PROBLEM.normalize(flown.x[-1])))
    assert psi >= 0.0 and float(PROBLEM.terminal_cost(PROBLEM.normalize(r.trajectory.x[-1]))) <= 1e-3
    assert r.cost - psi == pytest.approx(r.objective, rel=1e-3)
    d = r.to_dict()
    assert set(d) == {"solver", "status", "setup_time_s", "solve_time_s", "iterations", "cost", "landed_safely",
                      "touchdown"}  # fmt: skip
    assert set(d["touchdown"]) == {"t_s", "vx_mps", "vz_mps", "theta_deg", "q_degps", "rotor_pct"}
    assert d["status"] == "solved" and d["landed_safely"] is True
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.cost = 0.0  # type: ignore[misc]
    # the solution's trajectory: N + 1 nodes from the initial state to the ground, controls in the box
    t = r.trajectory
    assert len(t.t) == len(t.x) == len(t.u) + 1 == 41
    np.testing.assert_array_equal(t.x[0], CASE_1)
    assert t.x[-1, State.Z] == pytest.approx(0.0, abs=1e-9)


def test_controls_respect_box_and_rate_limits(case1, solver):
    u, t = case1.trajectory.u, case1.trajectory.t
    p, o = solver.problem, solver.options
    lo = np.array([p.collective_range[0], p.cyclic_range[0]])
    hi = np.array([p.collective_range[1], p.cyclic_range[1]])
    assert np.all(u >= lo - 1e-7) and np.all(u <= hi + 1e-7)
    rates = np.abs(np.diff(u, axis=0)) / np.diff(t)[1:, None]
    assert np.max(rates) <= o.control_rate_limit * (1 + 1e-6) + 1e-7


def test_warm_start_from_a_trajectory(case1, solver):
    r = solver.solve(CASE_1, warm_start=case1.trajectory)
    assert r.status is DirectStatus.SOLVED and r.guesses_needed == 1 and r.guess_label == "warm start"
    assert r.iterations < case1.iterations
    # started at the cold solve's optimum it can only stay there or find a better local optimum nearby (with the
    # +-45 deg pitch box it found one 0.27 % lower); the certified costs can differ more, by the exceedance
    # penalty's sensitivity to the touchdown's drift (see test_case1_result_fields)
    assert r.objective <= case1.objective * (1 + 1e-4)
    assert r.objective == pytest.approx(case1.objective, rel=1e-2)


def test_solver_never_prints(solver, case1, capfd):
    capfd.readouterr()
    solver.solve(CASE_1, warm_start=case1.trajectory)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_certificate_is_the_numpy_rk4_flight_and_catches_a_crash(solver):
    # exactness: the certificate's states are plain RK4 steps of the held controls (one control per 4 steps)
    p, o = solver.problem, solver.options
    trim = trim_autorotation(20.0, p.model)
    n, total = 10, 0.4
    controls = np.tile(trim.control, (n, 1)) + np.linspace(0, 1, n)[:, None] * np.radians([2.0, -1.0])
    cert = certify(CASE_1, total, controls, p, o)
    x = CASE_1.copy()
    for i in range(n * 4):
        x = rk4_step(x, controls[i // 4], total / n / 4, p.model)
        np.testing.assert_allclose(cert.trajectory.x[i + 1], x, rtol=0, atol=1e-12)
    # 0.4 s of plan and 5 s of held control do not reach the ground from 55 m: not landed, and judged so
    assert not cert.landed and not cert.landed_safely and cert.touchdown is None
    assert cert.final_time_error == math.inf
    # held trim controls fly the steady autorotation into the ground at ~10 m/s: landed, not safe, and the
    # cost carries the unsafe-landing penalty of the problem
    low = CASE_1.copy()
    low[State.Z] = -8.0
    cert = certify(low, 1.0, np.tile(trim.control, (5, 1)), p, o)
    assert cert.landed and not cert.landed_safely
    assert cert.touchdown[State.VZ] > 5.0
    assert cert.cost > p.unsafe_landing_cost * math.exp(-p.discount * cert.trajectory.t[-1])


# ---------------------------------------------------------------------------------------------------------------
# the transcription equals the model
# ---------------------------------------------------------------------------------------------------------------
def _integrated_guess(solver, total=3.0, x0=CASE_1):
    """A model-integrated trajectory on the NLP's grid: RK4 steps of h with varying held controls."""
    n = solver.options.intervals
    trim = trim_autorotation(20.0, solver.problem.model)
    t = np.linspace(0.0, total, n + 1)
    u = trim.control + np.column_stack([np.radians(2.0) * np.sin(t[:-1]), np.radians(1.5) * np.cos(2 * t[:-1])])
    x = [x0]
    for k in range(n):
        x.append(rk4_step(x[-1], u[k], total / n, solver.problem.model))
    return Guess(final_time=total, x=np.array(x), u=u, label="integrated")


def test_defects_and_residuals_vanish_on_a_model_integrated_trajectory(solver):
    g = _integrated_guess(solver)
    w = solver.decision_vector(g, clip=False)
    c = solver.constraint_values(w, CASE_1)
    n = solver.options.intervals
    n_def = (6 * (N_STAGES - 1) + 6) * n
    defects = c[:n_def]
    residual = c[n_def : n_def + 2 * N_STAGES * n].reshape(n, N_STAGES, 2)
    assert np.max(np.abs(defects)) < 1e-9  # normalised states O(1): round-off
    assert np.max(np.abs(residual[..., 0])) < 1e-9  # thrust balance (x100, C_T units)
    # momentum residual: exact wherever the homotopy keeps it (everywhere the blend uses momentum theory)
    _, _, _, stages, z = solver.layout.split(w)
    assert np.max(np.abs(residual[..., 1])) < 1e-9
    # a perturbed node breaks exactly its two intervals' defects
    w2 = w.copy()
    w2[1 + 6 * 10 + State.VX] += 1e-3
    c2 = solver.constraint_values(w2, CASE_1)
    bad = np.nonzero(np.abs(c2[:n_def] - defects) > 1e-12)[0] // 24
    assert set(bad.tolist()) == {10, 11}


def test_momentum_residual_is_only_relaxed_inside_the_vortex_ring_ellipse(solver):
    # the homotopy weight is 1 for metric >= 1 (wherever the blend weight is positive), 0 deep inside
    metric = np.array([0.5, 1.0 - 2 * FMOM_PIN_WIDTH, 0.9, 1.0, 1.05, 2.0])
    keep = momentum_weight(metric + 2 * FMOM_PIN_WIDTH, FMOM_PIN_WIDTH)
    blend = momentum_weight(metric, solver.problem.model.options.blend_width)
    np.testing.assert_array_equal(keep[metric >= 1.0], 1.0)
    np.testing.assert_array_equal(keep[:2], 0.0)
    assert np.all(blend[metric <= 1.0] == 0.0)


def _solver_with_faces(solver, faces):
    """The module's solver if its problem has these faces, else a small one (8 intervals) for such a problem."""
    if solver.problem.faces == faces:
        return solver
    try:
        problem = Problem(faces=faces)
    except ValueError:
        pytest.skip(f"this Problem has no {faces!r} faces")
    return DirectSolver(problem, DirectOptions(intervals=8))


@pytest.mark.parametrize("faces", ["absorbing", "soft"])
def test_objective_is_the_problems_discounted_stage_cost(solver, faces):
    # the NLP's objective at a model-integrated guess is the RK4 quadrature of e^{-beta t} g (Problem.stage_cost,
    # which with soft faces includes the face layers' penalty: the start below is inside four of them)
    x0 = CASE_1
    solver = _solver_with_faces(solver, faces)
    if faces == "soft":
        x0 = np.array([-115.0, 28.0, -3.0, math.radians(-3.7), 0.0, 1.1 * 235.0 * RPM])
        assert solver.problem.face_penalty(solver.problem.normalize(x0)) > 0.0
    g = _integrated_guess(solver, x0=x0)
    w = solver.decision_vector(g, clip=False)
    p = solver.problem
    n = solver.options.intervals
    h = g.final_time / n
    _, _, _, stages, _ = solver.layout.split(w)
    stage_x = np.concatenate([g.x[:-1, None, :], stages / p.normalize(np.ones(6))], axis=1)  # SI, (n, 4, 6)
    gs = p.stage_cost(p.normalize(stage_x), p.normalize_control(g.u)[:, None, :])
    t0 = np.arange(n) * h
    disc = np.exp(-p.discount * (t0[:, None] + np.array([0.0, 0.5, 0.5, 1.0]) * h))
    expect = np.sum(h / 6.0 * (disc * gs * np.array([1.0, 2.0, 2.0, 1.0])))
    assert solver.objective_value(w, x0) == pytest.approx(expect, rel=1e-12)
    if faces == "soft":  # and the face term is a real part of it, not round-off
        pen = p.face_penalty(p.normalize(stage_x))
        assert np.sum(h / 6.0 * (disc * pen * np.array([1.0, 2.0, 2.0, 1.0]))) > 0.01 * expect


def test_inflow_guess_solves_the_model_inflow(solver):
    g = _integrated_guess(solver, total=1.0)
    w = solver.decision_vector(g, clip=False)
    _, _, _, stages, z = solver.layout.split(w)
    sol = inflow_solution(g.x[:-1], g.u, solver.problem.model)
    np.testing.assert_allclose(z[:, 0, 0] * 10.0, sol[:, 0], rtol=1e-12)
    uu, ww, _, _ = induced_velocity_inputs(*(g.x[:-1, i] for i in (0, 1, 2, 3, 5)), solver.problem.model.vector)
    assert np.all(vrs_metric(-ww / sol[:, 0], np.abs(uu) / sol[:, 0]) > 1.0)  # forward flight: momentum theory


# ---------------------------------------------------------------------------------------------------------------
# guesses, solver availability, validation
# ---------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", COLD_VARIANTS, ids=lambda v: v.label)
@pytest.mark.parametrize(
    "x0",
    [
        CASE_1,
        np.array([-90.0, 20.0, 0.0, math.radians(-3.7), 0.0, 0.9 * 235 * RPM]),
        np.array([-12.0, 5.0, 3.0, 0.0, 0.0, 235 * RPM]),
    ],
    ids=["case1", "case6c", "low"],
)
def test_cold_guesses_run_from_the_state_to_the_ground(solver, variant, x0):
    g = cold_guess(x0, solver.problem.model, solver.options.intervals, variant, solver.limits)
    assert g.final_time > 0 and g.x.shape == (41, 6) and g.u.shape == (40, 2)
    np.testing.assert_array_equal(g.x[0], x0)
    assert g.x[-1, State.Z] == pytest.approx(0.0, abs=1e-12) and np.all(np.diff(g.x[:, State.Z]) >= 0)
    w = solver.decision_vector(g)
    assert np.all(np.isfinite(w))
    lb, ub = solver._bounds["lbx"], solver._bounds["ubx"]
    assert np.all(w >= lb - 1e-12) and np.all(w <= ub + 1e-12)


def test_snopt_absent_gives_one_clear_line():
    available, why = snopt_status()
    if available:
        pytest.skip("SNOPT is installed here")
    assert "\n" not in why and "SNOPT unavailable" in why
    assert re.search(r"libsnopt\w*\.so|no snopt plugin", why)
    with pytest.raises(SolverUnavailableError, match=r"^SNOPT unavailable: [^\n]*$"):
        DirectSolver(options=DirectOptions(solver="snopt", intervals=8))


def test_sqpmethod_runs_quietly(capfd):
    # a true SQP (CasADi sqpmethod + qpOASES); on this problem it is slow and fragile (see benchmarks/direct.py),
    # so only the plumbing is tested here: it builds, runs, reports, and never prints (qpOASES' banner included)
    capfd.readouterr()
    s = DirectSolver(options=DirectOptions(solver="sqpmethod", intervals=6, max_iterations=2, max_guesses=1))
    r = s.solve(np.array([-15.0, 5.0, 2.0, 0.0, 0.0, 235 * RPM]))
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert r.solver == "sqpmethod/qpoases" and r.iterations <= 2 and r.guesses_needed == 1
    assert isinstance(r.status, DirectStatus)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"intervals": 2}, r"^intervals = 2: must be in \[4, 2000\]$"),
        ({"intervals": 40.0}, r"^intervals = 40\.0: expected an integer$"),
        ({"solver": "knitro"}, r"^solver = 'knitro': expected 'ipopt', 'sqpmethod' or 'snopt'$"),
        ({"qpsol": "gurobi"}, r"^qpsol = 'gurobi': expected 'qpoases' or 'osqp'$"),
        ({"descent_rate_max": -1.0}, r"^descent_rate_max \(m/s\) = -1\.0: must be in \(0, 100\]$"),
        ({"rotor_speed_min": 1.5}, r"^rotor_speed_min \(x Omega0\) = 1\.5: must be in \(0, 1\]$"),
        ({"tolerance": float("nan")}, r"^tolerance = nan: must be in \(0, 1\]$"),
        ({"final_time_range": (5.0, 2.0)}, r"^final_time_range\[1\] \(s\) = 2\.0: must be in \(5, 1000\]$"),
        ({"max_guesses": 0}, r"^max_guesses = 0: must be in \[1, 5\]$"),
        ({"control_rate_limit": "fast"}, r"^control_rate_limit \(rad/s\) = 'fast': expected a real number$"),
        ({"blade_loading_max": 0.0}, r"^blade_loading_max \(C_T/sigma\) = 0\.0: must be in \(0, 1\]$"),
    ],
)
def test_options_validation_is_one_line(kwargs, message):
    with pytest.raises((ValueError, TypeError), match=message):
        DirectOptions(**kwargs)


def test_margin_beyond_the_true_limit_is_refused():
    with pytest.raises(ValueError, match=r"^touchdown_vz_max = 2\.5: must not exceed the problem's landing_vz_max = 2"):
        DirectSolver(problem=Problem(), options=DirectOptions(touchdown_vz_max=2.5, intervals=8))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ((State.Z, 5.0), r"^initial z = 5 m: must be in \[-120, -0\.001\] m$"),
        ((State.OMEGA, 0.5 * 235 * RPM), r"^initial omega = 50 % Omega0: must be in \[70, 115\] % Omega0$"),
        ((State.VZ, 30.0), r"^initial vz = 30 m/s: must be in \[0, 19\] m/s$"),
        ((State.THETA, math.radians(40.0)), r"^initial theta = 40 deg: must be in \[-30, 30\] deg$"),
    ],
)
def test_initial_state_validation_names_value_and_range(solver, change, message):
    x0 = CASE_1.copy()
    x0[change[0]] = change[1]
    with pytest.raises(ValueError, match=message):
        solver.solve(x0)


def test_bad_argument_types(solver):
    with pytest.raises(ValueError, match=r"^initial state has shape \(5,\)"):
        solver.solve(CASE_1[:5])
    with pytest.raises(TypeError, match=r"^warm_start = 3: expected an autorot.planning.Trajectory$"):
        solver.solve(CASE_1, warm_start=3)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^options = 1: expected a DirectOptions$"):
        DirectSolver(options=1)  # type: ignore[arg-type]


def test_failed_guesses_are_retried_and_counted():
    # 3 iterations cannot converge: every guess is tried, each is counted, and the status says what to do
    s = DirectSolver(options=DirectOptions(intervals=10, max_iterations=3, max_guesses=2))
    r = s.solve(CASE_1)
    assert r.status is DirectStatus.NOT_CONVERGED and not r.landed_safely
    assert r.guesses_needed == 2 and r.iterations <= 6
    assert "warm-start" in r.status.message and "max_iterations" in r.status.message
    assert r.to_dict()["status"] == "not_converged"


def _blade_loading(traj, problem: Problem) -> np.ndarray:
    """C_T / sigma of the numpy model at the trajectory's interval starts (their held controls)."""
    v = problem.model.vehicle
    tau = inflow_solution(traj.x[:-1], traj.u, problem.model)[..., 0]
    return 2.0 * tau * np.abs(tau) / (traj.x[:-1, State.OMEGA] * v.rotor_radius) ** 2 / v.solidity


def test_blade_loading_limit_holds_and_still_lands(case1):
    # without the limit the optimum of case 1 ends at full collective beyond the 6-DOF rotor's stall (~0.13)
    assert np.max(_blade_loading(case1.trajectory, PROBLEM)) > 0.13
    limited = DirectSolver(PROBLEM, DirectOptions(blade_loading_max=0.12)).solve(CASE_1)
    assert limited.landed_safely, limited.status.message
    # imposed at the RK4 stages, checked here at the interval starts on the numpy model's own inflow
    assert np.max(_blade_loading(limited.trajectory, PROBLEM)) <= 0.12 * (1.0 + 1e-5)


def test_6dof_preset_adds_the_rotor_and_tail_wheel_limits_and_keeps_the_defaults():
    default = DirectOptions()
    preset = DirectOptions.for_6dof()
    assert default.blade_loading_max is None and default.touchdown_theta_max == pytest.approx(math.radians(10.0))
    assert preset.blade_loading_max == 0.12
    assert preset.touchdown_theta_max == pytest.approx(math.radians(3.0))
    assert DirectOptions.for_6dof(intervals=30).intervals == 30
    with pytest.raises(ValueError, match="blade_loading_max"):
        DirectOptions.for_6dof(blade_loading_max=2.0)

"""Direct optimal control of the autorotation landing: the CasADi baseline FT-DP is measured against.

The problem is the one of :class:`autorot.dp.Problem` (planner.md §1) as a deterministic optimal control
problem with free final time, transcribed by lifted multiple shooting (one classical RK4 step per interval,
the inflow's algebraic variables and residual equations at every RK4 stage; see
:mod:`autorot.baselines._transcription`), built once as an SX graph (``expand=True``) with the initial state
as a parameter, and solved by IPOPT (default), CasADi's ``sqpmethod`` (a true SQP with qpOASES or OSQP) or
SNOPT where its library is installed.

- Objective: ``int_0^T e^{-beta t} g(x, u) dt``, g the problem's stage cost (eq 19, one definition:
  :func:`autorot.dp.problem.stage_cost_form`, plus the face-layer term when ``faces="soft"``), beta the
  problem's discount. The terminal cost psi (eq 20) is zero on a safe landing, which the hard touchdown
  constraints demand, so it does not appear (with ``landing_penalty="exceedance"`` psi is zero inside the
  aimed-for touchdown, which the default margins equal). Every result is costed afterwards by the full J on
  its re-simulation (:func:`autorot.planning.planner.trajectory_cost`), the function FT-DP plans are costed by.
- Touchdown (eqs 21, 28) as hard terminal constraints with margins (planner.md §8 pitfall 4): z(T) = 0,
  0 <= v_z <= 1.5 m/s, |v_x| <= 2.5 m/s, |theta| <= 10 deg, |q| <= 8 deg/s (pitfall 3), judged afterwards
  against the problem's true limits (2, 3, 12 deg, 10 deg/s).
- First ground contact = touchdown (pitfall 1): a descent corridor, height >= c (T - t) at every node.
- Path constraints (planner.md §6, the paper's SQP comparison): 0 <= v_z <= 19 m/s, |theta| <= 30 deg,
  Omega >= 70 % Omega0, |q| <= 0.5 rad/s, the problem's control box, rate limits 20 deg/s on both controls
  (§8), and the rest of the problem's state box.
- Certificate: the solution's controls are flown open loop on the numpy model (RK4, <= 0.01 s steps, the
  touchdown located inside the step by :func:`autorot.planning.rollout`) and the touchdown there is judged
  against the true limits: the solver's word is not enough.

The default descent-rate limit is 19 m/s, not the 9 m/s of the extracted paper text (planner.md §6 "possibly
19"): steady autorotation of this model descends at 10.1-17.1 m/s (model.md §5), 12.9 m/s at 10 m/s forward
speed, and the optima dive to 14-18 m/s before the flare (§8 found 12-19 m/s). Measured with
``benchmarks/direct.py --descent-rate-max 9``: the 20 m/s cases (1, 3, 6a-c, 6-DOF) still land, at 1.5-2.6 times
the cost (they trade forward speed for a slow descent), but from 10 m/s (cases 2 and 4) no guess converges
(IPOPT: locally infeasible). With 19 m/s all eight land.

Examples
--------
>>> from autorot.baselines.direct import DirectOptions, snopt_status
>>> DirectOptions().descent_rate_max
19.0
>>> available, why = snopt_status()
>>> isinstance(why, str)
True
"""

from __future__ import annotations

import ctypes
import dataclasses
import enum
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import casadi as ca
import numpy as np

from ..dp.problem import Problem
from ..model import ModelParams, Param, State
from ..model.longitudinal import control_scale, state_scale
from ..planning import Termination, Trajectory, rollout, smooth_reference, trajectory_from_rollout
from ..planning.planner import trajectory_cost
from ._casadi_model import ENVIRONMENT, environment_values
from ._guess import COLD_VARIANTS, Guess, cold_guess, decision_vector, trajectory_guess
from ._quiet import quiet_fds
from ._transcription import COST_SCALE, TIME_SCALE, TranscriptionLimits, build_nlp

__all__ = [
    "Certificate",
    "DirectOptions",
    "DirectResult",
    "DirectSolver",
    "DirectStatus",
    "SolverUnavailableError",
    "certify",
    "check_initial_state",
    "snopt_status",
    "solve_direct",
]

Solver = Literal["ipopt", "sqpmethod", "snopt"]
QPSolver = Literal["qpoases", "osqp"]

_RAD2DEG = 180.0 / math.pi
# tolerances of the certificate's path-constraint check (the constraints hold at the NLP's nodes; between
# them the re-simulated trajectory may overshoot by the motion within one interval): 1 % of each bound's scale
_PATH_SLACK = {"vz": 0.2, "theta": math.radians(0.3), "q": 0.005, "rotor": 0.01}


class SolverUnavailableError(RuntimeError):
    """The requested NLP solver (or its QP solver) cannot be loaded; the message says what is missing."""


class DirectStatus(enum.Enum):
    """Outcome of a direct solve; :attr:`message` says what to do."""

    SOLVED = "solved"
    UNSAFE = "unsafe"
    NOT_CONVERGED = "not_converged"

    @property
    def message(self) -> str:
        return {
            DirectStatus.SOLVED: "converged; the re-simulated landing is safe",
            DirectStatus.UNSAFE: "converged, but the re-simulated landing violates the safe-landing limits: "
            "increase intervals or the touchdown margins",
            DirectStatus.NOT_CONVERGED: "no initial guess converged: warm-start from a plan, raise "
            "max_iterations or max_guesses, or relax the path constraints (descent_rate_max, rotor_speed_min)",
        }[self]


# ------------------------------------------------------------------------------------------------------------
# validation helpers: one line naming the value and the allowed range
# ------------------------------------------------------------------------------------------------------------
def _real(name: str, value: object, lo: float, hi: float, *, open_lo: bool = False) -> float:
    if isinstance(value, bool):
        raise TypeError(f"{name} = {value!r}: expected a real number")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise TypeError(f"{name} = {value!r}: expected a real number") from None
    ok = (v > lo if open_lo else v >= lo) and v <= hi
    if not (math.isfinite(v) and ok):
        raise ValueError(f"{name} = {v!r}: must be in {'(' if open_lo else '['}{lo:g}, {hi:g}]")
    return v


def _integer(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} = {value!r}: expected an integer")
    if not lo <= int(value) <= hi:
        raise ValueError(f"{name} = {value}: must be in [{lo}, {hi}]")
    return int(value)


@dataclass(frozen=True, kw_only=True)
class DirectOptions:
    """Transcription and solver settings of the direct method (SI units, angles in rad).

    Parameters
    ----------
    intervals : int
        Shooting intervals N (one RK4 step each; h = T/N, about 0.15-0.2 s for the paper's cases).
    solver : {"ipopt", "sqpmethod", "snopt"}
        NLP solver. ``"sqpmethod"`` is CasADi's SQP with ``qpsol``; ``"snopt"`` needs the licensed library.
    qpsol : {"qpoases", "osqp"}
        QP solver of ``"sqpmethod"``.
    max_iterations : int
        Iteration limit of one solve.
    tolerance : float
        Convergence tolerance (IPOPT ``tol``; SQP primal and dual tolerances).
    max_guesses : int
        Initial guesses tried until one gives a certified landing (warm start first, then the cold ones).
    descent_rate_max, descent_rate_min : float
        Path constraint on v_z, m/s (planner.md §6: the paper's 0 <= v_z <= 9 as extracted, "possibly 19";
        19 is the default, see the module notes).
    pitch_limit : float
        |theta| <= pitch_limit on the path, rad (planner.md §6: 30 deg).
    pitch_rate_limit : float
        |q| <= pitch_rate_limit on the path, rad/s (§8: 0.5 rad/s).
    rotor_speed_min : float
        Omega >= rotor_speed_min Omega0 on the path (§6: 70 %).
    control_rate_limit : float
        |d theta0/dt|, |d theta1s/dt| <= control_rate_limit, rad/s (§8: 20 deg/s).
    touchdown_vz_max, touchdown_vx_max, touchdown_theta_max, touchdown_q_max : float
        Margined touchdown limits the NLP imposes (m/s, m/s, rad, rad/s); must not exceed the problem's
        true limits, against which the certificate judges (planner.md §8 pitfall 4).
    corridor_rate : float
        c of the descent corridor height >= c (T - t), m/s (§8 pitfall 1); 0 only forbids z > 0.
    final_time_range : tuple of 2 float
        Bounds on the free final time T, s.
    min_thrust_induced_velocity : float
        Lower bound on tau = signed nu_h, m/s: keeps the inflow variables vc = -w/tau, vx = u/tau finite
        (0.5 m/s is 0.3 % of hover thrust; the solutions touch it only at t = 0, if at all).
    certificate_step : float
        Largest RK4 step of the re-simulation, s (an integer number of steps per interval).
    blade_loading_max : float or None
        Upper limit on the blade loading C_T / sigma at every RK4 stage, or None (default: the 3-DOF model as
        specified, which has no blade stall and makes 3.5 g at full collective). A rotor that stalls cannot
        follow a plan that ends at full collective: the 6-DOF model's blade-element rotor peaks at 2.28 g
        (C_T / sigma = 0.131) at 100 % rotor speed, 14-16 deg collective, and at C_T / sigma 0.124-0.129 at
        70-90 % (held at v_x 4.5, v_z 6.7 m/s), the classic blade-stall boundary (McHugh's ~0.12-0.14 at low
        advance ratio). Measured on ``autorot track``'s 6dof case with 0.12: the 6-DOF touchdown v_z fell from
        5.85 to 4.45 m/s, v_x rose from 4.0 to 7.0 m/s; the default stays None (the problem as specified).
    """

    intervals: int = 40
    solver: Solver = "ipopt"
    qpsol: QPSolver = "qpoases"
    max_iterations: int = 1000
    tolerance: float = 1e-6
    max_guesses: int = 4
    descent_rate_max: float = 19.0
    descent_rate_min: float = 0.0
    pitch_limit: float = math.radians(30.0)
    pitch_rate_limit: float = 0.5
    rotor_speed_min: float = 0.70
    control_rate_limit: float = math.radians(20.0)
    touchdown_vz_max: float = 1.5
    touchdown_vx_max: float = 2.5
    touchdown_theta_max: float = math.radians(10.0)
    touchdown_q_max: float = math.radians(8.0)
    corridor_rate: float = 0.25
    final_time_range: tuple[float, float] = (2.0, 60.0)
    min_thrust_induced_velocity: float = 0.5
    certificate_step: float = 0.01
    blade_loading_max: float | None = None

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "intervals", _integer("intervals", self.intervals, 4, 2000))
        if self.solver not in ("ipopt", "sqpmethod", "snopt"):
            raise ValueError(f"solver = {self.solver!r}: expected 'ipopt', 'sqpmethod' or 'snopt'")
        if self.qpsol not in ("qpoases", "osqp"):
            raise ValueError(f"qpsol = {self.qpsol!r}: expected 'qpoases' or 'osqp'")
        put(self, "max_iterations", _integer("max_iterations", self.max_iterations, 1, 100000))
        put(self, "tolerance", _real("tolerance", self.tolerance, 0.0, 1.0, open_lo=True))
        put(self, "max_guesses", _integer("max_guesses", self.max_guesses, 1, 1 + len(COLD_VARIANTS)))
        put(self, "descent_rate_max", _real("descent_rate_max (m/s)", self.descent_rate_max, 0.0, 100.0,
                                            open_lo=True))  # fmt: skip
        put(self, "descent_rate_min", _real("descent_rate_min (m/s)", self.descent_rate_min, -100.0,
                                            self.descent_rate_max))  # fmt: skip
        put(self, "pitch_limit", _real("pitch_limit (rad)", self.pitch_limit, 0.0, math.pi / 2, open_lo=True))
        put(self, "pitch_rate_limit", _real("pitch_rate_limit (rad/s)", self.pitch_rate_limit, 0.0, 10.0,
                                            open_lo=True))  # fmt: skip
        put(self, "rotor_speed_min", _real("rotor_speed_min (x Omega0)", self.rotor_speed_min, 0.0, 1.0,
                                           open_lo=True))  # fmt: skip
        put(self, "control_rate_limit", _real("control_rate_limit (rad/s)", self.control_rate_limit, 0.0, 100.0,
                                              open_lo=True))  # fmt: skip
        for name, unit in (("touchdown_vz_max", "m/s"), ("touchdown_vx_max", "m/s"), ("touchdown_theta_max", "rad"),
                           ("touchdown_q_max", "rad/s")):  # fmt: skip
            put(self, name, _real(f"{name} ({unit})", getattr(self, name), 0.0, 100.0, open_lo=True))
        put(self, "corridor_rate", _real("corridor_rate (m/s)", self.corridor_rate, 0.0, 10.0))
        if isinstance(self.final_time_range, str) or not isinstance(self.final_time_range, Sequence):
            raise TypeError(f"final_time_range = {self.final_time_range!r}: expected (lower, upper) in s")
        if len(self.final_time_range) != 2:
            raise ValueError(f"final_time_range has {len(self.final_time_range)} entries: expected 2")
        lo = _real("final_time_range[0] (s)", self.final_time_range[0], 0.0, 1000.0, open_lo=True)
        hi = _real("final_time_range[1] (s)", self.final_time_range[1], lo, 1000.0, open_lo=True)
        put(self, "final_time_range", (lo, hi))
        put(
            self,
            "min_thrust_induced_velocity",
            _real("min_thrust_induced_velocity (m/s)", self.min_thrust_induced_velocity, 0.0, 20.0, open_lo=True),
        )
        put(self, "certificate_step", _real("certificate_step (s)", self.certificate_step, 0.0, 0.1, open_lo=True))
        if self.blade_loading_max is not None:
            put(self, "blade_loading_max", _real("blade_loading_max (C_T/sigma)", self.blade_loading_max, 0.0, 1.0,
                                                 open_lo=True))  # fmt: skip

    @classmethod
    def for_6dof(cls, **overrides: object) -> DirectOptions:
        """Preset for references flown on the 6-DOF model (``autorot track --reference direct --preset 6dof``).

        The defaults are the problem as specified (for ``autorot compare``); a reference for the 6-DOF blade-element
        model needs two more limits: ``blade_loading_max = 0.12`` (its rotor stalls at C_T/sigma 0.124-0.131) and
        ``touchdown_theta_max = 3 deg``: the S-58's tail wheel is 9 m aft of the CG, so at the default 10 deg the
        tail wheel touches while the 3-DOF point (the main wheels) is still ~1 m up, and the 6-DOF lands early,
        still in the planned flare. Measured on the 6dof case (packaged tracker gains): touchdown v_z 3.33 m/s,
        v_x 8.99 m/s against 4.45 / 6.98 with the blade-loading limit alone and 5.85 / 4.0 with neither; no
        safe landing yet. Tighter variants made the 6dof NLP infeasible (IPOPT not converged): rotor_speed_min
        0.8, touchdown_vx_max 1.0, pitch_limit 15 or 18 deg, pitch_rate_limit 0.25 rad/s.

        Examples
        --------
        >>> o = DirectOptions.for_6dof()
        >>> o.blade_loading_max, round(math.degrees(o.touchdown_theta_max), 6)
        (0.12, 3.0)
        """
        preset: dict[str, object] = {"blade_loading_max": 0.12, "touchdown_theta_max": math.radians(3.0)}
        preset.update(overrides)
        return cls(**preset)  # type: ignore[arg-type]

    def limits(self, problem: Problem) -> TranscriptionLimits:
        """The transcription's bounds: the problem's boxes intersected with the path and touchdown constraints.

        Raises ValueError (one line) when a margined touchdown limit exceeds the problem's true one.
        """
        for name, true_name in (
            ("touchdown_vz_max", "landing_vz_max"),
            ("touchdown_vx_max", "landing_vx_max"),
            ("touchdown_theta_max", "landing_theta_max"),
            ("touchdown_q_max", "landing_q_max"),
        ):
            mine, true = getattr(self, name), getattr(problem, true_name)
            if mine > true:
                raise ValueError(f"{name} = {mine:g}: must not exceed the problem's {true_name} = {true:g} "
                                 "(the margin must lie inside the true limit)")  # fmt: skip
        om0 = problem.model.vehicle.rotor_speed_nominal
        lo = np.array(problem.state_lower, dtype=float)
        hi = np.array(problem.state_upper, dtype=float)
        lo[State.VZ] = max(lo[State.VZ], self.descent_rate_min)
        hi[State.VZ] = min(hi[State.VZ], self.descent_rate_max)
        lo[State.THETA] = max(lo[State.THETA], -self.pitch_limit)
        hi[State.THETA] = min(hi[State.THETA], self.pitch_limit)
        lo[State.Q] = max(lo[State.Q], -self.pitch_rate_limit)
        hi[State.Q] = min(hi[State.Q], self.pitch_rate_limit)
        lo[State.OMEGA] = max(lo[State.OMEGA], self.rotor_speed_min * om0)
        for i in range(6):
            if not lo[i] < hi[i]:
                raise ValueError(f"path bounds on {State(i).name} are empty: [{lo[i]:g}, {hi[i]:g}]")
        td_lo, td_hi = lo.copy(), hi.copy()
        td_lo[State.Z] = td_hi[State.Z] = 0.0
        td_lo[State.VZ] = max(lo[State.VZ], 0.0)  # a touchdown is a descent (eqs 21, 28 bound v_z from above)
        td_hi[State.VZ] = min(hi[State.VZ], self.touchdown_vz_max)
        td_lo[State.VX], td_hi[State.VX] = (
            max(lo[State.VX], -self.touchdown_vx_max),
            min(hi[State.VX], self.touchdown_vx_max),
        )
        td_lo[State.THETA] = max(lo[State.THETA], -self.touchdown_theta_max)
        td_hi[State.THETA] = min(hi[State.THETA], self.touchdown_theta_max)
        td_lo[State.Q], td_hi[State.Q] = max(lo[State.Q], -self.touchdown_q_max), min(hi[State.Q], self.touchdown_q_max)
        return TranscriptionLimits(
            intervals=self.intervals, final_time=self.final_time_range, state_lower=lo, state_upper=hi,
            touchdown_lower=td_lo, touchdown_upper=td_hi,
            control_lower=np.array([problem.collective_range[0], problem.cyclic_range[0]]),
            control_upper=np.array([problem.collective_range[1], problem.cyclic_range[1]]),
            control_rate=self.control_rate_limit, corridor_rate=self.corridor_rate,
            tau_range=(self.min_thrust_induced_velocity, 60.0), f_mom_range=(1e-3, 10.0),
            tau_per_omega_max=self._tau_per_omega(problem),
        )  # fmt: skip

    def _tau_per_omega(self, problem: Problem) -> float | None:
        """c of tau <= c Omega, m/s per rad/s: C_T/sigma <= L, C_T = 2 tau^2/(Omega R)^2, so c = R sqrt(sigma L/2)."""
        if self.blade_loading_max is None:
            return None
        v = problem.model.vehicle
        return v.rotor_radius * math.sqrt(v.solidity * self.blade_loading_max / 2.0)


# ------------------------------------------------------------------------------------------------------------
# the certificate
# ------------------------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Certificate:
    """The solution's controls flown open loop on the numpy model, judged against the true limits.

    Attributes
    ----------
    trajectory : Trajectory
        The re-simulation (RK4 steps of ``step`` s, touchdown located inside the step).
    step : float
        RK4 step, s.
    landed : bool
        The re-simulation reached the ground (within the NLP's final time plus 5 s).
    landed_safely : bool
        Landed, and the touchdown satisfies the problem's safe-landing limits (eqs 21, 28).
    touchdown : ndarray (6,) or None
        The touchdown state (SI), None if it did not land.
    path_violation : dict of str to float
        Largest excess over each path constraint along the re-simulation before touchdown (SI units; 0 when
        satisfied): ``vz`` (m/s), ``theta`` (rad), ``q`` (rad/s), ``rotor`` (x Omega0).
    path_ok : bool
        Every path excess is within the slack of one interval's motion (0.2 m/s, 0.3 deg, 0.005 rad/s, 1 %).
    cost : float
        ``int e^{-beta t} g dt + e^{-beta tau} psi(x(tau))`` on the re-simulation (trapezoid rule per step):
        the problem's J (:func:`autorot.planning.planner.trajectory_cost`, the function the FT-DP plan is
        costed with), comparable with any other planner's.
    min_rotor_speed : float
        Smallest Omega/Omega0 along the re-simulation.
    final_time_error : float
        Touchdown time of the re-simulation minus the NLP's final time, s (inf if it did not land).
    """

    trajectory: Trajectory
    step: float
    landed: bool
    landed_safely: bool
    touchdown: np.ndarray | None
    path_violation: dict[str, float]
    path_ok: bool
    cost: float
    min_rotor_speed: float
    final_time_error: float


class _HeldControls:
    """Open-loop policy for :func:`autorot.planning.rollout`: step i gets ``controls[i // substeps]``.

    ``rollout`` calls its policy exactly once per step, in order (planner.md §5 and its docstring), so the
    call count is the time index; after the last interval the last control is held.
    """

    def __init__(self, controls: np.ndarray, substeps: int) -> None:
        self._u = np.asarray(controls, dtype=float)
        self._m = substeps
        self._i = 0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        del x
        k = min(self._i // self._m, len(self._u) - 1)
        self._i += 1
        return self._u[k]


def certify(
    x0: np.ndarray, final_time: float, controls: np.ndarray, problem: Problem, options: DirectOptions
) -> Certificate:
    """Re-simulate piecewise-constant ``controls`` (N, 2) on the uniform grid of ``final_time`` (s) from ``x0``.

    The step is ``h / m`` with m = ceil(h / certificate_step), so every control switch falls on a step
    boundary. The run continues up to 5 s past ``final_time`` with the last control held, so a trajectory that
    floats above the ground is caught; one that hits the ground early ends there (first contact).
    """
    n = len(controls)
    h = final_time / n
    m = max(1, math.ceil(h / options.certificate_step - 1e-9))
    run = rollout(np.asarray(x0, dtype=float), _HeldControls(controls, m), problem.model, dt=h / m,
                  t_max=final_time + 5.0)  # fmt: skip
    traj = trajectory_from_rollout(run, height=problem.model.options.touchdown)
    x = run.x
    om0 = problem.model.vehicle.rotor_speed_nominal
    lim = options.limits(problem)
    inner = x[:-1] if len(x) > 1 else x
    viol = {
        "vz": float(max(0.0, np.max(inner[:, State.VZ] - lim.state_upper[State.VZ]),
                        np.max(lim.state_lower[State.VZ] - inner[:, State.VZ]))),
        "theta": float(max(0.0, np.max(np.abs(x[:, State.THETA])) - options.pitch_limit)),
        "q": float(max(0.0, np.max(np.abs(x[:, State.Q])) - options.pitch_rate_limit)),
        "rotor": float(max(0.0, options.rotor_speed_min - np.min(x[:, State.OMEGA]) / om0)),
    }  # fmt: skip
    path_ok = all(viol[k] <= _PATH_SLACK[k] for k in viol)
    landed = run.termination is Termination.TOUCHDOWN
    td = x[-1] if landed else None
    safe = bool(landed and problem.is_safe_landing(td))
    # the problem's J on the re-simulation, by the one implementation every planner is judged with
    cost = trajectory_cost(traj, problem)
    return Certificate(
        trajectory=traj, step=h / m, landed=landed, landed_safely=safe, touchdown=td, path_violation=viol,
        path_ok=path_ok, cost=cost, min_rotor_speed=float(np.min(x[:, State.OMEGA]) / om0),
        final_time_error=float(run.t[-1] - final_time) if landed else math.inf,
    )  # fmt: skip


# ------------------------------------------------------------------------------------------------------------
# the result
# ------------------------------------------------------------------------------------------------------------
def _touchdown_dict(x: np.ndarray | None, t: float, om0: float) -> dict[str, float | None]:
    if x is None:
        return {"t_s": None, "vx_mps": None, "vz_mps": None, "theta_deg": None, "q_degps": None, "rotor_pct": None}
    return {"t_s": float(t), "vx_mps": float(x[State.VX]), "vz_mps": float(x[State.VZ]),
            "theta_deg": float(x[State.THETA] * _RAD2DEG), "q_degps": float(x[State.Q] * _RAD2DEG),
            "rotor_pct": float(100.0 * x[State.OMEGA] / om0)}  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class DirectResult:
    """One direct solve: the solution, its statistics and its certificate.

    Attributes
    ----------
    solver : str
        "ipopt", "sqpmethod/qpoases", "sqpmethod/osqp" or "snopt".
    status : DirectStatus
    solver_status : str
        The solver's own return status of the accepted attempt (e.g. IPOPT's "Solve_Succeeded").
    setup_time_s : float
        Wall time to build the NLP graph and the solver (paid once per :class:`DirectSolver`, shared by all its
        solves; ``solve_direct`` builds one per call).
    solve_time_s : float
        Wall time of this solve: guesses and solver runs over every attempt (the certificate excluded).
    certify_time_s : float
        Wall time of the certificates.
    iterations : int
        Solver iterations summed over every attempt.
    guesses_needed : int
        Attempts made (1 = the first guess gave a certified landing).
    guess_label : str
        Which guess the accepted attempt started from.
    cost : float
        The problem's J on the certificate's re-simulation (comparable with other planners).
    objective : float
        The NLP's objective at the solution (the discounted stage-cost integral on the RK4 grid).
    landed_safely : bool
        The certificate's verdict (re-simulation, true limits).
    touchdown : dict
        The re-simulated touchdown: t_s, vx_mps, vz_mps, theta_deg, q_degps, rotor_pct (None if no contact).
    min_rotor_pct : float
        Lowest rotor speed of the re-simulation, % of Omega0.
    trajectory : Trajectory
        The NLP solution on its grid (N + 1 nodes, controls held per interval).
    certificate : Certificate
    initial_state : ndarray (6,)
    """

    solver: str
    status: DirectStatus
    solver_status: str
    setup_time_s: float
    solve_time_s: float
    certify_time_s: float
    iterations: int
    guesses_needed: int
    guess_label: str
    cost: float
    objective: float
    landed_safely: bool
    touchdown: dict[str, float | None]
    min_rotor_pct: float
    trajectory: Trajectory
    certificate: Certificate
    initial_state: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.status, DirectStatus):
            raise TypeError(f"status = {self.status!r}: expected a DirectStatus")
        if self.guesses_needed < 1 or self.iterations < 0:
            raise ValueError(f"guesses_needed = {self.guesses_needed}, iterations = {self.iterations}: "
                             "must be >= 1 and >= 0")  # fmt: skip

    def to_dict(self) -> dict[str, object]:
        """The ``"direct"`` object of ``autorot compare --json`` (design.md)."""
        return {"solver": self.solver, "status": self.status.value, "setup_time_s": self.setup_time_s,
                "solve_time_s": self.solve_time_s, "iterations": self.iterations, "cost": self.cost,
                "landed_safely": self.landed_safely, "touchdown": dict(self.touchdown)}  # fmt: skip


# ------------------------------------------------------------------------------------------------------------
# solvers
# ------------------------------------------------------------------------------------------------------------
def snopt_status() -> tuple[bool, str]:
    """Whether CasADi can load SNOPT, and if not a one-line reason naming what is missing."""
    if ca.has_nlpsol("snopt"):
        return True, "snopt available"
    plugin = Path(ca.__file__).parent / "libcasadi_nlpsol_snopt.so"
    if not plugin.exists():
        return False, f"SNOPT unavailable: this CasADi build has no snopt plugin ({plugin.name})"
    try:
        ctypes.CDLL(str(plugin))
    except OSError as exc:  # e.g. "libsnopt7.so: cannot open shared object file: No such file or directory"
        missing = str(exc).split(":")[0].strip() if ":" in str(exc) else str(exc)
        return False, (f"SNOPT unavailable: CasADi's snopt plugin needs {Path(missing).name}, the licensed SNOPT 7 "
                       "library, on LD_LIBRARY_PATH; use solver='ipopt' or 'sqpmethod'")  # fmt: skip
    return False, "SNOPT unavailable: CasADi's snopt plugin failed to load; use solver='ipopt' or 'sqpmethod'"


def _solver_options(options: DirectOptions) -> tuple[str, dict, str]:
    """(plugin, CasADi options, label); raises SolverUnavailableError for a missing plugin."""
    common: dict[str, object] = {"expand": True, "print_time": False}
    if options.solver == "ipopt":
        # mu_init 1e-4: the cold guesses are already close to feasible; the default 0.1 spends ~50 % more
        # iterations re-centring (measured on the paper's cases)
        ipopt = {"print_level": 0, "sb": "yes", "max_iter": options.max_iterations, "tol": options.tolerance,
                 "mu_init": 1e-4}  # fmt: skip
        return "ipopt", {**common, "ipopt": ipopt}, "ipopt"
    if options.solver == "snopt":
        available, why = snopt_status()
        if not available:
            raise SolverUnavailableError(why)
        return "snopt", {**common, "snopt": {"Major iterations limit": options.max_iterations,
                                              "Major optimality tolerance": options.tolerance,
                                              "Summary file": 0, "Print file": 0}}, "snopt"  # fmt: skip
    if not ca.has_conic(options.qpsol):
        raise SolverUnavailableError(f"sqpmethod needs the QP solver {options.qpsol!r}, which this CasADi build "
                                     "cannot load; choose qpsol='qpoases' or 'osqp'")  # fmt: skip
    if options.qpsol == "qpoases":
        qp_opts: dict[str, object] = {"printLevel": "none", "error_on_fail": False, "sparse": True}
    else:
        qp_opts = {
            "error_on_fail": False,
            "warm_start_primal": True,
            "osqp": {"verbose": False, "eps_abs": 1e-8, "eps_rel": 1e-8, "max_iter": 20000, "polish": True},
        }
    sqp = {**common, "qpsol": options.qpsol, "qpsol_options": qp_opts, "max_iter": options.max_iterations,
           "tol_pr": options.tolerance, "tol_du": options.tolerance, "print_header": False,
           "print_iteration": False, "print_status": False, "error_on_fail": False,
           "convexify_strategy": "regularize", "hessian_approximation": "exact"}  # fmt: skip
    return "sqpmethod", sqp, f"sqpmethod/{options.qpsol}"


@dataclass(frozen=True)
class _Attempt:
    label: str
    converged: bool
    solver_status: str
    iterations: int
    w: np.ndarray
    objective: float
    infeasibility: float
    certificate: Certificate | None


def check_initial_state(x0: object, problem: Problem, limits: TranscriptionLimits) -> np.ndarray:
    """``x0`` as a (6,) SI array inside the transcription's path bounds (``DirectOptions.limits(problem)``).

    Raises a one-line ValueError (TypeError for non-numbers) naming the value and the allowed range; needs no
    built solver, so a caller can check a state before paying for the graph.
    """
    try:
        x = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"initial state = {x0!r}: expected 6 numbers (z, v_x, v_z, theta, q, Omega)") from None
    if x.shape != (6,):
        raise ValueError(f"initial state has shape {x.shape}: expected (6,) = (z, v_x, v_z, theta, q, Omega)")
    om0 = problem.model.vehicle.rotor_speed_nominal
    units = {State.Z: ("m", 1.0), State.VX: ("m/s", 1.0), State.VZ: ("m/s", 1.0), State.THETA: ("deg", _RAD2DEG),
             State.Q: ("deg/s", _RAD2DEG), State.OMEGA: ("% Omega0", 100.0 / om0)}  # fmt: skip
    for i in State:
        unit, k = units[i]
        lo, hi = limits.state_lower[i], limits.state_upper[i]
        if i is State.Z:
            hi = -1e-3  # strictly in the air: the touchdown is the end of the plan
        if not (math.isfinite(x[i]) and lo <= x[i] <= hi):
            raise ValueError(f"initial {i.name.lower()} = {x[i] * k:.6g} {unit}: must be in "
                             f"[{lo * k:.6g}, {hi * k:.6g}] {unit}")  # fmt: skip
    return x


class DirectSolver:
    """The transcribed problem with a built NLP solver, reused across initial states.

    Parameters
    ----------
    problem : Problem, optional
        The problem (model, stage cost, discount, safe-landing limits, boxes); default ``Problem()``.
    options : DirectOptions, optional
    mass_and_wind : bool
        Make the mass and the steady wind parameters of the built NLP, so that :meth:`solve` takes any
        (``model=``), as a Monte-Carlo sweep needs; default False: they are constants of the graph, the
        problem's model's (the graph the baseline comparisons were measured with; round-off differences of the
        parametrised graph give IPOPT other paths: other iteration counts to the same landings).

    Notes
    -----
    Building takes a few seconds (the exact Hessian of the SX graph); :attr:`setup_time_s` records it. Each
    :meth:`solve` then only sets the parameters (the initial state, and with ``mass_and_wind`` the mass and
    steady wind of its ``model``) and the initial guess.

    The transcription and the numpy model can differ where the model's implicit inflow has several solutions:
    just outside the vortex-ring ellipse the coupled thrust/inflow balance has up to three roots in tau
    (measured on case 2 at VRS metric 1.00-1.03, vc = -1.74: tau = 9.41, 9.50, 9.56 m/s). The numpy solve takes
    the root its bracket meets first; the optimiser may sit on another, and the re-simulation then drifts from
    the NLP's nodes (case 2: 0.03 s earlier touchdown, v_z 1.56 instead of 1.50 m/s). The certificate, which
    flies the numpy model, is the verdict.
    """

    def __init__(self, problem: Problem | None = None, options: DirectOptions | None = None, *,
                 mass_and_wind: bool = False) -> None:  # fmt: skip
        problem = Problem() if problem is None else problem
        options = DirectOptions() if options is None else options
        if not isinstance(problem, Problem):
            raise TypeError(f"problem = {problem!r}: expected an autorot.dp.Problem")
        if not isinstance(options, DirectOptions):
            raise TypeError(f"options = {options!r}: expected a DirectOptions")
        self.problem = problem
        self.options = options
        self.mass_and_wind = bool(mass_and_wind)
        plugin, opts, self.solver_label = _solver_options(options)
        t0 = time.perf_counter()
        self.limits = options.limits(problem)
        nlp, self._bounds, self.layout = build_nlp(problem, self.limits, environment=self.mass_and_wind)
        with quiet_fds():  # qpOASES prints a banner per instance
            self._solver = ca.nlpsol("autorot_direct", plugin, nlp, opts)
        self._constraints = ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]]).expand()
        self._objective = ca.Function("f", [nlp["x"], nlp["p"]], [nlp["f"] / COST_SCALE]).expand()
        self.setup_time_s = time.perf_counter() - t0

    # ---------------------------------------------------------------------------------------------------------
    def check_initial_state(self, x0: object) -> np.ndarray:
        """``x0`` as a (6,) SI array; raises a one-line ValueError naming the value and the allowed range."""
        return check_initial_state(x0, self.problem, self.limits)

    def problem_for(self, model: ModelParams | None) -> Problem:
        """The solver's problem with ``model`` (None: its own), which may differ from the problem's only in the
        mass and the steady wind, and only if the solver was built with ``mass_and_wind``; anything else needs
        its own solver (ValueError)."""
        if model is None or model == self.problem.model:
            return self.problem
        if not isinstance(model, ModelParams):
            raise TypeError(f"model = {model!r}: expected an autorot.model.ModelParams")
        if not self.mass_and_wind:
            raise ValueError("this solver was built for its problem's mass and wind: build it with "
                             "mass_and_wind=True to solve for another model's")  # fmt: skip
        mine, other = self.problem.model.vector, model.vector
        for i in Param:
            if i not in ENVIRONMENT and mine[i] != other[i]:
                raise ValueError(f"model differs from the solver's in {i.name.lower()} ({other[i]:.6g} against "
                                 f"{mine[i]:.6g}): only the mass and the wind vary per solve; build a DirectSolver "
                                 "for this model")  # fmt: skip
        return dataclasses.replace(self.problem, model=model)

    def _parameters(self, x0: np.ndarray, problem: Problem) -> np.ndarray:
        """The NLP parameter: the normalised initial state (then, with ``mass_and_wind``, the model's mass and
        steady wind)."""
        env = environment_values(problem.model) if self.mass_and_wind else []
        return np.concatenate([np.asarray(x0, dtype=float) * state_scale(problem.model), env])

    def constraint_values(self, w: np.ndarray, x0: np.ndarray, *, model: ModelParams | None = None) -> np.ndarray:
        """The NLP's constraint vector g(w; x0) (for tests: the defects of a model-integrated guess are 0)."""
        return np.asarray(self._constraints(w, self._parameters(x0, self.problem_for(model)))).ravel()

    def objective_value(self, w: np.ndarray, x0: np.ndarray, *, model: ModelParams | None = None) -> float:
        """The NLP's objective (the discounted stage-cost integral, unscaled) at a decision vector."""
        return float(self._objective(w, self._parameters(x0, self.problem_for(model))))

    def decision_vector(self, guess: Guess, *, clip: bool = True, model: ModelParams | None = None) -> np.ndarray:
        """A guess packed into the NLP's normalised decision vector (with its stage states and algebraic
        variables, solved on ``model``, default the problem's); ``clip=False`` packs it without moving it into
        the bounds."""
        return decision_vector(guess, self.problem_for(model).model, self.layout, self.limits, clip=clip)

    def _guesses(self, x0: np.ndarray, warm_start: Trajectory | None, model: ModelParams) -> list[Guess]:
        n = self.options.intervals
        out: list[Guess] = []
        if warm_start is not None:
            out.append(trajectory_guess(warm_start, x0, n))
        out += [cold_guess(x0, model, n, v, self.limits) for v in COLD_VARIANTS]
        return out[: self.options.max_guesses]

    def _run(self, w0: np.ndarray, x0: np.ndarray, problem: Problem) -> tuple[np.ndarray, float, dict]:
        """One solver run from ``w0``: (solution, scaled objective, stats); a solver exception is a failed run."""
        b = self._bounds
        try:
            with quiet_fds():
                sol = self._solver(x0=w0, p=self._parameters(x0, problem), lbx=b["lbx"], ubx=b["ubx"],
                                   lbg=b["lbg"], ubg=b["ubg"])  # fmt: skip
        except RuntimeError as exc:  # e.g. OSQP: "new KKT matrix is not quasidefinite"
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            return w0, math.nan, {"success": False, "return_status": f"error: {first[:200]}", "iter_count": 0}
        return np.asarray(sol["x"]).ravel(), float(sol["f"]), self._solver.stats()

    def _infeasibility(self, w: np.ndarray, x0: np.ndarray, problem: Problem) -> float:
        g = self.constraint_values(w, x0, model=problem.model)
        b = self._bounds
        return float(max(np.max(np.maximum(b["lbg"] - g, 0.0)), np.max(np.maximum(g - b["ubg"], 0.0))))

    def unpack(self, w: np.ndarray, x0: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(T s, states (N + 1, 6) SI, held controls (N, 2) rad) from a decision vector."""
        t_scaled, xn, un, _, _ = self.layout.split(w)
        x = np.vstack([x0, xn / state_scale(self.problem.model)])
        return t_scaled * TIME_SCALE, x, un / control_scale(self.problem.model)

    def solve(self, x0: object, *, warm_start: Trajectory | None = None, model: ModelParams | None = None
              ) -> DirectResult:  # fmt: skip
        """Plan a landing from ``x0`` (z m, v_x m/s, v_z m/s, theta rad, q rad/s, Omega rad/s; ground-relative).

        Tries the warm start (if given) and then the cold guesses, at most ``options.max_guesses`` in all,
        until an attempt converges and its certificate is safe. ``model``: the problem's model with another
        mass or steady wind (:meth:`problem_for`); the solution is certified on it, the touchdown limits judged
        on the ground-relative state.
        """
        x0 = self.check_initial_state(x0)
        if warm_start is not None and not isinstance(warm_start, Trajectory):
            raise TypeError(f"warm_start = {warm_start!r}: expected an autorot.planning.Trajectory")
        problem = self.problem_for(model)
        t_solve = time.perf_counter()
        t_cert = 0.0
        attempts: list[_Attempt] = []
        accepted: _Attempt | None = None
        for guess in self._guesses(x0, warm_start, problem.model):
            w0 = decision_vector(guess, problem.model, self.layout, self.limits)
            w, obj, stats = self._run(w0, x0, problem)
            converged = bool(stats.get("success", False))
            tc = time.perf_counter()
            cert = certify(x0, *self._controls(w, x0), problem, self.options) if converged else None
            t_cert += time.perf_counter() - tc
            att = _Attempt(label=guess.label, converged=converged, solver_status=str(stats.get("return_status", "")),
                           iterations=int(stats.get("iter_count", 0)), w=w, objective=obj / COST_SCALE,
                           infeasibility=self._infeasibility(w, x0, problem), certificate=cert)  # fmt: skip
            attempts.append(att)
            if converged and cert is not None and cert.landed_safely:
                accepted = att
                break
        solve_time = time.perf_counter() - t_solve - t_cert
        if accepted is not None:
            status = DirectStatus.SOLVED
        else:
            converged = [a for a in attempts if a.converged]
            if converged:
                status, accepted = DirectStatus.UNSAFE, min(converged, key=lambda a: a.objective)
            else:
                status, accepted = DirectStatus.NOT_CONVERGED, min(attempts, key=lambda a: a.infeasibility)
        cert = accepted.certificate
        if cert is None:  # not converged: still say what its controls would do
            tc = time.perf_counter()
            cert = certify(x0, *self._controls(accepted.w, x0), problem, self.options)
            t_cert += time.perf_counter() - tc
        return self._result(x0, accepted, attempts, status, cert, solve_time, t_cert)

    def _controls(self, w: np.ndarray, x0: np.ndarray) -> tuple[float, np.ndarray]:
        t_final, _, u = self.unpack(w, x0)
        return t_final, u

    def _result(self, x0: np.ndarray, att: _Attempt, attempts: list[_Attempt], status: DirectStatus,
                cert: Certificate, solve_time: float, cert_time: float) -> DirectResult:  # fmt: skip
        t_final, x, u = self.unpack(att.w, x0)
        t = np.linspace(0.0, t_final, self.options.intervals + 1)
        traj = Trajectory(t=t, x=x, u=u, termination=Termination.TOUCHDOWN,
                          message=f"direct solution ({self.solver_label}, {att.solver_status}): touchdown at "
                                  f"t = {t_final:.3f} s", reference=smooth_reference(t, x),
                          height=self.problem.model.options.touchdown)  # fmt: skip
        om0 = self.problem.model.vehicle.rotor_speed_nominal
        t_td = float(cert.trajectory.t[-1])
        return DirectResult(
            solver=self.solver_label, status=status, solver_status=att.solver_status,
            setup_time_s=self.setup_time_s, solve_time_s=solve_time, certify_time_s=cert_time,
            iterations=sum(a.iterations for a in attempts), guesses_needed=len(attempts), guess_label=att.label,
            cost=cert.cost, objective=att.objective, landed_safely=cert.landed_safely,
            touchdown=_touchdown_dict(cert.touchdown, t_td, om0), min_rotor_pct=100.0 * cert.min_rotor_speed,
            trajectory=traj, certificate=cert, initial_state=x0,
        )  # fmt: skip


def solve_direct(x0: object, *, problem: Problem | None = None, options: DirectOptions | None = None,
                 warm_start: Trajectory | None = None) -> DirectResult:  # fmt: skip
    """Build a :class:`DirectSolver` and plan one landing from ``x0`` (SI state; see :meth:`DirectSolver.solve`)
    on ``problem``, whose model may carry any mass and steady wind.

    The result's ``setup_time_s`` is this call's build time; to plan many landings build one solver and reuse it.
    """
    return DirectSolver(problem, options).solve(x0, warm_start=warm_start)

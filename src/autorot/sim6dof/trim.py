"""Power-on level-flight trim of the 6-DOF model (the start of every run).

Unknowns ``y = (theta_0, theta_1c, theta_1s, theta_TR, phi, theta)`` (rad); equations: the six body
accelerations the free aircraft would have with its rotor governed at Omega_0, averaged over one rotor
revolution, vanish. Each evaluation integrates the model with the fuselage held at the trial attitude
and velocity ("wind tunnel", :attr:`~autorot.sim6dof.state.Mode.BODY_FIXED`) until the blades and the
inflow are periodic, then averages the free-body accelerations over a whole revolution (the blade
loads are periodic, so their N_b/rev content averages out exactly on the uniform step grid). The
system is solved by Newton's method with a finite-difference Jacobian, Broyden updates in between and
a step-length limit; the rotor states are carried from one evaluation to the next, so later
evaluations start almost periodic.

The isolated lag mode (0.24/rev, ~25 % damped) needs ~20 revolutions to settle. The iterations are
therefore done in two phases: first with the lag damper ``lag_damping_factor`` times stiffer (fast
settling, a nearly identical periodic solution), then -- from that solution, so that little is left
to settle -- with the nominal damper and ``final_revs`` settling revolutions per evaluation, until the
tolerance is met on the nominal model. The residual reported is the nominal model's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from .dynamics import integrate
from .helicopter import HelicopterModel, Param
from .rigid_body import quat_from_euler, quat_to_dcm
from .simulator import lowest_wheel_height
from .state import Control, Mode, Output, State

__all__ = ["TrimConfig", "TrimStatus", "TrimResult", "trim_level_flight", "level_flight_state"]

_RES_NAMES = ("p_dot", "q_dot", "r_dot", "u_dot", "v_dot", "w_dot")


class TrimStatus(Enum):
    """Outcome of :func:`trim_level_flight`; the value says what to do."""

    CONVERGED = "converged"
    MAX_ITERATIONS = "not converged: increase TrimConfig.max_iter or start from a nearer initial guess"
    DIVERGED = "residual not finite: the trial state left the flight envelope; check speed and vehicle"


@dataclass(frozen=True, kw_only=True)
class TrimConfig:
    """Settings of :func:`trim_level_flight`.

    Parameters
    ----------
    azimuth_step_deg : float
        Rotor azimuth per time step, deg (<= 5, spec B integration); the step is
        ``azimuth_step / Omega_0`` and divides a revolution exactly.
    initial_revs, settle_revs, average_revs : int
        Revolutions flown before the first evaluation, before each later one, and averaged over.
    final_revs : int
        Settling revolutions per evaluation in the final phase, flown with the nominal lag damper
        (0: skip that phase and keep the stiff-damper solution).
    lag_damping_factor : float
        Lag-damper multiplier during settling (see the module docstring).
    tol : float
        Convergence on the largest averaged acceleration, m/s^2 (angular accelerations are
        multiplied by the rotor radius to compare them in the same unit).
    max_iter : int
        Newton/Broyden iterations.
    fd_step : float
        Finite-difference step of the Jacobian, rad.
    max_step : float
        Largest change of any unknown per iteration, rad.
    """

    azimuth_step_deg: float = 5.0
    initial_revs: int = 8
    settle_revs: int = 3
    average_revs: int = 1
    final_revs: int = 6
    lag_damping_factor: float = 5.0
    tol: float = 2e-3
    max_iter: int = 25
    fd_step: float = 2e-3
    max_step: float = math.radians(3.0)

    def __post_init__(self) -> None:
        if not 0.0 < self.azimuth_step_deg <= 5.0:
            raise ValueError(f"azimuth_step_deg = {self.azimuth_step_deg}: must be in (0, 5] (spec B)")
        if min(self.initial_revs, self.settle_revs, self.average_revs) < 1 or self.final_revs < 0:
            raise ValueError("revolution counts must be positive (final_revs >= 0)")
        if self.lag_damping_factor < 1.0 or self.tol <= 0 or self.max_iter < 1 or self.fd_step <= 0:
            raise ValueError("lag_damping_factor >= 1, tol > 0, max_iter >= 1, fd_step > 0 required")


@dataclass(frozen=True, kw_only=True)
class TrimResult:
    """Trimmed power-on level flight.

    Attributes
    ----------
    speed : float
        Flight speed, m/s.
    controls : numpy.ndarray, shape (4,)
        Collective, lateral cyclic, longitudinal cyclic, pedal, rad (:class:`~autorot.sim6dof.state.Control`).
    phi, theta : float
        Roll and pitch attitude, rad.
    state : numpy.ndarray
        Periodic state at the start of a revolution (blade 1 over the tail); z = 0 (the caller places it) when
        trimmed out of ground effect, else at ``height_m``.
    dt : float
        Time step the state is periodic for, s.
    residual : numpy.ndarray, shape (6,)
        Averaged free accelerations (p, q, r dot in rad/s^2; u, v, w dot in m/s^2).
    outputs : numpy.ndarray
        Revolution-averaged :class:`~autorot.sim6dof.state.Output` values.
    iterations, evaluations : int
    status : TrimStatus
    height_m : float or None
        Height of the lowest wheel the trim was computed at, m; ``None``: out of ground effect.
    """

    speed: float
    controls: np.ndarray
    phi: float
    theta: float
    state: np.ndarray
    dt: float
    residual: np.ndarray
    outputs: np.ndarray
    iterations: int
    evaluations: int
    status: TrimStatus
    history: tuple[float, ...] = field(default=())
    height_m: float | None = None

    @property
    def converged(self) -> bool:
        """True when the status is :attr:`TrimStatus.CONVERGED`."""
        return self.status is TrimStatus.CONVERGED

    @property
    def power(self) -> float:
        """Total shaft power to hold Omega_0 (main + tail rotor), W."""
        return float(self.outputs[Output.DRIVE_POWER])

    @property
    def main_rotor_power(self) -> float:
        """Main-rotor aerodynamic power, W."""
        return float(self.outputs[Output.ROTOR_POWER])

    @property
    def tail_rotor_power(self) -> float:
        """Tail-rotor power, W."""
        return float(self.outputs[Output.TR_POWER])

    def summary(self) -> dict:
        """Edge-unit summary (deg, kW, %), keys in the style of the ``autorot trim`` contract."""
        c = np.degrees(self.controls)
        return {
            "mode": "level",
            "speed_mps": self.speed,
            "vz_mps": 0.0,
            "phi_deg": math.degrees(self.phi),
            "theta_deg": math.degrees(self.theta),
            "collective_deg": float(c[Control.COLLECTIVE]),
            "lateral_cyclic_deg": float(c[Control.LATERAL_CYCLIC]),
            "cyclic_deg": float(c[Control.LONGITUDINAL_CYCLIC]),
            "pedal_deg": float(c[Control.PEDAL]),
            "power_kw": self.power / 1e3,
            "main_rotor_power_kw": self.main_rotor_power / 1e3,
            "tail_rotor_power_kw": self.tail_rotor_power / 1e3,
            "rotor_pct": 100.0,
            "status": self.status.value,
        }


def level_flight_state(
    model: HelicopterModel, speed: float, phi: float, theta: float, rotor: np.ndarray | None = None
) -> np.ndarray:
    """State of straight level flight at ``speed`` (m/s, earth x) with attitude (phi, theta), yaw 0.

    ``rotor`` supplies the rotor states (index >= PSI) from an earlier solution; otherwise blades at
    3 deg coning, 1 deg lag, and the inflow at its hover momentum value.
    """
    v = model.vehicle
    x = np.zeros(model.layout.size)
    q = quat_from_euler(phi, theta, 0.0)
    x[State.Q0 : State.Q3 + 1] = q
    c = quat_to_dcm(q)
    x[State.U : State.W + 1] = c.T @ np.array([speed, 0.0, 0.0])
    if rotor is not None:
        x[State.PSI :] = rotor[State.PSI :]
        x[State.PSI] = math.remainder(rotor[State.PSI], 2.0 * math.pi) % (2.0 * math.pi)
    else:
        x[State.OMEGA] = v.rotor_speed_nominal
        x[State.INFLOW_0] = math.sqrt(v.weight / (2.0 * v.air_density * v.disc_area)) * v.induced_power_factor
        x[State.INFLOW_TR] = 5.0
        x[model.layout.beta] = math.radians(3.0)
        x[model.layout.zeta] = math.radians(1.0)
    x[State.OMEGA] = v.rotor_speed_nominal
    return x


def _initial_guess(model: HelicopterModel, speed: float) -> np.ndarray:
    v = model.vehicle
    d_over_w = 0.5 * v.air_density * speed**2 * v.flat_plate_area / v.weight
    mu = speed / v.tip_speed_nominal
    th0 = math.radians(8.0)
    return np.array([th0, 0.0, -(d_over_w + 8.0 / 3.0 * mu * th0), math.radians(10.0), math.radians(-2.0), -d_over_w])


def trim_level_flight(
    model: HelicopterModel,
    speed: float,
    config: TrimConfig | None = None,
    guess: np.ndarray | None = None,
    *,
    height_m: float | None = None,
) -> TrimResult:
    """Trim power-on straight and level flight at ``speed`` (m/s) with the rotor at Omega_0.

    Parameters
    ----------
    model : HelicopterModel
    speed : float
        True air speed, m/s (0 = hover; the S-58 model is meant for 0..~60 m/s).
    config : TrimConfig, optional
    guess : numpy.ndarray, shape (6,), optional
        Starting ``(theta_0, theta_1c, theta_1s, theta_TR, phi, theta)``, rad.
    height_m : float, optional
        Height of the lowest wheel above the ground, m (> 0), for a trim in ground effect (the model's
        ``ground_effect`` option). ``None`` (default): out of ground effect, the trim of the entries of
        every run (tens of metres up or more, where ``f_G`` differs from 1 by < 0.3 %).

    Returns
    -------
    TrimResult
        Check :attr:`TrimResult.status`; a non-converged result still carries the best point.
    """
    cfg = config or TrimConfig()
    if not math.isfinite(speed) or speed < 0.0:
        raise ValueError(f"speed = {speed}: must be finite and >= 0 m/s")
    om0 = model.vehicle.rotor_speed_nominal
    spr = math.ceil(360.0 / cfg.azimuth_step_deg - 1e-9)
    dt = 2.0 * math.pi / (om0 * spr)
    if height_m is not None and not (isinstance(height_m, int | float) and math.isfinite(height_m) and height_m > 0.0):
        raise ValueError(
            f"height_m = {height_m!r}: must be a positive number of metres (or None: out of ground effect)"
        )
    args = model.args()
    if height_m is None:  # out of ground effect: the factor held at 1 wherever the trial state sits
        p_oge = args[0].copy()
        p_oge[Param.GROUND_EFFECT] = 0.0
        args = (p_oge,) + args[1:]
    p_settle = args[0].copy()
    p_settle[Param.LAG_C] *= cfg.lag_damping_factor
    args_settle = (p_settle,) + args[1:]
    mode = int(Mode.BODY_FIXED)
    scale = np.array([model.vehicle.rotor_radius] * 3 + [1.0] * 3)
    evals = 0

    def evaluate(y, rotor, settle_revs, settle_args=args_settle):
        nonlocal evals
        evals += 1
        x = level_flight_state(model, speed, y[4], y[5], rotor)
        if height_m is not None:
            x[State.Z] = lowest_wheel_height(x, model.gear) - height_m
        u = np.ascontiguousarray(y[:4])
        x, _ = integrate(x, u, dt, settle_revs * spr, mode, settle_args)
        x_end, avg = integrate(x, u, dt, cfg.average_revs * spr, mode, settle_args)
        res = avg[Output.FREE_PDOT : Output.FREE_WDOT + 1] * scale
        return res, x, x_end, avg

    y = np.array(guess if guess is not None else _initial_guess(model, speed), dtype=np.float64)
    res, x_start, rotor, avg = evaluate(y, None, cfg.initial_revs)
    history = [float(np.max(np.abs(res)))]
    jac = None
    status = TrimStatus.MAX_ITERATIONS
    it = 0
    # phase 0: stiff lag damper (fast settling); phase 1: the nominal model, longer settling
    phase = 0
    settle_args, settle_revs = args_settle, cfg.settle_revs
    while it < cfg.max_iter:
        if not np.all(np.isfinite(res)):
            status = TrimStatus.DIVERGED
            break
        if history[-1] < (cfg.tol if phase == 1 else 3.0 * cfg.tol):
            if phase == 1 or cfg.final_revs == 0:
                status = TrimStatus.CONVERGED
                break
            phase = 1
            settle_args, settle_revs = args, cfg.final_revs
            res, x_start, rotor, avg = evaluate(y, rotor, settle_revs, settle_args)
            history.append(float(np.max(np.abs(res))))
            continue
        it += 1
        if jac is None:
            jac = np.empty((6, 6))
            for k in range(6):
                yk = y.copy()
                yk[k] += cfg.fd_step
                rk, *_ = evaluate(yk, rotor, settle_revs, settle_args)
                jac[:, k] = (rk - res) / cfg.fd_step
        try:
            step = -np.linalg.solve(jac, res)
        except np.linalg.LinAlgError:
            status = TrimStatus.DIVERGED
            break
        big = np.max(np.abs(step))
        if big > cfg.max_step:
            step *= cfg.max_step / big
        y_new = y + step
        res_new, xs_new, rotor_new, avg_new = evaluate(y_new, rotor, settle_revs, settle_args)
        n_new = float(np.max(np.abs(res_new)))
        if np.all(np.isfinite(res_new)) and n_new < 1.5 * history[-1]:
            # Broyden rank-1 update of the Jacobian
            dr = res_new - res
            jac = jac + np.outer(dr - jac @ step, step) / float(step @ step)
            if n_new > 0.7 * history[-1]:
                jac = None  # slow progress: refresh the Jacobian next iteration
            y, res, x_start, rotor, avg = y_new, res_new, xs_new, rotor_new, avg_new
            history.append(n_new)
        else:
            jac = None  # rejected step: new Jacobian at the old point
            history.append(history[-1])
    return TrimResult(
        speed=float(speed),
        controls=y[:4].copy(),
        phi=float(y[4]),
        theta=float(y[5]),
        state=x_start,
        dt=dt,
        residual=res / scale,
        outputs=avg,
        iterations=it,
        evaluations=evals,
        status=status,
        history=tuple(history),
        height_m=None if height_m is None else float(height_m),
    )

"""Named indices of the 6-DOF state, controls, outputs and packed parameters.

State vector (SI units, radians), length ``19 + 4 N_b``::

    0-2    x, y, z          earth position of the CG reference point, m (z down: z = -altitude)
    3-6    q0..q3           attitude quaternion, body -> earth (scalar first)
    7-9    u, v, w          body velocity, m/s
    10-12  p, q, r          body rates, rad/s
    13     psi              rotor azimuth of blade 1 from the tail, relative to the fuselage, rad
    14     omega            rotor speed relative to the fuselage, rad/s
    15-17  v0, vs, vc       main-rotor Pitt-Peters induced velocities, m/s
    18     v_tr             tail-rotor uniform induced velocity, m/s
    19...  beta_k (N_b), zeta_k (N_b), beta_dot_k (N_b), zeta_dot_k (N_b)   flap up / lag back, rad, rad/s

Examples
--------
>>> lay = StateLayout(n_blades=4)
>>> lay.size, lay.beta, lay.zeta_dot
(35, slice(19, 23, None), slice(31, 35, None))
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

__all__ = ["State", "Control", "Output", "Mode", "StateLayout"]


class State(IntEnum):
    """Fixed part of the state vector (blade states follow at :attr:`BLADES`)."""

    X = 0
    Y = 1
    Z = 2
    Q0 = 3
    Q1 = 4
    Q2 = 5
    Q3 = 6
    U = 7
    V = 8
    W = 9
    P = 10
    Q = 11
    R = 12
    PSI = 13
    OMEGA = 14
    INFLOW_0 = 15
    INFLOW_S = 16
    INFLOW_C = 17
    INFLOW_TR = 18
    BLADES = 19


class Control(IntEnum):
    """Pilot controls, rad: collective at 0.75 R, cyclic (theta_1c cos psi + theta_1s sin psi), pedal."""

    COLLECTIVE = 0
    LATERAL_CYCLIC = 1  # theta_1c
    LONGITUDINAL_CYCLIC = 2  # theta_1s (< 0: forward stick, disc tilts forward)
    PEDAL = 3  # tail-rotor collective at 0.75 R_TR (> 0: thrust to starboard)


class Mode(IntEnum):
    """How the right-hand side treats the rotor drive and the fuselage."""

    ENGINE_OFF = 0  # free flight, rotor speed free: I_R Omega_dot = -Q (spec: engine failure at t = 0)
    ENGINE_ON = 1  # free flight, an ideal governor holds Omega (the drive torque is an output)
    BODY_FIXED = 2  # fuselage velocity and attitude held, Omega held ("wind tunnel"; trim)


class Output(IntEnum):
    """Diagnostic outputs of the right-hand side (SI)."""

    THRUST = 0  # main-rotor aerodynamic thrust along the shaft, N
    ROTOR_TORQUE = 1  # main-rotor aerodynamic torque absorbed, N m
    ROTOR_POWER = 2  # ROTOR_TORQUE * Omega, W
    TR_THRUST = 3  # N, +y body
    TR_TORQUE = 4  # tail-rotor shaft torque absorbed, N m
    TR_POWER = 5  # W
    DRIVE_TORQUE = 6  # governor torque on the hub in ENGINE_ON / BODY_FIXED modes, N m
    DRIVE_POWER = 7  # W (total shaft power: main + tail rotor + hub losses)
    MS = 8  # aerodynamic moment sum F_z y_S, N m (advancing side up)
    MC = 9  # aerodynamic moment sum F_z x_S, N m (aft up)
    V_EFF = 10  # lambda_0 mass-flow velocity, m/s
    CHI = 11  # wake skew, rad
    FREE_PDOT = 12  # body accelerations the free aircraft would have (governed rotor), spatial order
    FREE_QDOT = 13
    FREE_RDOT = 14
    FREE_UDOT = 15
    FREE_VDOT = 16
    FREE_WDOT = 17
    MEAN_ALPHA = 18  # lift-weighted mean blade angle of attack, rad
    GROUND_EFFECT = 19  # factor f_G on the uniform inflow the blades see (1: none), 1
    SIZE = 20


@dataclass(frozen=True, kw_only=True)
class StateLayout:
    """Slices of the blade states for ``n_blades`` blades."""

    n_blades: int

    def __post_init__(self) -> None:
        if self.n_blades < 2:
            raise ValueError(f"n_blades = {self.n_blades}: need at least 2")

    @property
    def size(self) -> int:
        """Length of the state vector."""
        return int(State.BLADES) + 4 * self.n_blades

    def _s(self, k: int) -> slice:
        b = int(State.BLADES) + k * self.n_blades
        return slice(b, b + self.n_blades)

    @property
    def beta(self) -> slice:
        """Flap angles, rad (up positive)."""
        return self._s(0)

    @property
    def zeta(self) -> slice:
        """Lag angles, rad (lag back positive)."""
        return self._s(1)

    @property
    def beta_dot(self) -> slice:
        """Flap rates, rad/s."""
        return self._s(2)

    @property
    def zeta_dot(self) -> slice:
        """Lag rates, rad/s."""
        return self._s(3)

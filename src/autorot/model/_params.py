"""Model options and the flat parameter vector shared by the numpy, numba and CasADi evaluations."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from enum import IntEnum
from functools import cached_property
from typing import Literal

import numpy as np

from ..vehicle import Vehicle, load_vehicle

__all__ = ["ModelOptions", "ModelParams", "Param", "TORQUE_OPTIONS", "TOUCHDOWN_OPTIONS", "WIND_X_MAX", "WIND_Z_MAX"]

TORQUE_OPTIONS: dict[str, int] = {"exact": 0, "paper": 1, "energy": 2}


class Param(IntEnum):
    """Indices of the flat parameter vector (SI units, radians)."""

    MASS = 0
    GRAVITY = 1
    RHO = 2
    RADIUS = 3
    SIGMA = 4
    LIFT_SLOPE = 5
    PROFILE_DRAG = 6
    TWIST = 7
    TIP_LOSS = 8
    KAPPA = 9
    LOCK = 10
    FLAT_PLATE = 11
    DISC_AREA = 12
    ROTOR_INERTIA = 13
    IYY = 14
    HUB_HEIGHT = 15  # h_R, hub above the CG
    HUB_AFT = 16  # l_R, hub aft of the CG
    Z0 = 17  # hub height above ground with the wheels on the ground
    SHAFT_TILT = 18
    HT_AREA = 19
    HT_SLOPE = 20
    HT_ARM = 21
    HINGE_OFFSET = 22
    N_BLADES = 23
    BLADE_MOMENT = 24  # S_b
    GROUND_EFFECT = 25  # 1.0 on, 0.0 off
    PITCH_DAMPING = 26  # 1.0 on, 0.0 off
    BLEND_WIDTH = 27  # vortex-ring blend half-width on the ellipse metric; 0 = hard switch
    TORQUE = 28  # TORQUE_OPTIONS code
    OMEGA0 = 29
    WIND_X = 30  # steady wind along the track, m/s, earth x (forward: a tailwind is positive)
    WIND_Z = 31  # steady vertical wind, m/s, earth z (down: a downdraft is positive)
    WHEEL_TOUCHDOWN = 32  # 1.0: the state's z is the lowest wheel's (ModelOptions.touchdown = "wheel"), 0.0 off
    GEAR_MAIN_FWD = 33  # main wheels ahead of the CG, m
    GEAR_MAIN_BELOW = 34  # main wheels below the CG, m (hub height on the ground minus hub above the CG)
    GEAR_TAIL_AFT = 35  # tail wheel aft of the CG, m
    GEAR_TAIL_BELOW = 36  # tail wheel below the CG, m
    BLADE_LOADING_MAX = 37  # C_T / sigma at most this (ModelOptions.blade_loading_max); 0.0: no limit


N_PARAMS = len(Param)
# the entries a still-air model's digest covers: the vector of a model without wind, so that adding the wind
# entries left the digest of every still-air model (and of every value file solved for one) unchanged
N_STILL_AIR = int(Param.WIND_X)
# likewise the entries of a model whose z is the reference point's (ModelOptions.touchdown = "reference"): the
# gear entries enter the digest only when the touchdown is the lowest wheel's
N_REFERENCE_POINT = int(Param.WHEEL_TOUCHDOWN)
# and the entries of a model without a blade-loading limit (ModelOptions.blade_loading_max None)
N_UNLIMITED = int(Param.BLADE_LOADING_MAX)
TOUCHDOWN_OPTIONS = ("reference", "wheel")
WIND_X_MAX = 25.0  # m/s, |wind_x| allowed (about 50 kt: beyond the entries autorotation planning is made for)
WIND_Z_MAX = 10.0  # m/s, |wind_z| allowed


@dataclass(frozen=True, kw_only=True)
class ModelOptions:
    """Modelling choices that the spec leaves open (spec model.md sec. 2-3).

    Parameters
    ----------
    torque : {"exact", "paper", "energy"}
        Rotor torque form (eq 17): ``"exact"`` hub-plane blade-element torque (default, physically
        consistent), ``"paper"`` the literal paper formula, ``"energy"`` the same with the earth descent rate.
    vrs_blend : bool
        Blend momentum theory and Johnson's vortex-ring fit across the ellipse boundary (default on) so that
        the dynamics are continuous; off gives the hard switch of eq 10.
    blend_width : float
        Half-width of the blend (a C^1 smoothstep, :func:`autorot.model.rotor.momentum_weight`) on the ellipse
        metric (2 vc + 3)^2 + vx^2 (dimensionless), in (0, 0.5]; ``vrs_blend=False`` is the hard switch.
    pitch_damping : bool
        Add the aerodynamic flap lag (16/gamma)(q/Omega)/(1 - mu^2/2) to beta_1c (not in the paper; default on).
    ground_effect : bool
        Apply the ground-effect factor f_G of eq 12.
    touchdown : {"reference", "wheel"}
        What the state's height z is the height of. ``"reference"`` (default, the paper): a point fixed to the
        airframe, the main wheels at level attitude, so pitching moves no height. ``"wheel"``: the lowest wheel
        of the vehicle's gear (main wheels ahead of the CG, tail wheel far aft), so that z = 0 is the instant
        the 6-DOF model touches down; z' = v_z + D'(theta) q with D(theta) the lowest wheel's depth below the CG
        minus the main wheels' at level attitude (:func:`autorot.model.longitudinal.wheel_offset`). A
        tail-wheel aircraft pitched up 20 deg in the flare has its tail wheel ~3 m below the reference point.
    blade_loading_max : float or None
        The blade-element thrust coefficient held to ``C_T / sigma <= blade_loading_max``, a stall limit (not
        in the paper; None, the default: eq 13 is linear in the collective whatever its value). The 6-DOF
        blade-element rotor (NACA 0012 sections) stalls: its steady thrust at v_x 4.5, v_z 6.7 m/s peaks near
        14 deg of collective at 2.28, 1.82, 1.38 and 1.10 g at 100, 90, 80 and 70 % rotor speed
        (:mod:`autorot.tracking.tracker`, "Known limit"), where eq 13 gives C_T / sigma 0.13 at 13 deg and
        keeps rising. Only the thrust is limited (torque, H-force and flapping keep eq 13's inflow); the thrust
        balance keeps a single root (its blade-element side stays non-increasing in the induced velocity).
    """

    torque: Literal["exact", "paper", "energy"] = "exact"
    vrs_blend: bool = True
    blend_width: float = 0.05
    pitch_damping: bool = True
    ground_effect: bool = True
    touchdown: Literal["reference", "wheel"] = "reference"
    blade_loading_max: float | None = None

    def __post_init__(self) -> None:
        c = self.blade_loading_max
        if c is not None and (isinstance(c, bool) or not isinstance(c, int | float) or not (math.isfinite(c)
                                                                                           and 0.05 <= c <= 0.5)):
            raise ValueError(f"blade_loading_max = {c!r}: must be None (no limit) or a C_T/sigma in [0.05, 0.5]")
        if self.touchdown not in TOUCHDOWN_OPTIONS:
            raise ValueError(f"touchdown = {self.touchdown!r}: expected one of {list(TOUCHDOWN_OPTIONS)}")
        if self.torque not in TORQUE_OPTIONS:
            raise ValueError(f"torque = {self.torque!r}: expected one of {sorted(TORQUE_OPTIONS)}")
        if not (math.isfinite(self.blend_width) and 0.0 < self.blend_width <= 0.5):
            raise ValueError(f"blend_width = {self.blend_width}: must be in (0, 0.5]")


def _wind(name: str, value: object, limit: float, meaning: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not (math.isfinite(value) and -limit <= value <= limit)
    ):
        raise ValueError(f"{name} = {value!r} m/s: must be a number in [{-limit:g}, {limit:g}] m/s ({meaning})")
    return float(value) + 0.0  # -0.0 becomes 0.0: one still-air vector, one digest


@dataclass(frozen=True, kw_only=True)
class ModelParams:
    """A vehicle, the model options and the steady wind: everything the 3-DOF right-hand side needs.

    The state stays ground-relative (the touchdown limits are ground-relative); the aerodynamics (rotor inflow,
    fuselage drag, tail) see the air-relative velocity ``(v_x - wind_x, v_z - wind_z)``. A steady wind is a
    Galilean change of frame, so it changes no acceleration law, only what the aerodynamics are evaluated at.

    Parameters
    ----------
    vehicle : Vehicle
        The aircraft (its ``mass`` is the gross mass the equations use).
    options : ModelOptions
    wind_x : float
        Steady horizontal wind along the track, m/s, in the state's x axis: positive from behind (a tailwind),
        negative a headwind; within +-25 m/s.
    wind_z : float
        Steady vertical wind, m/s, in the state's z axis (down positive: a downdraft), within +-10 m/s. A real
        vertical wind vanishes at the ground; this one does not, so keep it for studies away from it.

    Examples
    --------
    >>> ModelParams().digest == ModelParams(wind_x=0.0).digest != ModelParams(wind_x=-3.0).digest
    True
    >>> ModelParams(wind_x=40.0)
    Traceback (most recent call last):
    ...
    ValueError: wind_x = 40.0 m/s: must be a number in [-25, 25] m/s (along the track, tailwind positive)
    """

    vehicle: Vehicle = field(default_factory=load_vehicle)
    options: ModelOptions = field(default_factory=ModelOptions)
    wind_x: float = 0.0
    wind_z: float = 0.0

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "wind_x", _wind("wind_x", self.wind_x, WIND_X_MAX, "along the track, tailwind positive"))
        put(self, "wind_z", _wind("wind_z", self.wind_z, WIND_Z_MAX, "vertical, downdraft positive"))

    @property
    def still_air(self) -> bool:
        """No wind: the model of the paper (and of every value function solved before the wind entries)."""
        return self.wind_x == 0.0 and self.wind_z == 0.0

    @cached_property
    def vector(self) -> np.ndarray:
        """The flat float64 parameter vector indexed by :class:`Param` (read-only)."""
        v, o = self.vehicle, self.options
        p = np.empty(N_PARAMS)
        p[Param.MASS] = v.mass
        p[Param.GRAVITY] = v.gravity
        p[Param.RHO] = v.air_density
        p[Param.RADIUS] = v.rotor_radius
        p[Param.SIGMA] = v.solidity
        p[Param.LIFT_SLOPE] = v.lift_slope
        p[Param.PROFILE_DRAG] = v.profile_drag
        p[Param.TWIST] = v.blade_twist
        p[Param.TIP_LOSS] = v.tip_loss
        p[Param.KAPPA] = v.induced_power_factor
        p[Param.LOCK] = v.lock_number
        p[Param.FLAT_PLATE] = v.flat_plate_area
        p[Param.DISC_AREA] = v.disc_area
        p[Param.ROTOR_INERTIA] = v.rotor_inertia
        p[Param.IYY] = v.inertia_yy
        p[Param.HUB_HEIGHT] = v.hub_height_above_cg
        p[Param.HUB_AFT] = v.hub_aft_of_cg
        p[Param.Z0] = v.hub_height_on_ground
        p[Param.SHAFT_TILT] = v.shaft_tilt
        p[Param.HT_AREA] = v.htail_area
        p[Param.HT_SLOPE] = v.htail_lift_slope
        p[Param.HT_ARM] = v.htail_arm
        p[Param.HINGE_OFFSET] = v.hinge_offset
        p[Param.N_BLADES] = v.n_blades
        p[Param.BLADE_MOMENT] = v.blade_first_moment
        p[Param.GROUND_EFFECT] = 1.0 if o.ground_effect else 0.0
        p[Param.PITCH_DAMPING] = 1.0 if o.pitch_damping else 0.0
        p[Param.BLEND_WIDTH] = o.blend_width if o.vrs_blend else 0.0
        p[Param.TORQUE] = TORQUE_OPTIONS[o.torque]
        p[Param.OMEGA0] = v.rotor_speed_nominal
        p[Param.WIND_X] = self.wind_x
        p[Param.WIND_Z] = self.wind_z
        p[Param.WHEEL_TOUCHDOWN] = 1.0 if o.touchdown == "wheel" else 0.0
        p[Param.GEAR_MAIN_FWD] = v.gear_main_fwd_of_cg
        p[Param.GEAR_MAIN_BELOW] = v.gear_main_below_cg
        p[Param.GEAR_TAIL_AFT] = v.gear_tail_aft_of_cg
        p[Param.GEAR_TAIL_BELOW] = v.gear_tail_below_cg
        p[Param.BLADE_LOADING_MAX] = 0.0 if o.blade_loading_max is None else float(o.blade_loading_max)
        p.setflags(write=False)
        return p

    @cached_property
    def digest(self) -> str:
        """A stable sha256 of the parameter vector (goes into files that depend on the model).

        In still air the wind entries are left out, with the reference-point touchdown the gear entries, and
        without a blade-loading limit its entry, so the digest is that of the vector before they existed.
        """
        if self.options.blade_loading_max is not None:
            p = self.vector
        elif self.options.touchdown == "wheel":
            p = self.vector[:N_UNLIMITED]
        else:
            p = self.vector[:N_STILL_AIR] if self.still_air else self.vector[:N_REFERENCE_POINT]
        return hashlib.sha256(np.ascontiguousarray(p).tobytes()).hexdigest()

    def __hash__(self) -> int:
        return hash(self.digest)

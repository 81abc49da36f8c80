"""Assembly of the 6-DOF S-58 model from the vehicle file: the kinematic tree and packed parameters.

Bodies of the tree (:mod:`autorot.sim6dof.multibody`):

* 0 -- fuselage (floating base), origin at the aircraft CG with the blades unconed. Its mass is
  ``m - N_b m_b`` with its centre of mass shifted so that fuselage + blades balance at the origin;
  its inertia is the "fuselage inertia" of the paper's Table 1 (I_xx, I_yy, I_zz), no products.
* 1 -- hub, turning about the shaft axis (joint angle psi), inertia ``hub_drive_inertia`` about the
  shaft (hub, gearbox and tail drive referred to rotor speed) and half of it about the other axes.
* 2 + 2k -- massless flap link of blade k (flap hinge about -y, flap up positive).
* 3 + 2k -- blade k (lag hinge about -z, lag back positive), a rigid rod along the span with mass m_b,
  first moment S_b and flap inertia ``I_beta = I_R/N_b - 2 e S_b - e^2 m_b`` about the hinge, so that
  the blade's inertia about the shaft is I_R/N_b exactly as in the 3-DOF model's Lock number.

Every aircraft number comes from the :class:`~autorot.vehicle.Vehicle`; the configuration holds only
modelling choices (element counts, switches for the component tests, numerical floors).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ..vehicle import Vehicle
from .airfoil import AirfoilTable, CompressibilityModel, load_naca0012
from .airframe import gear_points
from .blades import element_layout
from .multibody import rotation_about, spatial_inertia
from .state import StateLayout

__all__ = ["ModelConfig", "HelicopterModel", "Param"]


class Param(IntEnum):
    """Indices of the packed parameter vector of the compiled right-hand side."""

    RHO = 0
    G = 1
    A_SOUND = 2
    R = 3
    E = 4
    CHORD = 5
    TWIST = 6
    NB = 7
    KAPPA = 8
    VRS = 9
    V_FLOOR = 10
    LAG_C = 11
    TR_R = 12
    TR_CHORD = 13
    TR_NB = 14
    TR_TWIST = 15
    TIP_LOSS = 16
    TR_X = 17
    TR_Y = 18
    TR_Z = 19
    TR_GEAR = 20
    F_AREA = 21
    S_LIFT = 22
    S_SIDE = 23
    HT_AREA = 24
    HT_SLOPE = 25
    HT_X = 26
    HT_Y = 27
    HT_Z = 28
    VT_AREA = 29
    VT_SLOPE = 30
    VT_X = 31
    VT_Y = 32
    VT_Z = 33
    TAIL_CD0 = 34
    AERO = 35
    GRAVITY = 36
    WIND_N = 37  #: steady (or per-step held) wind, earth axes north, east, down, m/s (0 in the model)
    WIND_E = 38
    WIND_D = 39
    GROUND_EFFECT = 40  #: 1.0: Cheeseman-Bennett ground effect on the uniform inflow; 0.0: none (the paper's)
    HUB_Z0 = 41  #: hub height above ground with the wheels on the ground, m (lower guard of the ground effect)
    SIZE = 42


@dataclass(frozen=True, kw_only=True)
class ModelConfig:
    """Modelling choices of the 6-DOF simulator (no aircraft numbers here).

    Parameters
    ----------
    n_elements : int
        Blade elements per main-rotor blade (>= 10, spec B.2).
    tr_radial, tr_azimuth : int
        Tail-rotor blade-element stations (radial x azimuth).
    vrs_correction : bool
        Pitt-Peters mass flow from the empirical VRS inflow (spec B.4); ``False`` is pure Pitt-Peters.
    induced_factor : float or None
        kappa applied with the VRS correction; ``None`` takes the vehicle's ``induced_power_factor``.
    tip_loss : bool
        No lift outboard of ``B R`` (vehicle ``tip_loss``).
    compressibility : bool
        Mach correction of the airfoil table.
    aerodynamics, gravity, lag_damper : bool
        Switches for the component tests (all on for flight).
    mass_flow_floor : float
        Lower bound of the inflow mass-flow velocities, m/s (numerical guard at zero flow).
    ground_effect : bool
        Cheeseman-Bennett ground effect on the uniform inflow component (default on, as in the 3-DOF
        planning model, model.md eq 12; :mod:`autorot.sim6dof.inflow`). ``False`` is the paper's 6-DOF
        model, which has none.
    """

    n_elements: int = 12
    tr_radial: int = 6
    tr_azimuth: int = 8
    vrs_correction: bool = True
    induced_factor: float | None = None
    tip_loss: bool = True
    compressibility: bool = True
    aerodynamics: bool = True
    gravity: bool = True
    lag_damper: bool = True
    mass_flow_floor: float = 0.5
    ground_effect: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.ground_effect, bool):
            raise ValueError(f"ground_effect = {self.ground_effect!r}: expected True or False")
        if self.n_elements < 10:
            raise ValueError(f"n_elements = {self.n_elements}: the spec asks for at least 10")
        if self.tr_radial < 2 or self.tr_azimuth < 2:
            raise ValueError("tr_radial and tr_azimuth must be at least 2")
        if self.induced_factor is not None and not 0.5 <= self.induced_factor <= 2.0:
            raise ValueError(f"induced_factor = {self.induced_factor}: expected in [0.5, 2]")
        if not self.mass_flow_floor > 0.0:
            raise ValueError("mass_flow_floor must be positive")


@dataclass(frozen=True, kw_only=True)
class HelicopterModel:
    """Packed arrays of the compiled 6-DOF model. Build with :meth:`from_vehicle`.

    Attributes
    ----------
    vehicle : Vehicle
    config : ModelConfig
    layout : StateLayout
    params : numpy.ndarray
        Packed scalars, indexed by :class:`Param`.
    gear : numpy.ndarray, shape (3, 3)
        Wheel contact points, body axes, m.
    """

    vehicle: Vehicle
    config: ModelConfig
    layout: StateLayout
    params: np.ndarray
    parent: np.ndarray
    axis: np.ndarray
    xt_e: np.ndarray
    xt_r: np.ndarray
    inertia: np.ndarray
    ex: np.ndarray
    edx: np.ndarray
    elift: np.ndarray
    tr_r: np.ndarray
    tr_dr: np.ndarray
    tr_cos: np.ndarray
    tr_sin: np.ndarray
    airfoil: AirfoilTable
    gear: np.ndarray
    flap_inertia: float

    @classmethod
    def from_vehicle(cls, vehicle: Vehicle, config: ModelConfig | None = None) -> HelicopterModel:
        """Build the model of ``vehicle`` (SI units) with modelling choices ``config``."""
        cfg = config or ModelConfig()
        v = vehicle
        nb = v.n_blades
        lay = StateLayout(n_blades=nb)
        m_b, s_b, e, rr = v.blade_mass, v.blade_first_moment, v.hinge_offset, v.rotor_radius
        i_beta = v.rotor_inertia / nb - 2.0 * e * s_b - e * e * m_b
        x_cg = s_b / m_b
        if not (0.0 < x_cg < rr - e) or i_beta <= m_b * x_cg**2:
            raise ValueError(
                f"vehicle {v.name!r}: blade mass data inconsistent (S_b/m_b = {x_cg:.3f} m, "
                f"I_beta = {i_beta:.1f} kg m^2 must exceed m_b x_cg^2 = {m_b * x_cg**2:.1f})"
            )
        if v.blade_root_cutout <= e or v.blade_root_cutout >= v.tip_loss * rr:
            raise ValueError(f"vehicle {v.name!r}: blade_root_cutout must lie between e and B R")
        if cfg.ground_effect and not v.hub_height_on_ground > 0.25 * rr:
            raise ValueError(
                f"vehicle {v.name!r}: hub_height_on_ground = {v.hub_height_on_ground} m must exceed R/4 = "
                f"{0.25 * rr:.3f} m for the ground effect (or use ModelConfig(ground_effect=False))"
            )
        if v.tail_rotor_root_cutout >= v.tail_rotor_radius:
            raise ValueError(f"vehicle {v.name!r}: tail_rotor_root_cutout must be below the radius")
        nbod = 2 + 2 * nb
        parent = np.zeros(nbod, dtype=np.int64)
        axis = np.zeros((nbod, 3))
        xt_e = np.tile(np.eye(3), (nbod, 1, 1))
        xt_r = np.zeros((nbod, 3))
        inertia = np.zeros((nbod, 6, 6))
        parent[0] = -1
        r_hub = np.array([-v.hub_aft_of_cg, 0.0, -v.hub_height_above_cg])
        tau = v.shaft_tilt
        # shaft frame S: x aft, y starboard, z up the (forward-tilted) shaft; rows = S axes in body axes
        xt_e[1] = np.array(
            [[-math.cos(tau), 0.0, -math.sin(tau)], [0.0, 1.0, 0.0], [math.sin(tau), 0.0, -math.cos(tau)]]
        )
        xt_r[1] = r_hub
        axis[1] = (0.0, 0.0, 1.0)
        parent[1] = 0
        j_hub = v.hub_drive_inertia
        inertia[1] = spatial_inertia(0.0, np.zeros(3), np.diag([0.5 * j_hub, 0.5 * j_hub, j_hub]))
        chord = v.blade_chord
        i_chord = m_b * chord**2 / 12.0
        i_rod = i_beta - m_b * x_cg**2
        blade_inertia = spatial_inertia(m_b, np.array([x_cg, 0.0, 0.0]), np.diag([i_chord, i_rod, i_rod + i_chord]))
        for k in range(nb):
            f, b = 2 + 2 * k, 3 + 2 * k
            ang = 2.0 * math.pi * k / nb
            parent[f] = 1
            xt_e[f] = rotation_about(np.array([0.0, 0.0, 1.0]), ang).T
            xt_r[f] = (e * math.cos(ang), e * math.sin(ang), 0.0)
            axis[f] = (0.0, -1.0, 0.0)
            parent[b] = f
            axis[b] = (0.0, 0.0, -1.0)
            inertia[b] = blade_inertia
        m_f = v.mass - nb * m_b
        c_f = -(nb * m_b / m_f) * r_hub
        inertia[0] = spatial_inertia(m_f, c_f, np.diag([v.inertia_xx, v.inertia_yy, v.inertia_zz]))

        b_tip = v.tip_loss if cfg.tip_loss else 1.0
        ex, edx, elift = element_layout(rr, e, v.blade_root_cutout, b_tip, cfg.n_elements)
        rt = v.tail_rotor_radius
        rb = np.linspace(v.tail_rotor_root_cutout, rt, cfg.tr_radial + 1)
        tr_r = 0.5 * (rb[1:] + rb[:-1])
        tr_dr = np.diff(rb)
        psi = 2.0 * math.pi * (np.arange(cfg.tr_azimuth) + 0.5) / cfg.tr_azimuth
        foil = load_naca0012(CompressibilityModel(enabled=cfg.compressibility))

        p = np.zeros(int(Param.SIZE))
        p[Param.RHO] = v.air_density
        p[Param.G] = v.gravity if cfg.gravity else 0.0
        p[Param.A_SOUND] = v.speed_of_sound
        p[Param.R] = rr
        p[Param.E] = e
        p[Param.CHORD] = chord
        p[Param.TWIST] = v.blade_twist
        p[Param.NB] = nb
        p[Param.KAPPA] = v.induced_power_factor if cfg.induced_factor is None else cfg.induced_factor
        p[Param.VRS] = 1.0 if cfg.vrs_correction else 0.0
        p[Param.V_FLOOR] = cfg.mass_flow_floor
        p[Param.LAG_C] = v.lag_damper_coefficient if cfg.lag_damper else 0.0
        p[Param.TR_R] = rt
        p[Param.TR_NB] = v.tail_rotor_blades
        p[Param.TR_CHORD] = v.tail_rotor_solidity * math.pi * rt / v.tail_rotor_blades
        p[Param.TR_TWIST] = v.tail_rotor_twist
        p[Param.TIP_LOSS] = b_tip
        p[Param.TR_X] = r_hub[0] - v.tail_rotor_arm
        p[Param.TR_Y] = 0.0
        p[Param.TR_Z] = -v.tail_rotor_height_above_cg
        p[Param.TR_GEAR] = v.tail_rotor_speed / v.rotor_speed_nominal
        p[Param.F_AREA] = v.flat_plate_area
        p[Param.S_LIFT] = v.fuselage_lift_area_slope
        p[Param.S_SIDE] = v.fuselage_side_area_slope
        p[Param.HT_AREA] = v.htail_area
        p[Param.HT_SLOPE] = v.htail_lift_slope
        p[Param.HT_X] = -v.htail_arm
        p[Param.HT_Z] = -v.htail_height_above_cg
        p[Param.VT_AREA] = v.vtail_area
        p[Param.VT_SLOPE] = v.vtail_lift_slope
        p[Param.VT_X] = -v.vtail_arm
        p[Param.VT_Z] = -v.vtail_height_above_cg
        p[Param.TAIL_CD0] = v.tail_surface_drag
        p[Param.AERO] = 1.0 if cfg.aerodynamics else 0.0
        p[Param.GRAVITY] = 1.0 if cfg.gravity else 0.0
        p[Param.GROUND_EFFECT] = 1.0 if cfg.ground_effect else 0.0
        p[Param.HUB_Z0] = v.hub_height_on_ground
        return cls(
            vehicle=v,
            config=cfg,
            layout=lay,
            params=p,
            parent=parent,
            axis=axis,
            xt_e=xt_e,
            xt_r=xt_r,
            inertia=inertia,
            ex=ex,
            edx=edx,
            elift=elift,
            tr_r=tr_r,
            tr_dr=tr_dr,
            tr_cos=np.cos(psi),
            tr_sin=np.sin(psi),
            airfoil=foil,
            gear=gear_points(v),
            flap_inertia=i_beta,
        )

    def args(self) -> tuple:
        """The tuple of arrays the compiled functions of :mod:`autorot.sim6dof.dynamics` take."""
        f = self.airfoil
        return (
            self.params,
            self.parent,
            self.axis,
            self.xt_e,
            self.xt_r,
            self.inertia,
            self.ex,
            self.edx,
            self.elift,
            self.tr_r,
            self.tr_dr,
            self.tr_cos,
            self.tr_sin,
            f.step,
            f.cl,
            f.cd,
            f.compressibility_params,
        )

    @property
    def lock_number(self) -> float:
        """gamma = rho a c R^4 / I_beta with the vehicle's lift slope and the hinge flap inertia."""
        v = self.vehicle
        return v.air_density * v.lift_slope * v.blade_chord * v.rotor_radius**4 / self.flap_inertia

"""Vehicle parameters: a frozen dataclass and its TOML loader.

The vehicle file (``vehicles/<name>.toml``) is the only place where aircraft numbers live. Each entry is
``name = { value = ..., unit = "...", source = "..." }``; the loader converts the file's unit to SI and
radians, checks that every field is present, known, finite and (unless signed) non-negative, and returns a
:class:`Vehicle`.

Examples
--------
>>> v = load_vehicle("s58")
>>> round(v.rotor_speed_nominal * 60 / (2 * 3.141592653589793), 1)
235.0
>>> round(v.solidity, 4)
0.0622
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path

__all__ = ["Vehicle", "VehicleError", "load_vehicle", "vehicle_path"]

VEHICLE_FORMAT = "autorot-vehicle/1"

# file unit -> (SI unit, factor to SI)
_CONVERSIONS: dict[str, tuple[str, float]] = {
    "deg": ("rad", math.pi / 180.0),
    "rpm": ("rad/s", 2.0 * math.pi / 60.0),
}


class VehicleError(ValueError):
    """A vehicle file is missing, malformed, or has an invalid field."""


def _p(unit: str, doc: str, *, signed: bool = False, integer: bool = False) -> dict:
    return {"unit": unit, "doc": doc, "signed": signed, "integer": integer}


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """Rigid-rotor helicopter parameters in SI units and radians (see ``vehicles/s58.toml`` for sources)."""

    name: str = field(metadata=_p("", "vehicle name"))
    # airframe
    mass: float = field(metadata=_p("kg", "gross mass m"))
    inertia_xx: float = field(metadata=_p("kg*m^2", "roll inertia I_xx"))
    inertia_yy: float = field(metadata=_p("kg*m^2", "pitch inertia I_yy"))
    inertia_zz: float = field(metadata=_p("kg*m^2", "yaw inertia I_zz"))
    flat_plate_area: float = field(metadata=_p("m^2", "fuselage equivalent flat-plate area f"))
    hub_height_above_cg: float = field(metadata=_p("m", "h_R, rotor hub above the CG"))
    hub_aft_of_cg: float = field(metadata=_p("m", "l_R, rotor hub aft of the CG", signed=True))
    hub_height_on_ground: float = field(metadata=_p("m", "z0, hub height above ground on the wheels"))
    shaft_tilt: float = field(metadata=_p("rad", "forward shaft tilt", signed=True))
    # horizontal tail
    htail_area: float = field(metadata=_p("m^2", "S_H, horizontal tail area"))
    htail_lift_slope: float = field(metadata=_p("1/rad", "a_H, horizontal tail lift-curve slope"))
    htail_arm: float = field(metadata=_p("m", "l_H, horizontal tail aft of the CG"))
    # main rotor
    rotor_radius: float = field(metadata=_p("m", "R"))
    blade_chord: float = field(metadata=_p("m", "c"))
    blade_twist: float = field(metadata=_p("rad", "theta_tw, linear twist root to tip", signed=True))
    n_blades: int = field(metadata=_p("1", "N_b", integer=True))
    hinge_offset: float = field(metadata=_p("m", "e, flap hinge offset"))
    rotor_inertia: float = field(metadata=_p("kg*m^2", "I_R, rotor polar inertia"))
    rotor_speed_nominal: float = field(metadata=_p("rad/s", "Omega_0"))
    lift_slope: float = field(metadata=_p("1/rad", "a, blade lift-curve slope"))
    profile_drag: float = field(metadata=_p("1", "c_d, mean blade profile drag coefficient"))
    tip_loss: float = field(metadata=_p("1", "B, tip-loss factor"))
    induced_power_factor: float = field(metadata=_p("1", "kappa"))
    blade_mass: float = field(metadata=_p("kg", "m_b, one blade"))
    blade_first_moment: float = field(metadata=_p("kg*m", "S_b, blade first mass moment about the hinge"))
    # environment
    air_density: float = field(metadata=_p("kg/m^3", "rho"))
    gravity: float = field(metadata=_p("m/s^2", "g"))
    # tail rotor (6-DOF model)
    tail_rotor_blades: int = field(metadata=_p("1", "tail rotor blade count", integer=True))
    tail_rotor_radius: float = field(metadata=_p("m", "R_TR"))
    tail_rotor_arm: float = field(metadata=_p("m", "tail rotor hub aft of the main shaft"))
    tail_rotor_speed: float = field(metadata=_p("rad/s", "tail rotor speed"))
    tail_rotor_solidity: float = field(metadata=_p("1", "sigma_TR"))
    # 6-DOF model
    speed_of_sound: float = field(metadata=_p("m/s", "a, speed of sound (blade-element Mach number)"))
    blade_root_cutout: float = field(metadata=_p("m", "radius (from the shaft) where the lifting blade starts"))
    lag_damper_coefficient: float = field(metadata=_p("N*m*s/rad", "linear lag-damper moment per lag rate"))
    hub_drive_inertia: float = field(
        metadata=_p("kg*m^2", "hub + drive train (incl. tail rotor) inertia at main-rotor speed, beyond I_R")
    )
    tail_rotor_height_above_cg: float = field(metadata=_p("m", "tail rotor hub above the CG", signed=True))
    tail_rotor_twist: float = field(metadata=_p("rad", "tail rotor blade linear twist", signed=True))
    tail_rotor_root_cutout: float = field(metadata=_p("m", "tail rotor lifting blade starts at this radius"))
    htail_height_above_cg: float = field(metadata=_p("m", "horizontal tail above the CG", signed=True))
    vtail_area: float = field(metadata=_p("m^2", "S_V, vertical tail (fin) area"))
    vtail_lift_slope: float = field(metadata=_p("1/rad", "a_V, fin lift-curve slope"))
    vtail_arm: float = field(metadata=_p("m", "l_V, fin aft of the CG"))
    vtail_height_above_cg: float = field(metadata=_p("m", "fin centre of pressure above the CG", signed=True))
    tail_surface_drag: float = field(metadata=_p("1", "zero-lift drag coefficient of the tail plates"))
    fuselage_lift_area_slope: float = field(metadata=_p("m^2/rad", "fuselage lift per dynamic pressure per rad"))
    fuselage_side_area_slope: float = field(
        metadata=_p("m^2/rad", "fuselage side force per dynamic pressure per rad of sideslip")
    )
    gear_main_fwd_of_cg: float = field(metadata=_p("m", "main wheels ahead of the CG", signed=True))
    gear_main_half_track: float = field(metadata=_p("m", "half the main-wheel track"))
    gear_tail_aft_of_cg: float = field(metadata=_p("m", "tail wheel aft of the CG"))
    gear_tail_below_cg: float = field(metadata=_p("m", "tail wheel contact point below the CG", signed=True))

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "name":
                continue
            _check_value(f.name, getattr(self, f.name), f.metadata, "<Vehicle>")
        if self.tip_loss > 1.0:
            raise VehicleError(f"tip_loss = {self.tip_loss} in <Vehicle>: must be in (0, 1]")
        if self.hinge_offset >= self.rotor_radius:
            raise VehicleError("hinge_offset must be smaller than rotor_radius")

    # ---- derived quantities (never stored, so they cannot disagree with the primaries) ----
    @property
    def disc_area(self) -> float:
        """A = pi R^2, m^2."""
        return math.pi * self.rotor_radius**2

    @property
    def gear_main_below_cg(self) -> float:
        """Main wheels below the CG, m: ``hub_height_on_ground - hub_height_above_cg`` (the hub is z0 above the
        ground when they touch with the fuselage level)."""
        return self.hub_height_on_ground - self.hub_height_above_cg

    @property
    def solidity(self) -> float:
        """sigma = N_b c / (pi R)."""
        return self.n_blades * self.blade_chord / (math.pi * self.rotor_radius)

    @property
    def tip_speed_nominal(self) -> float:
        """Omega_0 R, m/s."""
        return self.rotor_speed_nominal * self.rotor_radius

    @property
    def blade_flap_inertia(self) -> float:
        """I_b = I_R / N_b, kg m^2 (the rotor inertia is carried by the blades)."""
        return self.rotor_inertia / self.n_blades

    @property
    def lock_number(self) -> float:
        """gamma = rho a c R^4 / I_b (spec model.md sec. 4: about 8.73 for the S-58)."""
        return self.air_density * self.lift_slope * self.blade_chord * self.rotor_radius**4 / self.blade_flap_inertia

    @property
    def weight(self) -> float:
        """m g, N."""
        return self.mass * self.gravity


def _check_value(name: str, value: object, meta, where: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise VehicleError(f"{name} = {value!r} in {where}: must be a number")
    if meta["integer"] and (not float(value).is_integer() or value < 1):
        raise VehicleError(f"{name} = {value!r} in {where}: must be a positive integer")
    if not math.isfinite(value):
        raise VehicleError(f"{name} = {value!r} in {where}: must be finite")
    if not meta["signed"] and value < 0:
        raise VehicleError(f"{name} = {value!r} in {where}: must be non-negative")


def vehicle_path(name_or_path: str | Path) -> Path:
    """Resolve a vehicle name shipped with the package (``"s58"``) or a path to a TOML file."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    shipped = resources.files("autorot") / "vehicles" / f"{name_or_path}.toml"
    if not shipped.is_file():
        available = sorted(
            q.name.removesuffix(".toml")
            for q in (resources.files("autorot") / "vehicles").iterdir()
            if q.name.endswith(".toml")
        )
        raise VehicleError(f"unknown vehicle {str(name_or_path)!r}: expected one of {available} or a .toml path")
    return Path(str(shipped))


def load_vehicle(name_or_path: str | Path = "s58") -> Vehicle:
    """Load and validate a vehicle file; return a :class:`Vehicle` in SI units.

    Raises
    ------
    VehicleError
        One line naming the file and the offending field.
    """
    path = vehicle_path(name_or_path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise VehicleError(f"vehicle file {path} does not exist") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise VehicleError(f"vehicle file {path} is not valid TOML: {exc}") from None
    if raw.get("format") != VEHICLE_FORMAT:
        raise VehicleError(f"vehicle file {path}: format = {raw.get('format')!r}, expected {VEHICLE_FORMAT!r}")
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        raise VehicleError(f"vehicle file {path}: missing field 'name'")
    entries: dict[str, object] = {}
    for section, table in raw.items():
        if section in ("format", "name"):
            continue
        if not isinstance(table, dict):
            raise VehicleError(f"vehicle file {path}: unexpected top-level key {section!r}")
        for key, entry in table.items():
            if key in entries:
                raise VehicleError(f"vehicle file {path}: field {key!r} appears twice")
            entries[key] = entry
    spec = {f.name: f for f in fields(Vehicle) if f.name != "name"}
    unknown = sorted(set(entries) - set(spec))
    if unknown:
        raise VehicleError(f"vehicle file {path}: unknown field {unknown[0]!r}")
    missing = [k for k in spec if k not in entries]
    if missing:
        raise VehicleError(f"vehicle file {path}: missing field {missing[0]!r}")
    values: dict[str, object] = {"name": name}
    for key, f in spec.items():
        values[key] = _convert_entry(key, entries[key], f.metadata, path)
    try:
        return Vehicle(**values)
    except VehicleError as exc:
        raise VehicleError(f"vehicle file {path}: {exc}".replace(" in <Vehicle>", "")) from None


def _convert_entry(key: str, entry: object, meta, path: Path) -> float | int:
    if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry or "source" not in entry:
        raise VehicleError(f"vehicle file {path}: field {key!r} must be {{ value, unit, source }}")
    value, unit = entry["value"], entry["unit"]
    _check_value(key, value, meta, f"vehicle file {path}")
    if unit == meta["unit"]:
        factor = 1.0
    elif unit in _CONVERSIONS and _CONVERSIONS[unit][0] == meta["unit"]:
        factor = _CONVERSIONS[unit][1]
    else:
        allowed = [meta["unit"]] + [u for u, (si, _) in _CONVERSIONS.items() if si == meta["unit"]]
        raise VehicleError(f"vehicle file {path}: field {key!r} has unit {unit!r}, allowed {allowed}")
    if meta["integer"]:
        return int(value)
    return float(value) * factor

"""Vehicle file and loader: values from the paper's Table 1, derived quantities, and clear errors."""

import dataclasses
import math
from pathlib import Path

import pytest

from autorot.vehicle import Vehicle, VehicleError, load_vehicle, vehicle_path

S58 = vehicle_path("s58")


def test_s58_table1_values_and_units():
    v = load_vehicle("s58")
    # paper Table 1
    assert v.mass == 4500.0 and v.rotor_radius == 8.53 and v.blade_chord == 0.417
    assert v.blade_twist == pytest.approx(math.radians(-8.0))
    assert v.rotor_speed_nominal == pytest.approx(24.609, abs=1e-3)  # 235 rpm
    assert v.tip_speed_nominal == pytest.approx(209.9, abs=0.1)
    # derived (model.md sec. 4): sigma = 0.0622, Lock number ~ 8.73, hub stiffness ~ 1.07e5 N m/rad
    assert v.solidity == pytest.approx(0.0622, abs=1e-4)
    assert v.lock_number == pytest.approx(8.73, abs=0.01)
    stiffness = 0.5 * v.n_blades * v.hinge_offset * v.blade_first_moment * v.rotor_speed_nominal**2
    assert stiffness == pytest.approx(1.07e5, rel=0.01)


def test_vehicle_is_frozen():
    v = load_vehicle()
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.mass = 1.0  # type: ignore[misc]


def test_every_field_has_unit_and_source():
    import tomllib

    raw = tomllib.loads(S58.read_text())
    entries = {k: e for sec, t in raw.items() if isinstance(t, dict) for k, e in t.items()}
    assert set(entries) == {f.name for f in dataclasses.fields(Vehicle)} - {"name"}
    for key, e in entries.items():
        assert e["unit"] and e["source"].startswith(("[C]", "[E]")), key


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "v.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s.replace("mass = { value = 4500.0", "mass = { value = -4500.0"), "mass = -4500.0.*non-negative"),
        (lambda s: s.replace("mass = { value = 4500.0", "mass = { value = nan"), "mass = nan.*finite"),
        (lambda s: s.replace('mass = { value = 4500.0, unit = "kg"', 'mass = { value = 4500.0, unit = "lb"'),
         "'mass' has unit 'lb'"),
        (lambda s: "\n".join(ln for ln in s.splitlines() if not ln.startswith("rotor_radius")),
         "missing field 'rotor_radius'"),
        (lambda s: s + '\n[extra]\nwing_span = { value = 1.0, unit = "m", source = "[E] x" }\n',
         "unknown field 'wing_span'"),
        (lambda s: s.replace("[airframe]", "[airframe"), "not valid TOML"),
        (lambda s: s.replace('n_blades = { value = 4,', 'n_blades = { value = 4.5,'), "n_blades = 4.5.*integer"),
    ],
)  # fmt: skip
def test_bad_vehicle_file_gives_one_clear_error(tmp_path, edit, message):
    path = _write(tmp_path, edit(S58.read_text()))
    with pytest.raises(VehicleError, match=message) as info:
        load_vehicle(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_unknown_vehicle_name():
    with pytest.raises(VehicleError, match="unknown vehicle 'bell47'"):
        load_vehicle("bell47")


def test_signed_fields_may_be_negative(tmp_path):
    path = _write(
        tmp_path, S58.read_text().replace("hub_aft_of_cg = { value = 0.175", "hub_aft_of_cg = { value = -0.1")
    )
    assert load_vehicle(path).hub_aft_of_cg == -0.1

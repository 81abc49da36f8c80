"""The public API of autorot.sim6dof is pinned; the vehicle file carries every 6-DOF number with a source."""

import tomllib
from importlib import resources

import autorot.sim6dof as s6


def test_public_api_is_pinned():
    assert sorted(s6.__all__) == sorted(
        ["AirfoilTable", "ControlSchedule", "Control", "FrozenControls", "HelicopterModel", "Mode", "ModelConfig",
         "Output", "SimConfig", "SimResult", "SimStatus", "Simulator", "State", "StateLayout", "TimeHistory",
         "TouchdownState", "TrimConfig", "TrimResult", "TrimStatus", "earth_velocity", "euler_angles",
         "initial_state", "load_naca0012", "lowest_wheel_height", "run_open_loop", "trim_level_flight"]
    )  # fmt: skip
    for name in s6.__all__:
        obj = getattr(s6, name)  # raises if a listed name is missing
        # defined in autorot (not a re-exported third-party object) and documented (design.md rule 7)
        assert obj.__module__.startswith("autorot."), (name, obj.__module__)
        assert obj.__doc__ and obj.__doc__.strip(), name


def test_sixdof_vehicle_fields_have_sources():
    raw = tomllib.loads((resources.files("autorot") / "vehicles" / "s58.toml").read_text())
    six = raw["sixdof"]
    assert len(six) >= 19
    for key, entry in six.items():
        assert entry["source"].startswith(("[C]", "[E]")), key
        assert len(entry["source"]) > 20, key  # a reason, not just a tag

"""Shared test harness: seeded RNG, deterministic hypothesis profile, numpy errors raise (design.md rule 14)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "autorot",
    derandomize=True,
    deadline=None,
    max_examples=200,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("autorot")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20200705)


@pytest.fixture
def strict_numpy():
    old = np.seterr(all="raise", under="ignore")
    try:
        yield
    finally:
        np.seterr(**old)


@pytest.fixture(scope="session")
def vehicle():
    """The S-58 vehicle file (shared by the 6-DOF and tracker tests)."""
    from autorot import load_vehicle

    return load_vehicle("s58")


@pytest.fixture(scope="session")
def model(vehicle):
    """The 6-DOF S-58 model, built once per session."""
    from autorot.sim6dof import HelicopterModel

    return HelicopterModel.from_vehicle(vehicle)

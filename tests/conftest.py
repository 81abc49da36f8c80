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

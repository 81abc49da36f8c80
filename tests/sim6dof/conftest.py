"""Shared fixtures of the 6-DOF tests: the S-58 model and the trims that several tests start from.

Trims cost ~1-2 s each, so they are computed once per session.
"""

import sys
from pathlib import Path

import pytest

from autorot.sim6dof import trim_level_flight

sys.path.insert(0, str(Path(__file__).parent))  # reference_3dof helper


@pytest.fixture(scope="session")
def trims(model):
    """Power-on level trims at 0, 10 and 20 m/s, computed on first use."""
    cache = {}

    def get(speed):
        if speed not in cache:
            cache[speed] = trim_level_flight(model, speed)
        return cache[speed]

    return get

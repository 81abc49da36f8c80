"""Shared fixtures of the tracker tests: the S-58 6-DOF model and its 20 m/s power-on trim (~2 s, once)."""

import pytest

from autorot.sim6dof import trim_level_flight


@pytest.fixture(scope="session")
def trim20(model):
    """Power-on level trim at 20 m/s, the paper's 6-DOF initial speed (eq 30)."""
    return trim_level_flight(model, 20.0)

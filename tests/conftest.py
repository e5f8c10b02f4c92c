"""Shared fixtures: the loaded robots (loading is cheap, but the tests share one Biped each)."""

import pytest

from steadystep.kinematics import load_biped


@pytest.fixture(scope="session")
def biped():
    """The project's 12-DoF biped."""
    return load_biped()


@pytest.fixture(scope="session")
def talos():
    """TALOS from example-robot-data (32 joints), for the code paths that must not assume our robot."""
    return load_biped("talos")

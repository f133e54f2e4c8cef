"""Fixtures shared by several test modules."""

import pytest

from core.planning import load_scene


@pytest.fixture(scope="session")
def scene():
    """The assistive scene (square regions); scenes are immutable, so one serves every test."""
    return load_scene("assistive")


@pytest.fixture(scope="module")
def world(scene):
    """A MuJoCo world of the assistive scene, one per module (tests reset it as they need)."""
    from core.sim import SimWorld

    return SimWorld(scene)

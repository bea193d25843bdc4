"""Fixtures of the collision backend tests: a cluttered test scene and the robot model."""

from __future__ import annotations

from pathlib import Path

import pytest

from envmanip_tamp.world.scene import Scene, load_scene
from tests.conftest import BUILTIN_TYPES, GEOMETRY

CLUTTER = Path(__file__).resolve().parent.parent / "fixtures" / "scenes" / "backend_clutter.yaml"


def load_test_scene(path: Path = CLUTTER) -> Scene:
    """A scene file loaded against the built-in types, without the domain parser."""
    return load_scene(path, movable_types=BUILTIN_TYPES, geometry_roots=(GEOMETRY.resolve(),))


@pytest.fixture(scope="session")
def clutter_scene() -> Scene:
    return load_test_scene()


@pytest.fixture(scope="session")
def pin_robot(clutter_scene):
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot

    return PinocchioRobot(clutter_scene.robot)

"""Fixtures shared by the sampler tests: the built-in robot, its reachable area
(built once and cached on disk), and the real collision backends on test scenes."""

from __future__ import annotations

import pytest

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.samplers.reachable_area import load_or_build
from envmanip_tamp.world.robot import load_robot_description
from tests.conftest import GEOMETRY


@pytest.fixture(scope="session")
def hrp2() -> PinocchioRobot:
    description = load_robot_description(GEOMETRY / "robots" / "hrp2.yaml", allowed_roots=(GEOMETRY,))
    return PinocchioRobot(description)


@pytest.fixture(scope="session")
def reachable_area(hrp2):
    return load_or_build(hrp2)

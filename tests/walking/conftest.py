"""Fixtures of the walking tests: HRP-2's walking parameters."""

from __future__ import annotations

import pytest

from envmanip_tamp.world.robot import load_robot_description
from envmanip_tamp.world.walking_params import WalkingParameters
from tests.conftest import GEOMETRY

ROBOT_YAML = GEOMETRY / "robots" / "hrp2.yaml"


@pytest.fixture(scope="session")
def params() -> WalkingParameters:
    walking = load_robot_description(ROBOT_YAML, allowed_roots=[GEOMETRY]).walking
    assert walking is not None
    return walking

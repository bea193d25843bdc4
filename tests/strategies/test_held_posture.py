"""The robot's holding posture along a carry (`held_posture_check`, `HeldPostureCheck`): the
planner's 3-D check of a robot that leans out of its walking footprint, and the floor
silhouette the carrying lattice plans with."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envmanip_tamp.backends.pinocchio_robot import move_configuration
from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.motion_steps import (
    HeldPostureCheck,
    bounding_octagon,
    held_posture_check,
    relative_points,
)
from envmanip_tamp.validation.base import HELD_REACH
from envmanip_tamp.world.se2 import Pose2D, densify
from tests.conftest import DOMAIN, SCENES

STANCE = Pose2D(3.49, 1.5, 0.0)
"""Where the robot stands to grasp ``brown_box_5`` in `paper_lab`, facing gap_A between the
shelf rows."""


@pytest.fixture(scope="module")
def lab():
    inputs = load_inputs(DOMAIN, SCENES / "paper_lab.yaml")
    ctx = PlanningContext.build(inputs.scene, seed=0, domain=inputs.domain)
    yield ctx



def leaning(ctx: PlanningContext) -> np.ndarray:
    """A posture bent forward with the arms out (not the nominal one)."""
    q = ctx.robot.nominal_configuration(STANCE.as_tuple())
    names = ctx.robot.joint_names
    for name, value in (("CHEST_JOINT1", 0.9), ("RARM_JOINT0", -1.2), ("LARM_JOINT0", -1.2),
                        ("RARM_JOINT1", -0.5), ("LARM_JOINT1", 0.5)):
        q[7 + names.index(name)] = value
    return q


def test_the_bounding_octagon_holds_every_point_and_has_eight_sides():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(200, 2)) * (0.4, 0.2) + (0.3, 0.0)
    octagon = bounding_octagon(points)
    assert octagon.vertices.shape == (8, 2)
    assert octagon.contains_points(points * (1 - 1e-9) + 1e-9 * np.asarray(octagon.centre)).all()
    # tight: each of its sides touches a point
    for k in range(8):
        a, b = octagon.vertices[k], octagon.vertices[(k + 1) % 8]
        normal = np.array([b[1] - a[1], a[0] - b[0]]) / np.linalg.norm(b - a)
        assert np.max((points - a) @ normal) == pytest.approx(0.0, abs=1e-9)


def test_the_check_along_a_path_answers_as_the_configuration_moved_pose_by_pose(lab):
    held = leaning(lab)
    check = held_posture_check(lab, "brown_box_5", held, STANCE)
    assert isinstance(check, HeldPostureCheck)  # the posture leaves the walking footprint
    rng = np.random.default_rng(4)
    answers = []
    for _ in range(40):  # carries from the stance in every direction, some turning
        angle, length, turn = rng.uniform(-math.pi, math.pi), rng.uniform(0.05, 0.8), rng.uniform(-0.8, 0.8)
        end = Pose2D(STANCE.x + length * math.cos(angle), STANCE.y + length * math.sin(angle), turn)
        path = [STANCE, end]
        dense = densify(np.array([p.as_tuple() for p in path]), radius_m=HELD_REACH)
        expected = not any(lab.collision.robot_collisions(move_configuration(held, STANCE, Pose2D(*map(float, p))),
                                                          ignore=("brown_box_5",)) for p in dense)
        assert check(path) == expected, end  # remembered hits reorder the checks, not the answer
        answers.append(expected)
    assert set(answers) == {True, False}
    # the silhouette the carrying lattice plans with holds the posture's floor projection
    local = relative_points(STANCE, lab.collision.robot_silhouette(held))
    assert check.silhouette.contains_points(local * (1 - 1e-9)).all()
    assert check.silhouette.vertices[:, 0].max() > 0.3  # leaning out ahead of the 0.36 m footprint

"""The carried object against the floor (issue 13, item 4): its parts, at the hands' poses, stay
above the floor plane z = 0 (less `FLOOR_TOLERANCE`). `lowest_point` is checked on posed
primitives; the validator on ``paper_lab``'s solved plan, its arms pitched down while carrying
so that the object in the hands dips into the floor."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.planner import solve
from envmanip_tamp.validation import validate_plan
from envmanip_tamp.validation.carried import FLOOR_TOLERANCE, floor_frame, lowest_point
from envmanip_tamp.world.shapes import Box, Cylinder, Primitive

ROOT = Path(__file__).resolve().parents[2]


def tilted(pitch: float, height: float) -> np.ndarray:
    """A 4x4 frame at ``height`` (m) turned by ``pitch`` (rad) about y."""
    c, s = math.cos(pitch), math.sin(pitch)
    frame = np.eye(4)
    frame[:3, :3] = ((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c))
    frame[2, 3] = height
    return frame


def test_the_lowest_point_of_an_upright_part_standing_on_the_floor_is_zero():
    parts = (Primitive(Box((0.4, 0.3, 0.3)), (0.0, 0.0, 0.15), 0.7),
             Primitive(Cylinder(0.17, 0.4), (0.5, 0.0, 0.2)))
    assert lowest_point(parts, floor_frame((3.0, 2.0, 1.1))) == pytest.approx(0.0, abs=1e-12)


def test_a_tilted_box_reaches_down_by_its_corner_and_a_tilted_cylinder_by_its_rim():
    pitch = 0.3
    box = (Primitive(Box((0.4, 0.3, 0.2)), (0.0, 0.0, 0.0)),)
    corner = 0.2 * math.sin(pitch) + 0.1 * math.cos(pitch)
    assert lowest_point(box, tilted(pitch, 1.0)) == pytest.approx(1.0 - corner)
    can = (Primitive(Cylinder(0.17, 0.4), (0.0, 0.0, 0.0)),)
    rim = 0.2 * math.cos(pitch) + 0.17 * math.sin(pitch)
    assert lowest_point(can, tilted(pitch, 1.0)) == pytest.approx(1.0 - rim)
    # turned about its own axis, a cylinder reaches as low; the box by its other corner alike
    yawed = (Primitive(Cylinder(0.17, 0.4), (0.0, 0.0, 0.0), 1.0),)
    assert lowest_point(yawed, tilted(pitch, 1.0)) == pytest.approx(1.0 - rim)


@pytest.fixture(scope="module")
def paper_lab():
    inputs = load_inputs(ROOT / "domains" / "envmanip.pddl", ROOT / "scenes" / "paper_lab.yaml")
    plan = solve(inputs, strategy="task-graph", cost="distance", seed=0, time_limit_s=60.0, walking="none")
    assert plan.status == "solved", plan.reason
    return inputs.scene, plan, PinocchioRobot(inputs.scene.robot)


def arms_pitched_down(plan, robot, index: int, total: float):
    """The plan with displace step ``index`` carrying from the grasp's last posture while both
    shoulders pitch by ``total`` (rad) over four vectors."""
    names = list(robot.joint_names)
    rows = [np.array(plan.steps[index - 1].trajectory[-1])]
    for _ in range(4):
        q = rows[-1].copy()
        for side in "RL":
            q[names.index(f"{side}ARM_JOINT0")] += total / 4
        rows.append(q)
    steps = list(plan.steps)
    steps[index] = replace(steps[index], trajectory=rows)
    return replace(plan, steps=tuple(steps))


def test_the_solved_plan_keeps_what_it_carries_above_the_floor(paper_lab):
    scene, plan, robot = paper_lab
    assert validate_plan(plan, scene, robot=robot) is None


@pytest.mark.parametrize("obj", ["brown_box_5", "red_chair_2"])
def test_a_carried_object_dipped_into_the_floor_is_rejected_by_the_carried_object_check(paper_lab, obj):
    scene, plan, robot = paper_lab
    index = next(k for k, s in enumerate(plan.steps) if s.action == "displace" and s.object == obj)
    violation = validate_plan(arms_pitched_down(plan, robot, index, 0.1), scene, robot=robot)
    assert violation is not None
    assert (violation.step, violation.check) == (index, "carried_object_collision"), str(violation)
    assert f"{obj} in the hands touches the floor" in violation.message
    assert f"at most {FLOOR_TOLERANCE * 1000:.0f} mm" in violation.message

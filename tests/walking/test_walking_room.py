"""Room to walk on footsteps (issue 11): with walking patterns the planner plans with the legs'
stepping footprint, checks the swaying holding posture, and certifies each carry's whole-body
walking motion in the displacement search; where no plan leaves that room, it searches for base
paths. End to end: the push of `doorway_chair` walked on footsteps, every step validated."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.plan.model import DisplaceStep, WalkStep
from envmanip_tamp.planner import solve
from envmanip_tamp.samplers.base import Budget, Failure
from envmanip_tamp.samplers.displacement_location import WALKING_REJECTIONS, search_displacement_location
from envmanip_tamp.strategies.walking_modes import NONE, PATTERN, planning_scene
from envmanip_tamp.validation import validate_plan
from envmanip_tamp.world.shapes import Box, Pose2D

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = ROOT / "domains" / "envmanip.pddl"


def test_with_walking_patterns_the_planner_plans_with_the_stepping_footprint():
    scene = load_inputs(DOMAIN, ROOT / "scenes" / "doorway_chair.yaml").scene
    assert scene.robot.footprint == (0.36, 0.62)
    assert planning_scene(scene, NONE) is scene
    stepping = planning_scene(scene, PATTERN)
    assert stepping.robot.footprint == scene.robot.walking.stepping_footprint == (0.46, 0.78)
    assert stepping.fixed == scene.fixed and stepping.movable == scene.movable


def test_a_start_without_room_to_step_keeps_the_walking_footprint():
    scene = load_inputs(DOMAIN, ROOT / "scenes" / "doorway_chair.yaml").scene
    wall = scene.fixed[0]  # wall_south, 0.1 m thick along y = 0.05
    cramped = replace(scene, start=Pose2D(2.0, 0.1 + 0.18 + 0.01, 1.5708))  # its back 1 cm off the wall
    assert wall.name == "wall_south"
    assert planning_scene(cramped, PATTERN) is cramped


def test_the_walking_motion_is_asked_last_and_a_carry_it_refuses_is_skipped():
    asked: list[str] = []
    refused: list[Pose2D] = []

    def walkable(robot_path, object_path) -> bool:
        asked.append("walk")
        if len(refused) < WALKING_REJECTIONS - 1:
            refused.append(robot_path[-1])
            return False
        return True

    def release_free(at: Pose2D) -> bool:
        asked.append("release")
        return True

    free = lambda pose: True
    out = search_displacement_location(
        Box((0.45, 0.45, 0.9)), Pose2D(3.0, 2.0, 0.0), Pose2D(2.45, 2.0, 0.0), 1.5, object_free=free,
        robot_free=free, corridors=[], budget=Budget(attempts=500, time_s=30.0), release_free=release_free,
        walkable=walkable)
    assert out.ok and len(refused) == WALKING_REJECTIONS - 1
    assert out.value.release_stance not in refused
    assert asked == ["release", "walk"] * WALKING_REJECTIONS  # each walking motion after its release check


def test_a_search_gives_up_once_the_robot_walks_none_of_a_few_carries():
    walked: list[Pose2D] = []

    def walkable(robot_path, object_path) -> bool:
        walked.append(robot_path[-1])
        return False

    free = lambda pose: True
    out = search_displacement_location(
        Box((0.45, 0.45, 0.9)), Pose2D(3.0, 2.0, 0.0), Pose2D(2.45, 2.0, 0.0), 1.5, object_free=free,
        robot_free=free, corridors=[], budget=Budget(attempts=500, time_s=30.0), walkable=walkable)
    assert not out.ok and out.failure is Failure.BUDGET  # given up, nothing proven
    assert len(walked) == WALKING_REJECTIONS == len(set(walked))
    assert f"walks none of {WALKING_REJECTIONS} carries" in out.detail


@pytest.fixture(scope="module")
def pushed():
    inputs = load_inputs(DOMAIN, ROOT / "scenes" / "doorway_chair.yaml")
    plan = solve(inputs, strategy="task-graph", cost="distance", seed=0, time_limit_s=120.0, walking="pattern")
    return inputs.scene, plan


def test_the_doorway_chair_push_is_walked_on_footsteps_and_validated(pushed):
    scene, plan = pushed
    assert plan.status == "solved", plan.reason
    assert plan.displaced == ("red_chair_1",)
    assert plan.walking is not None, "the plan fell back to base paths"
    moving = [s for s in plan.steps if isinstance(s, (WalkStep, DisplaceStep))]
    assert any(isinstance(s, DisplaceStep) for s in moving)
    assert all(s.walking is not None and len(s.walking.footsteps) >= 2 for s in moving)
    assert plan.metrics.footsteps == sum(len(s.walking.footsteps) for s in moving)
    assert validate_plan(plan, scene) is None

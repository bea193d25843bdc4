"""The footstep checker rejects each kind of bad sequence with its own message."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from envmanip_tamp.walking.footstep_check import check_footsteps
from envmanip_tamp.walking.footsteps import FootstepPlan, plan_footsteps
from envmanip_tamp.walking.steps import Footstep
from envmanip_tamp.world.shapes import Pose2D
from tests.walking.floors import boxes, free

STRAIGHT = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])


@pytest.fixture(scope="module")
def plan(params) -> FootstepPlan:
    result = plan_footsteps(STRAIGHT, params, free)
    assert isinstance(result, FootstepPlan)
    return result


def check(plan, params, footsteps, collides=free):
    return check_footsteps(footsteps, plan.start, plan.stance, params, collides)


def moved(step: Footstep, dx: float = 0.0, dy: float = 0.0, dyaw: float = 0.0) -> Footstep:
    pose = step.pose
    return dataclasses.replace(step, pose=Pose2D(pose.x + dx, pose.y + dy, pose.yaw + dyaw))


def test_the_planned_sequence_is_valid(plan, params):
    assert check(plan, params, plan.footsteps) is None


def test_a_step_too_long_is_rejected(plan, params):
    steps = list(plan.footsteps)
    steps[3] = moved(steps[3], dx=0.05)  # 0.27 m ahead of the support foot
    assert "forward (limit 0.22)" in check(plan, params, steps)


def test_a_step_too_far_out_is_rejected(plan, params):
    steps = list(plan.footsteps)
    steps[2] = moved(steps[2], dy=-0.2)  # a right foot, 0.2 m further right
    assert "outward" in check(plan, params, steps)


def test_a_foot_turned_in_too_far_is_rejected(plan, params):
    steps = list(plan.footsteps)
    steps[1] = moved(steps[1], dyaw=-0.6)  # a left foot turned towards the body
    assert "turned" in check(plan, params, steps) and "in" in check(plan, params, steps)


def test_overlapping_soles_are_rejected(plan, params):
    steps = list(plan.footsteps)
    steps[1] = moved(steps[1], dx=-0.2, dy=-0.02, dyaw=0.3)
    assert "overlap" in check(plan, params, steps)


def test_a_sole_in_collision_is_rejected(plan, params):
    target = plan.footsteps[4].pose
    stone = boxes((target.x - 0.01, target.y - 0.01, target.x + 0.01, target.y + 0.01))
    message = check(plan, params, plan.footsteps, stone)
    assert message.startswith("footstep 4") and "collides" in message


def test_the_same_foot_twice_is_rejected(plan, params):
    steps = list(plan.footsteps)
    steps[1] = dataclasses.replace(steps[1], side=steps[0].side)
    assert "twice in a row" in check(plan, params, steps)


def test_a_foot_landing_too_early_is_rejected(plan, params):
    steps = list(plan.footsteps)
    steps[5] = dataclasses.replace(steps[5], t=steps[4].t + 0.3)
    assert "less than one step duration" in check(plan, params, steps)


def test_a_walk_not_ending_on_the_stance_is_rejected(plan, params):
    message = check(plan, params, plan.footsteps[:-1])
    assert "not on the stance" in message


def test_a_last_foot_off_its_stance_is_rejected(plan, params):
    steps = list(plan.footsteps)
    steps[-1] = moved(steps[-1], dx=0.01)
    assert "not on the stance" in check(plan, params, steps)

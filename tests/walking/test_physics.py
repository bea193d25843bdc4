"""Physics replay of walking motions (issue 11, item 7): PyBullet's physics on a flat floor,
every joint position-controlled at the motion's targets, keeps the robot upright.

Slow (a 2 m walk is 11 s of simulated time at 1 kHz): run with ``pytest -m slow``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.walking import FootstepPlan, plan_footsteps, walking_pattern
from envmanip_tamp.walking.motion import WalkingMotion, walking_motion
from envmanip_tamp.walking.physics import replay
from envmanip_tamp.world.robot import load_robot_description
from tests.conftest import GEOMETRY
from tests.walking.conftest import ROBOT_YAML
from tests.walking.floors import free

pytestmark = pytest.mark.slow

HEIGHT = 0.05
"""Largest deviation (m) of the base height from nominal (issue 11)."""
SLIP = 0.02
"""Largest horizontal sliding (m) of a standing sole (issue 11)."""

STRAIGHT_2M = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
TURN_90 = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 1.5708], [1.0, 1.0, 1.5708]])
"""1 m ahead, a quarter turn in place to the left, 1 m ahead."""


@pytest.fixture(scope="module")
def description():
    return load_robot_description(ROBOT_YAML, allowed_roots=[GEOMETRY])


def _motion(description, params, path) -> WalkingMotion:
    plan = plan_footsteps(path, params, free)
    assert isinstance(plan, FootstepPlan)
    pattern = walking_pattern(plan.footsteps, plan.start, params)
    motion = walking_motion(PinocchioRobot(description), plan, pattern, params)
    assert isinstance(motion, WalkingMotion), motion
    return motion


def _turning(params):
    """hrp2's walking parameters, whose inner foot turns at most 0.1 rad a step (with the
    0.4 rad of HRP-2-class planners the knees collide: tests/walking/test_motion.py)."""
    assert params.limits.turn_in == 0.1
    return params


@pytest.mark.parametrize("name, path", [("straight 2 m", STRAIGHT_2M), ("90 degree turn", TURN_90)])
def test_walk_keeps_the_robot_upright_in_physics(description, params, name, path):
    motion = _motion(description, _turning(params), path)
    report = replay(description, motion)
    assert report.height_error <= HEIGHT and report.nominal_height_error <= HEIGHT, report
    assert report.slip <= SLIP, report
    assert report.upright()
    # It walked about where it was meant to (open loop: the feet pivot a little on landing,
    # so the body drifts; 6 cm after the turn, 2 cm after the straight walk, when written).
    assert np.hypot(*(np.array(report.final_base[:2]) - motion.base[-1, :2])) < 0.1, report


def test_a_walk_without_weight_shift_falls_in_physics(description, params):
    """The replay has teeth: the same footsteps with the CoM kept between the feet (no
    pattern) tip the robot over as soon as a foot lifts."""
    plan = plan_footsteps(STRAIGHT_2M, params, free)
    pattern = walking_pattern(plan.footsteps, plan.start, params)
    com = pattern.com.copy()
    feet = [plan.start] + [None] * len(plan.footsteps)
    for k, step in enumerate(plan.footsteps):
        feet[k + 1] = (feet[k] or plan.start).moved(step.side, step.pose)
    # the CoM over the middle of the feet as they are at each landing, never over one foot
    landings = np.array([0.0] + [s.t for s in plan.footsteps])
    middles = np.array([f.midpoint() for f in feet])
    com[:, 1] = np.interp(com[:, 0], landings, middles[:, 0])
    com[:, 2] = np.interp(com[:, 0], landings, middles[:, 1])
    motion = walking_motion(PinocchioRobot(description), plan,
                            dataclasses.replace(pattern, com=com), params)
    assert isinstance(motion, WalkingMotion), motion
    report = replay(description, motion)
    assert not report.upright(HEIGHT, SLIP), report

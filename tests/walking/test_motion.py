"""Whole-body walking motions (issue 11, item 4): limits, continuity, sole and CoM tracking,
arms held, self-collision, determinism, and the checks firing on bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.ik_tasks import BaseOrientationTask, base_orientation_rows
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.backends.pybullet_world import PyBulletWorld
from envmanip_tamp.walking import FootstepPlan, plan_footsteps, walking_pattern
from envmanip_tamp.walking.motion import (
    COM_TOLERANCE,
    MAX_JOINT_STEP,
    SOLE_TOLERANCE,
    MotionFailure,
    WalkingMotion,
    bullet_self_collision,
    fcl_self_collision,
    sole_targets,
    swing_profile,
    walking_motion,
)
from envmanip_tamp.world.robot import load_robot_description
from envmanip_tamp.world.scene import load_scene
from tests.conftest import BUILTIN_TYPES, GEOMETRY
from tests.walking.conftest import ROBOT_YAML
from tests.walking.floors import free

SHORT_WALK = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
"""0.5 m straight: three steps and the closing step."""
TURN_IN_PLACE = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.5708]])

ARMS = ("LARM_JOINT0", "LARM_JOINT1", "LARM_JOINT3", "RARM_JOINT0", "RARM_JOINT1", "RARM_JOINT3")
HOLDING = dict(zip(ARMS, (-0.6, 0.2, -1.2, -0.6, -0.2, -1.2)))
"""Forearms raised in front of the chest, as when carrying a box (rad)."""

FLOOR_SCENE = """format: envmanip-scene/1
name: empty_floor
bounds: [[-3.0, -3.0], [3.0, 3.0]]
robot: {model: hrp2, start: [0.0, 0.0, 0.0]}
goal: [1.0, 0.0, 0.0]
"""


@pytest.fixture(scope="module")
def robot() -> PinocchioRobot:
    return PinocchioRobot(load_robot_description(ROBOT_YAML, allowed_roots=[GEOMETRY]))


@pytest.fixture(scope="module")
def short_walk(params) -> tuple[FootstepPlan, object]:
    plan = plan_footsteps(SHORT_WALK, params, free)
    assert isinstance(plan, FootstepPlan) and 2 <= len(plan.footsteps) <= 5
    return plan, walking_pattern(plan.footsteps, plan.start, params)


@pytest.fixture(scope="module")
def motion(robot, short_walk, params) -> WalkingMotion:
    result = walking_motion(robot, *short_walk, params)
    assert isinstance(result, WalkingMotion), result
    return result


@pytest.fixture(scope="module")
def floor_scene(tmp_path_factory):
    path = tmp_path_factory.mktemp("floor") / "floor.yaml"
    path.write_text(FLOOR_SCENE)
    return load_scene(path, movable_types=BUILTIN_TYPES, geometry_roots=(GEOMETRY.resolve(),))


@pytest.fixture(scope="module", params=["fcl", "pybullet"])
def self_collides(request, floor_scene, robot):
    """The self-collision test of a walking motion: FCL's (the planner's) and PyBullet's."""
    if request.param == "fcl":
        yield fcl_self_collision(FclCollisionWorld(floor_scene, robot))
    else:
        with PyBulletWorld(floor_scene) as world:
            yield bullet_self_collision(world)


# --- the swing trajectory ---------------------------------------------------------------------

def test_swing_profile_goes_from_0_to_1_monotonically_with_zero_end_velocity():
    s = np.linspace(0.0, 1.0, 2001)
    b = swing_profile(s)
    assert b[0] == pytest.approx(0.0, abs=1e-12) and b[-1] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diff(b) >= -1e-12)
    velocity = np.gradient(b, s)
    assert abs(velocity[0]) < 1e-2 and abs(velocity[-1]) < 1e-2
    assert velocity.max() == pytest.approx(1.0 / 0.8, rel=1e-3)  # the flat middle, ramp 0.2


def test_swing_profile_with_half_ramps_is_the_cycloid():
    s = np.linspace(0.0, 1.0, 101)
    cycloid = s - np.sin(2.0 * math.pi * s) / (2.0 * math.pi)
    assert np.allclose(swing_profile(s, ramp=0.5), cycloid, atol=1e-12)


def test_sole_targets_keep_the_support_foot_on_its_footstep_and_lift_the_swing_foot(short_walk,
                                                                                      params):
    plan, pattern = short_walk
    times = pattern.com[:, 0]
    targets = sole_targets(plan, params, times)
    feet = plan.start
    for step in plan.footsteps:
        swing = (times > step.t - params.single_support + 1e-9) & (times < step.t - 1e-9)
        support = "left" if step.side == "right" else "right"
        fixed = feet.of(support)
        assert np.allclose(targets.poses[support][swing], [fixed.x, fixed.y, 0.0, fixed.yaw])
        assert all(targets.support[k] == support for k in np.flatnonzero(swing))
        heights = targets.poses[step.side][swing, 2]
        assert heights.max() == pytest.approx(params.swing_height, abs=1e-9)  # at mid-swing
        landed = np.flatnonzero(times >= step.t - 1e-9)[0]
        assert np.allclose(targets.poses[step.side][landed],
                           [step.pose.x, step.pose.y, 0.0, step.pose.yaw])
        feet = feet.moved(step.side, step.pose)


# --- the motion -------------------------------------------------------------------------------

def test_motion_is_sampled_at_the_pattern_period_in_joint_name_order(motion, short_walk, robot):
    _, pattern = short_walk
    assert motion.dt == pattern.dt
    assert np.array_equal(motion.t, pattern.com[:, 0])
    assert motion.joint_names == robot.joint_names
    assert motion.q.shape == (len(motion.t), len(robot.joint_names))
    assert motion.base.shape == (len(motion.t), 7)
    assert np.allclose(np.linalg.norm(motion.base[:, 3:7], axis=1), 1.0)


def test_motion_stays_inside_the_joint_limits(motion, robot):
    lower, upper = robot.joint_limits()
    assert np.all(motion.q >= lower - 1e-9) and np.all(motion.q <= upper + 1e-9)


def test_motion_moves_no_joint_more_than_0_1_rad_a_sample(motion):
    assert np.abs(np.diff(motion.q, axis=0)).max() <= MAX_JOINT_STEP


def test_soles_reproduce_their_targets_within_5_mm_and_stay_level(motion, robot):
    """Recomputed by forward kinematics from the stored configurations."""
    for k in range(len(motion.t)):
        for side, pose in robot.foot_sole_poses(motion.configuration(k)).items():
            target = motion.sole_targets.poses[side][k]
            assert np.linalg.norm(pose.translation - target[:3]) <= SOLE_TOLERANCE
            assert pose.rotation[2, 2] > math.cos(0.01)  # flat: tilted under 10 mrad
            yaw = math.atan2(pose.rotation[1, 0], pose.rotation[0, 0])
            assert abs(math.remainder(yaw - target[3], 2 * math.pi)) < 0.01


def test_com_follows_the_pattern_within_1_cm(motion, robot, short_walk):
    _, pattern = short_walk
    for k in range(len(motion.t)):
        com = robot.com(motion.configuration(k))
        assert np.linalg.norm(com[:2] - pattern.com[k, 1:3]) <= COM_TOLERANCE
    assert motion.com_errors().max() <= COM_TOLERANCE


def test_the_walk_ends_standing_on_the_final_stance(motion, short_walk):
    plan, _ = short_walk
    for side in ("left", "right"):
        final = plan.stance.of(side)
        assert np.allclose(motion.soles[side][-1, :2], [final.x, final.y], atol=SOLE_TOLERANCE)


def test_arms_keep_the_nominal_posture_by_default(motion, robot):
    nominal = robot.nominal_configuration()[7:]
    arms = [robot.joint_names.index(name) for name in robot.joint_names
            if not name.startswith(("LLEG", "RLEG"))]
    assert np.array_equal(motion.q[:, arms], np.tile(nominal[arms], (len(motion.t), 1)))


def test_arms_keep_the_holding_posture_while_carrying(robot, short_walk, params):
    carried = walking_motion(robot, *short_walk, params, holding=HOLDING)
    assert isinstance(carried, WalkingMotion), carried
    for name, value in HOLDING.items():
        assert np.all(carried.q[:, robot.joint_names.index(name)] == value)
    assert carried.com_errors().max() <= COM_TOLERANCE


def test_a_held_leg_joint_is_rejected(robot, short_walk, params):
    with pytest.raises(ValueError, match="RLEG_JOINT3"):
        walking_motion(robot, *short_walk, params, holding={"RLEG_JOINT3": 0.5})


def test_motion_is_deterministic(motion, robot, short_walk, params):
    again = walking_motion(robot, *short_walk, params)
    assert np.array_equal(again.q, motion.q) and np.array_equal(again.base, motion.base)


def test_short_walk_is_self_collision_free(robot, short_walk, params, self_collides):
    checked = walking_motion(robot, *short_walk, params, self_collides=self_collides)
    assert isinstance(checked, WalkingMotion), checked


@pytest.mark.parametrize("engine", ["fcl", "pybullet"])
def test_knees_colliding_in_a_sharp_turn_are_reported(robot, params, floor_scene, engine):
    """With the 0.4 rad turn_in of HRP-2-class planners, a turn in place brings the inner foot's
    knee onto the other knee (this model's hips are 0.12 m apart): the motion is a failure, not
    a path (which is why hrp2.yaml allows 0.1 rad). The knee cylinders touch (exactly, FCL
    with no tolerance; from 0.2 rad) and overlap by under the 1 mm tolerance; PyBullet, whose
    URDF cylinders are polygonal meshes with a 1 mm margin, measures 2.5 mm."""
    params = dataclasses.replace(params, limits=dataclasses.replace(params.limits, turn_in=0.4))
    plan = plan_footsteps(TURN_IN_PLACE, params, free)
    pattern = walking_pattern(plan.footsteps, plan.start, params)
    if engine == "fcl":
        result = walking_motion(robot, plan, pattern, params,
                                self_collides=fcl_self_collision(FclCollisionWorld(floor_scene, robot, tolerance=0.0)))
    else:
        with PyBulletWorld(floor_scene) as world:
            result = walking_motion(robot, plan, pattern, params, self_collides=bullet_self_collision(world))
    assert isinstance(result, MotionFailure) and "collides" in result.reason


def test_a_com_jump_in_the_pattern_is_a_failure(robot, short_walk, params):
    plan, pattern = short_walk
    com = pattern.com.copy()
    com[40:, 1] += 0.15   # the CoM asked to jump 15 cm within one sample
    result = walking_motion(robot, plan, dataclasses.replace(pattern, com=com), params)
    assert isinstance(result, MotionFailure) and result.sample == 40


# --- the IK's base-orientation rows -----------------------------------------------------------

def test_base_orientation_rows_match_finite_differences_near_the_target(robot):
    """The rows are the error's derivative where it vanishes (a Gauss-Newton step, as the
    sole rows): checked by finite differences 1 mrad from the target."""
    rng = np.random.default_rng(3)
    q = robot.nominal_configuration((0.2, -0.1, 0.4))
    rotation = pin.exp3(rng.normal(0.0, 0.2, 3))
    q[3:7] = pin.Quaternion(rotation).coeffs()
    task = BaseOrientationTask(rotation @ pin.exp3(np.array([1e-3, -5e-4, 2e-4])))
    variables = np.arange(robot.nv)
    jacobian, error = base_orientation_rows(q, task, variables)
    h = 1e-6
    for i in range(robot.nv):
        dq = np.zeros(robot.nv)
        dq[i] = h
        moved = base_orientation_rows(pin.integrate(robot.model, q, dq), task, variables)[1]
        assert np.allclose((moved - error) / h, jacobian[:, i], atol=2e-3)

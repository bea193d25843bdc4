"""The standing location search (paper VI-A): every stance it returns has the grasp
points in the reachable area, a collision-free footprint, and a balanced whole-body
posture that IK confirms with the hands on the grasp points."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.pybullet_world import PyBulletWorld
from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.samplers.base import Budget, Failure, Outcome
from envmanip_tamp.samplers.standing_location import (
    grasp_facing,
    search_standing_location,
    standing_candidates,
)
from envmanip_tamp.world.shapes import Pose2D, wrap_angle
from tests.conftest import DOMAIN, SCENES

BUDGET = Budget(attempts=10, time_s=10.0)


@pytest.fixture(scope="module")
def lab(hrp2):
    scene = load_inputs(DOMAIN, SCENES / "paper_lab.yaml").scene
    with PyBulletWorld(scene) as bullet:
        yield scene, FclCollisionWorld(scene, hrp2), bullet


def self_collisions(bullet: PyBulletWorld, q: np.ndarray) -> list[str]:
    bullet.set_robot_base_transform(q[:3], q[3:7])
    bullet.set_robot_joints(q[7:])
    return [f"{c.link_a}/{c.link_b}" for c in bullet.self_collisions()]


def search(hrp2, area, lab, obj, preferred=None, seed=0):
    _, world, bullet = lab

    def footprint_free(pose: Pose2D) -> bool:
        return not world.footprint_collides(pose)

    def collides(q: np.ndarray) -> list[str]:
        # the environment (the hands touch the grasped object: it does not count), then
        # the robot itself
        return world.robot_collisions(q, ignore=(obj.name,)) or self_collisions(bullet, q)

    return search_standing_location(
        hrp2, area, obj.type.grasps, obj.pose, footprint_free=footprint_free, collides=collides,
        rng=np.random.default_rng(seed), budget=BUDGET, preferred_heading=preferred)


@pytest.mark.parametrize("name", ["red_chair_2", "red_chair_3", "brown_box_5", "blue_trash_box_7"])
def test_stance_reaches_the_grasp_balanced_and_collision_free(hrp2, reachable_area, lab, name):
    scene, world, bullet = lab
    obj = scene.movable_named(name)
    out = search(hrp2, reachable_area, lab, obj, preferred=0.0)
    assert out.ok, out
    stance = out.value
    assert not world.footprint_collides(stance.pose)
    for target in stance.targets:
        assert reachable_area.contains_world(target.hand, target.position, stance.pose)
    q = stance.posture.configuration()
    assert hrp2.com_margin(q) >= 0.02 - 1e-6
    lower, upper = hrp2.joint_limits()
    assert np.all(q[7:] >= lower - 1e-9) and np.all(q[7:] <= upper + 1e-9)
    for target in stance.targets:
        hand = hrp2.hand_poses(q)[target.hand]
        assert np.linalg.norm(hand.translation - np.array(target.position)) < 0.005
    for sole in hrp2.foot_sole_poses(q).values():
        assert abs(sole.translation[2]) < 0.001
    assert world.robot_collisions(q, ignore=(name,)) == []
    assert self_collisions(bullet, q) == []


@pytest.mark.parametrize("preferred", [0.0, 1.0, math.pi / 2, -2.5])
def test_heading_closest_to_the_walking_direction_is_preferred(hrp2, reachable_area, lab, preferred):
    scene, _world, _bullet = lab
    # a trash box in the open: its rim grasp repeats every 45 degrees, so some stance
    # faces within 22.5 degrees of any walking direction
    trash = replace(scene.movable_named("blue_trash_box_7"), pose=Pose2D(2.5, 6.5, 0.0))
    out = search(hrp2, reachable_area, lab, trash, preferred=preferred)
    assert out.ok, out
    assert out.value.heading_error == pytest.approx(abs(wrap_angle(out.value.pose.yaw - preferred)))
    # the 8 rim grasps face every 45 degrees and each stance may turn by up to 30 more:
    # the stance found faces the walking direction, not away from it
    assert out.value.heading_error <= math.radians(45)
    assert out.value.heading_error < abs(wrap_angle(out.value.pose.yaw - preferred - math.pi))


def test_candidates_face_the_grasp(hrp2, reachable_area, lab):
    scene, _, _ = lab
    chair = scene.movable_named("red_chair_2")
    candidates = standing_candidates(chair.type.grasps, chair.pose, reachable_area)
    assert candidates
    for pose, grasp, targets in candidates:
        centre, facing = grasp_facing(targets)
        assert abs(wrap_angle(pose.yaw - facing)) <= math.radians(30) + 1e-9
        assert math.dist((pose.x, pose.y), centre) <= 0.70


def test_an_object_walled_in_gives_collision(hrp2, reachable_area, lab):
    scene, _world, _bullet = lab
    obj = scene.movable_named("red_chair_2")
    out = search_standing_location(
        hrp2, reachable_area, obj.type.grasps, obj.pose, footprint_free=lambda pose: False,
        collides=None, rng=np.random.default_rng(0), budget=BUDGET)
    assert not out.ok and out.failure is Failure.COLLISION


def test_an_object_out_of_reach_gives_unreachable(hrp2, reachable_area, lab):
    scene, _world, _bullet = lab
    obj = scene.movable_named("red_chair_2")
    # grasp points 3 m up: no stance has them in the reachable area
    lifted = list(obj.type.grasps)
    high = [replace(g, hands=tuple(replace(h, position=(h.position[0], h.position[1], 3.0)) for h in g.hands))
            for g in lifted]
    out = search_standing_location(
        hrp2, reachable_area, high, obj.pose, footprint_free=lambda pose: True,
        collides=None, rng=np.random.default_rng(0), budget=BUDGET)
    assert not out.ok and out.failure is Failure.UNREACHABLE


def test_same_seed_same_stance(hrp2, reachable_area, lab):
    scene, _world, _bullet = lab
    obj = scene.movable_named("red_chair_3")
    a = search(hrp2, reachable_area, lab, obj, preferred=0.0, seed=3)
    b = search(hrp2, reachable_area, lab, obj, preferred=0.0, seed=3)
    assert a.ok and b.ok
    assert a.value.pose == b.value.pose and a.value.posture.q == b.value.posture.q


def test_a_stance_the_caller_does_not_confirm_is_passed_over_for_another_grasp(hrp2, reachable_area, lab):
    scene, world, _ = lab
    obj = scene.movable_named("blue_trash_box_7")
    offered = []

    def confirm(stance):
        offered.append(stance)
        return Outcome.fail(Failure.NO_PATH, "no straight reach") if len(offered) == 1 else Outcome.success(True)

    out = search_standing_location(
        hrp2, reachable_area, obj.type.grasps, obj.pose, footprint_free=lambda p: not world.footprint_collides(p),
        collides=None, rng=np.random.default_rng(0), budget=BUDGET, preferred_heading=0.0, confirm=confirm)
    assert out.ok and len(offered) == 2 and out.value is offered[1]
    assert out.value.grasp.name != offered[0].grasp.name  # the unconfirmed grasp waits behind the others


def test_an_expired_budget_gives_budget_exhausted_without_ik(hrp2, reachable_area, lab):
    scene, world, _ = lab
    obj = scene.movable_named("red_chair_2")
    out = search_standing_location(
        hrp2, reachable_area, obj.type.grasps, obj.pose, footprint_free=lambda p: not world.footprint_collides(p),
        collides=None, rng=np.random.default_rng(0), budget=BUDGET.until(time.perf_counter() - 1.0))
    assert out.failure is Failure.BUDGET

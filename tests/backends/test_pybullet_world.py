"""PyBulletWorld: builds a scene in its own client, poses it, answers filtered collision
queries, restores saved states and renders pictures."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from envmanip_tamp.backends import BOUNDS, FLOOR, ROBOT
from envmanip_tamp.backends.pybullet_world import TOLERANCE, Contact, PyBulletWorld
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import REPO


@pytest.fixture
def world(clutter_scene):
    with PyBulletWorld(clutter_scene) as w:
        yield w


def close(a: Pose2D, b: Pose2D, tol: float = 1e-5) -> bool:
    turn = math.remainder(a.yaw - b.yaw, math.tau)
    return abs(a.x - b.x) < tol and abs(a.y - b.y) < tol and abs(turn) < tol


def test_build_places_everything_as_the_scene_says(world, clutter_scene):
    assert close(world.robot_base(), clutter_scene.start)
    position, _ = world.robot_base_transform()
    assert position[2] == pytest.approx(clutter_scene.robot.base_height, abs=1e-6)
    joints = world.robot_joints()
    assert list(joints) == list(clutter_scene.robot.joint_names)
    for name, value in clutter_scene.robot.nominal_posture.items():
        assert joints[name] == pytest.approx(value, abs=1e-9)
    for obj in clutter_scene.movable:
        assert close(world.object_pose(obj.name), obj.pose)
    # The robot stands free at the start: feet on the floor are no collision.
    assert world.robot_collisions() == []
    assert world.self_collisions() == []
    assert world.footprint_collisions(clutter_scene.start) == []


def test_import_and_build_print_nothing():
    code = (
        "from tests.backends.conftest import load_test_scene\n"
        "from envmanip_tamp.backends.pybullet_world import PyBulletWorld\n"
        "w = PyBulletWorld(load_test_scene())\n"
        "w.close()\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""
    assert done.stderr == ""


def test_two_worlds_have_their_own_clients(clutter_scene):
    with PyBulletWorld(clutter_scene) as a, PyBulletWorld(clutter_scene) as b:
        assert a.client._client != b.client._client
        spot = Pose2D(1.0, 1.6, 0.0)
        assert not a.footprint_collides(spot) and not b.footprint_collides(spot)
        a.set_object_pose("crate_1", spot)
        a.set_robot_joints({"RARM_JOINT0": -1.0})
        assert a.footprint_collisions(spot) == ["crate_1"]
        assert not b.footprint_collides(spot)
        assert close(b.object_pose("crate_1"), clutter_scene.movable_named("crate_1").pose)
        assert b.robot_joints()["RARM_JOINT0"] == pytest.approx(0.0)


def test_saved_restores_poses_joints_and_footprints(world, clutter_scene):
    chair = clutter_scene.movable_named("chair_1")
    before_joints = world.robot_joints()
    spot = Pose2D(2.5, 2.2, 0.3)
    with world.saved():
        world.set_object_pose("chair_1", spot)
        world.set_object_transform("bin_1", (1.0, 1.0, 0.8), (0.0, 0.0, 0.0, 1.0))
        world.set_robot_base(Pose2D(2.0, 4.5, 1.0))
        world.set_robot_joints([0.3] * len(world.joint_names))
        assert close(world.object_pose("chair_1"), spot)
        assert world.footprint_collisions(spot) == ["chair_1"]
    assert close(world.object_pose("chair_1"), chair.pose)
    assert close(world.robot_base(), clutter_scene.start)
    assert world.robot_joints() == pytest.approx(before_joints)
    assert world.footprint_collisions(spot) == []
    assert world.footprint_collisions(chair.pose) == ["chair_1"]
    position, _ = world.object_transform("bin_1")
    assert position[2] == pytest.approx(0.0)
    # The broadphase knows where restored bodies are: the robot still meets the chair there.
    world.set_robot_base(Pose2D(chair.pose.x - 0.25, chair.pose.y, 0.0))
    assert "chair_1" in {c.body_b for c in world.robot_collisions()}


def test_contacts_are_named_filtered_and_frozen(world):
    world.set_robot_base(Pose2D(2.85, 1.0, 0.0))  # walked into the middle wall
    contacts = world.robot_collisions()
    assert contacts and {c.body_b for c in contacts} == {"wall_mid"}
    assert all(c.body_a == ROBOT and c.link_a in world.scene.robot.links for c in contacts)
    assert all(c.distance < -TOLERANCE for c in contacts)
    assert len({(c.link_a, c.body_b) for c in contacts}) == len(contacts)
    with pytest.raises(dataclasses.FrozenInstanceError):
        contacts[0].distance = 0.0  # type: ignore[misc]
    assert world.robot_collisions(ignore={"wall_mid"}) == []
    # Standing clear of the wall by 1 cm is no collision.
    world.set_robot_base(Pose2D(3.0 - 0.05 - 0.18 - 0.01, 1.0, 0.0))
    assert world.robot_collisions() == []


def test_soles_may_touch_the_floor_but_not_sink(world):
    position, orientation = world.robot_base_transform()
    world.set_robot_base_transform((position[0], position[1], position[2] - 0.003), orientation)
    assert world.robot_collisions() == []
    world.set_robot_base_transform((position[0], position[1], position[2] - 0.02), orientation)
    sunk = world.robot_collisions()
    feet = {foot.link for foot in world.scene.robot.feet.values()}
    assert {c.link_a for c in sunk} == feet and {c.body_b for c in sunk} == {FLOOR}
    assert world.robot_collisions(ignore={FLOOR}) == []


def test_self_collisions_skip_adjacent_links_and_find_an_arm_in_the_waist(world):
    assert world.self_collisions() == []
    world.set_robot_joints({"RARM_JOINT1": 0.5})  # right arm swung inwards
    pairs = {(c.link_a, c.link_b) for c in world.self_collisions()}
    assert ("WAIST", "RARM_LINK5") in pairs
    assert all(c.distance < -TOLERANCE for c in world.self_collisions())
    world.set_robot_joints(world.scene.robot.nominal_posture)
    assert world.self_collisions() == []


def test_joint_setters_check_names_and_lengths(world):
    with pytest.raises(ValueError):
        world.set_robot_joints([0.0, 0.1])
    with pytest.raises(KeyError):
        world.set_robot_joints({"NO_SUCH_JOINT": 0.0})
    values = np.linspace(-0.2, 0.2, len(world.joint_names))
    world.set_robot_joints(values)
    assert list(world.robot_joints().values()) == pytest.approx(list(values))
    with pytest.raises(KeyError):
        world.set_object_pose("wall_mid", Pose2D(1.0, 1.0))  # fixed objects do not move


def test_footprint_queries(world, clutter_scene):
    chair = clutter_scene.movable_named("chair_1")
    assert world.footprint_collisions(chair.pose) == ["chair_1"]
    assert world.footprint_collides(chair.pose)
    assert not world.footprint_collides(chair.pose, ignore={"chair_1"})
    assert world.footprint_collisions(Pose2D(0.1, 2.0, 0.0)) == [BOUNDS]
    assert world.footprint_collisions(Pose2D(3.0, 1.0, 0.5)) == ["wall_mid"]
    # Robot footprint 0.36 x 0.62: touching the bound is allowed, crossing it by 2 cm is not.
    assert not world.footprint_collides(Pose2D(0.18, 2.5, 0.0))
    assert world.footprint_collisions(Pose2D(0.16, 2.5, 0.0)) == [BOUNDS]


def test_object_collides_leaves_the_object_in_place(world, clutter_scene):
    crate = clutter_scene.movable_named("crate_1")
    chair = clutter_scene.movable_named("chair_1")
    assert not world.object_collides("chair_1", chair.pose)
    assert world.object_collisions("chair_1", crate.pose) == ["crate_1"]
    assert world.object_collisions("chair_1", Pose2D(5.3, 0.6, 0.0)) == ["cabinet"]
    assert not world.object_collides("chair_1", crate.pose, ignore={"crate_1"})
    assert world.object_collisions("chair_1", Pose2D(5.9, 2.5, 0.0)) == [BOUNDS]
    assert close(world.object_pose("chair_1"), chair.pose)
    assert world.footprint_collisions(chair.pose) == ["chair_1"]


def test_a_lifted_object_collides_in_3d(world, clutter_scene):
    start = clutter_scene.start
    # The trash box held in front of the robot's chest is in collision with its arms.
    world.set_object_transform("bin_1", (start.x + 0.15, start.y, 0.75), (0.0, 0.0, 0.0, 1.0))
    hits = {c.body_b for c in world.robot_collisions()}
    assert "bin_1" in hits
    assert world.robot_collisions(ignore={"bin_1"}) == []
    contacts = world.object_contacts("bin_1")
    assert contacts and all(c.body_b == ROBOT for c in contacts)
    assert world.object_contacts("bin_1", ignore={ROBOT}) == []


def test_camera_image(world):
    image = world.camera_image(160, 120)
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert image.std() > 5.0  # not a blank picture
    close_up = world.camera_image(64, 48, target=(0.8, 0.8, 0.8), distance=1.5, yaw=0.0, pitch=-0.3)
    assert close_up.shape == (48, 64, 3)


def test_contact_dataclass_fields():
    c = Contact("a", "b", None, "L", -0.01)
    assert (c.body_a, c.body_b, c.link_a, c.link_b, c.distance) == ("a", "b", None, "L", -0.01)


def test_joint_vectors_in_another_order_are_set_by_name(world):
    """The planner's vectors are in pinocchio's joint order, which a URDF may list differently:
    a vector with its names sets the same joints as the mapping of those names."""
    names = list(reversed(world.joint_names))
    values = [0.01 * (k + 1) for k in range(len(names))]
    world.set_robot_joints(values, names)
    by_vector = world.robot_joints()
    world.set_robot_joints(dict.fromkeys(names, 0.0))
    world.set_robot_joints(dict(zip(names, values, strict=True)))
    assert by_vector == pytest.approx(world.robot_joints())
    assert by_vector[names[0]] == pytest.approx(0.01)

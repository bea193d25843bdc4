"""FclCollisionWorld: footprint queries on the floor, moving and removing objects, the URDF
collision reader and the robot's 3-D queries."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from envmanip_tamp.backends import BOUNDS, FLOOR
from envmanip_tamp.backends.fcl_collision import FLOOR_PENETRATION, FclCollisionWorld
from envmanip_tamp.backends.urdf_collision import LinkGeometry, read_urdf_collisions
from envmanip_tamp.errors import InputError
from envmanip_tamp.world.shapes import Pose2D


@pytest.fixture
def world(clutter_scene, pin_robot):
    return FclCollisionWorld(clutter_scene, pin_robot)


def test_footprint_queries(world, clutter_scene):
    start = clutter_scene.start
    assert not world.footprint_collides(start)
    assert world.footprint_collisions(start) == []
    chair = clutter_scene.movable_named("chair_1")
    assert world.footprint_collisions(chair.pose) == ["chair_1"]
    assert world.footprint_collides(chair.pose)
    assert not world.footprint_collides(chair.pose, ignore={"chair_1"})
    assert world.footprint_collisions(Pose2D(3.0, 1.0, 0.5)) == ["wall_mid"]
    assert world.footprint_collisions(Pose2D(2.0, 3.6, 0.0)) == ["pillar"]


def test_bounds_are_walls(world):
    # Footprint 0.36 along the heading: at x = 0.18 it touches the bound, at 0.16 it crosses it.
    assert not world.footprint_collides(Pose2D(0.18, 2.5, 0.0))
    assert world.footprint_collisions(Pose2D(0.16, 2.5, 0.0)) == [BOUNDS]
    assert world.footprint_collisions(Pose2D(3.0, 4.9, 0.0)) == [BOUNDS]
    assert world.footprint_collisions(Pose2D(-1.0, -1.0, 0.0)) == [BOUNDS]
    assert world.footprint_clearance(Pose2D(0.28, 2.5, 0.0)) == pytest.approx(0.10, abs=1e-6)


def test_clearance_is_the_distance_and_negative_in_collision(world, clutter_scene):
    # Facing +x, the front edge 0.18 m ahead; wall_mid's face at x = 2.95.
    pose = Pose2D(2.95 - 0.18 - 0.25, 1.0, 0.0)
    assert world.footprint_clearance(pose) == pytest.approx(0.25, abs=1e-6)
    inside = Pose2D(2.95 - 0.18 + 0.03, 1.0, 0.0)
    assert world.footprint_clearance(inside) < 0.0
    assert world.footprint_collides(inside)
    assert world.footprint_clearance(inside, ignore={"wall_mid"}) > 0.0
    # Touching by less than the tolerance is not a collision.
    touching = Pose2D(2.95 - 0.18 + 0.0005, 1.0, 0.0)
    assert not world.footprint_collides(touching)


def test_objects_move_and_can_be_treated_as_absent(world, clutter_scene):
    spot = Pose2D(1.0, 1.6, 0.2)
    assert not world.footprint_collides(spot)
    world.set_object_pose("crate_1", spot)
    assert world.object_pose("crate_1") == spot
    assert world.footprint_collisions(spot) == ["crate_1"]
    assert not world.footprint_collides(clutter_scene.movable_named("crate_1").pose)
    world.remove_object("crate_1")
    assert world.absent == {"crate_1"}
    assert not world.footprint_collides(spot)
    world.set_object_pose("crate_1", Pose2D(1.1, 1.6, 0.0))  # moving an absent object is fine
    world.restore_object("crate_1")
    assert world.footprint_collisions(spot) == ["crate_1"]
    with world.without(["crate_1", "wall_mid"]):
        assert not world.footprint_collides(spot)
        assert not world.footprint_collides(Pose2D(3.0, 1.0, 0.0))
    assert world.footprint_collides(spot) and world.footprint_collides(Pose2D(3.0, 1.0, 0.0))
    with pytest.raises(KeyError):
        world.set_object_pose("wall_mid", spot)


def test_saved_restores_poses_and_absent_objects(world, clutter_scene, pin_robot):
    crate = clutter_scene.movable_named("crate_1")
    spot = Pose2D(1.0, 1.6, 0.2)
    world.remove_object("chair_2")
    with world.saved():
        world.set_object_pose("crate_1", spot)
        world.set_object_transform("bin_1", (0.95, 0.8, 0.75), (0.0, 0.0, 0.0, 1.0))
        world.remove_object("wall_mid")
        world.restore_object("chair_2")
        assert world.footprint_collisions(spot) == ["crate_1"]
    assert world.object_pose("crate_1") == crate.pose
    assert world.footprint_collisions(crate.pose) == ["crate_1"] and not world.footprint_collides(spot)
    assert world.absent == {"chair_2"}
    assert world.footprint_collisions(Pose2D(3.0, 1.0, 0.0)) == ["wall_mid"]
    q = pin_robot.nominal_configuration(clutter_scene.start.as_tuple())
    assert world.robot_collisions(q) == []  # the trash box is back on the floor


def test_object_footprint_queries(world, clutter_scene):
    chair = clutter_scene.movable_named("chair_1")
    crate = clutter_scene.movable_named("crate_1")
    assert not world.object_footprint_collides("chair_1", chair.pose)  # never with itself
    assert world.object_footprint_collisions("chair_1", crate.pose) == ["crate_1"]
    assert not world.object_footprint_collides("chair_1", crate.pose, ignore={"crate_1"})
    assert world.object_footprint_collisions("chair_1", Pose2D(5.9, 2.5, 0.0)) == [BOUNDS]
    assert world.object_pose("chair_1") == chair.pose
    # The trash box (r 0.17) 0.1 m from wall_mid's face at x = 2.95.
    clear = world.object_footprint_clearance("bin_1", Pose2D(2.95 - 0.27, 1.0, 0.0))
    assert clear == pytest.approx(0.10, abs=1e-6)


def test_urdf_collisions_are_read(clutter_scene):
    parts = read_urdf_collisions(clutter_scene.robot.urdf_path)
    assert len(parts) == 35
    assert {p.kind for p in parts} == {"box", "cylinder", "sphere"}
    assert {p.link for p in parts} <= set(clutter_scene.robot.links)
    waist = [p for p in parts if p.link == "WAIST"]
    assert waist[0] == LinkGeometry("WAIST", "box", (0.2, 0.26, 0.18), (0.0, 0.0, 0.07), (0.0, 0.0, 0.0))


def test_unsupported_urdf_geometry_is_an_input_error(tmp_path):
    urdf = tmp_path / "mesh.urdf"
    urdf.write_text(textwrap.dedent("""\
        <robot name="m"><link name="base"><collision><geometry><mesh filename="a.stl"/></geometry>
        </collision></link></robot>"""))
    with pytest.raises(InputError, match="unsupported collision geometry <mesh>"):
        read_urdf_collisions(urdf)


def test_lowest_point_of_turned_primitives():
    box = LinkGeometry("l", "box", (0.2, 0.4, 0.6))
    tilt = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)  # 90 deg about x
    assert box.lowest_z(np.eye(3), np.array([0, 0, 1.0])) == pytest.approx(0.7)
    assert box.lowest_z(tilt, np.array([0, 0, 1.0])) == pytest.approx(0.8)
    cylinder = LinkGeometry("l", "cylinder", (0.1, 0.5))
    assert cylinder.lowest_z(tilt, np.array([0, 0, 1.0])) == pytest.approx(0.9)
    assert LinkGeometry("l", "sphere", (0.3,)).lowest_z(tilt, np.zeros(3)) == pytest.approx(-0.3)


def test_robot_standing_at_the_start_is_free(world, pin_robot, clutter_scene):
    q = pin_robot.nominal_configuration(clutter_scene.start.as_tuple())
    assert world.robot_collisions(q) == []
    assert world.robot_object_distance(q, "chair_1") > 0.3


def test_robot_in_a_wall_and_sinking_into_the_floor(world, pin_robot):
    q = pin_robot.nominal_configuration((2.85, 1.0, 0.0))
    assert world.robot_collisions(q) == ["wall_mid"]
    assert ("CHEST_LINK1", "wall_mid") in world.robot_link_collisions(q)
    assert world.robot_collisions(q, ignore={"wall_mid"}) == []
    assert world.robot_object_distance(q, "wall_mid") < 0.0
    q = pin_robot.nominal_configuration((0.8, 0.8, 0.0))
    q[2] -= FLOOR_PENETRATION / 2
    assert world.robot_collisions(q) == []
    q[2] -= 0.02
    assert world.robot_collisions(q) == [FLOOR]
    assert world.robot_collisions(q, ignore={FLOOR}) == []


def test_robot_hits_a_lifted_object(world, pin_robot, clutter_scene):
    start = clutter_scene.start
    q = pin_robot.nominal_configuration(start.as_tuple())
    world.set_object_transform("bin_1", (start.x + 0.15, start.y, 0.75), (0.0, 0.0, 0.0, 1.0))
    assert world.robot_collisions(q) == ["bin_1"]
    assert world.object_pose("bin_1") == Pose2D(start.x + 0.15, start.y, 0.0)
    turned = (0.0, 0.0, math.sin(0.25), math.cos(0.25))
    world.set_object_transform("bin_1", (4.0, 4.0, 0.5), turned)
    assert world.object_pose("bin_1").yaw == pytest.approx(0.5)
    assert world.robot_collisions(q) == []


def test_without_a_robot_only_floor_queries_work(clutter_scene):
    world = FclCollisionWorld(clutter_scene)
    assert not world.footprint_collides(clutter_scene.start)
    with pytest.raises(ValueError):
        world.robot_collisions(np.zeros(37))


ABORTING_PAIR = textwrap.dedent("""
    import math, sys
    import numpy as np
    import fcl
    # the trash box and robot footprint poses on which FCL's signed distance (libccd EPA) threw a
    # C++ exception that aborted the planner (corpus scene rooms_023)
    def transform(yaw, x, y):
        c, s = math.cos(yaw), math.sin(yaw)
        return fcl.Transform(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, 0.5]))
    cylinder = fcl.CollisionObject(fcl.Cylinder(0.17, 1.0), transform(-math.pi / 6, 12.0, 4.3810127018922191411))
    robot = fcl.CollisionObject(fcl.Box(0.36, 0.62, 1.0),
                                transform(-0.3490658503988659, 11.671107582724934204, 4.5007197520562032267))
    print(fcl.distance(cylinder, robot, fcl.DistanceRequest(enable_signed_distance=False), fcl.DistanceResult()))
""")


def test_the_planners_footprint_distance_query_survives_the_pair_that_aborted_fcl(tmp_path):
    import subprocess
    import sys

    script = tmp_path / "pair.py"
    script.write_text(ABORTING_PAIR)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr[-500:]
    assert float(done.stdout.strip().splitlines()[-1]) < 0.0  # they overlap: reported, not a crash


def test_footprint_clearance_is_unsigned_by_default(world, clutter_scene):
    chair = clutter_scene.movable_named("chair_1")
    assert world.footprint_clearance(chair.pose) == -1.0  # overlapping: no depth computed
    assert world.footprint_clearance(chair.pose, signed=True) < 0.0


# --- a carried object in 3-D (`FclCollisionWorld.carried_collisions`) ----------------------------

def _carried_world():
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
    from tests.plan.conftest import fixture_scene

    scene = fixture_scene("validate_doorway")
    robot = PinocchioRobot(scene.robot)
    return FclCollisionWorld(scene, robot), robot


def test_a_carried_object_where_it_stands_touches_nothing():
    world, _ = _carried_world()
    assert world.carried_collisions("chair_1", np.eye(3), np.array([3.0, 2.0, 0.0])) == []


def test_a_carried_object_in_a_wall_is_found_in_3d_only_above_its_parts():
    world, _ = _carried_world()
    assert world.carried_collisions("chair_1", np.eye(3), np.array([3.0, 0.9, 0.0])) == ["wall_south"]
    # lifted above the 2 m wall, the parts clear it though the footprint would not
    assert world.carried_collisions("chair_1", np.eye(3), np.array([3.0, 0.9, 2.1])) == []


def test_a_carried_object_in_the_robot_names_its_links_but_the_ignored_ones():
    world, robot = _carried_world()
    q = robot.nominal_configuration((1.0, 2.0, 0.0))
    hits = world.carried_collisions("chair_1", np.eye(3), np.array([1.0, 2.0, 0.0]), q=q)
    assert "robot link RLEG_LINK2" in hits and all(h.startswith("robot link ") for h in hits)
    links = {h.removeprefix("robot link ") for h in hits}
    assert world.carried_collisions("chair_1", np.eye(3), np.array([1.0, 2.0, 0.0]), q=q,
                                    ignore_links=links) == []


def test_a_moved_posture_touches_what_the_moved_configuration_touches(world, pin_robot, clutter_scene):
    # A bent, arms-out posture (not the nominal one), carried rigidly over a grid of floor poses
    # across the cluttered scene: the one-FK check gives robot_collisions' answer at every pose.
    from envmanip_tamp.backends.pinocchio_robot import move_configuration

    rng = np.random.default_rng(3)
    source = Pose2D(1.0, 1.0, 0.4)
    q = pin_robot.nominal_configuration(source.as_tuple())
    lower, upper = pin_robot.model.lowerPositionLimit[7:], pin_robot.model.upperPositionLimit[7:]
    q[7:] = np.clip(q[7:] + rng.uniform(-0.6, 0.6, q.size - 7), lower, upper)
    moved = world.moved_posture(q, source)
    (x0, y0), (x1, y1) = clutter_scene.bounds
    answers = set()
    for x in np.linspace(x0, x1, 13):
        for y in np.linspace(y0, y1, 9):
            for yaw in (-2.0, 0.0, 1.3):
                pose = Pose2D(float(x), float(y), yaw)
                expected = world.robot_collisions(move_configuration(q, source, pose), ignore={"chair_1"})
                assert moved.collisions(pose, ignore={"chair_1"}) == expected, pose
                answers.add(bool(expected))
    assert answers == {True, False}  # both kinds of pose were met
    q[2] -= 0.05  # sunk into the floor: every pose touches it
    assert world.moved_posture(q, source).collisions(Pose2D(0.5, 3.0, 0.0)) == [FLOOR] + world.robot_collisions(
        move_configuration(q, source, Pose2D(0.5, 3.0, 0.0)), ignore={FLOOR})

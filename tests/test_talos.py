"""The second built-in robot, PAL's TALOS from example-robot-data (`geometry/robots/talos.yaml`):
its description against the model, the planning copy of its URDF, the shipped reachable area,
PyBullet with its meshes, a scene naming it without the extra, and a solve on its scene."""

from __future__ import annotations

import importlib.metadata
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.cli import main
from envmanip_tamp.world import robot_packages
from envmanip_tamp.world.robot import load_robot_description
from envmanip_tamp.world.robot_packages import package_share, planning_urdf
from tests.conftest import DOMAIN, GEOMETRY, SCENES

TALOS_YAML = GEOMETRY / "robots" / "talos.yaml"
SCENE = SCENES / "paper_lab_wide.yaml"
REFERENCE = "package://example-robot-data/robots/talos_data/robots/talos_reduced.urdf"
MISSING = ("'talos' needs the optional package example-robot-data "
           "(pip install 'envmanip-tamp[robots]')")

needs_data = pytest.mark.skipif(package_share("example-robot-data") is None,
                                reason="needs the extra envmanip-tamp[robots] (example-robot-data)")


@pytest.fixture(scope="module")
def talos():
    return load_robot_description(TALOS_YAML, allowed_roots=[GEOMETRY])


@pytest.fixture(scope="module")
def robot(talos):
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot

    return PinocchioRobot(talos)


# --- without the extra ----------------------------------------------------------------------

@pytest.fixture
def without_data(monkeypatch):
    """example-robot-data looks uninstalled to the package lookup."""
    real = importlib.metadata.distribution

    def distribution(name: str):
        if name == "example-robot-data":
            raise importlib.metadata.PackageNotFoundError(name)
        return real(name)

    monkeypatch.setattr(robot_packages.importlib.metadata, "distribution", distribution)


@pytest.mark.parametrize("command", ["check", "solve"])
def test_a_scene_naming_talos_without_the_extra_is_one_error_line_and_exit_2(
        command, without_data, tmp_path, capsys):
    out = tmp_path / "plan.json"
    args = [command, str(DOMAIN), str(SCENE)] + (["-o", str(out)] if command == "solve" else [])
    assert main(args) == 2
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [f"error: {SCENE}: robot.model: {MISSING}"]
    assert "Traceback" not in captured.err and not out.exists()


def test_a_description_naming_a_missing_package_says_what_to_install(without_data):
    with pytest.raises(robot_packages.MissingRobotPackage) as error:
        load_robot_description(TALOS_YAML, allowed_roots=[GEOMETRY])
    assert error.value.package == "example-robot-data"
    assert error.value.install == "envmanip-tamp[robots]"
    assert str(error.value).startswith(f"{TALOS_YAML}: urdf: needs the optional package")


def test_bad_package_references_are_input_errors():
    for bad in ("package://", "package://example-robot-data", "package://x/../../etc/passwd"):
        with pytest.raises(ValueError):
            robot_packages.split_reference(bad)


# --- the description against the model -----------------------------------------------------

@needs_data
def test_talos_has_32_joints_with_the_urdf_limits(talos):
    assert talos.name == "talos" and talos.root_link == "base_link"
    assert len(talos.joints) == 32
    groups = {"leg_left": 6, "leg_right": 6, "torso": 2, "head": 2, "arm_left": 7,
              "arm_right": 7, "gripper_left": 1, "gripper_right": 1}
    for prefix, count in groups.items():
        assert sum(j.name.startswith(prefix) for j in talos.joints) == count, prefix
    knee = talos.joint("leg_left_4_joint")
    assert (knee.lower, knee.upper) == (0.0, 2.618)
    assert talos.hands["right"].gripper_joint == "gripper_right_joint"
    assert talos.walking is not None


@needs_data
def test_joint_vectors_mean_the_same_in_pinocchio_and_in_the_description(talos, robot):
    # the planning copy lists the joints in pinocchio's order, so a q[7:] given to PyBullet
    # by position (PyBulletWorld.set_robot_joints) sets the joints pinocchio means
    assert robot.joint_names == talos.joint_names


@needs_data
def test_nominal_posture_is_the_srdf_half_sitting_with_level_soles(talos):
    share = package_share("example-robot-data")
    srdf = ET.parse(share / "robots" / "talos_data" / "srdf" / "talos.srdf").getroot()
    state = next(s for s in srdf.iter("group_state") if s.get("name") == "half_sitting")
    values = {j.get("name"): [float(v) for v in j.get("value").split()] for j in state.iter("joint")}
    assert values.pop("root_joint")[2] == pytest.approx(talos.base_height, abs=1e-6)
    zeroed = {"torso_2_joint", "leg_left_6_joint", "leg_right_6_joint"}  # documented in talos.yaml
    for name, (value,) in values.items():
        expected = 0.0 if name in zeroed else value
        assert talos.nominal_posture[name] == pytest.approx(expected, abs=1e-9), name
        assert abs(value - expected) < 0.007, name


@needs_data
def test_soles_stand_flat_on_the_floor_where_the_walking_section_says(talos, robot):
    q = robot.nominal_configuration()
    walking = talos.walking
    for side, sign in (("right", -1.0), ("left", 1.0)):
        sole = robot.frame_placement(q, robot.sole_frame(side))
        assert sole.translation[2] == pytest.approx(0.0, abs=1e-5)
        assert np.allclose(sole.rotation, np.eye(3), atol=1e-6)
        assert sole.translation[0] == pytest.approx(walking.sole_forward, abs=1e-4)
        assert sole.translation[1] == pytest.approx(sign * walking.foot_separation / 2, abs=1e-4)
    assert robot.com(q)[2] == pytest.approx(walking.com_height, abs=1e-4)
    assert robot.total_mass() == pytest.approx(90.27, abs=0.01)


@needs_data
def test_walking_footprint_covers_the_robot_in_the_nominal_posture(talos, robot):
    from envmanip_tamp.backends.urdf_collision import read_urdf_collisions

    q = robot.nominal_configuration()
    corners = []
    for part in read_urdf_collisions(talos.urdf_path):
        placement = robot.frame_placement(q, part.link)
        half = (np.asarray(part.size) / 2 if part.kind == "box"
                else np.array([part.size[0], part.size[0], part.size[-1] / 2]))
        for signs in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T:
            corners.append(placement.act(part.rotation() @ (half * signs) + np.asarray(part.xyz)))
    extent = np.abs(np.array(corners)[:, :2]).max(axis=0)
    length, width = talos.footprint
    assert extent[0] <= length / 2 + 1e-3 and extent[1] <= width / 2 + 1e-3
    assert extent[0] > length / 2 - 0.02 and extent[1] > width / 2 - 0.02  # and is not loose


# --- the planning copy of the URDF ----------------------------------------------------------

@needs_data
def test_planning_copy_has_box_collisions_and_relative_meshes_that_open(tmp_path):
    path = planning_urdf(REFERENCE, TALOS_YAML, tmp_path)
    assert path.parent == tmp_path and (tmp_path / "example-robot-data").is_symlink()
    root = ET.parse(path).getroot()
    for collision in root.iter("collision"):
        assert collision.find("geometry/mesh") is None
    meshes = [m.get("filename") for m in root.iter("mesh")]
    assert meshes and all(m.startswith("example-robot-data/") for m in meshes)
    assert all((tmp_path / m).is_file() for m in meshes)
    assert all(m.lower().endswith(".stl") for m in meshes)  # PyBullet loads STL, not DAE


@needs_data
def test_planning_copy_does_not_depend_on_where_the_package_is(tmp_path):
    first = planning_urdf(REFERENCE, TALOS_YAML, tmp_path / "a").read_bytes()
    second = planning_urdf(REFERENCE, TALOS_YAML, tmp_path / "b").read_bytes()
    assert first == second
    assert str(package_share("example-robot-data")).encode() not in first


@needs_data
def test_a_wrist_sensor_rides_with_the_wrist_link(tmp_path):
    root = ET.parse(planning_urdf(REFERENCE, TALOS_YAML, tmp_path)).getroot()
    links = {link.get("name"): link for link in root.iter("link")}
    assert not links["wrist_left_ft_link"].findall("collision")
    assert len(links["arm_left_7_link"].findall("collision")) > 1


@needs_data
def test_planning_copy_has_the_convex_hull_of_each_collision_mesh_inside_its_box(tmp_path):
    from envmanip_tamp.backends.urdf_collision import read_urdf_collisions

    path = planning_urdf(REFERENCE, TALOS_YAML, tmp_path)
    hulls = robot_packages.read_hulls(path)
    parts = read_urdf_collisions(path)
    counts: dict[str, int] = {}
    boxed = 0
    for part in parts:  # a box made of a mesh has its hull, inside it (a primitive has none)
        k = counts[part.link] = counts.get(part.link, -1) + 1
        hull = hulls.get((part.link, k))
        if hull is None:
            continue
        boxed += 1
        assert part.kind == "box" and hull.shape[1] == 3 and len(hull) >= 4
        assert np.all(np.abs(hull) <= np.asarray(part.size) / 2 + 1e-6)
        assert np.any(np.isclose(np.abs(hull), np.asarray(part.size) / 2, atol=1e-5))  # touches its box
    upstream = ET.parse(package_share("example-robot-data") / REFERENCE.split("example-robot-data/")[1]).getroot()
    meshes = sum(1 for c in upstream.iter("collision") if c.find("geometry/mesh") is not None)
    assert boxed == len(hulls) == meshes > 30


@needs_data
def test_self_collision_is_tested_on_the_hulls_a_flexed_hip_clears(talos, robot):
    """At a hip pitch of -0.8 rad the bounding boxes of the pelvis and the thigh overlap by
    centimetres, their meshes' convex hulls are apart: FCL's self-collision test, the
    planner's and the validator's, finds nothing."""
    import fcl

    from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
    from envmanip_tamp.world.scene import load_scene
    from tests.conftest import BUILTIN_TYPES

    scene = load_scene(SCENE, movable_types=BUILTIN_TYPES, geometry_roots=(GEOMETRY.resolve(),))
    world = FclCollisionWorld(scene, robot)
    assert ("base_link", "leg_left_3_link") in world.self_collision_pairs()
    q = robot.nominal_configuration((1.0, 1.0, 0.0))
    q[7 + list(robot.joint_names).index("leg_left_3_joint")] = -0.8
    rotation, translation = world._part_transforms(q)
    boxes = [i for i, p in enumerate(world._link_parts) if p.link in ("base_link", "leg_left_3_link")]
    a, b = (i for i in boxes)
    for i in (a, b):
        world._robot_parts_exact[i].setTransform(fcl.Transform(rotation[i], translation[i]))
    overlap = fcl.collide(world._robot_parts_exact[a], world._robot_parts_exact[b], fcl.CollisionRequest(),
                          fcl.CollisionResult())
    assert overlap  # the boxes
    assert ("base_link", "leg_left_3_link") not in world.robot_self_collisions(q)  # the hulls


def test_stl_reader_reads_binary_and_ascii(tmp_path):
    ascii_stl = tmp_path / "a.stl"
    ascii_stl.write_text("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                         "vertex 0 2 0.5\nendloop\nendfacet\nendsolid t\n")
    assert robot_packages.read_stl_vertices(ascii_stl).max(axis=0).tolist() == [1.0, 2.0, 0.5]
    binary = tmp_path / "b.stl"
    triangle = np.array([0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 2, 0.5], dtype="<f4").tobytes()
    binary.write_bytes(b"\0" * 80 + (1).to_bytes(4, "little") + triangle + b"\0\0")
    assert robot_packages.read_stl_vertices(binary).max(axis=0).tolist() == [1.0, 2.0, 0.5]


# --- the reachable area, PyBullet -----------------------------------------------------------

@needs_data
def test_the_shipped_reachable_area_is_talos_own(talos):
    from envmanip_tamp.samplers.reach_map import ReachGrid, cache_key
    from envmanip_tamp.samplers.reachable_area import load_reachable_area, shipped_path

    path = shipped_path(talos)
    assert path == GEOMETRY / "robots" / "talos.reachable.npz"
    area = load_reachable_area(path, cache_key(talos, ReachGrid()))
    assert area is not None, "stale: run tools/build_reachable_area.py talos --ship"
    assert area.count("right") > 20000 and area.count("left") > 20000


@needs_data
def test_pybullet_loads_talos_with_its_meshes():
    from envmanip_tamp.backends.bullet_client import pybullet
    from envmanip_tamp.backends.pybullet_world import PyBulletWorld
    from envmanip_tamp.inputs import load_inputs

    scene = load_inputs(DOMAIN, SCENE).scene
    with PyBulletWorld(scene) as world:
        shapes = world.client.getVisualShapeData(world._robot)  # the world's own body id
        meshes = [Path(s[4].decode()) for s in shapes if s[2] == pybullet.GEOM_MESH]
        assert len(meshes) > 30 and all(m.is_file() for m in meshes)
        assert not world.self_collisions()  # the nominal posture


# --- planning on its scene ------------------------------------------------------------------

@needs_data
@pytest.mark.slow  # two solves of a 14 m x 11 m lab, then their validation: a minute or two
@pytest.mark.parametrize("strategy", ["task-graph", "backtrack"])
def test_talos_solves_paper_lab_wide_and_the_plan_validates(strategy, tmp_path):
    out = tmp_path / "plan.json"
    assert main(["solve", str(DOMAIN), str(SCENE), "--strategy", strategy, "-q",
                 "--time-limit", "300", "-o", str(out)]) == 0
    plan = json.loads(out.read_text())
    assert plan["status"] == "solved"
    assert plan["displaced"] == ["brown_box_5", "red_chair_2", "red_chair_3"]
    assert len(plan["joint_names"]) == 32
    assert main(["validate", str(DOMAIN), str(SCENE), str(out), "-q"]) == 0
    assert math.isfinite(plan["metrics"]["planning_time_s"])

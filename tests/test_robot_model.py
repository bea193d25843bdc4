"""The built-in robot hrp2: URDF, description file, loader and pinocchio model.

The URDF is checked in both engines (pinocchio with a free flyer, PyBullet DIRECT) against
the description and against HRP-2's published figures; the loader is made to reject every
kind of bad description file.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import importlib.util
import math
import os
import shutil
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot, convex_hull, polygon_margin
from envmanip_tamp.errors import InputError
from envmanip_tamp.world.robot import (
    RobotDescription,
    builtin_robot_names,
    builtin_robot_path,
    load_robot_description,
)

REPO = Path(__file__).resolve().parent.parent
GEOMETRY = REPO / "geometry"
ROBOT_YAML = GEOMETRY / "robots" / "hrp2.yaml"
ROBOT_URDF = GEOMETRY / "robots" / "hrp2.urdf"

EXPECTED_JOINTS = {
    *(f"{side}LEG_JOINT{i}" for side in "RL" for i in range(6)),
    *(f"{side}ARM_JOINT{i}" for side in "RL" for i in range(6)),
    "CHEST_JOINT0", "CHEST_JOINT1", "HEAD_JOINT0", "HEAD_JOINT1", "RHAND_JOINT0", "LHAND_JOINT0",
}
HEIGHT = 1.54   # m, HRP-2's standing height
MASS = 58.0     # kg, HRP-2's mass with batteries


@contextlib.contextmanager
def quiet_native_output():
    """Send file descriptors 1 and 2 to /dev/null: PyBullet's C code prints its build banner
    (and "argv[0]=" on connecting) there, on stdout or stderr depending on the build."""
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "w") as devnull:
            for fd in saved:
                os.dup2(devnull.fileno(), fd)
        yield
    finally:
        libc.fflush(None)  # C stdio may hold the text in its buffer: drop it first
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)


# --- fixtures --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def description() -> RobotDescription:
    return load_robot_description(ROBOT_YAML, allowed_roots=[GEOMETRY])


@pytest.fixture(scope="module")
def robot(description) -> PinocchioRobot:
    return PinocchioRobot(description)


@pytest.fixture(scope="module")
def nominal_q(robot) -> np.ndarray:
    return robot.nominal_configuration((0.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def bullet(description):
    """(client, body, joint names by index): hrp2 in nominal posture, WAIST at base_height."""
    with quiet_native_output():
        pybullet = importlib.import_module("pybullet")
        bullet_client = importlib.import_module("pybullet_utils.bullet_client")
        client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        body = client.loadURDF(str(description.urdf_path), basePosition=[0, 0, description.base_height],
                               flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
    names = [client.getJointInfo(body, i)[1].decode() for i in range(client.getNumJoints(body))]
    for index, name in enumerate(names):
        client.resetJointState(body, index, description.nominal_posture[name])
    yield client, body, names
    client.disconnect()


def urdf_joints() -> dict[str, ET.Element]:
    return {j.get("name"): j for j in ET.parse(ROBOT_URDF).getroot().findall("joint")}


def collision_points(robot: PinocchioRobot, q: np.ndarray) -> np.ndarray:
    """World points (m) bounding every collision shape of the URDF at ``q`` (exact extremes
    for boxes and spheres along the world axes, cylinder rims sampled every 2 degrees)."""
    points = []
    angles = np.radians(np.arange(0.0, 360.0, 2.0))
    for link in ET.parse(ROBOT_URDF).getroot().findall("link"):
        placement = robot.frame_placement(q, link.get("name"))
        for collision in link.findall("collision"):
            origin = collision.find("origin")
            xyz = np.array([float(v) for v in origin.get("xyz").split()])
            rpy = np.array([float(v) for v in origin.get("rpy").split()])
            shape = placement * pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)
            geometry = collision.find("geometry")[0]
            if geometry.tag == "box":
                half = np.array([float(v) for v in geometry.get("size").split()]) / 2
                local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                                  for sz in (-1, 1)]) * half
            elif geometry.tag == "cylinder":
                r, h = float(geometry.get("radius")), float(geometry.get("length"))
                rim = np.column_stack([r * np.cos(angles), r * np.sin(angles)])
                local = np.vstack([np.column_stack([rim, np.full(len(rim), z)])
                                   for z in (-h / 2, h / 2)])
            else:
                assert geometry.tag == "sphere", geometry.tag
                local = np.zeros((1, 3))
                r = float(geometry.get("radius"))
                points.append(shape.translation + r * np.vstack([np.eye(3), -np.eye(3)]))
            points.append(local @ shape.rotation.T + shape.translation)
    return np.vstack(points)


# --- the model in both engines ---------------------------------------------------------------

def test_urdf_is_what_the_generator_writes(monkeypatch):
    spec = importlib.util.spec_from_file_location("make_hrp2_urdf",
                                                  REPO / "tools" / "make_hrp2_urdf.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # dataclasses look their module up
    spec.loader.exec_module(module)
    assert ROBOT_URDF.read_text(encoding="utf-8") == module.render_urdf()


def test_description_matches_contract(description):
    assert description.name == "hrp2"
    assert description.root_link == "WAIST"
    assert description.urdf_path == ROBOT_URDF.resolve()
    assert description.source == ROBOT_YAML
    assert description.footprint == (0.36, 0.62)
    assert set(description.joint_names) == EXPECTED_JOINTS
    assert len(description.joint_names) == 30
    assert list(description.nominal_posture) == list(description.joint_names)
    assert description.hands["right"].gripper_joint == "RHAND_JOINT0"
    assert description.feet["left"].link == "LLEG_LINK5"
    with pytest.raises(TypeError):
        description.nominal_posture["RLEG_JOINT3"] = 0.0  # read-only


def test_pinocchio_free_flyer_dimensions(robot, description):
    assert robot.nq == 7 + 30 and robot.nv == 6 + 30
    assert set(robot.joint_names) == EXPECTED_JOINTS
    # The URDF is written in pinocchio's joint order, so the orders coincide for hrp2.
    assert robot.joint_names == description.joint_names
    assert robot.model.frames[robot.frame_id("WAIST")].parentJoint == 1  # the free flyer


def test_same_joints_and_limits_in_both_engines(bullet, robot, description):
    client, body, names = bullet
    assert names == list(description.joint_names)
    model = robot.model
    for index, name in enumerate(names):
        info = client.getJointInfo(body, index)
        joint = description.joint(name)
        assert info[2] == 0, f"{name} is not revolute in PyBullet"
        assert info[8:12] == pytest.approx((joint.lower, joint.upper, joint.effort, joint.velocity))
        jid = model.getJointId(name)
        iq, iv = model.idx_qs[jid], model.idx_vs[jid]
        assert model.lowerPositionLimit[iq] == pytest.approx(joint.lower)
        assert model.upperPositionLimit[iq] == pytest.approx(joint.upper)
        assert model.effortLimit[iv] == pytest.approx(joint.effort)
        assert model.velocityLimit[iv] == pytest.approx(joint.velocity)
        assert joint.lower < joint.upper and joint.effort > 0 and joint.velocity > 0
    lower, upper = robot.joint_limits()
    assert lower == pytest.approx([j.lower for j in description.joints])
    assert upper == pytest.approx([j.upper for j in description.joints])


def test_published_joint_ranges(description):
    degrees = {j.name: (round(math.degrees(j.lower)), round(math.degrees(j.upper)))
               for j in description.joints}
    assert degrees["RLEG_JOINT0"] == (-45, 30)
    assert degrees["RLEG_JOINT1"] == (-35, 20)
    assert degrees["RLEG_JOINT2"] == (-125, 42)
    assert degrees["RLEG_JOINT3"] == (0, 150)
    assert degrees["RLEG_JOINT4"] == (-75, 42)
    assert degrees["RLEG_JOINT5"] == (-20, 35)
    assert degrees["CHEST_JOINT1"] == (-5, 60)
    assert degrees["RARM_JOINT0"] == (-180, 60)
    assert degrees["RARM_JOINT1"] == (-95, 10)
    assert degrees["RARM_JOINT3"] == (-135, 0)


def test_left_right_mirror(description):
    """Reflecting in the x-z plane keeps pitch (y) ranges, mirrors roll and yaw (x, z) ones."""
    elements = urdf_joints()
    links = {link.get("name"): link for link in ET.parse(ROBOT_URDF).getroot().findall("link")}
    pairs = [(n, "L" + n[1:]) for n in description.joint_names if n.startswith("R")]
    assert len(pairs) == 6 + 6 + 1
    for right, left in pairs:
        r, l = description.joint(right), description.joint(left)
        axis = elements[right].find("axis").get("xyz")
        assert elements[left].find("axis").get("xyz") == axis
        if axis == "0 1 0":
            assert (l.lower, l.upper) == pytest.approx((r.lower, r.upper))
        else:
            assert (l.lower, l.upper) == pytest.approx((-r.upper, -r.lower))
        assert (l.effort, l.velocity) == (r.effort, r.velocity)
        rx, ry, rz = (float(v) for v in elements[right].find("origin").get("xyz").split())
        lxyz = [float(v) for v in elements[left].find("origin").get("xyz").split()]
        assert lxyz == pytest.approx([rx, -ry, rz])
        r_link = links[elements[right].find("child").get("link")]
        l_link = links[elements[left].find("child").get("link")]
        assert r_link.find("inertial/mass").get("value") == l_link.find("inertial/mass").get("value")


def test_total_mass_in_both_engines(bullet, robot):
    client, body, names = bullet
    bullet_mass = sum(client.getDynamicsInfo(body, i)[0] for i in range(-1, len(names)))
    assert robot.total_mass() == pytest.approx(MASS, abs=2.0)
    assert bullet_mass == pytest.approx(robot.total_mass(), abs=1e-6)


def test_inertias_are_physical():
    for link in ET.parse(ROBOT_URDF).getroot().findall("link"):
        attrs = link.find("inertial/inertia").attrib
        inertia = np.array([[float(attrs[f"i{a}{b}" if f"i{a}{b}" in attrs else f"i{b}{a}"])
                             for b in "xyz"] for a in "xyz"])
        moments = np.linalg.eigvalsh(inertia)
        assert moments.min() > 0, link.get("name")
        assert moments.sum() - 2 * moments.max() >= -1e-12, link.get("name")  # triangle rule
        assert float(link.find("inertial/mass").get("value")) > 0


def test_links_agree_between_engines(bullet, robot, nominal_q):
    """Same link frames and centre of mass in PyBullet and pinocchio in the nominal posture."""
    client, body, names = bullet
    total, weighted = 0.0, np.zeros(3)
    for index in range(-1, len(names)):
        mass = client.getDynamicsInfo(body, index)[0]
        if index < 0:
            com = client.getBasePositionAndOrientation(body)[0]
        else:
            state = client.getLinkState(body, index, computeForwardKinematics=True)
            com, frame = state[0], state[4]
            link = client.getJointInfo(body, index)[12].decode()
            assert frame == pytest.approx(robot.frame_placement(nominal_q, link).translation,
                                          abs=1e-6)
        total += mass
        weighted += mass * np.asarray(com)
    assert weighted / total == pytest.approx(robot.com(nominal_q), abs=1e-6)


# --- standing in the nominal posture ---------------------------------------------------------

def test_nominal_posture_within_limits(description, robot):
    lower, upper = robot.joint_limits()
    q = robot.nominal_configuration()
    assert np.all(q[7:] >= lower) and np.all(q[7:] <= upper)
    for joint in description.joints:
        assert joint.contains(description.nominal_posture[joint.name])


def test_soles_flat_on_the_floor(robot, nominal_q, description):
    """base_height puts both soles at z = 0 (+-1 mm), level, in the nominal posture."""
    for side, pose in robot.foot_sole_poses(nominal_q).items():
        assert pose.translation[2] == pytest.approx(0.0, abs=1e-3), side
        assert pose.rotation[:, 2] == pytest.approx([0.0, 0.0, 1.0], abs=1e-6), side
    for side, corners in robot.sole_corners(nominal_q).items():
        assert corners[:, 2] == pytest.approx(np.zeros(4), abs=1e-3), side
    # And so, read the other way: FK gives the base height within 1 mm.
    sole_z = np.mean([p.translation[2] for p in robot.foot_sole_poses(nominal_q).values()])
    assert description.base_height - sole_z == pytest.approx(description.base_height, abs=1e-3)


def test_nominal_standing_height(robot, nominal_q, bullet):
    points = collision_points(robot, nominal_q)
    assert points[:, 2].min() == pytest.approx(0.0, abs=1e-3)  # nothing below the soles
    assert points[:, 2].max() - points[:, 2].min() == pytest.approx(HEIGHT, abs=0.03)
    client, body, names = bullet
    boxes = np.array([client.getAABB(body, i) for i in range(-1, len(names))
                      if client.getCollisionShapeData(body, i)])
    bottom, top = boxes[:, 0, 2].min(), boxes[:, 1, 2].max()
    assert bottom == pytest.approx(0.0, abs=3e-3)  # PyBullet pads AABBs by a small margin
    assert top - bottom == pytest.approx(HEIGHT, abs=0.03)


def test_body_inside_walking_footprint(robot, description):
    """Seen from above, the nominal robot fits its walking footprint centred on the base."""
    for yaw in (0.0, 0.7):
        q = robot.nominal_configuration((1.0, -2.0, yaw))
        points = collision_points(robot, q)[:, :2] - (1.0, -2.0)
        c, s = math.cos(yaw), math.sin(yaw)
        local = points @ np.array([[c, -s], [s, c]])  # into the base's heading frame
        length, width = description.footprint
        assert np.abs(local[:, 0]).max() <= length / 2
        assert np.abs(local[:, 1]).max() <= width / 2


def test_com_over_support_polygon(robot):
    for pose in ((0.0, 0.0, 0.0), (2.5, -1.0, 2.0)):
        q = robot.nominal_configuration(pose)
        polygon = robot.support_polygon(q)
        assert polygon.shape[1] == 2 and len(polygon) >= 4
        assert robot.com_margin(q) >= 0.02
        assert polygon_margin(polygon, robot.com(q)[:2]) == pytest.approx(robot.com_margin(q))
        for corners in robot.sole_corners(q).values():
            for corner in corners[:, :2]:
                assert polygon_margin(polygon, corner) >= -1e-9


def test_no_self_contact_in_nominal_posture(bullet):
    """Links that are not parent and child are at least 2 mm apart."""
    client, body, names = bullet
    parent = {i: client.getJointInfo(body, i)[16] for i in range(len(names))}
    for a in range(-1, len(names)):
        for b in range(a + 1, len(names)):
            if parent[b] == a:
                continue
            close = client.getClosestPoints(body, body, 0.002, linkIndexA=a, linkIndexB=b)
            assert not close, (a, b)


# --- the PinocchioRobot API -------------------------------------------------------------------

def test_configuration_layout(robot, description):
    q = robot.configuration((1.0, 2.0, math.pi / 2), {"RARM_JOINT3": -1.0})
    assert q.shape == (37,)
    assert q[:3] == pytest.approx([1.0, 2.0, description.base_height])
    assert q[3:7] == pytest.approx([0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    joints = robot.joint_positions(q)
    assert joints["RARM_JOINT3"] == -1.0
    assert joints["RLEG_JOINT3"] == description.nominal_posture["RLEG_JOINT3"]
    base = robot.frame_placement(q, "WAIST")
    assert base.rotation[:, 0] == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)  # heading +y
    vector = np.arange(30) * 0.01
    assert robot.configuration((0, 0, 0), vector)[7:] == pytest.approx(vector)
    with pytest.raises(ValueError):
        robot.configuration((0, 0, 0), {"RARM_JOINT6": 0.0})
    with pytest.raises(ValueError):
        robot.configuration((0, 0, 0), np.zeros(29))
    with pytest.raises(ValueError):
        robot.frame_placement(q, "NO_SUCH_LINK")
    neutral = robot.neutral_configuration()
    assert neutral[:7] == pytest.approx([0, 0, 0, 0, 0, 0, 1]) and not neutral[7:].any()


def test_hands_hang_beside_the_body(robot, nominal_q):
    hands = robot.hand_poses(nominal_q)
    right, left = hands["right"].translation, hands["left"].translation
    assert right[1] < -0.2 and left[1] > 0.2
    assert right[[0, 2]] == pytest.approx(left[[0, 2]])
    assert 0.5 < right[2] < 0.75  # about hip height
    assert robot.tool_frame("left") == "left_tool" and robot.sole_frame("right") == "right_sole"


@pytest.mark.parametrize("frame", ["right_tool", "left_sole", "HEAD_LINK1"])
def test_frame_jacobian_matches_finite_differences(robot, frame):
    rng = np.random.default_rng(7)
    lower, upper = robot.joint_limits()
    q = robot.configuration((0.3, -0.2, 0.4), rng.uniform(lower, upper))
    jacobian = robot.frame_jacobian(q, frame)
    assert jacobian.shape == (6, robot.nv)
    eps = 1e-6
    numeric = np.empty((3, robot.nv))
    for k in range(robot.nv):
        dv = np.zeros(robot.nv)
        dv[k] = eps
        plus = robot.frame_placement(pin.integrate(robot.model, q, dv), frame).translation
        minus = robot.frame_placement(pin.integrate(robot.model, q, -dv), frame).translation
        numeric[:, k] = (plus - minus) / (2 * eps)
    assert jacobian[:3] == pytest.approx(numeric, abs=1e-6)


def test_com_jacobian_matches_finite_differences(robot):
    q = robot.configuration((0.0, 0.0, 1.0), {"CHEST_JOINT1": 0.5, "RARM_JOINT0": -1.0})
    jacobian = robot.com_jacobian(q)
    eps = 1e-6
    for k in range(robot.nv):
        dv = np.zeros(robot.nv)
        dv[k] = eps
        numeric = (robot.com(pin.integrate(robot.model, q, dv))
                   - robot.com(pin.integrate(robot.model, q, -dv))) / (2 * eps)
        assert jacobian[:, k] == pytest.approx(numeric, abs=1e-6)


def test_convex_hull_and_margin():
    square = [[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0]]
    hull = convex_hull(np.array(square, dtype=float))
    assert hull.tolist() == [[0, 0], [1, 0], [1, 1], [0, 1]]  # counter-clockwise
    assert polygon_margin(hull, np.array([0.5, 0.4])) == pytest.approx(0.4)
    assert polygon_margin(hull, np.array([2.0, 0.5])) == pytest.approx(-1.0)
    assert polygon_margin(hull, np.array([2.0, 2.0])) == pytest.approx(-math.sqrt(2))


# --- built-in robots and the loader's errors --------------------------------------------------

def test_builtin_robot_lookup(tmp_path):
    assert builtin_robot_path("hrp2", [tmp_path, GEOMETRY]) == GEOMETRY / "robots" / "hrp2.yaml"
    assert builtin_robot_path("nao", [GEOMETRY]) is None
    assert builtin_robot_path("../robots/hrp2", [GEOMETRY / "objects"]) is None
    assert "hrp2" in builtin_robot_names([GEOMETRY])


@pytest.fixture
def workspace(tmp_path):
    """An allowed folder holding a copy of the robot, and a URDF outside it."""
    inside = tmp_path / "inside" / "robots"
    inside.mkdir(parents=True)
    shutil.copy(ROBOT_URDF, inside / "hrp2.urdf")
    outside = tmp_path / "outside"
    outside.mkdir()
    shutil.copy(ROBOT_URDF, outside / "evil.urdf")
    (inside / "sneaky.urdf").symlink_to(outside / "evil.urdf")
    return tmp_path


def write_description(workspace: Path, text: str) -> Path:
    path = workspace / "inside" / "robots" / "robot.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def load(workspace: Path, path: Path) -> RobotDescription:
    return load_robot_description(path, allowed_roots=[workspace / "inside"])


def base_data() -> dict:
    return yaml.safe_load(ROBOT_YAML.read_text(encoding="utf-8"))


def test_copy_of_the_robot_loads(workspace):
    path = write_description(workspace, ROBOT_YAML.read_text(encoding="utf-8"))
    assert load(workspace, path).joint_names == load_robot_description(
        ROBOT_YAML, allowed_roots=[GEOMETRY]).joint_names


def _delete(*keys):
    def edit(data):
        target = data
        for key in keys[:-1]:
            target = target[key]
        del target[keys[-1]]
    return edit


def _set(value, *keys):
    def edit(data):
        target = data
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value
    return edit


BAD_DESCRIPTIONS = {
    "missing field": (_delete("base_height"), "base_height"),
    "missing nested field": (_delete("feet", "left", "size"), "feet.left.size"),
    "missing side": (_delete("hands", "left"), "hands.left"),
    "unknown key": (_set("red", "colour"), "colour"),
    "unknown nested key": (_set(1, "hands", "right", "finger"), "hands.right.finger"),
    "short footprint": (_set([0.36], "footprint"), "footprint"),
    "long footprint": (_set([0.36, 0.62, 1.0], "footprint"), "footprint"),
    "negative footprint": (_set([0.36, -0.62], "footprint"), "footprint.1"),
    "footprint not a list": (_set("0.36 0.62", "footprint"), "footprint"),
    "nan base height": (_set(float("nan"), "base_height"), "base_height"),
    "infinite sole": (_set([0.0, float("inf"), -0.105], "feet", "right", "sole"),
                      "feet.right.sole.1"),
    "boolean number": (_set(True, "base_height"), "base_height"),
    "bad format": (_set("envmanip-robot/9", "format"), "format"),
    "name not a string": (_set(3, "name"), "name"),
    "feet not a mapping": (_set([], "feet"), "feet"),
    "wrong root link": (_set("CHEST_LINK1", "root_link"), "root_link"),
    "unknown foot link": (_set("RLEG_LINK9", "feet", "right", "link"), "feet.right.link"),
    "unknown gripper joint": (_set("LHAND_JOINT7", "hands", "left", "gripper_joint"),
                              "hands.left.gripper_joint"),
    "urdf escapes by ..": (_set("../../outside/evil.urdf", "urdf"), "urdf"),
    "urdf escapes by absolute path": (_set("/etc/hostname", "urdf"), "urdf"),
    "urdf escapes by symlink": (_set("sneaky.urdf", "urdf"), "urdf"),
    "urdf missing": (_set("nothing.urdf", "urdf"), "urdf"),
    "nominal joint not in URDF": (_set(0.0, "nominal_posture", "RARM_JOINT6"),
                                  "nominal_posture.RARM_JOINT6"),
    "nominal value outside limits": (_set(-0.5, "nominal_posture", "RLEG_JOINT3"),
                                     "nominal_posture.RLEG_JOINT3"),
    "nominal value not a number": (_set("bent", "nominal_posture", "RLEG_JOINT3"),
                                   "nominal_posture.RLEG_JOINT3"),
}


@pytest.mark.parametrize("case", sorted(BAD_DESCRIPTIONS))
def test_loader_rejects_bad_description(workspace, case):
    edit, field = BAD_DESCRIPTIONS[case]
    data = base_data()
    edit(data)
    path = write_description(workspace, yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(InputError) as caught:
        load(workspace, path)
    (problem,) = caught.value.problems
    assert problem.field == field
    assert problem.file == str(path)
    assert str(caught.value).startswith(f"{path}:")


def test_loader_reports_the_line_of_a_bad_value(workspace):
    lines = ROBOT_YAML.read_text(encoding="utf-8").splitlines()
    number = next(i for i, line in enumerate(lines) if "RLEG_JOINT3:" in line)
    lines[number] = "  RLEG_JOINT3: 3.0"
    path = write_description(workspace, "\n".join(lines) + "\n")
    with pytest.raises(InputError) as caught:
        load(workspace, path)
    (problem,) = caught.value.problems
    assert (problem.line, problem.field) == (number + 1, "nominal_posture.RLEG_JOINT3")
    assert "limits" in problem.what and problem.expected


def test_loader_reports_yaml_syntax_errors_with_line(workspace):
    path = write_description(workspace, "format: envmanip-robot/1\nname: hrp2\nfeet: [1, 2\n")
    with pytest.raises(InputError) as caught:
        load(workspace, path)
    assert caught.value.problems[0].line == 4  # the document ends inside the list
    path = write_description(workspace, "format: envmanip-robot/1\nname: a\nname: b\n")
    with pytest.raises(InputError) as caught:
        load(workspace, path)
    assert caught.value.problems[0].line == 3 and "duplicate" in caught.value.problems[0].what


def test_loader_rejects_bad_urdf(workspace):
    robots = workspace / "inside" / "robots"
    (robots / "broken.urdf").write_text('<robot name="x">\n  <link name="a">\n</robot>\n')
    text = ROBOT_YAML.read_text(encoding="utf-8").replace("urdf: hrp2.urdf", "urdf: broken.urdf")
    with pytest.raises(InputError) as caught:
        load(workspace, write_description(workspace, text))
    problem = caught.value.problems[0]
    assert problem.file == str((robots / "broken.urdf").resolve()) and problem.line == 3

    no_limit = ROBOT_URDF.read_text(encoding="utf-8").replace(
        '<limit lower="-0.7853981634" upper="0.7853981634" effort="150" velocity="2"/>', "", 1)
    assert no_limit != ROBOT_URDF.read_text(encoding="utf-8")
    (robots / "nolimit.urdf").write_text(no_limit)
    text = ROBOT_YAML.read_text(encoding="utf-8").replace("urdf: hrp2.urdf", "urdf: nolimit.urdf")
    with pytest.raises(InputError, match="CHEST_JOINT0"):
        load(workspace, write_description(workspace, text))


def test_missing_description_file(tmp_path):
    with pytest.raises(InputError) as caught:
        load_robot_description(tmp_path / "none.yaml", allowed_roots=[tmp_path])
    assert caught.value.problems[0].file == str(tmp_path / "none.yaml")

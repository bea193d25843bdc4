"""The ``walking:`` section of the robot description: parsed, checked against the model,
and rejected with one-line errors naming the field when wrong."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import yaml

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.errors import InputError
from envmanip_tamp.world.robot import load_robot_description
from envmanip_tamp.world.walking_params import StepLimits
from tests.conftest import GEOMETRY
from tests.walking.conftest import ROBOT_YAML


def test_hrp2_walking_section_is_parsed(params):
    assert params.sole == (0.22, 0.14)
    assert params.stepping_footprint == (0.46, 0.78)
    assert params.foot_size == (0.24, 0.14)
    assert params.limits == StepLimits(forward=0.22, backward=0.10, outward=0.12, inward=0.02,
                                       turn_out=0.7, turn_in=0.1)
    assert (params.single_support, params.double_support) == (0.7, 0.1)
    assert params.step_duration == pytest.approx(0.8)
    assert params.swing_height == 0.05


def test_stance_and_com_height_agree_with_the_model(params):
    """The stance the walks end on is where pinocchio puts the soles in the nominal posture,
    and the CoM height is the model's: the file's numbers are not made up."""
    robot = PinocchioRobot(load_robot_description(ROBOT_YAML, allowed_roots=[GEOMETRY]))
    q = robot.nominal_configuration((0.0, 0.0, 0.0))
    soles = robot.foot_sole_poses(q)
    left, right = soles["left"].translation, soles["right"].translation
    assert left[1] - right[1] == pytest.approx(params.foot_separation, abs=1e-4)
    assert (left[0] + right[0]) / 2 == pytest.approx(params.sole_forward, abs=1e-4)
    assert robot.com(q)[2] == pytest.approx(params.com_height, abs=1e-4)
    # the soles of the stance lie inside the plates the model has
    assert np.all(np.asarray(params.sole) <= np.asarray(robot.description.feet["left"].size))


@pytest.fixture
def workspace(tmp_path):
    robots = tmp_path / "robots"
    robots.mkdir()
    shutil.copy(GEOMETRY / "robots" / "hrp2.urdf", robots / "hrp2.urdf")
    return tmp_path


def write(workspace, data) -> object:
    path = workspace / "robots" / "robot.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def test_a_robot_without_walking_section_has_no_walking_pattern(workspace):
    data = yaml.safe_load(ROBOT_YAML.read_text(encoding="utf-8"))
    del data["walking"]
    description = load_robot_description(write(workspace, data), allowed_roots=[workspace])
    assert description.walking is None


def _with(field, value):
    def edit(walking):
        target = walking
        keys = field.split(".")
        for key in keys[:-1]:
            target = target[key]
        if value is _DELETE:
            del target[keys[-1]]
        else:
            target[keys[-1]] = value
    return edit


_DELETE = object()

BAD_WALKING = {
    "missing field": ("com_height", _DELETE, "walking.com_height"),
    "unknown field": ("stride", 0.3, "walking.stride"),
    "negative step limit": ("step_limits.backward", -0.1, "walking.step_limits.backward"),
    "zero forward limit": ("step_limits.forward", 0.0, "walking.step_limits.forward"),
    "missing step limit": ("step_limits.turn_in", _DELETE, "walking.step_limits.turn_in"),
    "sole larger than the foot": ("sole", [0.30, 0.14], "walking.sole"),
    "sole not a pair": ("sole", [0.22], "walking.sole"),
    "overlapping stance": ("foot_separation", 0.10, "walking.foot_separation"),
    "inward step overlapping the soles": ("step_limits.inward", 0.05, "walking.step_limits.inward"),
    "zero single support": ("single_support", 0.0, "walking.single_support"),
    "text duration": ("double_support", "fast", "walking.double_support"),
    "infinite com height": ("com_height", float("inf"), "walking.com_height"),
    "stepping footprint not a pair": ("stepping_footprint", [0.46], "walking.stepping_footprint"),
    "negative stepping footprint": ("stepping_footprint", [0.46, -0.62], "walking.stepping_footprint.1"),
}


@pytest.mark.parametrize("case", sorted(BAD_WALKING))
def test_bad_walking_values_are_rejected_naming_the_field(workspace, case):
    field, value, expected_field = BAD_WALKING[case]
    data = yaml.safe_load(ROBOT_YAML.read_text(encoding="utf-8"))
    _with(field, value)(data["walking"])
    path = write(workspace, data)
    with pytest.raises(InputError) as caught:
        load_robot_description(path, allowed_roots=[workspace])
    (problem,) = caught.value.problems
    assert problem.field == expected_field
    assert problem.file == str(path)
    assert problem.line is not None and problem.expected
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}:")


@pytest.mark.parametrize(("robot_name", "leg_prefixes", "whole_body"),
                         [("hrp2", ("RLEG", "LLEG"), True), ("talos", ("leg_",), False)])
def test_the_stepping_footprint_holds_the_legs_standing_and_stepping_sideways_back_and_round(
        robot_name, leg_prefixes, whole_body):
    """A robot's ``stepping_footprint`` is what its legs need: the leg links' bounding boxes, in
    the frame of the base between the two soles, stay inside it standing and through walking
    motions sideways, backwards and turning in place (walking forwards, the legs reach into the
    free way ahead), and stepping they leave the walking footprint ahead (the reason the field
    exists; hrp2's knees already do standing). hrp2's holds every link (the arms swaying
    across, past its walking footprint); talos's, its legs only (talos.yaml says why)."""
    import math
    import tempfile
    from pathlib import Path

    from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
    from envmanip_tamp.walking import plan_footsteps, walking_pattern
    from envmanip_tamp.walking.motion import WalkingMotion, walking_motion
    from envmanip_tamp.world.robot_packages import package_share
    from envmanip_tamp.world.scene import load_scene
    from tests.conftest import BUILTIN_TYPES
    from tests.walking.floors import free
    from tests.walking.test_motion import FLOOR_SCENE

    if robot_name == "talos" and package_share("example-robot-data") is None:
        pytest.skip("needs the extra envmanip-tamp[robots] (example-robot-data)")
    description = load_robot_description(GEOMETRY / "robots" / f"{robot_name}.yaml", allowed_roots=[GEOMETRY])
    params = description.walking
    robot = PinocchioRobot(description)
    assert "model: hrp2" in FLOOR_SCENE
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "floor.yaml"
        path.write_text(FLOOR_SCENE.replace("model: hrp2", f"model: {robot_name}"))
        scene = load_scene(path, movable_types=BUILTIN_TYPES, geometry_roots=(GEOMETRY.resolve(),))
    world = FclCollisionWorld(scene, robot)
    legs = np.array([p.link.startswith(leg_prefixes) for p in world._link_parts])
    assert legs.sum() >= 6
    length, width = params.stepping_footprint

    everything = np.ones(len(legs), dtype=bool)

    def reach(q: np.ndarray, x: float, y: float, yaw: float, links: np.ndarray = legs) -> tuple[float, float, float]:
        corners = world._part_corners(*world._part_transforms(q))[links].reshape(-1, 3)
        c, s = math.cos(yaw), math.sin(yaw)
        ahead = (corners[:, 0] - x) * c + (corners[:, 1] - y) * s
        across = -(corners[:, 0] - x) * s + (corners[:, 1] - y) * c
        return float(ahead.max()), float(-ahead.min()), float(np.abs(across).max())

    standing = reach(robot.nominal_configuration((0.0, 0.0, 0.0)), 0.0, 0.0, 0.0)
    assert standing[0] <= length / 2
    if robot_name == "hrp2":
        assert description.footprint[0] / 2 < standing[0]  # the knees over the toes
    farthest = widest = 0.0
    for end in ((0.0, -0.5, 0.0), (0.0, 0.5, 0.0), (-0.3, 0.0, 0.0), (0.0, 0.0, 1.5708)):
        plan = plan_footsteps(np.array([(0.0, 0.0, 0.0), end]), params, free)
        motion = walking_motion(robot, plan, walking_pattern(plan.footsteps, plan.start, params), params)
        assert isinstance(motion, WalkingMotion), motion
        for k in range(len(motion.t)):
            left, right = motion.sole_targets.poses["left"][k], motion.sole_targets.poses["right"][k]
            yaw = (left[3] + right[3]) / 2.0
            x = (left[0] + right[0]) / 2.0 - params.sole_forward * math.cos(yaw)
            y = (left[1] + right[1]) / 2.0 - params.sole_forward * math.sin(yaw)
            ahead, behind, side = reach(motion.configuration(k), x, y, yaw)
            assert ahead <= length / 2 and behind <= length / 2 and side <= width / 2, (end, k)
            farthest = max(farthest, ahead)
            if whole_body:
                ahead, behind, side = reach(motion.configuration(k), x, y, yaw, everything)
                assert ahead <= length / 2 and behind <= length / 2 and side <= width / 2, (end, k)
                widest = max(widest, side)
    assert farthest > description.footprint[0] / 2
    if whole_body:
        assert widest > description.footprint[1] / 2  # the arms sway past the walking footprint

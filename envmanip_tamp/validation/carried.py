"""The carried object in 3-D: during a displace step, the object's collision parts (its type
file's ``parts``) follow the hands that hold it and must touch neither the fixed geometry, nor
the other objects, nor the robot's links other than the hands and forearms holding it, and
must stay above the floor plane (z = 0, less `FLOOR_TOLERANCE`).

`grasped` takes the object's pose in a holding hand's frame at the end of the grasp (the
object standing at its floor pose, the hands on it); `carried_path` keeps that relative pose
along the displace step: at its first base pose for every trajectory vector (the robot's
links checked too), then, with the last vector held, at every pose of the densified base path
(the robot and what it holds move rigidly on the floor, so the links are checked once, and
the height of the parts, which a floor motion leaves unchanged, too).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.plan.model import DisplaceStep, GraspStep
from envmanip_tamp.samplers.whole_body_ik import grasp_targets
from envmanip_tamp.validation.balance import BodyChecks, Stance
from envmanip_tamp.validation.base import Violation, as_pose, fmt, object_radius
from envmanip_tamp.world.se2 import CHECK_STEP, body_radius, densify
from envmanip_tamp.world.shapes import Box, Primitive

__all__ = ["FLOOR_TOLERANCE", "FOREARM_JOINTS", "Carry", "carried_path", "floor_frame", "grasped", "holding_links",
           "lowest_point"]

FOREARM_JOINTS = 2
"""How many joints above a hand's link (wrist, elbow) move the links that count as the hand
and forearm holding an object; every link below the hand's (the gripper) counts too."""

FLOOR_TOLERANCE = 0.005
"""How far (m) a carried object's parts may reach below the floor plane: the hands' placement
tolerance of a grasp (an object pushed along the floor stands on it at z = 0)."""


@dataclass(frozen=True, slots=True, eq=False)
class Carry:
    """What is held since the grasp: ``object``, the ``hand`` it is attached to, every hand
    of the grasp (``hands``) and the object frame in that hand's frame (``in_hand``, 4x4)."""

    object: str
    hand: str
    hands: tuple[str, ...]
    in_hand: np.ndarray


def floor_frame(pose: Sequence[float]) -> np.ndarray:
    """The 4x4 transform of a floor pose (x, y, yaw) at z = 0."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    out = np.eye(4)
    out[:2, :2] = ((c, -s), (s, c))
    out[:2, 3] = pose[0], pose[1]
    return out


def _hand_frame(body: BodyChecks, stance: Sequence[float], vector: Sequence[float], hand: str
                ) -> tuple[np.ndarray, np.ndarray]:
    """The configuration standing at ``stance`` with the joints ``vector`` (clipped to the
    limits) and the 4x4 world frame of ``hand`` there."""
    q = Stance(body.robot, as_pose(stance)).configuration(
        np.clip(np.asarray(vector, dtype=float), body.lower, body.upper))
    return q, body.robot.hand_poses(q)[hand].homogeneous


def grasped(body: BodyChecks, step: GraspStep, object_pose: Sequence[float]) -> Carry:
    """The carry a (checked) grasp step begins: the grasp of the object's type whose hands
    are nearest their points at the end of the trajectory, the object at ``object_pose``."""
    obj = body.scene.movable_named(step.object)
    q, _ = _hand_frame(body, step.stance, step.trajectory[-1], "right")
    hands = body.robot.hand_poses(q)

    def offset(grasp) -> float:
        return max(float(np.linalg.norm(hands[t.hand].translation - np.asarray(t.position)))
                   for t in grasp_targets(grasp, as_pose(object_pose)))

    grasp = min(obj.type.grasps, key=offset)
    sides = tuple(t.hand for t in grasp.hands)
    frame = hands[sides[0]].homogeneous
    return Carry(step.object, sides[0], sides, np.linalg.inv(frame) @ floor_frame(object_pose))


def holding_links(body: BodyChecks, hands: Sequence[str]) -> frozenset[str]:
    """The names of the robot's links that hold with ``hands``: each hand's link, the links
    moved by the `FOREARM_JOINTS` joints above it and every link below it."""
    model, robot = body.robot.model, body.robot
    held: set[int] = set()
    for side in hands:
        joint = model.frames[model.getFrameId(robot.description.hands[side].link)].parentJoint
        top = joint
        for _ in range(FOREARM_JOINTS):
            top = model.parents[top] if model.parents[top] > 0 else top
        held |= {j for j in range(1, model.njoints) if _below(model, j, top)}
    return frozenset(f.name for f in model.frames if f.parentJoint in held)


def _below(model, joint: int, top: int) -> bool:
    """Whether ``joint`` is ``top`` or one of its descendants in the kinematic tree."""
    while joint > 0:
        if joint == top:
            return True
        joint = model.parents[joint]
    return False


def lowest_point(parts: Sequence[Primitive], frame: np.ndarray) -> float:
    """The lowest height (m) that the ``parts`` (in the object frame) reach with the object
    frame at the 4x4 ``frame``: a box's lowest corner, a cylinder's lowest rim point."""
    lowest = math.inf
    for part in parts:
        c, s = math.cos(part.yaw), math.sin(part.yaw)
        rotation = frame[:3, :3] @ np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))
        z = float(frame[2, :3] @ np.asarray(part.position, dtype=float) + frame[2, 3])
        if isinstance(part.shape, Box):
            z -= float(np.abs(rotation[2]) @ np.asarray(part.shape.size, dtype=float)) / 2.0
        else:  # a cylinder along its frame's z axis
            tilt = float(rotation[2, 2])
            z -= abs(tilt) * part.shape.height / 2.0 + part.shape.radius * math.sqrt(max(1.0 - tilt * tilt, 0.0))
        lowest = min(lowest, z)
    return lowest


def _below_floor(body: BodyChecks, i: int, carry: Carry, frame: np.ndarray, where: str) -> Violation | None:
    """[``carried_object_collision``] the object's parts at ``frame`` above the floor plane."""
    lowest = lowest_point(body.scene.movable_named(carry.object).type.parts, frame)
    if lowest >= -FLOOR_TOLERANCE:
        return None
    return Violation(i, "carried_object_collision", f"{where}: {carry.object} in the hands touches the floor, "
                     f"reaching {-lowest * 1000:.0f} mm below it (at most {FLOOR_TOLERANCE * 1000:.0f} mm)")


def carried_path(body: BodyChecks, i: int, step: DisplaceStep, carry: Carry) -> Violation | None:
    """[``carried_object_collision``] the object's parts, attached to the holding hand, clear
    of the scene and of the robot's other links along the displace step, and above the floor
    plane (below it by more than `FLOOR_TOLERANCE`, the object touches the floor)."""
    if not step.trajectory or len(step.trajectory[0]) != len(body.robot.joint_names):
        return None  # the ``trajectory`` check reports it
    fcl, start = body.fcl, step.path[0]
    skip = holding_links(body, carry.hands)
    frame = floor_frame(start)
    for k, vector in enumerate(step.trajectory):
        q, hand = _hand_frame(body, start, vector, carry.hand)
        frame = hand @ carry.in_hand
        sunk = _below_floor(body, i, carry, frame, f"vector {k}")
        if sunk is not None:
            return sunk
        hits = fcl.carried_collisions(carry.object, frame[:3, :3], frame[:3, 3], q=q, ignore_links=skip)
        if hits:
            return Violation(i, "carried_object_collision", f"vector {k}: {carry.object} in the "
                             f"hands touches {', '.join(hits)}")
    relative = np.linalg.inv(floor_frame(start)) @ frame
    reach = math.hypot(relative[0, 3], relative[1, 3]) + object_radius(body.scene, carry.object)
    radius = max(body_radius(body.scene.robot.footprint), reach)
    for pose in densify(np.asarray(step.path, dtype=float), CHECK_STEP, radius):
        placed = floor_frame(pose) @ relative
        hits = fcl.carried_collisions(carry.object, placed[:3, :3], placed[:3, 3])
        if hits:
            return Violation(i, "carried_object_collision", f"{carry.object} carried with the "
                             f"robot at {fmt(pose)} touches {', '.join(hits)}")
    return None


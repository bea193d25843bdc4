"""The whole-body checks of a replay: each trajectory vector within the joint limits, the
soles on their stance, the centre of mass inside the support polygon, free of collision and
of self collision; and the hands on a grasp point at the end of a grasp.

A trajectory vector carries joints only: `Stance` puts the free-flyer base where the right
sole lands on its stance pose, then the left sole is checked (``feet``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot, polygon_margin
from envmanip_tamp.plan.model import DisplaceStep, GraspStep, ReleaseStep
from envmanip_tamp.samplers.whole_body_ik import grasp_targets
from envmanip_tamp.samplers.whole_body_motion import PostureChecker
from envmanip_tamp.validation.base import (
    FOOT_TILT,
    FOOT_TOLERANCE,
    GRASP_TOLERANCE,
    HELD_REACH,
    LIMIT_TOLERANCE,
    MIN_MARGIN,
    ValidationTimeout,
    Violation,
    as_pose,
    fmt,
)
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.se2 import Pose2D, densify


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    """The unit quaternion (x, y, z, w) of a 3x3 rotation matrix."""
    m = rotation
    trace = float(np.trace(m))
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4.0)
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(0.0, 1.0 + m[i, i] - m[j, j] - m[k, k]))
        q = [0.0, 0.0, 0.0, 0.0]
        q[i] = s / 4.0
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    out = np.array(q, dtype=float)
    return out / np.linalg.norm(out)


def _rotation(quaternion: Sequence[float]) -> np.ndarray:
    x, y, z, w = quaternion
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


class Stance:
    """The posture checks at one base pose: soles, support polygon, base reconstruction."""

    def __init__(self, robot: PinocchioRobot, pose: Pose2D):
        self.robot = robot
        self.pose = pose
        checker = PostureChecker(robot, pose)
        self.right = checker.soles[robot.sole_frame("right")].homogeneous
        self.left = checker.soles[robot.sole_frame("left")]
        self.polygon = checker.polygon

    def configuration(self, joints: np.ndarray) -> np.ndarray:
        """The configuration with ``joints`` whose right sole stands on its stance pose."""
        q = self.robot.configuration(self.pose.as_tuple(), joints)
        sole = self.robot.foot_sole_poses(q)["right"].homogeneous
        base = np.eye(4)
        base[:3, :3] = _rotation(q[3:7])
        base[:3, 3] = q[:3]
        placed = self.right @ np.linalg.inv(sole) @ base
        q[:3] = placed[:3, 3]
        q[3:7] = _quaternion(placed[:3, :3])
        return q


class BodyChecks:
    """The whole-body checks in one scene, with its robot model and FCL world (collisions
    with the scene and of the robot with itself). ``deadline``: a
    ``time.perf_counter()`` value (s) past which a check raises `ValidationTimeout`, or None."""

    def __init__(self, scene: Scene, robot: PinocchioRobot, fcl: FclCollisionWorld,
                 deadline: float | None = None):
        self.scene, self.robot, self.fcl = scene, robot, fcl
        self.lower, self.upper = robot.joint_limits()
        self.deadline = deadline

    def in_time(self) -> None:
        """Raise `ValidationTimeout` once the deadline has passed."""
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise ValidationTimeout("the validation did not finish by its deadline")

    def trajectory(self, i: int, step: GraspStep | DisplaceStep | ReleaseStep,
                   stance: Sequence[float], handled: str) -> Violation | None:
        """[``trajectory``, ``joint_limit``, ``feet``, ``balance``, ``collision``,
        ``self_collision``] every vector of the step's trajectory, standing at ``stance``
        (``handled`` left out of the collision check)."""
        if not step.trajectory:
            return Violation(i, "trajectory", f"a {step.action} step needs a non-empty trajectory")
        at = Stance(self.robot, as_pose(stance))
        for k, vector in enumerate(step.trajectory):
            found = self._vector(i, k, vector, at, handled)
            if found is not None:
                return found
        return None

    def _vector(self, i: int, k: int, vector: Sequence[float], at: Stance, handled: str
                ) -> Violation | None:
        robot, n = self.robot, len(self.robot.joint_names)
        joints = np.asarray(vector, dtype=float)
        if joints.shape != (n,):
            return Violation(i, "trajectory", f"vector {k} has {len(joints)} values for {n} joints")
        outside = np.flatnonzero((joints < self.lower - LIMIT_TOLERANCE)
                                 | (joints > self.upper + LIMIT_TOLERANCE))
        if len(outside):
            j = int(outside[0])
            return Violation(i, "joint_limit", f"vector {k}: {robot.joint_names[j]} at "
                             f"{joints[j]:.4f}, limits [{self.lower[j]:.4f}, {self.upper[j]:.4f}]")
        q = at.configuration(np.clip(joints, self.lower, self.upper))
        left = robot.foot_sole_poses(q)["left"]
        drift = float(np.linalg.norm(left.translation - at.left.translation))
        relative = left.rotation @ at.left.rotation.T
        tilt = math.acos(max(-1.0, min(1.0, (float(np.trace(relative)) - 1.0) / 2.0)))
        if drift > FOOT_TOLERANCE or tilt > FOOT_TILT:
            return Violation(i, "feet", f"vector {k}: the left sole is {drift * 1000:.1f} mm and "
                             f"{tilt * 1000:.1f} mrad off its stance pose")
        margin = polygon_margin(at.polygon, robot.com(q)[:2])
        if margin < MIN_MARGIN:
            return Violation(i, "balance", f"vector {k}: CoM {margin * 100:.2f} cm inside the "
                             f"support polygon, {MIN_MARGIN * 100:.1f} cm needed")
        return self.collisions(i, k, q, (handled,))

    def collisions(self, i: int, k: int, q: np.ndarray, ignore: tuple[str, ...]) -> Violation | None:
        """[``collision``, ``self_collision``] configuration ``q`` (vector ``k`` of step ``i``)
        keeps the robot's links off the scene (``ignore`` left out) and off each other."""
        self.in_time()
        links, pairs = self.fcl.robot_contacts(q, ignore=ignore)  # one forward kinematics
        if links:
            hits = sorted({name for _, name in links})
            return Violation(i, "collision", f"vector {k}: the robot touches {', '.join(hits)}")
        if pairs:
            return Violation(i, "self_collision", f"vector {k}: {', '.join(f'{a}-{b}' for a, b in pairs[:3])}")
        return None

    def held_along(self, i: int, step: DisplaceStep) -> Violation | None:
        """[``collision``] the robot in the displace step's holding posture (its last
        trajectory vector, standing at the path's first pose) keeps its links off the scene
        (the moved object left out) at every pose of its base path, densified for a body
        reaching `HELD_REACH` (m): a holding posture may lean out of the walking footprint."""
        if not step.trajectory or len(step.trajectory[-1]) != len(self.robot.joint_names):
            return None  # the ``trajectory`` check reports it
        start = as_pose(step.path[0])
        held = Stance(self.robot, start).configuration(np.clip(np.asarray(step.trajectory[-1], dtype=float),
                                                               self.lower, self.upper))
        moved = self.fcl.moved_posture(held, start)
        for pose in densify(np.asarray(step.path, dtype=float), radius_m=HELD_REACH):
            hits = moved.collisions(Pose2D(*map(float, pose)), ignore=(step.object,))
            if hits:
                return Violation(i, "collision", f"holding {step.object}, the robot at {fmt(pose)} touches "
                                 f"{', '.join(hits)}")
        return None

    def grasp_point(self, i: int, step: GraspStep, object_pose: Sequence[float]) -> Violation | None:
        """[``grasp_point``] at the end of the grasp every hand of some grasp of the object
        (standing at ``object_pose``) is on its grasp point."""
        at = Stance(self.robot, as_pose(step.stance))
        q = at.configuration(np.clip(np.asarray(step.trajectory[-1], dtype=float),
                                     self.lower, self.upper))
        hands = self.robot.hand_poses(q)
        obj = self.scene.movable_named(step.object)
        best = math.inf
        for grasp in obj.type.grasps:
            off = max(float(np.linalg.norm(hands[t.hand].translation - np.asarray(t.position)))
                      for t in grasp_targets(grasp, as_pose(object_pose)))
            best = min(best, off)
        if best > GRASP_TOLERANCE:
            return Violation(i, "grasp_point", f"at the end of the grasp the hands are {best:.3f} m "
                             f"from the nearest grasp of {step.object} ({GRASP_TOLERANCE:.3f} m allowed)")
        return None

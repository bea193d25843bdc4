"""Plan validation (contract section 3): replay a plan in the scene and check every invariant.

:func:`validate_plan` replays the steps in order, moving the objects as the plan moves them
(they start where the scene puts them), and returns the first :class:`Violation` found, or
None for a valid plan. It is the one definition of a correct plan: ``envmanip validate`` and
every planner call it before reporting ``solved``.

What is checked, per step, in this order (the ``check`` names of a violation in brackets):

- the plan: status ``solved`` with at least one step [``status``]; ``joint_names`` equal to
  the robot's joint names, the layout of every trajectory vector [``joint_names``].
- where the robot is: the first step's base path begins at the scene's start, each later
  one where the previous ended (``START_TOLERANCE``) [``start``, ``continuity``]; a grasp's
  ``stance`` is the robot's current pose; a release is made where the displace path ended.
- what is held: a grasp takes an object of the scene with the hands free, a displace and
  a release handle the object held, a walk is made with the hands free [``holding``].
- walking: the straight interpolation of every base path, densified so that no point of the
  robot within 0.36 m of its centre moves more than ``CHECK_STEP`` (heading the short way),
  keeps the walking footprint off fixed geometry, off the movables where they stand at that
  time and inside the bounds [``base_collision``]. During a displace step the object moved
  is left out of this check.
- displacing: ``from`` is the object's current pose [``from_pose``]; ``object_path`` runs
  from ``from`` to ``to`` [``object_path``]; the object's footprint, densified along it
  likewise, touches no fixed geometry and no other movable [``object_collision``]; the
  object stays rigidly with the robot: the base and object paths have the same number of
  waypoints and the object's pose relative to the base is the same at each of them within
  ``HELD_TOLERANCE`` (m) and ``HELD_YAW_TOLERANCE`` (rad) [``held_rigid``]; ``to`` is within
  the object's range of its scene pose [``range``].
- trajectories (required non-empty for grasp, displace and release) [``trajectory``]: each
  joint vector within the joint limits (``LIMIT_TOLERANCE``) [``joint_limit``]; standing at
  the step's stance (grasp: ``stance``; displace: the first pose of its path, the
  trajectory being held while walking; release: the last pose of the displace path) with
  both soles where the nominal posture puts them (``FOOT_TOLERANCE``) [``feet``] and the
  centre of mass at least ``MIN_MARGIN`` inside their support polygon [``balance``]; free of
  collision with the environment (FCL, the handled object left out) [``collision``] and
  of self collision (PyBullet) [``self_collision``].
- grasping: at the end of the grasp trajectory every hand of some grasp of the object's
  type is within ``GRASP_TOLERANCE`` of its grasp point [``grasp_point``].
- the end: no object is still held [``holding``]; the last base pose reaches the goal
  within its tolerances (heading only if the goal has one) [``goal``]; ``displaced`` lists
  the displace steps' objects in order [``displaced``].

A trajectory vector carries joints only: the validator puts the free-flyer base where the
right sole lands on its stance pose, then checks the left sole (``feet``).

Violations at a step carry its index (0-based) in ``plan.steps``; plan-level ones carry
``None`` (``displaced`` is reported after the steps, ``goal`` at the last step). Units: m, rad.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot, polygon_margin
from envmanip_tamp.backends.pybullet_world import PyBulletWorld
from envmanip_tamp.plan.model import DisplaceStep, GraspStep, Plan, ReleaseStep, Step, WalkStep
from envmanip_tamp.samplers.walking_path import densify
from envmanip_tamp.samplers.whole_body_ik import grasp_targets
from envmanip_tamp.samplers.whole_body_motion import PostureChecker
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.shapes import Box, Pose2D

__all__ = [
    "CHECKS", "CHECK_STEP", "FOOT_TOLERANCE", "GRASP_TOLERANCE", "HELD_TOLERANCE",
    "HELD_YAW_TOLERANCE", "LIMIT_TOLERANCE", "MIN_MARGIN", "START_TOLERANCE",
    "START_YAW_TOLERANCE", "Violation", "validate_plan",
]

START_TOLERANCE = 0.01
"""How far (m) a path may begin from where the robot stands (plan files round to 1e-6)."""
START_YAW_TOLERANCE = 0.02
"""How far (rad) a path's first heading may be from the robot's."""
CHECK_STEP = 0.02
"""Largest motion (m) of a point of the robot or the object between densified poses."""
ROBOT_RADIUS = 0.36
"""Radius (m) of the robot points whose motion `CHECK_STEP` bounds when it turns."""
HELD_TOLERANCE = 0.02
"""How much (m) the object's position relative to the base may change along a displacement."""
HELD_YAW_TOLERANCE = 0.05
"""How much (rad) the object's heading relative to the base may change along a displacement."""
LIMIT_TOLERANCE = 1e-6
"""How far (rad; m) a joint may pass its limit (plan files round to 1e-6)."""
MIN_MARGIN = 0.02 - 1e-3
"""Least distance (m) of the CoM inside the support polygon (the planners keep 2 cm)."""
FOOT_TOLERANCE = 2e-3
"""How far (m) the left sole may be from its stance pose once the right one is on it."""
FOOT_TILT = 2e-3
"""How much (rad) the left sole may be turned from its stance pose."""
GRASP_TOLERANCE = 0.01
"""How far (m) each hand may be from its grasp point at the end of a grasp."""

CHECKS = (
    "status", "joint_names", "start", "continuity", "holding", "base_collision", "from_pose",
    "object_path", "object_collision", "held_rigid", "range", "trajectory", "joint_limit",
    "feet", "balance", "collision", "self_collision", "grasp_point", "goal", "displaced",
)
"""The names a `Violation.check` takes (see the module docstring)."""


@dataclass(frozen=True, slots=True)
class Violation:
    """Why a plan is invalid: the step (0-based index into ``plan.steps``, or None for the
    plan as a whole), the check that failed (one of `CHECKS`) and what exactly is wrong."""

    step: int | None
    check: str
    message: str

    def __post_init__(self) -> None:
        if self.check not in CHECKS:
            raise ValueError(f"unknown check {self.check!r}; known: {', '.join(CHECKS)}")

    def __str__(self) -> str:
        where = "plan" if self.step is None else f"step {self.step}"
        return f"{where}: {self.check}: {self.message}"


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _pose(values: Sequence[float]) -> Pose2D:
    return Pose2D(float(values[0]), float(values[1]), float(values[2]))


def _fmt(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.3f}" for v in values) + "]"


def _near(a: Sequence[float], b: Sequence[float], tol: float = START_TOLERANCE,
          yaw_tol: float = START_YAW_TOLERANCE) -> bool:
    return math.hypot(a[0] - b[0], a[1] - b[1]) <= tol and abs(_wrap(a[2] - b[2])) <= yaw_tol


def _relative(base: Sequence[float], obj: Sequence[float]) -> tuple[float, float, float]:
    """The pose of ``obj`` in the frame of ``base`` (both floor poses)."""
    c, s = math.cos(base[2]), math.sin(base[2])
    dx, dy = obj[0] - base[0], obj[1] - base[1]
    return (c * dx + s * dy, -s * dx + c * dy, _wrap(obj[2] - base[2]))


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


def _object_radius(scene: Scene, name: str) -> float:
    shape = scene.movable_named(name).type.shape
    if isinstance(shape, Box):
        return math.hypot(shape.size[0], shape.size[1]) / 2.0
    return float(shape.radius)


class _Stance:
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


def _rotation(quaternion: Sequence[float]) -> np.ndarray:
    x, y, z, w = quaternion
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


class _Replay:
    """The state of a replay: object poses, the robot's pose, what it holds."""

    def __init__(self, plan: Plan, scene: Scene, robot: PinocchioRobot | None):
        self.plan, self.scene = plan, scene
        self.robot = robot if robot is not None else PinocchioRobot(scene.robot)
        self.fcl = FclCollisionWorld(scene, self.robot)
        self.bullet: PyBulletWorld | None = None
        self.poses = {obj.name: obj.pose.as_tuple() for obj in scene.movable}
        self.here: tuple[float, float, float] | None = None
        self.held: str | None = None
        self.lower, self.upper = self.robot.joint_limits()

    def close(self) -> None:
        if self.bullet is not None:
            self.bullet.close()

    # --- the plan ------------------------------------------------------------------------

    def run(self) -> Violation | None:
        plan = self.plan
        if plan.status != "solved":
            return Violation(None, "status", f"status {plan.status!r}, not 'solved'")
        if not plan.steps:
            return Violation(None, "status", "a solved plan without steps")
        if tuple(plan.joint_names) != tuple(self.robot.joint_names):
            return Violation(None, "joint_names", f"{len(plan.joint_names)} joint names differ from "
                             f"the robot's {len(self.robot.joint_names)} "
                             f"({', '.join(self.robot.joint_names[:3])}, ...)")
        for i, step in enumerate(plan.steps):
            found = self._step(i, step)
            if found is not None:
                return found
        last = len(plan.steps) - 1
        if self.held is not None:
            return Violation(last, "holding", f"the plan ends holding {self.held}")
        found = self._goal(last)
        if found is not None:
            return found
        moved = [s.object for s in plan.steps if isinstance(s, DisplaceStep)]
        if list(plan.displaced) != moved:
            return Violation(None, "displaced", f"{list(plan.displaced)} differs from the objects "
                             f"of the displace steps {moved}")
        return None

    def _step(self, i: int, step: Step) -> Violation | None:
        path = step.base_path
        if path:
            if self.here is None:
                if not _near(path[0], self.scene.start.as_tuple()):
                    return Violation(i, "start", f"begins at {_fmt(path[0])}, not at the start "
                                     f"{_fmt(self.scene.start.as_tuple())}")
            elif not _near(path[0], self.here):
                return Violation(i, "continuity", f"begins at {_fmt(path[0])}, not where the "
                                 f"robot stands {_fmt(self.here)}")
        elif self.here is None:
            return Violation(i, "start", f"the plan begins with a {step.action} step, without a "
                             "base pose")
        if isinstance(step, WalkStep):
            return self._walk(i, step)
        if isinstance(step, GraspStep):
            return self._grasp(i, step)
        if isinstance(step, DisplaceStep):
            return self._displace(i, step)
        return self._release(i, step)

    def _walk(self, i: int, step: WalkStep) -> Violation | None:
        if self.held is not None:
            return Violation(i, "holding", f"walks holding {self.held}")
        found = self._base_path(i, step.path, ())
        self.here = step.path[-1]
        return found

    def _grasp(self, i: int, step: GraspStep) -> Violation | None:
        if self.held is not None:
            return Violation(i, "holding", f"grasps {step.object} holding {self.held}")
        if step.object not in self.poses:
            return Violation(i, "holding", f"no movable object {step.object!r} in the scene")
        self.here = step.stance
        found = self._base_path(i, step.base_path, ())
        if found is None:
            found = self._trajectory(i, step, step.stance, step.object)
        if found is None:
            found = self._grasp_point(i, step)
        self.held = step.object
        return found

    def _displace(self, i: int, step: DisplaceStep) -> Violation | None:
        name = step.object
        if self.held != name:
            what = f"holding {self.held}" if self.held else "with the hands free"
            return Violation(i, "holding", f"displaces {name} {what}")
        current = self.poses[name]
        if not _near(step.from_pose, current):
            return Violation(i, "from_pose", f"'from' {_fmt(step.from_pose)} is not where {name} "
                             f"stands, {_fmt(current)}")
        if not _near(step.object_path[0], step.from_pose) or not _near(step.object_path[-1],
                                                                         step.to_pose):
            return Violation(i, "object_path", f"object_path runs {_fmt(step.object_path[0])} -> "
                             f"{_fmt(step.object_path[-1])}, not 'from' {_fmt(step.from_pose)} -> "
                             f"'to' {_fmt(step.to_pose)}")
        found = self._base_path(i, step.path, (name,))
        if found is None:
            found = self._object_path(i, step)
        if found is None:
            found = self._rigid(i, step)
        if found is None:
            found = self._range(i, step)
        if found is None:
            found = self._trajectory(i, step, step.path[0], name)
        self.here = step.path[-1]
        self.poses[name] = step.to_pose
        self.fcl.set_object_pose(name, _pose(step.to_pose))
        return found

    def _release(self, i: int, step: ReleaseStep) -> Violation | None:
        if self.held != step.object:
            what = f"holding {self.held}" if self.held else "with the hands free"
            return Violation(i, "holding", f"releases {step.object} {what}")
        self.held = None
        return self._trajectory(i, step, self.here, step.object)

    def _goal(self, last: int) -> Violation | None:
        goal = self.scene.goal
        end = self.here
        off = math.hypot(end[0] - goal.x, end[1] - goal.y)
        if off > goal.position_tolerance + 1e-9:
            return Violation(last, "goal", f"ends at {_fmt(end)}, {off:.3f} m from the goal "
                             f"({goal.position_tolerance:.3f} m allowed)")
        if goal.yaw is not None:
            turn = abs(_wrap(end[2] - goal.yaw))
            if turn > goal.heading_tolerance + 1e-9:
                return Violation(last, "goal", f"ends heading {end[2]:.3f} rad, {turn:.3f} rad from "
                                 f"the goal's ({goal.heading_tolerance:.3f} rad allowed)")
        return None

    # --- floor geometry ------------------------------------------------------------------

    def _base_path(self, i: int, path: Sequence[Sequence[float]], ignore: Collection[str]
                   ) -> Violation | None:
        for pose in densify(np.asarray(path, dtype=float), CHECK_STEP, ROBOT_RADIUS):
            hits = self.fcl.footprint_collisions(_pose(pose), ignore=ignore)
            if hits:
                return Violation(i, "base_collision", f"the robot's footprint at {_fmt(pose)} "
                                 f"overlaps {', '.join(hits)}")
        return None

    def _object_path(self, i: int, step: DisplaceStep) -> Violation | None:
        radius = _object_radius(self.scene, step.object)
        for pose in densify(np.asarray(step.object_path, dtype=float), CHECK_STEP, radius):
            hits = self.fcl.object_footprint_collisions(step.object, _pose(pose))
            if hits:
                return Violation(i, "object_collision", f"{step.object} at {_fmt(pose)} overlaps "
                                 f"{', '.join(hits)}")
        return None

    def _rigid(self, i: int, step: DisplaceStep) -> Violation | None:
        if len(step.path) != len(step.object_path):
            return Violation(i, "held_rigid", f"{len(step.path)} base waypoints for "
                             f"{len(step.object_path)} object waypoints")
        first = _relative(step.path[0], step.object_path[0])
        for k, (base, obj) in enumerate(zip(step.path, step.object_path)):
            rel = _relative(base, obj)
            shift = math.hypot(rel[0] - first[0], rel[1] - first[1])
            turn = abs(_wrap(rel[2] - first[2]))
            if shift > HELD_TOLERANCE or turn > HELD_YAW_TOLERANCE:
                return Violation(i, "held_rigid", f"at waypoint {k} the object is {shift:.3f} m and "
                                 f"{turn:.3f} rad off its pose relative to the base at the grasp")
        return None

    def _range(self, i: int, step: DisplaceStep) -> Violation | None:
        obj = self.scene.movable_named(step.object)
        far = math.hypot(step.to_pose[0] - obj.pose.x, step.to_pose[1] - obj.pose.y)
        if far > obj.range + 1e-9:
            return Violation(i, "range", f"{obj.name} ends {far:.3f} m from where it stood, its "
                             f"range is {obj.range:.3f} m")
        return None

    # --- whole-body trajectories ---------------------------------------------------------

    def _trajectory(self, i: int, step: GraspStep | DisplaceStep | ReleaseStep,
                    stance: Sequence[float], handled: str) -> Violation | None:
        if not step.trajectory:
            return Violation(i, "trajectory", f"a {step.action} step needs a non-empty trajectory")
        robot, n = self.robot, len(self.robot.joint_names)
        at = _Stance(robot, _pose(stance))
        for k, vector in enumerate(step.trajectory):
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
            hits = self.fcl.robot_collisions(q, ignore=(handled,))
            if hits:
                return Violation(i, "collision", f"vector {k}: the robot touches {', '.join(hits)}")
            pairs = self._self_collisions(q)
            if pairs:
                return Violation(i, "self_collision", f"vector {k}: {pairs}")
        return None

    def _self_collisions(self, q: np.ndarray) -> str:
        if self.bullet is None:
            self.bullet = PyBulletWorld(self.scene)
        self.bullet.set_robot_base_transform(q[:3], q[3:7])
        self.bullet.set_robot_joints(dict(zip(self.robot.joint_names, (float(v) for v in q[7:]))))
        contacts = self.bullet.self_collisions()
        return ", ".join(f"{c.link_a}-{c.link_b}" for c in contacts[:3])

    def _grasp_point(self, i: int, step: GraspStep) -> Violation | None:
        at = _Stance(self.robot, _pose(step.stance))
        q = at.configuration(np.clip(np.asarray(step.trajectory[-1], dtype=float),
                                     self.lower, self.upper))
        hands = self.robot.hand_poses(q)
        obj = self.scene.movable_named(step.object)
        best = math.inf
        for grasp in obj.type.grasps:
            off = max(float(np.linalg.norm(hands[t.hand].translation - np.asarray(t.position)))
                      for t in grasp_targets(grasp, _pose(self.poses[step.object])))
            best = min(best, off)
        if best > GRASP_TOLERANCE:
            return Violation(i, "grasp_point", f"at the end of the grasp the hands are {best:.3f} m "
                             f"from the nearest grasp of {step.object} ({GRASP_TOLERANCE:.3f} m allowed)")
        return None


def validate_plan(plan: Plan, scene: Scene, *, robot: PinocchioRobot | None = None
                  ) -> Violation | None:
    """The first violation of the plan's invariants in plan order, or None if it is valid.

    plan: the plan to check; scene: the scene it was planned in (objects start where it
    puts them); robot: the scene's robot model (built from ``scene.robot`` if None). See the
    module docstring for the checks and their order.
    """
    replay = _Replay(plan, scene, robot)
    try:
        return replay.run()
    finally:
        replay.close()

"""A plan as a timeline of keyframes: where the robot's base, its joints and each object are
when, for the 3-D replay (HTML and GIF) to play.

`build_timeline` walks the plan's steps in order, each from where the previous one ended:

- ``walk``: the base along the path at `WALK_SPEED` and `TURN_SPEED`, one key per waypoint,
  in the posture it has. A step with walking data (``step.walking``: footsteps, CoM rows
  every ``dt``, and the whole-body trajectory every ``dt``) plays that trajectory instead,
  the base following the CoM, and its footsteps are kept for drawing.
- ``grasp`` and ``release``: the trajectory's joint vectors, each taking the time its largest
  joint move takes at the robot's nominal joint speed (`MANIPULATION_JOINT_SPEED`).
- ``displace``: the holding posture, the base along ``path`` and the object along
  ``object_path`` (waypoint for waypoint when both have as many, else by the fraction of
  the way). A lifted object (manipulation ``lift``) rises with the hands from the lowest
  point of the grasp motion on and comes down with them in ``release``; a pushed one
  stays on the floor.
- ``push``: the base along ``path``, the object in front of it along ``object_path``.

Units: s, m, rad. Joint vectors are in the robot's joint order
(`envmanip_tamp.backends.visual_geometry.RobotGeometry.joint_names`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from envmanip_tamp.backends.visual_geometry import RobotGeometry
from envmanip_tamp.plan.model import DisplaceStep, GraspStep, Plan, PushStep, ReleaseStep, WalkStep
from envmanip_tamp.plan.walking_fields import MANIPULATION_JOINT_SPEED
from envmanip_tamp.world.shapes import wrap_angle

WALK_SPEED = 0.25
"""Base speed (m/s) of a walk without walking data: about HRP-2's 0.22 m step every 0.8 s."""
TURN_SPEED = 0.5
"""Base turning speed (rad/s) of a walk without walking data."""
MIN_KEY_INTERVAL = 0.04
"""Shortest time (s) between two keys of a motion, so that every key shows."""
HOLD_S = 0.4
"""Pause (s) at the start of the replay and after each step, to tell the steps apart."""

ObjectPose = tuple[float, float, float, float]
"""An object's pose: x, y (m), height of its frame above the floor (m), yaw (rad)."""


@dataclass(frozen=True, slots=True)
class RobotKey:
    """The robot at time ``t`` (s): base (x, y, z, yaw; m, rad) and joints (rad)."""

    t: float
    base: tuple[float, float, float, float]
    joints: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class ObjectKey:
    """A movable object at time ``t`` (s) at ``pose`` (`ObjectPose`)."""

    t: float
    pose: ObjectPose


@dataclass(frozen=True, slots=True)
class StepSpan:
    """When step ``index`` (0-based) of the plan plays: from ``start`` to ``end`` (s)."""

    index: int
    action: str
    pddl: str
    start: float
    end: float


@dataclass(frozen=True, slots=True)
class FootstepMark:
    """A footstep to draw: its ``side``, sole-centre floor ``pose`` (x, y, yaw) and the time
    ``t`` (s from the replay's start) at which the foot lands."""

    side: str
    pose: tuple[float, float, float]
    t: float


@dataclass(frozen=True, slots=True)
class Timeline:
    """The replay of a plan (or of a scene alone: one robot key, no spans).

    Attributes:
        robot: the robot's keys, in time order.
        objects: per movable object that moves, its keys in time order; an object absent
            stays where the scene puts it.
        spans: the steps, in order.
        footsteps: the footsteps of walks with walking data.
        duration: the replay's length (s).
    """

    robot: tuple[RobotKey, ...]
    objects: Mapping[str, tuple[ObjectKey, ...]] = field(default_factory=lambda: MappingProxyType({}))
    spans: tuple[StepSpan, ...] = ()
    footsteps: tuple[FootstepMark, ...] = ()
    duration: float = 0.0

    def robot_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The base (x, y, z, yaw) and joints at time ``t`` (s), interpolated between keys."""
        i, s = _bracket([k.t for k in self.robot], t)
        a, b = self.robot[i], self.robot[min(i + 1, len(self.robot) - 1)]
        base = np.array(a.base) + s * (np.array(b.base) - np.array(a.base))
        base[3] = a.base[3] + s * wrap_angle(b.base[3] - a.base[3])
        joints = np.array(a.joints) + s * (np.array(b.joints) - np.array(a.joints))
        return base, joints

    def object_at(self, name: str, t: float, rest: ObjectPose) -> ObjectPose:
        """Where object ``name`` is at time ``t`` (s); ``rest`` if it never moves."""
        keys = self.objects.get(name)
        if not keys:
            return rest
        i, s = _bracket([k.t for k in keys], t)
        a, b = keys[i].pose, keys[min(i + 1, len(keys) - 1)].pose
        return (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]),
                a[3] + s * wrap_angle(b[3] - a[3]))

    def span_at(self, t: float) -> StepSpan | None:
        """The step playing at time ``t`` (s), or the last one begun (None before the first)."""
        current = None
        for span in self.spans:
            if span.start <= t + 1e-9:
                current = span
        return current


def _bracket(times: Sequence[float], t: float) -> tuple[int, float]:
    """The key index before ``t`` and the fraction (0..1) of the way to the next key."""
    i = max(0, int(np.searchsorted(times, t, side="right")) - 1)
    if i >= len(times) - 1:
        return len(times) - 1, 0.0
    gap = times[i + 1] - times[i]
    return i, 0.0 if gap <= 0 else min(1.0, max(0.0, (t - times[i]) / gap))


def _base_move_time(a: Sequence[float], b: Sequence[float]) -> float:
    """Time (s) of the straight base motion from ``a`` to ``b`` ((x, y, yaw))."""
    move = math.hypot(b[0] - a[0], b[1] - a[1]) / WALK_SPEED
    turn = abs(wrap_angle(b[2] - a[2])) / TURN_SPEED
    return max(move, turn, MIN_KEY_INTERVAL)


def _fractions(path: Sequence[Sequence[float]]) -> np.ndarray:
    """Cumulative length fractions (0..1) at each waypoint of a path (uniform if it has none)."""
    steps = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(path)]
    total = sum(steps)
    if total <= 0:
        return np.linspace(0.0, 1.0, len(path)) if len(path) > 1 else np.zeros(1)
    return np.concatenate([[0.0], np.cumsum(steps) / total])


def _along(path: Sequence[Sequence[float]], s: float) -> tuple[float, float, float]:
    """The pose at fraction ``s`` (0..1) of a path's length (heading turned the short way)."""
    fractions = _fractions(path)
    i, u = _bracket(list(fractions), s)
    a, b = path[i], path[min(i + 1, len(path) - 1)]
    return (a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), a[2] + u * wrap_angle(b[2] - a[2]))


class _Builder:
    """The running state while the steps are laid out: time, robot, held object."""

    def __init__(self, geometry: RobotGeometry, names: Sequence[str], start: Sequence[float], height: float,
                 rest: Mapping[str, ObjectPose]):
        self.geometry = geometry
        self.names = tuple(names)
        self.height = height
        self.t = 0.0
        self.base = (float(start[0]), float(start[1]), float(start[2]))
        self.joints = geometry.nominal()
        self.robot: list[RobotKey] = []
        self.objects: dict[str, list[ObjectKey]] = {}
        self.poses: dict[str, ObjectPose] = dict(rest)
        self.footsteps: list[FootstepMark] = []
        self.grip_height = 0.0  # hand height (m above the base) when the held object was taken
        self.key()

    def vector(self, row: Sequence[float]) -> np.ndarray:
        return self.geometry.joint_vector(self.names, row)

    def key(self, base: Sequence[float] | None = None) -> None:
        x, y, yaw = self.base
        full = (x, y, self.height, yaw) if base is None else tuple(float(v) for v in base)
        if self.robot and self.robot[-1].t >= self.t - 1e-9:
            self.robot.pop()
        self.robot.append(RobotKey(self.t, full, tuple(float(v) for v in self.joints)))  # type: ignore[arg-type]

    def move_object(self, name: str, pose: ObjectPose) -> None:
        keys = self.objects.setdefault(name, [ObjectKey(0.0, self.poses[name])])
        if len(keys) > 1 and keys[-1].t >= self.t - 1e-9:
            keys.pop()  # a later pose at the same time replaces the earlier one
        keys.append(ObjectKey(self.t, pose))
        self.poses[name] = pose

    def hold_object(self, name: str) -> None:
        """Key ``name`` where it is now, so that it stays there until its next key."""
        self.move_object(name, self.poses[name])

    def lift(self) -> float:
        """How far (m) the hands are above where they took the held object."""
        return max(0.0, self.geometry.hand_height(self.joints) - self.grip_height)

    def pause(self, seconds: float = HOLD_S) -> None:
        self.t += seconds
        self.key()

    # --- the steps -----------------------------------------------------------------------

    def joint_motion(self, trajectory: Sequence[Sequence[float]], held: str | None = None,
                     lowering: bool = False) -> None:
        for row in trajectory:
            q = self.vector(row)
            self.t += max(float(np.abs(q - self.joints).max(initial=0.0)) / MANIPULATION_JOINT_SPEED,
                          MIN_KEY_INTERVAL)
            self.joints = q
            self.key()
            if held is not None:
                x, y, z, yaw = self.poses[held]
                lift = self.lift()
                self.move_object(held, (x, y, min(z, lift) if lowering else lift, yaw))

    def base_motion(self, path: Sequence[Sequence[float]], object_path: Sequence[Sequence[float]] | None = None,
                    held: str | None = None, lift: float = 0.0) -> None:
        same = object_path is not None and len(object_path) == len(path)
        fractions = _fractions(path)
        for k, waypoint in enumerate(path):
            if k:
                self.t += _base_move_time(self.base, waypoint)
            self.base = (float(waypoint[0]), float(waypoint[1]), float(waypoint[2]))
            self.key()
            if held is not None and object_path is not None:
                ox, oy, oyaw = object_path[k] if same else _along(object_path, float(fractions[k]))
                self.move_object(held, (float(ox), float(oy), lift, float(oyaw)))

    def walking_motion(self, step: WalkStep | DisplaceStep, walking: object,
                       held: str | None = None, lift: float = 0.0) -> bool:
        """Play a step's walking trajectory (True), or return False if it has none."""
        trajectory = getattr(walking, "trajectory", None) or step.trajectory
        dt = float(getattr(walking, "dt", 0.0) or 0.0)
        if not trajectory or dt <= 0 or len(trajectory) < 2:
            return False
        start = self.t
        com = getattr(walking, "com", ()) or ()
        n = len(trajectory)
        for k, row in enumerate(trajectory):
            s = k / (n - 1)
            x, y, yaw = _along(step.path, s)
            self.joints = self.vector(row)
            if len(com) == n:
                offset = self.geometry.com_in_base(self.joints)
                c, si = math.cos(yaw), math.sin(yaw)
                x = float(com[k][1]) - (c * offset[0] - si * offset[1])
                y = float(com[k][2]) - (si * offset[0] + c * offset[1])
            self.t = start + k * dt
            self.base = (x, y, yaw)
            self.key()
            if held is not None and isinstance(step, DisplaceStep):
                ox, oy, oyaw = _along(step.object_path, s)
                self.move_object(held, (ox, oy, lift, oyaw))
        for f in getattr(walking, "footsteps", ()) or ():
            self.footsteps.append(FootstepMark(str(f.side), tuple(float(v) for v in f.pose), start + float(f.t)))  # type: ignore[arg-type]
        last = step.path[-1]
        self.base = (float(last[0]), float(last[1]), float(last[2]))
        return True


def build_timeline(geometry: RobotGeometry, plan: Plan | None, start: Sequence[float], base_height: float,
                   rest: Mapping[str, ObjectPose], lifted: Collection[str] = ()) -> Timeline:
    """The replay of ``plan`` (see the module docstring); without a plan, the robot standing
    at ``start`` (x, y, yaw) in its nominal posture.

    Args:
        geometry: the robot.
        plan: a solved plan, or None.
        start: the robot's start pose (x, y, yaw).
        base_height: height (m) of the base origin above the floor.
        rest: each movable object's pose where the scene puts it.
        lifted: the objects that are lifted (manipulation ``lift``): they rise and come down
            with the hands, from the lowest point of the grasp on; the others stay on the floor.
    """
    if plan is None or not plan.solved:
        return Timeline(robot=tuple(_Builder(geometry, (), start, base_height, rest).robot))
    b = _Builder(geometry, plan.joint_names, start, base_height, rest)
    b.pause()
    spans: list[StepSpan] = []
    held: str | None = None
    lift = 0.0
    for index, step in enumerate(plan.steps):
        begin = b.t
        walking = getattr(step, "walking", None)
        if isinstance(step, WalkStep):
            if walking is None or not b.walking_motion(step, walking):
                if step.trajectory:
                    b.joints = b.vector(step.trajectory[-1])
                b.base_motion(step.path)
        elif isinstance(step, GraspStep):
            b.base = step.stance
            b.key()
            held = step.object
            rows = step.trajectory
            heights = [b.geometry.hand_height(b.vector(row)) for row in rows]
            contact = int(np.argmin(heights)) if rows and held in lifted else len(rows) - 1
            b.joint_motion(rows[:contact + 1])
            b.grip_height = heights[contact] if rows else b.geometry.hand_height(b.joints)
            b.hold_object(held)
            b.joint_motion(rows[contact + 1:], held=held if held in lifted else None)
        elif isinstance(step, DisplaceStep):
            held = step.object
            if step.trajectory:
                b.joint_motion(step.trajectory[:1], held=held if held in lifted else None)
            lift = b.lift() if held in lifted else 0.0
            if walking is None or not b.walking_motion(step, walking, held=held, lift=lift):
                b.base_motion(step.path, step.object_path, held=held, lift=lift)
        elif isinstance(step, ReleaseStep):
            b.joint_motion(step.trajectory, held=step.object if step.object in lifted else None,
                           lowering=True)
            x, y, _, yaw = b.poses[step.object]
            b.move_object(step.object, (x, y, 0.0, yaw))
            held = None
        elif isinstance(step, PushStep):
            b.hold_object(step.object)
            b.base_motion(step.path, step.object_path, held=step.object, lift=0.0)
        spans.append(StepSpan(index, step.action, step.pddl, begin, b.t))
        b.pause()
    objects = MappingProxyType({name: tuple(keys) for name, keys in b.objects.items()})
    return Timeline(robot=tuple(b.robot), objects=objects, spans=tuple(spans),
                    footsteps=tuple(b.footsteps), duration=b.t)

"""The displacing obstacle location search (paper VII-A): where to put an object.

Candidate poses lie within the object's movable range around where it stands. A candidate
is rejected if the object there would overlap the walking corridor of the path to the
goal, or any corridor the caller says later steps will use (so that a displaced object
never blocks a later part of the walk), if it collides with fixed geometry or another
object, or if the robot cannot carry or push it there: the robot keeps its grip, so robot
and object move rigidly together from the stance to the release stance, and both
footprints must stay clear all along. Among the remaining candidates the one closest to
the object's current pose is chosen (paper VII-B).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from envmanip_tamp.samplers.base import Budget, Failure, Outcome
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Pose2D, Shape, wrap_angle

RING_STEP = 0.05
"""Radial spacing (m) of candidate positions."""
ARC_STEP = 0.05
"""Spacing (m) of candidate positions along each ring."""
YAW_OFFSETS = tuple(math.radians(a) for a in (0, -15, 15, -30, 30, -45, 45, -90, 90))
"""Turns (rad) of the object (and the robot holding it) tried at each position."""
CHECK_STEP = 0.02
"""Spacing (m) at which the carrying motion is checked."""
CHECK_TURN = math.radians(2.0)
"""Heading spacing (rad) at which the carrying motion is checked."""


class Corridor(Protocol):
    """A region of the floor the robot will sweep (see `samplers.corridor`)."""

    def overlaps(self, footprint: Footprint) -> bool: ...


@dataclass(frozen=True, slots=True)
class Displacement:
    """Where an object goes and how it gets there.

    Attributes:
        to_pose: the object's new pose on the floor.
        release_stance: the robot's base pose when it lets go.
        base_path: the robot's base waypoints from the grasp stance to the release stance.
        object_path: the object's poses along ``base_path`` (same length). Both are the
            straight segment for a translation, and densely sampled when the object turns
            (so that straight interpolation between waypoints follows the rigid motion).
        distance: how far the object moves (m).
    """

    to_pose: Pose2D
    release_stance: Pose2D
    base_path: tuple[Pose2D, ...]
    object_path: tuple[Pose2D, ...]
    distance: float


def relative(frame: Pose2D, pose: Pose2D) -> Pose2D:
    """``pose`` expressed in ``frame`` (both floor poses)."""
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    dx, dy = pose.x - frame.x, pose.y - frame.y
    return Pose2D(c * dx + s * dy, -s * dx + c * dy, wrap_angle(pose.yaw - frame.yaw))


def compose(frame: Pose2D, local: Pose2D) -> Pose2D:
    """``local`` (given in ``frame``) in the world."""
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    return Pose2D(frame.x + c * local.x - s * local.y, frame.y + s * local.x + c * local.y,
                  wrap_angle(frame.yaw + local.yaw))


def candidate_poses(from_pose: Pose2D, range_m: float) -> list[Pose2D]:
    """Candidate object poses within ``range_m`` of ``from_pose``, closest first."""
    out: list[tuple[float, int, Pose2D]] = []
    radii = np.arange(RING_STEP, range_m + 1e-9, RING_STEP)
    for radius in radii:
        count = max(8, int(math.ceil(2 * math.pi * radius / ARC_STEP)))
        for k in range(count):
            angle = 2 * math.pi * k / count
            x = from_pose.x + radius * math.cos(angle)
            y = from_pose.y + radius * math.sin(angle)
            for j, turn in enumerate(YAW_OFFSETS):
                out.append((round(float(radius), 9), j, Pose2D(x, y, wrap_angle(from_pose.yaw + turn))))
    out.sort(key=lambda item: (item[0], item[1]))
    return [pose for _, _, pose in out]


def interpolate(a: Pose2D, b: Pose2D) -> list[Pose2D]:
    """Poses from ``a`` to ``b`` (straight, heading the short way) at the check spacing."""
    turn = wrap_angle(b.yaw - a.yaw)
    n = max(1, int(math.ceil(max(a.distance_to(b) / CHECK_STEP, abs(turn) / CHECK_TURN))))
    return [Pose2D(a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, wrap_angle(a.yaw + turn * t))
            for t in (i / n for i in range(n + 1))]


def search_displacement_location(
    shape: Shape,
    from_pose: Pose2D,
    stance: Pose2D,
    range_m: float,
    *,
    object_free: Callable[[Pose2D], bool],
    robot_free: Callable[[Pose2D], bool],
    corridors: Sequence[Corridor],
    budget: Budget,
    release_free: Callable[[Pose2D], bool] | None = None,
    plan_carry: Callable[[Pose2D, Pose2D], Sequence[Pose2D] | None] | None = None,
    planned_carries: int = 10,
) -> Outcome[Displacement]:
    """Find the closest pose within range that keeps every corridor free.

    Args:
        shape: the object's footprint shape.
        from_pose: where the object stands; ``stance``: where the robot holding it stands.
        range_m: the object's movable range (m).
        object_free: the object's footprint at a pose is clear of fixed geometry and
            every other object (and inside the floor).
        robot_free: the robot's walking footprint at a pose is clear (the held object
            does not count).
        corridors: regions the object must stay off: the walk to the goal and later walks.
        release_free: whether the robot, holding the object, may stand at a release stance
            (its whole-body posture there is collision-free); checked last, being the
            dearest test.
        plan_carry: where the straight carrying motion is blocked, a planner of the robot's
            base path (the object rigidly held) from the stance to a release stance, or None;
            tried for the first ``planned_carries`` such candidates.
        budget: ``time_s`` bounds the search; ``attempts`` bounds the candidates whose
            carrying motion is checked.
    """
    deadline = budget.deadline()
    candidates = candidate_poses(from_pose, range_m)
    clear = _corridor_prefilter(candidates, shape, corridors)
    grip = relative(from_pose, stance)  # the robot in the object's frame, fixed while holding
    ungrip = relative(stance, from_pose)  # the object in the robot's frame
    rejected = {"corridor": 0, "collision": 0, "robot": 0, "carry": 0, "posture": 0}
    carried = 0
    for pose, verdict in zip(candidates, clear):
        if time.perf_counter() > deadline:
            return Outcome.fail(Failure.BUDGET, _summary(rejected))
        footprint = Footprint.of_shape(shape, pose)
        if verdict == _ON or (verdict == _UNKNOWN and any(c.overlaps(footprint) for c in corridors)):
            rejected["corridor"] += 1
            continue
        if not object_free(pose):
            rejected["collision"] += 1
            continue
        release = compose(pose, grip)
        if not robot_free(release):
            rejected["robot"] += 1
            continue
        if carried >= budget.attempts:
            return Outcome.fail(Failure.BUDGET, _summary(rejected))
        carried += 1
        robot_path = interpolate(stance, release)
        object_path = [compose(q, ungrip) for q in robot_path]
        if not all(robot_free(q) and object_free(p) for q, p in zip(robot_path[1:], object_path[1:])):
            planned = None
            if plan_carry is not None and planned_carries > 0:
                planned_carries -= 1
                planned = plan_carry(stance, release)
            if planned is None:
                rejected["carry"] += 1
                continue
            robot_path = [q for a, b in zip(planned[:-1], planned[1:]) for q in interpolate(a, b)[:-1]]
            robot_path.append(planned[-1])
            object_path = [compose(q, ungrip) for q in robot_path]
            # the plan is followed waypoint to waypoint in straight moves: check those
            if not all(robot_free(q) for a, b in zip(robot_path, robot_path[1:]) for q in interpolate(a, b)) or \
                    not all(object_free(p) for a, b in zip(object_path, object_path[1:]) for p in interpolate(a, b)):
                rejected["carry"] += 1
                continue
        if release_free is not None and not release_free(release):
            rejected["posture"] += 1
            continue
        if len(robot_path) == len(interpolate(stance, release)) and abs(wrap_angle(pose.yaw - from_pose.yaw)) < 1e-9:
            # a pure translation: the straight segments are the motion itself
            robot_path, object_path = [stance, release], [from_pose, pose]
        return Outcome.success(Displacement(
            pose, release, tuple(robot_path), tuple(object_path), from_pose.distance_to(pose)))
    return Outcome.fail(Failure.NO_CANDIDATE, _summary(rejected))


_ON, _OFF, _UNKNOWN = 0, 1, 2


def _corridor_prefilter(candidates: Sequence[Pose2D], shape: Shape, corridors: Sequence[Corridor]) -> np.ndarray:
    """For each candidate, whether its footprint is surely on a corridor, surely off every
    corridor, or needs the exact test: from the distance of its centre to the nearest
    corridor sample (a centre within the footprint's inscribed radius of a sample's centre
    lies inside that sample; beyond both circumradii the two cannot meet)."""
    verdict = np.full(len(candidates), _UNKNOWN, dtype=np.int8)
    samples = [c for c in corridors if getattr(c, "centres", None) is not None and len(c.centres)]
    if len(samples) != len(corridors) or not candidates:
        return verdict
    from scipy.spatial import cKDTree

    centres = np.array([(p.x, p.y) for p in candidates])
    far = np.ones(len(candidates), dtype=bool)
    on = np.zeros(len(candidates), dtype=bool)
    radius = shape.footprint_radius()
    for corridor in samples:
        distance, _ = cKDTree(corridor.centres).query(centres)
        inner = min(corridor.length, corridor.width) / 2.0
        outer = math.hypot(corridor.length, corridor.width) / 2.0
        on |= distance < inner - 1e-6
        far &= distance > outer + radius + 1e-3
    verdict[on] = _ON
    verdict[far & ~on] = _OFF
    return verdict


def _summary(rejected: dict[str, int]) -> str:
    return "candidates rejected: " + ", ".join(f"{n} {why}" for why, n in rejected.items())

"""The displacing obstacle location search (paper VII-A): where to put an object.

Candidate poses lie within the object's movable range around where it stands. A candidate
is rejected if the object there would overlap the walking corridor of the path to the
goal, or any corridor the caller says later steps will use (so that a displaced object
never blocks a later part of the walk), if it collides with fixed geometry or another
object, or if the robot cannot carry or push it there: the robot keeps its grip, so robot
and object move rigidly together from the stance to the release stance, and both
footprints must stay clear all along. Among the remaining candidates the one closest to
the object's current pose is chosen (paper VII-B).

Cost. Candidates are made a ring (radius) at a time, as the search reaches them, and each
ring's corridor test is one vectorised pass (`envmanip_tamp.samplers.corridor.shape_overlaps`
after a distance prefilter). The tests then run cheapest first: the object's and the robot's
footprints, the straight carrying motion, and only for a candidate that passes them all, the
caller's release check; where the straight carry is blocked, a planned carry and its checks come
before the release check (most planned carries that fail, fail their checks: a release motion
costs as much as a planner run).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from envmanip_tamp.samplers.base import Budget, Failure, Outcome
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.se2 import CHECK_STEP, Pose2D, compose, densify, relative, wrap_angle
from envmanip_tamp.world.shapes import Shape

RING_STEP = 0.05
"""Radial spacing (m) of candidate positions."""
ARC_STEP = 0.05
"""Spacing (m) of candidate positions along each ring."""
YAW_OFFSETS = tuple(math.radians(a) for a in (0, -15, 15, -30, 30, -45, 45, -90, 90))
"""Turns (rad) of the object (and the robot holding it) tried at each position."""
ROBOT_TURN_RADIUS = 0.36
"""Default radius (m) of the robot points whose motion the carrying checks bound when it turns:
HRP-2's half diagonal (`envmanip_tamp.world.se2.body_radius` of its footprint); callers pass
their robot's."""
CARRY_DETOUR = 3.0
"""A planned carrying motion may be at most this many times as long as the straight one..."""
CARRY_SLACK = 0.5
"""... plus this much (m): a pose that takes a long walk round to reach is no closer."""
WALKING_REJECTIONS = 3
"""Carries the robot may fail to walk (``walkable``) before a search gives up (``BUDGET``):
a walking motion costs 0.3-1 s, and where three fail from one stance the holding posture
there is what fails (a lean that takes a hip beyond its limit, an arm near a shelf), which
another stance or grasp of the strategies' mends and another place seldom does."""


class SweptRegion(Protocol):
    """A region of the floor the robot will sweep, that a displaced object must stay off
    (an `envmanip_tamp.samplers.corridor.Corridor`, or any value with ``overlaps``)."""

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


def candidate_rings(from_pose: Pose2D, range_m: float) -> Iterator[list[Pose2D]]:
    """Candidate object poses within ``range_m`` of ``from_pose``, one ring (radius) at a
    time, closest ring first; in a ring, by turn (`YAW_OFFSETS` order), then by angle.
    Rings are made as the search reaches them (most searches end in the first few)."""
    for radius in np.arange(RING_STEP, range_m + 1e-9, RING_STEP):
        count = max(8, math.ceil(2 * math.pi * radius / ARC_STEP))
        positions = []
        for k in range(count):
            angle = 2 * math.pi * k / count
            positions.append((from_pose.x + radius * math.cos(angle), from_pose.y + radius * math.sin(angle)))
        yield [Pose2D(x, y, wrap_angle(from_pose.yaw + turn)) for turn in YAW_OFFSETS for x, y in positions]


def candidate_poses(from_pose: Pose2D, range_m: float) -> list[Pose2D]:
    """Candidate object poses within ``range_m`` of ``from_pose``, closest first (the rings
    of `candidate_rings`, concatenated)."""
    return [pose for ring in candidate_rings(from_pose, range_m) for pose in ring]


def interpolate(a: Pose2D, b: Pose2D, radius: float = ROBOT_TURN_RADIUS) -> list[Pose2D]:
    """Poses from ``a`` to ``b`` (the straight motion, both ends included) at the validator's
    spacing for a robot of ``radius`` (m; `envmanip_tamp.world.se2.densify`)."""
    return [Pose2D(*map(float, p)) for p in densify(np.array([a.as_tuple(), b.as_tuple()]), CHECK_STEP, radius)]


def search_displacement_location(
    shape: Shape,
    from_pose: Pose2D,
    stance: Pose2D,
    range_m: float,
    *,
    object_free: Callable[[Pose2D], bool],
    robot_free: Callable[[Pose2D], bool],
    corridors: Sequence[SweptRegion],
    budget: Budget,
    release_free: Callable[[Pose2D], bool] | None = None,
    plan_carry: Callable[[Pose2D, Pose2D], Sequence[Pose2D] | None] | None = None,
    planned_carries: int = 10,
    robot_radius: float = ROBOT_TURN_RADIUS,
    posture_free: Callable[[Sequence[Pose2D]], bool] | None = None,
    walkable: Callable[[Sequence[Pose2D], Sequence[Pose2D]], bool] | None = None,
    walking_rejections: int = WALKING_REJECTIONS,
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
            `envmanip_tamp.samplers.corridor.Corridor` values are tested a ring of
            candidates at a time (vectorised); any other object with ``overlaps(footprint)``
            one candidate at a time.
        release_free: whether the robot, holding the object, may stand at a release stance
            (its whole-body posture there is collision-free, the release motion exists);
            asked only of candidates that pass every other test (a planned carry's too).
        plan_carry: where the straight carrying motion is blocked, a planner of the robot's
            base path (the object rigidly held) from the stance to a release stance, or None;
            tried for the first ``planned_carries`` such candidates. A planned path longer
            than `CARRY_DETOUR` times the straight one plus `CARRY_SLACK` is not taken.
        budget: ``time_s`` (and the hard deadline ``stop_at``) bound the search;
            ``attempts`` bounds the candidates whose carrying motion is checked.
        robot_radius: how far (m) the robot's walking footprint reaches from its centre
            (`envmanip_tamp.world.se2.body_radius`): the carrying checks' spacing.
        posture_free: whether the robot in its holding posture keeps its links clear of the
            scene along a base path of the carry (in 3-D: a posture may lean out of the
            walking footprint); None not to check.
        walkable: whether the robot walks the carry (its robot and object paths) with its
            footsteps, walking pattern and whole-body walking motion, asked last of a carry
            that passed every other test (the dearest test); None not to ask.
        walking_rejections: how many carries may fail ``walkable`` before the search gives
            up (``BUDGET``, `WALKING_REJECTIONS`).

    Candidates are visited in the order of `candidate_poses`; the first that passes every
    test is returned, so the result does not depend on the machine's speed (only a deadline
    can cut the search short, with ``BUDGET``).
    """
    if budget.expired():
        return Outcome.fail(Failure.BUDGET, "time limit reached before the displacement search")
    deadline = budget.deadline()
    screen = _CorridorScreen(shape, corridors)
    checks = _CarryChecks(robot_free, object_free, shape.footprint_radius(), robot_radius)
    grip = relative(from_pose, stance)  # the robot in the object's frame, fixed while holding
    carrier = _Carrier(from_pose, stance, relative(stance, from_pose), checks, robot_radius, release_free,
                       plan_carry, planned_carries, posture_free, walkable)
    rejected = {"corridor": 0, "collision": 0, "robot": 0, "carry": 0, "posture": 0, "walking": 0}
    carried = 0
    for ring in candidate_rings(from_pose, range_m):
        on_corridor = screen.verdicts(ring)
        for pose, blocked in zip(ring, on_corridor):
            if time.perf_counter() > deadline:
                return Outcome.fail(Failure.BUDGET, _summary(rejected))
            release = compose(pose, grip)
            why = _placement_rejection(pose, release, blocked, screen, object_free, robot_free)
            if why is None:
                if carried >= budget.attempts:
                    return Outcome.fail(Failure.BUDGET, _summary(rejected))
                carried += 1
                found = carrier.carry(pose, release)
                if not isinstance(found, str):
                    robot_path, object_path = found
                    return Outcome.success(Displacement(
                        pose, release, tuple(robot_path), tuple(object_path), from_pose.distance_to(pose)))
                why = found
            rejected[why] += 1
            if rejected["walking"] >= walking_rejections:
                return Outcome.fail(Failure.BUDGET, f"{_summary(rejected)}: the robot walks none of "
                                                    f"{walking_rejections} carries from this stance")
    return Outcome.fail(Failure.NO_CANDIDATE, _summary(rejected))


def _placement_rejection(pose: Pose2D, release: Pose2D, blocked: bool | None, screen: _CorridorScreen,
                         object_free: Callable[[Pose2D], bool], robot_free: Callable[[Pose2D], bool]
                         ) -> str | None:
    """Why the object may not be put down at ``pose`` (the robot standing at ``release``):
    ``corridor``, ``collision`` or ``robot``; None if it may. ``blocked``: the corridor
    screen's verdict, None if it must be checked exactly."""
    if blocked is None:
        blocked = screen.exact(pose)
    if blocked:
        return "corridor"
    if not object_free(pose):
        return "collision"
    if not robot_free(release):
        return "robot"
    return None


class _Carrier:
    """The carrying motions of one search: the straight (or turning) one from the stance to a
    release stance, else one planned (`plan_carry`, at most ``planned_carries`` times), both
    checked as the validator does; and whether the robot may release there."""

    def __init__(self, from_pose: Pose2D, stance: Pose2D, ungrip: Pose2D, checks: _CarryChecks,
                 robot_radius: float, release_free: Callable[[Pose2D], bool] | None,
                 plan_carry: Callable[[Pose2D, Pose2D], Sequence[Pose2D] | None] | None,
                 planned_carries: int, posture_free: Callable[[Sequence[Pose2D]], bool] | None = None,
                 walkable: Callable[[Sequence[Pose2D], Sequence[Pose2D]], bool] | None = None) -> None:
        self.from_pose, self.stance, self.ungrip, self.checks = from_pose, stance, ungrip, checks
        self.robot_radius, self.release_free = robot_radius, release_free
        self.plan_carry, self.planned_carries = plan_carry, planned_carries
        self.posture_free, self.walkable = posture_free, walkable

    def _clear(self, paths: tuple[list[Pose2D], list[Pose2D]]) -> bool:
        """The carry's footprints, then the holding posture along it, are clear."""
        return self.checks.clear(*paths) and (self.posture_free is None or self.posture_free(paths[0]))

    def _rigid(self, robot_path: list[Pose2D]) -> tuple[list[Pose2D], list[Pose2D]]:
        return robot_path, [compose(q, self.ungrip) for q in robot_path]

    def carry(self, pose: Pose2D, release: Pose2D) -> tuple[list[Pose2D], list[Pose2D]] | str:
        """The robot's and the object's paths carrying it to ``pose`` (the robot ending at
        ``release``), or why there are none: ``carry`` or ``posture``."""
        if abs(wrap_angle(pose.yaw - self.from_pose.yaw)) < 1e-9:
            # a pure translation: the straight segments are the motion itself
            paths = [self.stance, release], [self.from_pose, pose]
        else:  # turning: the rigid motion sampled densely, straight moves in between
            paths = self._rigid(interpolate(self.stance, release, self.robot_radius))
        if not self._clear(paths):
            return self._planned(release)
        return self._accepted(paths, release)

    def _accepted(self, paths: tuple[list[Pose2D], list[Pose2D]], release: Pose2D
                  ) -> tuple[list[Pose2D], list[Pose2D]] | str:
        """A clear carry ``paths`` if the robot may release at ``release`` and walks it, else
        why not (``posture``, ``walking``)."""
        if self.release_free is not None and not self.release_free(release):
            return "posture"
        if self.walkable is not None and not self.walkable(*paths):
            return "walking"
        return paths

    def _planned(self, release: Pose2D) -> tuple[list[Pose2D], list[Pose2D]] | str:
        """Where the straight carry is blocked: a planned one, if any planning is left, checked
        as the straight one is, and then whether the robot may release at ``release`` (a
        release motion costs as much as a planner run, and most planned carries that fail,
        fail their checks). Only the holding posture at ``release`` is checked before planning."""
        if self.plan_carry is None or self.planned_carries <= 0:
            return "carry"
        if self.posture_free is not None and not self.posture_free([release]):
            return "posture"
        self.planned_carries -= 1
        planned = self.plan_carry(self.stance, release)
        if planned is not None and _length(planned) > CARRY_DETOUR * self.stance.distance_to(release) + CARRY_SLACK:
            planned = None  # a detour: a farther pose carried straight is the better choice
        if planned is None:
            return "carry"
        robot_path = [q for a, b in itertools.pairwise(planned) for q in interpolate(a, b, self.robot_radius)[:-1]]
        robot_path.append(planned[-1])
        paths = self._rigid(robot_path)
        if not self._clear(paths):
            return "carry"
        return self._accepted(paths, release)


def _length(path: Sequence[Pose2D]) -> float:
    return sum(a.distance_to(b) for a, b in itertools.pairwise(path))


@dataclass(frozen=True, slots=True)
class _CarryChecks:
    """The carrying motion's collision checks, as plan validation makes them: both paths
    densified (`envmanip_tamp.world.se2.densify`) so that no footprint point moves more
    than `CHECK_STEP` between checked poses, the robot's points within ``robot_radius`` of
    its centre, the object's within its footprint radius."""

    robot_free: Callable[[Pose2D], bool]
    object_free: Callable[[Pose2D], bool]
    object_radius: float
    robot_radius: float

    def clear(self, robot_path: Sequence[Pose2D], object_path: Sequence[Pose2D]) -> bool:
        """Whether the robot following ``robot_path`` and the object following ``object_path``
        (straight moves between waypoints, the heading the short way) stay clear; the
        first poses (where both stand) are not checked."""
        for path, free, radius in ((robot_path, self.robot_free, self.robot_radius),
                                   (object_path, self.object_free, self.object_radius)):
            dense = densify(np.array([q.as_tuple() for q in path]), CHECK_STEP, radius)
            if not all(free(Pose2D(float(x), float(y), float(t))) for x, y, t in dense[1:]):
                return False
        return True


class _CorridorScreen:
    """Whether candidate footprints touch any corridor, decided a ring at a time.

    Corridors with sampled centres (`envmanip_tamp.samplers.corridor.Corridor`) are
    prefiltered by the distance of each candidate's centre to the nearest sample (inside a
    sample's inscribed circle: surely on it; beyond both circumradii: surely off), and the
    rest tested exactly in one vectorised pass (`shape_overlaps`); other corridors are
    left to `exact`, one candidate at a time."""

    def __init__(self, shape: Shape, corridors: Sequence[SweptRegion]) -> None:
        from scipy.spatial import cKDTree

        self.shape, self.corridors = shape, list(corridors)
        self.vectorised = bool(self.corridors) and all(
            getattr(c, "centres", None) is not None and len(c.centres) for c in self.corridors)
        self.trees = [cKDTree(c.centres) for c in self.corridors] if self.vectorised else []

    def verdicts(self, ring: Sequence[Pose2D]) -> list[bool | None]:
        """Per candidate: on a corridor (True), off every corridor (False), or None (ask
        `exact`)."""
        if not self.corridors:
            return [False] * len(ring)
        if not self.vectorised:
            return [None] * len(ring)
        from envmanip_tamp.samplers.corridor import shape_overlaps

        poses = np.array([p.as_tuple() for p in ring])
        radius = self.shape.footprint_radius()
        on = np.zeros(len(ring), dtype=bool)
        unknown = np.zeros(len(ring), dtype=bool)
        for corridor, tree in zip(self.corridors, self.trees):
            distance, _ = tree.query(poses[:, :2])
            inner = min(corridor.length, corridor.width) / 2.0
            outer = math.hypot(corridor.length, corridor.width) / 2.0
            on |= distance < inner - 1e-6
            unknown |= (distance <= outer + radius + 1e-3)
        ask = np.flatnonzero(unknown & ~on)
        for corridor, tree in zip(self.corridors, self.trees):
            if not ask.size:
                break
            hit = shape_overlaps(corridor, self.shape, poses[ask], tree=tree)
            on[ask[hit]] = True
            ask = ask[~hit]
        return on.tolist()

    def exact(self, pose: Pose2D) -> bool:
        footprint = Footprint.of_shape(self.shape, pose)
        return any(c.overlaps(footprint) for c in self.corridors)


def _summary(rejected: dict[str, int]) -> str:
    return "candidates rejected: " + ", ".join(f"{n} {why}" for why, n in rejected.items()
                                               if n or why != "walking")

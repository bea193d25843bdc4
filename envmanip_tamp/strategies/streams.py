"""The samplers of the domain, bound to the planning context: what the `backtrack`
strategy calls to turn optimistic values into real ones.

The shipped samplers of the domain (``(:sampler NAME ...)`` / ``(:test NAME ...)``) are
implemented here; `envmanip_tamp.samplers.registry` names each function under its sampler's
name, with its policies (plugins add theirs). A stream takes the *values* of its input
objects and the *context* of the state it is evaluated in (where each movable object
stands then: PDDLStream's "fluent" streams) and returns the values of its outputs, or a
failure. The values are frozen dataclasses: `ConfValue` (a base pose, with the stance
that produced it), `PoseValue` (an object's floor pose), `GraspValue`, `PathValue` (a base
path with the floor it sweeps) and `TrajValue` (a whole-body trajectory).

Geometry the symbolic layer sees through facts (``path-collides``) is decided by the
``footprint-collision`` test; what it cannot see (whole-body postures against the objects
around) is checked here against the context, and checked again when a plan is accepted
(`motions_valid`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from envmanip_tamp.samplers.base import Failure, Outcome
from envmanip_tamp.samplers.corridor import Corridor
from envmanip_tamp.samplers.displacement_location import Displacement, search_displacement_location
from envmanip_tamp.samplers.standing_location import Stance, search_standing_location
from envmanip_tamp.samplers.walking_path import GoalRegion, WalkingPath
from envmanip_tamp.samplers.whole_body_motion import PostureSequence
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.motion_steps import (
    DISPLACEMENT_BUDGET,
    HEADING_SLACK,
    MOTION_BUDGET,
    STANCE_BUDGET,
    STRAIGHT_MOTION_BUDGET,
    STRAIGHT_STANCE_BUDGET,
    carrying_tests,
    heading_towards,
    near,
    reach_at,
    release_at,
    starting_with,
    walk_to,
)
from envmanip_tamp.world.footprint import Footprint, overlaps
from envmanip_tamp.world.object_types import GraspSpec
from envmanip_tamp.world.scene import MovableObject
from envmanip_tamp.world.se2 import body_radius
from envmanip_tamp.world.shapes import Pose2D

PLANNED_CARRIES = 10
"""Candidates of a first displacement call whose blocked straight carry is planned around
(each plan may take thousands of checks); each retry plans for this many more."""

DISPLACEMENT_MODES = ((True, "full"), (True, None), (False, "lane"), (False, None))
"""Per call of a displacement instance: whether the other objects count as obstacles, and
which corridor of the walk to the goal the object keeps off: the robot's whole footprint
(``full``), a lane as wide as the robot is deep (``lane``: it may pass sideways), or none."""

Context = Mapping[str, Pose2D]
"""Where each movable object stands in the state a stream is evaluated in."""


@dataclass(frozen=True, slots=True, eq=False)
class ConfValue:
    """A robot base configuration: ``pose`` (m, rad); ``stance`` when a standing location
    search made it (the posture and hand targets of its grasp); ``goal`` for the goal."""

    pose: Pose2D
    stance: Stance | None = None
    goal: bool = False


@dataclass(frozen=True, slots=True, eq=False)
class PoseValue:
    """Where object ``obj`` stands on the floor."""

    obj: str
    pose: Pose2D


@dataclass(frozen=True, slots=True, eq=False)
class GraspValue:
    """Grasp ``spec`` of object ``obj``."""

    obj: str
    spec: GraspSpec


@dataclass(frozen=True, slots=True, eq=False)
class PathValue:
    """A base path and what it sweeps: the robot's corridor and, for a carrying path, the
    carried object's footprints along ``object_path``. ``length_m`` is the base's travel."""

    waypoints: tuple[tuple[float, float, float], ...]
    length_m: float
    sweep: Corridor
    carried: str | None = None
    object_path: tuple[Pose2D, ...] = ()
    object_footprints: tuple[Footprint, ...] = ()
    free_of: frozenset[tuple[str, Pose2D]] = frozenset()
    object_sweep: Corridor | None = None

    def collides(self, footprint: Footprint) -> bool:
        """Whether an object standing on ``footprint`` is on the floor this path sweeps."""
        if self.sweep.overlaps(footprint):
            return True
        return any(overlaps(f, footprint) for f in self.object_footprints)


@dataclass(frozen=True, slots=True, eq=False)
class TrajValue:
    """A whole-body trajectory (``motion``), made at stance ``stance`` with ``handled`` in
    the hands' way (left out of collision checks)."""

    motion: PostureSequence
    stance: Pose2D
    handled: str


@dataclass
class StreamWorld:
    """The planning context as the streams see it, with what they remember between calls.

    Attributes:
        ctx: the run's planning context (its collision world is posed per call).
        preview: per object, a walking path from its stance region to the goal with every
            movable removed, whose corridor a displacement keeps free (paper VII-A).
        deadline: the run's (``time.perf_counter()``, s) or None: every sampler stops there.
        regions: the task graph's labelled conservative grid (every movable where the scene
            puts it), or None; initial: those poses.
        releases: the release motions found while checking displacement candidates.
        reaches: the straight reach motions that confirmed stances, and their back-offs.
        produced: per stream instance, the outputs it made so far (for diverse retries).
    """

    ctx: PlanningContext
    deadline: float | None = None
    regions: object | None = None
    initial: Mapping[str, Pose2D] = field(default_factory=dict)
    releases: dict[tuple[str, Pose2D], PostureSequence] = field(default_factory=dict)
    reaches: dict[tuple[str, Pose2D], tuple[PostureSequence, float]] = field(default_factory=dict)
    produced: dict[tuple, list] = field(default_factory=dict)
    _goal_walks: dict[tuple, WalkingPath | None] = field(default_factory=dict)

    def posed(self, context: Context, absent: Sequence[str] = ()) -> None:
        """Put every movable where ``context`` says (those in ``absent`` are left where
        they are and must be ignored by the caller)."""
        for name, pose in context.items():
            if name not in absent:
                self.ctx.collision.set_object_pose(name, pose)

    def separated(self, a: Pose2D, b: Pose2D | None, context: Context) -> bool:
        """Whether, with every object where the scene puts it (``context`` is the initial
        state), ``a`` and ``b`` lie in different regions of the task graph's conservative
        grid (a first walk there is not worth planning: the walk round the fixed geometry
        says what blocks it; a retry plans it anyway). False when unsure."""
        if self.regions is None or b is None or dict(context) != dict(self.initial):
            return False
        la, lb = self.regions.label_of(a), self.regions.label_of(b)
        return bool(la) and bool(lb) and la != lb

    def goal_walk(self, start: Pose2D, moved: Sequence[str] | None = None) -> WalkingPath | None:
        """A walk from ``start`` to the goal with the objects ``moved`` removed and the
        others where they stand now, or, if there is none (or ``moved`` is None), with
        every movable removed (cached)."""
        everything = tuple(o.name for o in self.ctx.scene.movable)
        for ignore in ((tuple(moved), everything) if moved is not None else (everything,)):
            poses = tuple(sorted((n, self.ctx.collision.object_pose(n).as_tuple()) for n in everything
                                 if n not in ignore))
            key = (start.as_tuple(), ignore, poses)
            if key not in self._goal_walks:
                out = walk_to(self.ctx, start, GoalRegion.of_goal(self.ctx.scene.goal), ignore=ignore,
                              deadline=self.deadline, footsteps=False)
                self._goal_walks[key] = out.value if out.ok else None
            if self._goal_walks[key] is not None:
                return self._goal_walks[key]
        return None


def _path_value(path: WalkingPath, footprint: tuple[float, float], free_of: Context = None) -> PathValue:
    if free_of is None:
        free_of = {}
    return PathValue(tuple(tuple(w) for w in path.waypoints), path.length_m, Corridor.along(path, footprint),
                     free_of=frozenset(free_of.items()))


def walking_path(world: StreamWorld, inputs: Sequence[object], context: Context, *,
                 attempt: int) -> Outcome[tuple]:
    """``walking-path (q1 q2) -> (t)``: a walk from ``q1`` to ``q2`` that keeps off the
    objects where the context puts them; if none is found, one round the fixed geometry
    only (the objects it crosses become ``path-collides`` facts: what must be moved)."""
    q1, q2 = inputs
    ctx = world.ctx
    world.posed(context)
    goal = GoalRegion.of_goal(ctx.scene.goal) if q2.goal else q2.pose
    exact = None if q2.goal else q2.pose
    if attempt == 0 and world.separated(q1.pose, q2.pose if not q2.goal else None, context):
        out = Outcome.fail(Failure.NO_PATH, "the start and goal regions of the task graph differ")
    else:
        out = walk_to(ctx, q1.pose, goal, exact=exact, deadline=world.deadline)
    if not out.ok and out.failure == Failure.NO_PATH and attempt > 0:
        out = walk_to(ctx, q1.pose, goal, exact=exact, deadline=world.deadline)  # not proven impossible: again
    if out.ok:
        return Outcome.success((_path_value(out.value, ctx.scene.robot.footprint, context),))
    out = walk_to(ctx, q1.pose, goal, exact=exact, ignore=tuple(context), deadline=world.deadline)
    if not out.ok:
        return Outcome.fail(out.failure, out.detail)
    return Outcome.success((_path_value(out.value, ctx.scene.robot.footprint),))


def standing_location(world: StreamWorld, inputs: Sequence[object], context: Context, *,
                      attempt: int, previous: Sequence[tuple] = (),
                      alternatives: Sequence[GraspValue] = ()) -> Outcome[tuple]:
    """``standing-location (o p g) -> (q)`` (paper VI-A): where to stand to take grasp
    ``g`` of ``o`` at ``p``, clear of the objects around, heading closest to the walk to
    the goal; a retry avoids the stances found before. With ``alternatives`` (other grasps
    of ``o``), the search picks the best of them all: the stance says which
    (``q.stance.grasp``). As in the task graph's refinement, each stance is confirmed by a
    straight reach motion (kept for ``whole-body-reach``); if none reaches straight, a
    stance confirmed by IK alone is returned and the reach is planned."""
    obj, pose, grasp = inputs
    specs = (grasp.spec, *(g.spec for g in alternatives))
    ctx = world.ctx
    world.posed({**context, obj: pose.pose})
    before = [out[0].pose for out in previous]
    walk = world.goal_walk(ctx.scene.start)
    heading = heading_towards(walk, pose.pose) if walk is not None else None

    def reach_straight(s: Stance) -> Outcome:
        reach = reach_at(ctx, obj, s, STRAIGHT_MOTION_BUDGET, world.deadline)
        if reach.ok:
            world.reaches[(obj, s.pose)] = reach.value
        return reach

    def search(budget, confirm) -> Outcome:
        return ctx.stats.call(
            "standing-location", search_standing_location, ctx.robot, ctx.area, specs, pose.pose,
            footprint_free=lambda p: (not ctx.collision.footprint_collides(p) and not any(near(p, b) for b in before)),
            collides=lambda q: ctx.posture_collisions(q, obj), rng=ctx.rng, budget=budget.until(world.deadline),
            preferred_heading=heading, confirm=confirm, heading_slack=HEADING_SLACK)

    out = search(STRAIGHT_STANCE_BUDGET, reach_straight)
    if not out.ok:
        out = search(STANCE_BUDGET, None)
    if not out.ok:
        return Outcome.fail(out.failure, out.detail)
    return Outcome.success((ConfValue(out.value.pose, out.value),))


def whole_body_reach(world: StreamWorld, inputs: Sequence[object], context: Context, *,
                     attempt: int) -> Outcome[tuple]:
    """``whole-body-reach (o p g q) -> (tr)`` (paper VII-B): a balanced, collision-free
    motion from the nominal posture at ``q`` to the grasp: the straight one that confirmed
    the stance, else a planned one (shorter pre-grasp back-offs in turn; one planner run
    each on a first call, more on retries)."""
    obj, pose, _grasp, conf = inputs
    ctx = world.ctx
    s = conf.stance
    if s is None:
        return Outcome.fail(Failure.NO_CANDIDATE, "the configuration was not made by a standing location search")
    found = world.reaches.get((obj, s.pose))
    if found is None or attempt > 0:
        world.posed({**context, obj: pose.pose})
        budget = MOTION_BUDGET.with_attempts(min(MOTION_BUDGET.attempts, 1 + attempt))
        out = reach_at(ctx, obj, s, budget, world.deadline)
        if not out.ok:
            return Outcome.fail(out.failure, out.detail)
        found = world.reaches[(obj, s.pose)] = out.value
    motion, _ = found
    return Outcome.success((TrajValue(motion, s.pose, obj),))


def displacing_location(world: StreamWorld, inputs: Sequence[object], context: Context, *,
                        attempt: int, previous: Sequence[tuple] = (),
                        keep_free: Sequence[Corridor] = (), moved: Sequence[str] | None = None,
                        walked_from: Pose2D | None = None) -> Outcome[tuple]:
    """``displacing-location (o p1 g q1) -> (p2 q2 t tr)`` (paper VII-A, VII-B): the
    closest pose within the object's range off the walk to the goal from where the robot
    stood before walking to the object (``walked_from``), with the objects ``moved`` by
    the plan from now on removed, and off ``keep_free`` (the later walks of the plan),
    with the carrying motion and the release checked.

    Calls differ by ``attempt`` (`DISPLACEMENT_MODES`): the first keeps the object clear of
    the other objects where the context puts them and off the robot's whole corridor to the
    goal (the paper's rule); later ones drop that corridor (it is only a guess at the walks
    to come: the symbolic layer rejects a place that blocks a later walk), then place the
    object against fixed geometry only, leaving the symbolic layer to move what is in the
    way first (non-monotone problems)."""
    obj, pose, _grasp, conf = inputs
    ctx = world.ctx
    s = conf.stance
    reach = world.reaches.get((obj, conf.pose)) if s is not None else None
    if reach is None:
        return Outcome.fail(Failure.NO_CANDIDATE, "no reach motion known for this stance")
    grasp_q = np.array(reach[0].q[-1])
    movable = ctx.scene.movable_named(obj)
    against_others, lane = DISPLACEMENT_MODES[min(attempt, len(DISPLACEMENT_MODES) - 1)]
    others = () if against_others else tuple(n for n in context if n != obj)
    world.posed({**context, obj: pose.pose})
    corridors = _kept_free(world, keep_free, lane, walked_from or conf.pose, moved)
    before = [out[0].pose for out in previous]
    releases: dict[Pose2D, PostureSequence] = {}
    back_offs = starting_with(reach[1])

    def can_release(at: Pose2D) -> bool:
        release = release_at(ctx, obj, grasp_q, conf.pose, s.targets, pose.pose, at, world.deadline, back_offs)
        if release is not None:
            releases[at] = release
        return release is not None

    with ctx.collision.without(others):
        out = ctx.stats.call(
            "displacing-location", search_displacement_location, movable.type.shape, pose.pose, conf.pose,
            movable.range,
            object_free=lambda p: (not ctx.collision.object_footprint_collides(obj, p)
                                   and not any(p.distance_to(b) < 0.1 for b in before)),
            robot_free=lambda p: not ctx.collision.footprint_collides(p, ignore=(obj,)),
            corridors=corridors, budget=DISPLACEMENT_BUDGET.until(world.deadline), release_free=can_release,
            robot_radius=body_radius(ctx.scene.robot.footprint),
            planned_carries=PLANNED_CARRIES * (1 + attempt),
            **carrying_tests(ctx, obj, pose.pose, conf.pose, grasp_q, world.deadline))
    if not out.ok:
        return Outcome.fail(out.failure, out.detail)
    d = out.value
    world.releases[(obj, d.release_stance)] = releases[d.release_stance]
    free_of = frozenset((n, p) for n, p in context.items() if n != obj and n not in others)
    carry = _carry_path(ctx, movable, d, free_of)
    held = PostureSequence.of([grasp_q], "held")
    return Outcome.success((PoseValue(obj, d.to_pose), ConfValue(d.release_stance), carry,
                            TrajValue(held, conf.pose, obj)))


def _kept_free(world: StreamWorld, keep_free: Sequence[Corridor], lane: str | None, walked_from: Pose2D,
               moved: Sequence[str] | None) -> list[Corridor]:
    """The corridors a displaced object must stay off: ``keep_free``, and with a ``lane``
    (``full``: the footprint's width; else its length) the walk to the goal from ``walked_from``."""
    corridors = list(keep_free)
    if lane is not None:
        walk = world.goal_walk(walked_from, moved)
        length, width = world.ctx.scene.robot.footprint
        if walk is not None:
            corridors.append(Corridor.along(walk, (length, width) if lane == "full" else (length, length)))
    return corridors


def _carry_path(ctx: PlanningContext, movable: MovableObject, d: Displacement,
                free_of: frozenset[tuple[str, Pose2D]]) -> PathValue:
    """The carrying walk of displacement ``d`` as a path value: the robot's base path, its
    length and sweep, the object's path, footprints and sweep."""
    obj = movable.name
    base = tuple(p.as_tuple() for p in d.base_path)
    length = sum(d.base_path[i].distance_to(d.base_path[i + 1]) for i in range(len(d.base_path) - 1))
    sweep = Corridor.along(np.array(base), ctx.scene.robot.footprint)
    shape = movable.type.shape
    extent = (shape.size[0], shape.size[1]) if hasattr(shape, "size") else (2 * shape.radius, 2 * shape.radius)
    object_sweep = Corridor.along(np.array([p.as_tuple() for p in d.object_path]), extent)
    return PathValue(base, length, sweep, obj, d.object_path,
                     tuple(Footprint.of_shape(movable.type.shape, p) for p in d.object_path), free_of, object_sweep)


def whole_body_release(world: StreamWorld, inputs: Sequence[object], context: Context, *,
                       attempt: int) -> Outcome[tuple]:
    """``whole-body-release (o p g q) -> (tr)`` (paper VII-B): the hands off ``o`` and
    back to the nominal posture, standing at ``q``. The displacement search has already
    planned it for each place it chose (the release decides whether a place is usable)."""
    obj, _pose, _grasp, conf = inputs
    motion = world.releases.get((obj, conf.pose))
    if motion is None:
        return Outcome.fail(Failure.NO_CANDIDATE, "no release motion known for this place")
    return Outcome.success((TrajValue(motion, conf.pose, obj),))


def footprint_collision(world: StreamWorld, path: PathValue, obj: str, pose: PoseValue) -> bool:
    """``footprint-collision (t o p)``: whether ``o`` standing at ``p`` is on the floor
    path ``t`` sweeps (for a carrying path, the robot's and the carried object's)."""
    movable = world.ctx.scene.movable_named(obj)
    return path.collides(Footprint.of_shape(movable.type.shape, pose.pose))


def motion_valid(world: StreamWorld, traj: TrajValue, context: Context) -> bool:
    """Whether every posture of ``traj`` is clear of the objects where ``context`` puts
    them (checked again when a plan is accepted: a motion found in one state may be used
    in another)."""
    ctx = world.ctx
    with ctx.collision.saved():
        world.posed(context, absent=(traj.handled,))
        configurations = traj.motion.configurations()
        if len(configurations) == 1:
            return not ctx.posture_collisions(configurations[0], traj.handled)
        return not any(ctx.collision.robot_collisions(q, ignore=(traj.handled,)) for q in configurations)

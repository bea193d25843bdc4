"""The samplers of the domain, bound to the planning context: what the `backtrack`
strategy calls to turn optimistic values into real ones.

Every sampler a domain declares (``(:sampler NAME ...)`` / ``(:test NAME ...)``) is
implemented here under the same name (`STREAMS`). A stream takes the *values* of its input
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

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from envmanip_tamp.samplers.base import Failure, Outcome
from envmanip_tamp.samplers.corridor import Corridor
from envmanip_tamp.samplers.displacement_location import search_displacement_location
from envmanip_tamp.samplers.motion_phases import reach_motion, release_motion
from envmanip_tamp.samplers.standing_location import Stance, search_standing_location
from envmanip_tamp.samplers.walking_path import GoalRegion, WalkingPath
from envmanip_tamp.samplers.whole_body_motion import PostureSequence
from envmanip_tamp.strategies.context import PlanningContext, move_configuration
from envmanip_tamp.strategies.refine import (
    DISPLACEMENT_BUDGET, MOTION_BUDGET, MOTION_SETTINGS, PRE_GRASP_DISTANCES, STANCE_BUDGET,
    _heading_towards, _moved_targets, _near, _plan_carry, _walk, compose_pose,
)
from envmanip_tamp.world.footprint import Footprint, overlaps
from envmanip_tamp.world.object_types import GraspSpec
from envmanip_tamp.world.shapes import Pose2D

PLANNED_CARRIES = 4
"""Candidates of a first displacement call whose blocked straight carry is planned around
(each plan may take thousands of checks); each retry plans for this many more."""

FIRST_REACH_CHECKS = 1000
"""Posture checks of a first reach motion from a stance (a few ms each): past them another
stance is tried first; a retry gets the task graph's full budget."""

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
        releases: the release motions found while checking displacement candidates.
        produced: per stream instance, the outputs it made so far (for diverse retries).
    """

    ctx: PlanningContext
    releases: dict[tuple[str, Pose2D], PostureSequence] = field(default_factory=dict)
    held: dict[tuple[str, Pose2D], np.ndarray] = field(default_factory=dict)
    produced: dict[tuple, list] = field(default_factory=dict)
    _goal_walks: dict[tuple, WalkingPath | None] = field(default_factory=dict)

    def posed(self, context: Context, absent: Sequence[str] = ()) -> None:
        """Put every movable where ``context`` says (those in ``absent`` are left where
        they are and must be ignored by the caller)."""
        for name, pose in context.items():
            if name not in absent:
                self.ctx.collision.set_object_pose(name, pose)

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
                out = _walk(self.ctx, start, GoalRegion.of_goal(self.ctx.scene.goal), ignore=ignore)
                self._goal_walks[key] = out.value if out.ok else None
            if self._goal_walks[key] is not None:
                return self._goal_walks[key]
        return None


def _path_value(path: WalkingPath, footprint: tuple[float, float], free_of: Context = {}) -> PathValue:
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
    out = _walk(ctx, q1.pose, goal, exact=exact)
    if not out.ok and out.failure == Failure.NO_PATH and attempt > 0:
        out = _walk(ctx, q1.pose, goal, exact=exact)  # not proven impossible: once more
    if out.ok:
        return Outcome.success((_path_value(out.value, ctx.scene.robot.footprint, context),))
    out = _walk(ctx, q1.pose, goal, exact=exact, ignore=tuple(context))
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
    (``q.stance.grasp``)."""
    obj, pose, grasp = inputs
    specs = (grasp.spec, *(g.spec for g in alternatives))
    ctx = world.ctx
    world.posed({**context, obj: pose.pose})
    before = [out[0].pose for out in previous]
    walk = world.goal_walk(ctx.scene.start)
    heading = _heading_towards(walk, pose.pose) if walk is not None else None
    out = ctx.stats.call(
        "standing-location", search_standing_location, ctx.robot, ctx.area, specs, pose.pose,
        footprint_free=lambda p: (not ctx.collision.footprint_collides(p) and not any(_near(p, b) for b in before)),
        collides=lambda q: ctx.posture_collisions(q, obj),
        rng=ctx.rng, budget=STANCE_BUDGET, preferred_heading=heading)
    if not out.ok:
        return Outcome.fail(out.failure, out.detail)
    return Outcome.success((ConfValue(out.value.pose, out.value),))


def whole_body_reach(world: StreamWorld, inputs: Sequence[object], context: Context, *,
                     attempt: int) -> Outcome[tuple]:
    """``whole-body-reach (o p g q) -> (tr)`` (paper VII-B): a balanced, collision-free
    motion from the nominal posture at ``q`` to the grasp, trying shorter pre-grasp
    back-offs in turn; one planner run each on a first call (another stance is cheaper
    than a long search from a bad one), more on retries."""
    obj, pose, grasp, conf = inputs
    ctx = world.ctx
    s = conf.stance
    if s is None:
        return Outcome.fail(Failure.NO_CANDIDATE, "the configuration was not made by a standing location search")
    world.posed({**context, obj: pose.pose})
    out: Outcome = Outcome.fail(Failure.NO_CANDIDATE, "no back-off tried")
    budget = replace(MOTION_BUDGET, attempts=min(MOTION_BUDGET.attempts, 1 + attempt))
    settings = MOTION_SETTINGS if attempt else replace(MOTION_SETTINGS, max_checks=FIRST_REACH_CHECKS)
    for back_off in PRE_GRASP_DISTANCES:
        out = ctx.stats.call("whole-body-reach", reach_motion, ctx.robot, s.pose, s.posture, s.targets,
                             valid=lambda q: not ctx.posture_collisions(q, obj), rng=ctx.rng,
                             budget=budget, pre_grasp_distance=back_off, settings=settings)
        if out.ok:
            world.held[(obj, s.pose)] = np.array(out.value.q[-1])
            return Outcome.success((TrajValue(out.value, s.pose, obj),))
    return Outcome.fail(out.failure, out.detail)


def displacing_location(world: StreamWorld, inputs: Sequence[object], context: Context, *,
                        attempt: int, previous: Sequence[tuple] = (),
                        keep_free: Sequence[Corridor] = (), moved: Sequence[str] | None = None,
                        walked_from: Pose2D | None = None) -> Outcome[tuple]:
    """``displacing-location (o p1 g q1) -> (p2 q2 t tr)`` (paper VII-A, VII-B): the
    closest pose within the object's range off the walk to the goal from where the robot
    stood before walking to the object (``walked_from``), with the objects ``moved`` by
    the plan from now on removed, and off ``keep_free`` (the later walks of the plan),
    with the carrying motion and the release checked.

    The first call keeps the object clear of the other objects where the context puts
    them and off the robot's full corridor to the goal; a retry (``attempt`` > 0) places
    it against fixed geometry only and off a lane of the corridor as wide as the robot is
    deep, leaving the symbolic layer to move what is in the way first (non-monotone
    problems) and to reject a place that blocks a later walk."""
    obj, pose, grasp, conf = inputs
    ctx = world.ctx
    s = conf.stance
    grasp_q = world.held.get((obj, conf.pose)) if s is not None else None
    if grasp_q is None:
        return Outcome.fail(Failure.NO_CANDIDATE, "no reach motion known for this stance")
    movable = ctx.scene.movable_named(obj)
    others = tuple(n for n in context if n != obj) if attempt > 0 else ()
    world.posed({**context, obj: pose.pose})
    walk = world.goal_walk(walked_from or conf.pose, moved)
    corridors = list(keep_free)
    if walk is not None:
        length, width = ctx.scene.robot.footprint
        # a retry keeps only a lane as wide as the robot is deep (it may pass sideways)
        corridors.append(Corridor.along(walk, (length, width) if attempt == 0 else (length, length)))
    before = [out[0].pose for out in previous]
    releases: dict[Pose2D, PostureSequence] = {}

    def can_release(at: Pose2D) -> bool:
        held = move_configuration(grasp_q, conf.pose, at)
        if ctx.posture_collisions(held, obj):
            return False
        placed = compose_pose(pose.pose, conf.pose, at)
        moved = _moved_targets(s.targets, pose.pose, placed)
        with ctx.collision.saved():
            ctx.collision.set_object_pose(obj, placed)
            for back_off in PRE_GRASP_DISTANCES:
                out = ctx.stats.call(
                    "whole-body-release", release_motion, ctx.robot, at, held, moved,
                    valid=lambda q: not ctx.posture_collisions(q, obj), rng=ctx.rng, budget=MOTION_BUDGET,
                    pre_grasp_distance=back_off, settings=MOTION_SETTINGS)
                if out.ok:
                    releases[at] = out.value
                    return True
        return False

    with ctx.collision.without(others):
        out = ctx.stats.call(
            "displacing-location", search_displacement_location, movable.type.shape, pose.pose, conf.pose,
            movable.range,
            object_free=lambda p: (not ctx.collision.object_footprint_collides(obj, p)
                                   and not any(p.distance_to(b) < 0.1 for b in before)),
            robot_free=lambda p: not ctx.collision.footprint_collides(p, ignore=(obj,)),
            corridors=corridors, budget=DISPLACEMENT_BUDGET, release_free=can_release,
            plan_carry=lambda a, b: _plan_carry(ctx, obj, pose.pose, conf.pose, a, b),
            planned_carries=PLANNED_CARRIES * (1 + attempt))
    if not out.ok:
        return Outcome.fail(out.failure, out.detail)
    d = out.value
    world.releases[(obj, d.release_stance)] = releases[d.release_stance]
    base = tuple(p.as_tuple() for p in d.base_path)
    length = sum(d.base_path[i].distance_to(d.base_path[i + 1]) for i in range(len(d.base_path) - 1))
    sweep = Corridor.along(np.array(base), ctx.scene.robot.footprint)
    free_of = frozenset((n, p) for n, p in context.items() if n != obj and n not in others)
    carry = PathValue(base, length, sweep, obj, d.object_path,
                      tuple(Footprint.of_shape(movable.type.shape, p) for p in d.object_path), free_of)
    held = PostureSequence.of([grasp_q], "held")
    return Outcome.success((PoseValue(obj, d.to_pose), ConfValue(d.release_stance), carry,
                            TrajValue(held, conf.pose, obj)))


def whole_body_release(world: StreamWorld, inputs: Sequence[object], context: Context, *,
                       attempt: int) -> Outcome[tuple]:
    """``whole-body-release (o p g q) -> (tr)`` (paper VII-B): the hands off ``o`` and
    back to the nominal posture, standing at ``q``. The displacement search has already
    planned it for each place it chose (the release decides whether a place is usable)."""
    obj, pose, grasp, conf = inputs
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


Stream = Callable[..., Outcome[tuple]]

STREAMS: Mapping[str, Stream] = {
    "walking-path": walking_path,
    "standing-location": standing_location,
    "whole-body-reach": whole_body_reach,
    "displacing-location": displacing_location,
    "whole-body-release": whole_body_release,
}
"""Sampler implementations by their domain names; tests are in `TESTS`."""

TESTS: Mapping[str, Callable[..., bool]] = {"footprint-collision": footprint_collision}

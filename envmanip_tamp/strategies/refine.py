"""Refining a task-graph route into a geometric plan (paper VI and VII).

A route names the objects to displace, in order. For each object: the standing location
search finds where to stand (the heading closest to the walking direction of the rest of
the route), a walking path leads there, the whole-body reach motion takes the grasp, the
displacing obstacle location search finds where to put the object off the corridor of the
walk still to come (to the goal with the rest of the route's objects removed), the robot
carries or pushes it there, and the release motion lets go. A last walk reaches the goal.
Each failure names the step and the sampler's reason, so that the strategy can record it
and try the next route.

Reaching is tried in two tiers. First the standing location search confirms each stance
it finds with a straight (projected) joint motion to the pre-grasp posture (a stance whose
reach would thread the arms past a wall is passed over for another, often of another
grasp; among headings within `HEADING_SLACK` of the walking direction the squarest stance
comes first). Only if no stance reaches straight are planned (RRT-Connect) reach motions
tried at the stances passed over. Straight motions take no random draw, so the usual case
does not depend on OMPL's process-wide random stream. Stances that no walk from the
robot's position can reach are never offered (`disk_reachability`). The release motion
tries first the pre-grasp back-off the reach used.

Time limit: every function here takes ``deadline``, a ``time.perf_counter()`` value (s) or
None; every sampler call gets its budget capped there (`Budget.until`), and once it has
passed the refinement stops with a ``BUDGET`` failure whose detail starts with
`TIME_LIMIT`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from envmanip_tamp.plan.model import DisplaceStep, GraspStep, ReleaseStep, Step, WalkStep
from envmanip_tamp.samplers.base import Budget, Failure, Outcome
from envmanip_tamp.samplers.carry_path import carrying_body, plan_carry_path
from envmanip_tamp.samplers.corridor import Corridor
from envmanip_tamp.samplers.displacement_location import (
    CARRY_DETOUR,
    CARRY_SLACK,
    compose,
    relative,
    search_displacement_location,
)
from envmanip_tamp.samplers.motion_phases import reach_motion, release_motion
from envmanip_tamp.samplers.standing_location import Stance, search_standing_location
from envmanip_tamp.samplers.walking_path import (
    GoalRegion,
    WalkingPath,
    check_path,
    sample_walking_path,
)
from envmanip_tamp.samplers.walking_world import WalkingValidity, disk_reachability
from envmanip_tamp.samplers.whole_body_ik import HandWorldTarget
from envmanip_tamp.samplers.whole_body_motion import MotionSettings, PostureSequence
from envmanip_tamp.strategies.context import PlanningContext, move_configuration
from envmanip_tamp.world.shapes import Pose2D

# Every search below stops on a count (candidates, attempts, validity checks), which makes a
# run reproducible whatever the machine's load; the times are only safety nets (and the
# run's deadline, `Budget.until`, caps them all).
STANCE_BUDGET = Budget(attempts=10, time_s=30.0)
"""One standing location search without a reach confirmation (as other strategies search)."""
STRAIGHT_STANCE_BUDGET = Budget(attempts=24, time_s=30.0)
"""Stances IK-confirmed per search when each is also confirmed by a straight reach: one of
the first few grasps tried often fails alike, and grasps take turns (a round of an object's
symmetric grasps is 8)."""
WALK_BUDGET = Budget(attempts=8, time_s=30.0)
DISPLACEMENT_BUDGET = Budget(attempts=200, time_s=60.0)
MOTION_BUDGET = Budget(attempts=3, time_s=30.0)
STRAIGHT_MOTION_BUDGET = MOTION_BUDGET.with_attempts(0)
"""The first tier of reaching: the straight joint motion only, no planning round."""
MOTION_SETTINGS = replace(MotionSettings(), max_checks=3000)
"""Whole-body motions: RRT-Connect stops after 3000 posture checks."""
PRE_GRASP_DISTANCES = (0.08, 0.04, 0.0)
"""Pre-grasp back-offs (m) tried in turn: a hand close to the body may not back off far
(0: the whole-body motion goes to the grasp posture directly)."""
HEADING_SLACK = math.radians(15.0)
"""Stance headings this close to the walking direction count alike; the squarest stance among
them is tried first (reaching straight ahead sweeps the arms least)."""
STANCE_TRIES = 5
"""Standing locations tried per object when walking there or reaching from there fails."""
ARRIVAL = 0.02
"""How close (m) a walk's planned end must come to a stance before the last straight step."""
TIME_LIMIT = "time limit reached"
"""How the detail of a failure caused by the run's deadline begins."""


@dataclass(frozen=True, slots=True)
class Refinement:
    """The steps of a refined route and its measures (m, kg)."""

    steps: tuple[Step, ...]
    displaced: tuple[str, ...]
    walk_distance: float
    workload: float


def past(deadline: float | None) -> bool:
    """True once ``deadline`` (a ``time.perf_counter()`` value; None: never) has passed."""
    return deadline is not None and time.perf_counter() >= deadline


def _out_of_time(what: str) -> Outcome:
    return Outcome.fail(Failure.BUDGET, f"{TIME_LIMIT} {what}")


def _fmt(pose: Pose2D) -> str:
    return f"[{pose.x:.3f} {pose.y:.3f} {pose.yaw:.3f}]"


def _walk(ctx: PlanningContext, start: Pose2D, goal: Pose2D | GoalRegion, *, exact: Pose2D | None = None,
          ignore: Sequence[str] = (), deadline: float | None = None) -> Outcome[WalkingPath]:
    """A walking path; with ``exact``, ending exactly there (a last straight step).
    ``deadline``: the run's (``time.perf_counter()``), or None."""
    if past(deadline):
        return _out_of_time("before a walk")
    region = goal if isinstance(goal, GoalRegion) else GoalRegion.around(goal, ARRIVAL, 0.05)
    out = ctx.stats.call("walking-path", sample_walking_path, ctx.walking, start, region, rng=ctx.rng,
                         ignore=tuple(ignore), cache=ctx.cache, budget=WALK_BUDGET.until(deadline),
                         planner=ctx.walk_planner)
    if not out.ok or exact is None:
        return out
    waypoints = np.vstack([out.value.as_array(), [exact.as_tuple()]])
    path = WalkingPath.from_array(waypoints)
    bad = check_path(path, lambda x, y, t: not ctx.collision.footprint_collides(Pose2D(x, y, t), ignore=ignore))
    if bad is not None:
        return Outcome.fail(Failure.COLLISION, "the last step onto the stance collides")
    return Outcome.success(path)


def _heading_towards(path: WalkingPath, near: Pose2D) -> float:
    """The walking direction of ``path`` where it passes closest to ``near`` (rad)."""
    a = path.as_array()
    if len(a) < 2:
        return math.atan2(near.y - a[0, 1], near.x - a[0, 0])
    k = int(np.argmin(np.hypot(a[:, 0] - near.x, a[:, 1] - near.y)))
    k = min(max(k, 1), len(a) - 1)
    return math.atan2(a[k, 1] - a[k - 1, 1], a[k, 0] - a[k - 1, 0])


def refine_route(ctx: PlanningContext, route: Sequence[str], *,
                 deadline: float | None = None, ruled_out: list[tuple[str, ...]] | None = None
                 ) -> Outcome[Refinement]:
    """Turn a route (objects to displace, in order) into plan steps, or say why not.

    The context's object poses are left as the plan leaves them; the caller rolls them
    back (`FclCollisionWorld.saved`) when the route fails. ``deadline``: the run's
    (``time.perf_counter()``, s), or None; past it, a ``BUDGET`` failure (detail
    `TIME_LIMIT` ...). ``ruled_out``: when the route fails at an object for a reason its
    prefix alone decides (no stance from which the robot, after displacing the objects
    before it, reaches it), that prefix (up to and with the object) is appended: every
    route beginning so fails alike.
    """
    scene = ctx.scene
    goal = GoalRegion.of_goal(scene.goal)
    here = scene.start
    steps: list[Step] = []
    walked = workload = 0.0
    poses = {obj.name: obj.pose for obj in scene.movable}
    remaining = list(route)
    for name in route:
        obj = scene.movable_named(name)
        rest = _walk(ctx, here, goal, ignore=remaining, deadline=deadline)
        if not rest.ok:
            return Outcome.fail(rest.failure, f"no walk to the goal even with {', '.join(remaining)} moved: "
                                              f"{rest.detail}")
        corridor = Corridor.along(rest.value, scene.robot.footprint)
        got = _stance_and_reach(ctx, name, poses[name], here, _heading_towards(rest.value, poses[name]), deadline)
        if not got.ok:
            if ruled_out is not None and got.failure is not Failure.BUDGET:
                ruled_out.append(tuple(route[:len(route) - len(remaining) + 1]))
            return got
        s, approach, (reach, back_off) = got.value
        grasp_q = np.array(reach.q[-1])
        back_offs = _starting_with(back_off)
        releases: dict[Pose2D, PostureSequence] = {}

        def can_release(at: Pose2D, n: str = name, q0: np.ndarray = grasp_q, st: Pose2D = s.pose,
                        targets=s.targets, source: Pose2D = poses[name], tries=back_offs,
                        found: dict[Pose2D, PostureSequence] = releases) -> bool:
            """The robot holding the object can stand at ``at`` and let go of it there."""
            release = _release_at(ctx, n, q0, st, targets, source, at, deadline, tries)
            if release is not None:
                found[at] = release
            return release is not None

        if past(deadline):
            return _out_of_time(f"before the displacement of {name}")
        displacement = ctx.stats.call(
            "displacing-location", search_displacement_location, obj.type.shape, poses[name], s.pose, obj.range,
            object_free=lambda p, n=name: not ctx.collision.object_footprint_collides(n, p),
            robot_free=lambda p, n=name: not ctx.collision.footprint_collides(p, ignore=(n,)),
            corridors=[corridor], budget=DISPLACEMENT_BUDGET.until(deadline), release_free=can_release,
            plan_carry=lambda a, b, n=name, src=poses[name], st=s.pose: _plan_carry(ctx, n, src, st, a, b,
                                                                                    deadline=deadline))
        if not displacement.ok:
            return Outcome.fail(displacement.failure, f"displacement of {name}: {displacement.detail}")
        d = displacement.value
        release = releases[d.release_stance]
        ctx.collision.set_object_pose(name, d.to_pose)

        steps.append(WalkStep(f"(walk {_fmt(here)} {_fmt(s.pose)})", approach.waypoints))
        steps.append(GraspStep(f"(grasp {name} {s.grasp.name} {_fmt(s.pose)})", name, s.pose.as_tuple(),
                               tuple(map(tuple, reach.joints()))))
        base_path = tuple(p.as_tuple() for p in d.base_path)
        object_path = tuple(p.as_tuple() for p in d.object_path)
        steps.append(DisplaceStep(f"(displace {name} {_fmt(poses[name])} {_fmt(d.to_pose)})", name,
                                  poses[name].as_tuple(), d.to_pose.as_tuple(), base_path, object_path,
                                  (tuple(grasp_q[7:]),)))
        steps.append(ReleaseStep(f"(release {name} {_fmt(d.to_pose)})", name,
                                 tuple(map(tuple, release.joints()))))
        walked += approach.length_m + sum(
            d.base_path[i].distance_to(d.base_path[i + 1]) for i in range(len(d.base_path) - 1))
        workload += obj.workload
        poses[name] = d.to_pose
        here = d.release_stance
        remaining.remove(name)
    last = _walk(ctx, here, goal, deadline=deadline)
    if not last.ok:
        return Outcome.fail(last.failure, f"walk to the goal: {last.detail}")
    steps.append(WalkStep(f"(walk {_fmt(here)} goal)", last.value.waypoints))
    walked += last.value.length_m
    return Outcome.success(Refinement(tuple(steps), tuple(route), walked, workload))


def _stance_and_reach(ctx: PlanningContext, name: str, pose: Pose2D, here: Pose2D, heading: float,
                      deadline: float | None) -> Outcome[tuple[Stance, WalkingPath, tuple[PostureSequence, float]]]:
    """Where to stand to grasp ``name`` (standing at ``pose``), the walk there from ``here``
    and the reach motion: a stance whose reach is straight first (the standing location
    search confirms each stance with it), then planned reaches at the stances it passed
    over (see the module docstring). Stances no walk from ``here`` can reach are skipped
    (`disk_reachability`)."""
    failed: list[Pose2D] = []
    straight: dict[Pose2D, tuple[PostureSequence, float]] = {}
    passed_over: list[Stance] = []
    reachable = disk_reachability(ctx.walking, here, cache=ctx.cache)
    free = WalkingValidity(ctx.walking, (), cache=ctx.cache)  # footprint checks, mostly from the field

    def reach_straight(s: Stance) -> Outcome[tuple[PostureSequence, float]]:
        reach = _reach(ctx, name, s, STRAIGHT_MOTION_BUDGET, deadline)
        if reach.ok:
            straight[s.pose] = reach.value
        elif not any(_near(s.pose, o.pose) for o in passed_over):
            passed_over.append(s)
        return reach

    why: Outcome | None = None
    for _ in range(STANCE_TRIES):
        if past(deadline):
            return _out_of_time(f"while reaching for {name}")
        stance = ctx.stats.call(
            "standing-location", search_standing_location, ctx.robot, ctx.area,
            ctx.scene.movable_named(name).type.grasps, pose,
            footprint_free=lambda p, f=tuple(failed): (free(p.x, p.y, p.yaw) and reachable(p)
                                                       and not any(_near(p, g) for g in f)),
            collides=lambda q: ctx.posture_collisions(q, name), rng=ctx.rng,
            budget=STRAIGHT_STANCE_BUDGET.until(deadline), preferred_heading=heading, confirm=reach_straight,
            heading_slack=HEADING_SLACK)
        if not stance.ok:
            if why is None and not passed_over:
                why = Outcome.fail(stance.failure, f"standing location for {name}: {stance.detail}")
            break
        s = stance.value
        approach = _walk(ctx, here, s.pose, exact=s.pose, deadline=deadline)
        if approach.ok:
            return Outcome.success((s, approach.value, straight[s.pose]))
        why = Outcome.fail(approach.failure, f"walk to {name}: {approach.detail}")
        failed.append(s.pose)
    for s in passed_over[:STANCE_TRIES]:
        if any(_near(s.pose, g) for g in failed):
            continue
        approach = _walk(ctx, here, s.pose, exact=s.pose, deadline=deadline)
        if not approach.ok:
            why = why or Outcome.fail(approach.failure, f"walk to {name}: {approach.detail}")
            failed.append(s.pose)
            continue
        reach = _reach(ctx, name, s, MOTION_BUDGET, deadline)
        if reach.ok:
            return Outcome.success((s, approach.value, reach.value))
        why = Outcome.fail(reach.failure, f"reach for {name}: {reach.detail}")
    if past(deadline):
        return _out_of_time(f"while reaching for {name}")
    return why if why is not None else Outcome.fail(Failure.NO_CANDIDATE, f"reach for {name}: no stance found")


def _reach(ctx: PlanningContext, name: str, s: Stance, budget: Budget,
           deadline: float | None) -> Outcome[tuple[PostureSequence, float]]:
    """The reach motion at stance ``s`` and its pre-grasp back-off (m), each back-off of
    `PRE_GRASP_DISTANCES` in turn."""
    reach: Outcome = _out_of_time(f"before reaching for {name}")
    for back_off in PRE_GRASP_DISTANCES:
        if past(deadline):
            return _out_of_time(f"while reaching for {name}")
        reach = ctx.stats.call(
            "whole-body-reach", reach_motion, ctx.robot, s.pose, s.posture, s.targets,
            valid=lambda q: not ctx.posture_collisions(q, name), rng=ctx.rng,
            budget=budget.until(deadline), pre_grasp_distance=back_off, settings=MOTION_SETTINGS)
        if reach.ok:
            return Outcome.success((reach.value, back_off))
    return reach


def _starting_with(back_off: float) -> tuple[float, ...]:
    """`PRE_GRASP_DISTANCES`, the one the reach used first: the hands let go as they took hold."""
    return (back_off, *(d for d in PRE_GRASP_DISTANCES if d != back_off))


def _release_at(ctx: PlanningContext, name: str, grasp_q: np.ndarray, stance: Pose2D,
                targets: Sequence[HandWorldTarget], source: Pose2D, at: Pose2D,
                deadline: float | None, back_offs: Sequence[float] = PRE_GRASP_DISTANCES) -> PostureSequence | None:
    """The release motion of the robot that grasped ``name`` (standing at ``source``) from
    ``stance`` with ``grasp_q``, carried it rigidly and stands at ``at``; None if it
    collides there or no release motion is found."""
    held = move_configuration(grasp_q, stance, at)
    if ctx.posture_collisions(held, name):
        return None
    placed = compose_pose(source, stance, at)
    moved = _moved_targets(targets, source, placed)
    with ctx.collision.saved():
        ctx.collision.set_object_pose(name, placed)
        for back_off in back_offs:
            if past(deadline):
                return None
            out = ctx.stats.call(
                "whole-body-release", release_motion, ctx.robot, at, held, moved,
                valid=lambda q: not ctx.posture_collisions(q, name), rng=ctx.rng,
                budget=MOTION_BUDGET.until(deadline), pre_grasp_distance=back_off, settings=MOTION_SETTINGS)
            if out.ok:
                return out.value
    return None


def _plan_carry(ctx: PlanningContext, name: str, source: Pose2D, stance: Pose2D, a: Pose2D,
                b: Pose2D, *, deadline: float | None = None) -> list[Pose2D] | None:
    """A base path from ``a`` to ``b`` along which the robot holding ``name`` (which stood
    at ``source`` when grasped from ``stance``) and the object both stay clear
    (`envmanip_tamp.samplers.carry_path.plan_carry_path`); None if none is found (or before
    ``deadline``)."""
    if past(deadline):
        return None
    ungrip = relative(stance, source)
    robot_free = WalkingValidity(ctx.walking, (name,), cache=ctx.cache)  # the clearance field decides most

    def valid(x: float, y: float, t: float) -> bool:
        return (robot_free(x, y, t)
                and not ctx.collision.object_footprint_collides(name, compose(Pose2D(x, y, t), ungrip)))

    # A carry longer than the displacement search accepts (CARRY_DETOUR x the straight one +
    # CARRY_SLACK) strays at most half that length from the straight segment: plan in that box.
    reach = (CARRY_DETOUR * a.distance_to(b) + CARRY_SLACK) / 2.0
    (lo_x, lo_y), (hi_x, hi_y) = ctx.scene.bounds
    box = ((max(lo_x, min(a.x, b.x) - reach), max(lo_y, min(a.y, b.y) - reach)),
           (min(hi_x, max(a.x, b.x) + reach), min(hi_y, max(a.y, b.y) + reach)))
    body = carrying_body(ctx.scene.robot.footprint, ctx.scene.movable_named(name).type.shape, ungrip)
    return plan_carry_path(ctx.walking.obstacle_footprints(ignore=(name,)), ctx.scene.bounds, body, a, b, box,
                           valid, deadline=deadline)


def _near(a: Pose2D, b: Pose2D) -> bool:
    """Two stances so alike that one failing says the other will."""
    return a.distance_to(b) < 0.08 and abs(math.remainder(a.yaw - b.yaw, 2 * math.pi)) < 0.2


def compose_pose(source: Pose2D, stance: Pose2D, release: Pose2D) -> Pose2D:
    """Where an object standing at ``source``, held from ``stance``, stands when the robot
    holding it stands at ``release``."""
    return compose(release, relative(stance, source))


def _moved_targets(targets, source: Pose2D, target: Pose2D):
    """Hand targets on an object moved rigidly from ``source`` to ``target``."""
    dyaw = target.yaw - source.yaw
    c, s = math.cos(dyaw), math.sin(dyaw)
    out = []
    for t in targets:
        dx, dy = t.position[0] - source.x, t.position[1] - source.y
        position = (target.x + c * dx - s * dy, target.y + s * dx + c * dy, t.position[2])
        approach = None if t.approach is None else (c * t.approach[0] - s * t.approach[1],
                                                    s * t.approach[0] + c * t.approach[1], t.approach[2])
        out.append(HandWorldTarget(t.hand, position, approach))
    return tuple(out)

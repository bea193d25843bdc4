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

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.plan.model import DisplaceStep, GraspStep, ReleaseStep, Step, WalkStep
from envmanip_tamp.samplers.base import Failure, Outcome, past
from envmanip_tamp.samplers.corridor import Corridor
from envmanip_tamp.samplers.displacement_location import (
    search_displacement_location,
)
from envmanip_tamp.samplers.standing_location import Stance, search_standing_location
from envmanip_tamp.samplers.walking_path import (
    GoalRegion,
    WalkingPath,
)
from envmanip_tamp.samplers.walking_world import WalkingValidity, disk_reachability
from envmanip_tamp.samplers.whole_body_motion import PostureSequence
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.motion_steps import (
    DISPLACEMENT_BUDGET,
    HEADING_SLACK,
    MOTION_BUDGET,
    STANCE_TRIES,
    STRAIGHT_MOTION_BUDGET,
    STRAIGHT_STANCE_BUDGET,
    carrying_tests,
    fmt_pose,
    heading_towards,
    near,
    out_of_time,
    reach_at,
    release_at,
    starting_with,
    walk_to,
)
from envmanip_tamp.world.se2 import Pose2D, body_radius


@dataclass(frozen=True, slots=True)
class Refinement:
    """The steps of a refined route and its measures (m, kg)."""

    steps: tuple[Step, ...]
    displaced: tuple[str, ...]
    walk_distance: float
    workload: float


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
        rest = walk_to(ctx, here, goal, ignore=remaining, deadline=deadline, footsteps=False)
        if not rest.ok:
            return Outcome.fail(rest.failure, f"no walk to the goal even with {', '.join(remaining)} moved: "
                                              f"{rest.detail}")
        corridor = Corridor.along(rest.value, scene.robot.footprint)
        got = _stance_and_reach(ctx, name, poses[name], here, heading_towards(rest.value, poses[name]), deadline)
        if not got.ok:
            if ruled_out is not None and got.failure is not Failure.BUDGET:
                ruled_out.append(tuple(route[:len(route) - len(remaining) + 1]))
            return got
        s, approach, (reach, back_off) = got.value
        grasp_q = np.array(reach.q[-1])
        back_offs = starting_with(back_off)
        releases: dict[Pose2D, PostureSequence] = {}

        def can_release(at: Pose2D, n: str = name, q0: np.ndarray = grasp_q, st: Pose2D = s.pose,
                        targets=s.targets, source: Pose2D = poses[name], tries=back_offs,
                        found: dict[Pose2D, PostureSequence] = releases) -> bool:
            """The robot holding the object can stand at ``at`` and let go of it there."""
            release = release_at(ctx, n, q0, st, targets, source, at, deadline, tries)
            if release is not None:
                found[at] = release
            return release is not None

        if past(deadline):
            return out_of_time(f"before the displacement of {name}")
        displacement = ctx.stats.call(
            "displacing-location", search_displacement_location, obj.type.shape, poses[name], s.pose, obj.range,
            object_free=lambda p, n=name: not ctx.collision.object_footprint_collides(n, p),
            robot_free=lambda p, n=name: not ctx.collision.footprint_collides(p, ignore=(n,)),
            corridors=[corridor], budget=DISPLACEMENT_BUDGET.until(deadline), release_free=can_release,
            robot_radius=body_radius(ctx.scene.robot.footprint),
            **carrying_tests(ctx, name, poses[name], s.pose, grasp_q, deadline))
        if not displacement.ok:
            return Outcome.fail(displacement.failure, f"displacement of {name}: {displacement.detail}")
        d = displacement.value
        release = releases[d.release_stance]
        ctx.collision.set_object_pose(name, d.to_pose)

        steps.append(WalkStep(f"(walk {fmt_pose(here)} {fmt_pose(s.pose)})", approach.waypoints))
        steps.append(GraspStep(f"(grasp {name} {s.grasp.name} {fmt_pose(s.pose)})", name, s.pose.as_tuple(),
                               tuple(map(tuple, reach.joints()))))
        base_path = tuple(p.as_tuple() for p in d.base_path)
        object_path = tuple(p.as_tuple() for p in d.object_path)
        steps.append(DisplaceStep(f"(displace {name} {fmt_pose(poses[name])} {fmt_pose(d.to_pose)})", name,
                                  poses[name].as_tuple(), d.to_pose.as_tuple(), base_path, object_path,
                                  (tuple(grasp_q[7:]),)))
        steps.append(ReleaseStep(f"(release {name} {fmt_pose(d.to_pose)})", name,
                                 tuple(map(tuple, release.joints()))))
        walked += approach.length_m + sum(
            d.base_path[i].distance_to(d.base_path[i + 1]) for i in range(len(d.base_path) - 1))
        workload += obj.workload
        poses[name] = d.to_pose
        here = d.release_stance
        remaining.remove(name)
    last = walk_to(ctx, here, goal, deadline=deadline)
    if not last.ok:
        return Outcome.fail(last.failure, f"walk to the goal: {last.detail}")
    steps.append(WalkStep(f"(walk {fmt_pose(here)} goal)", last.value.waypoints))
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
        reach = reach_at(ctx, name, s, STRAIGHT_MOTION_BUDGET, deadline)
        if reach.ok:
            straight[s.pose] = reach.value
        elif not any(near(s.pose, o.pose) for o in passed_over):
            passed_over.append(s)
        return reach

    why: Outcome | None = None
    for _ in range(STANCE_TRIES):
        if past(deadline):
            return out_of_time(f"while reaching for {name}")
        stance = ctx.stats.call(
            "standing-location", search_standing_location, ctx.robot, ctx.area,
            ctx.scene.movable_named(name).type.grasps, pose,
            footprint_free=lambda p, f=tuple(failed): (free(p.x, p.y, p.yaw) and reachable(p)
                                                       and not any(near(p, g) for g in f)),
            collides=lambda q: ctx.posture_collisions(q, name), rng=ctx.rng,
            budget=STRAIGHT_STANCE_BUDGET.until(deadline), preferred_heading=heading, confirm=reach_straight,
            heading_slack=HEADING_SLACK)
        if not stance.ok:
            if why is None and not passed_over:
                why = Outcome.fail(stance.failure, f"standing location for {name}: {stance.detail}")
            break
        s = stance.value
        approach = walk_to(ctx, here, s.pose, exact=s.pose, deadline=deadline)
        if approach.ok:
            return Outcome.success((s, approach.value, straight[s.pose]))
        why = Outcome.fail(approach.failure, f"walk to {name}: {approach.detail}")
        failed.append(s.pose)
    for s in passed_over[:STANCE_TRIES]:
        if any(near(s.pose, g) for g in failed):
            continue
        approach = walk_to(ctx, here, s.pose, exact=s.pose, deadline=deadline)
        if not approach.ok:
            why = why or Outcome.fail(approach.failure, f"walk to {name}: {approach.detail}")
            failed.append(s.pose)
            continue
        reach = reach_at(ctx, name, s, MOTION_BUDGET, deadline)
        if reach.ok:
            return Outcome.success((s, approach.value, reach.value))
        why = Outcome.fail(reach.failure, f"reach for {name}: {reach.detail}")
    if past(deadline):
        return out_of_time(f"while reaching for {name}")
    return why if why is not None else Outcome.fail(Failure.NO_CANDIDATE, f"reach for {name}: no stance found")



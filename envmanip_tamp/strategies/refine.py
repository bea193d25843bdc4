"""Refining a task-graph route into a geometric plan (paper VI and VII).

A route names the objects to displace, in order. For each object: the standing location
search finds where to stand (the heading closest to the walking direction of the rest of
the route), a walking path leads there, the whole-body reach motion takes the grasp, the
displacing obstacle location search finds where to put the object off the corridor of the
walk still to come (to the goal with the rest of the route's objects removed), the robot
carries or pushes it there, and the release motion lets go. A last walk reaches the goal.
Each failure names the step and the sampler's reason, so that the strategy can record it
and try the next route.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from envmanip_tamp.backends.ompl_planning import plan_se2
from envmanip_tamp.plan.model import DisplaceStep, GraspStep, ReleaseStep, Step, WalkStep
from envmanip_tamp.samplers.base import Budget, Failure, Outcome
from envmanip_tamp.samplers.corridor import Corridor
from envmanip_tamp.samplers.displacement_location import compose, relative, search_displacement_location
from envmanip_tamp.samplers.motion_phases import reach_motion, release_motion
from envmanip_tamp.samplers.whole_body_motion import MotionSettings
from envmanip_tamp.samplers.standing_location import search_standing_location
from envmanip_tamp.samplers.whole_body_ik import HandWorldTarget
from envmanip_tamp.samplers.walking_path import GoalRegion, WalkingPath, check_path, sample_walking_path
from envmanip_tamp.strategies.context import PlanningContext, move_configuration
from envmanip_tamp.world.shapes import Pose2D

# Every search below stops on a count (candidates, attempts, validity checks), which makes a
# run reproducible whatever the machine's load; the times are only safety nets.
STANCE_BUDGET = Budget(attempts=10, time_s=30.0)
WALK_BUDGET = Budget(attempts=8, time_s=30.0)
DISPLACEMENT_BUDGET = Budget(attempts=200, time_s=60.0)
MOTION_BUDGET = Budget(attempts=3, time_s=30.0)
MOTION_SETTINGS = replace(MotionSettings(), max_checks=3000)
"""Whole-body motions: RRT-Connect stops after 3000 posture checks."""
CARRY_CHECKS = 20000
"""Validity checks for planning one carrying motion that cannot go straight."""
PRE_GRASP_DISTANCES = (0.08, 0.04, 0.0)
"""Pre-grasp back-offs (m) tried in turn: a hand close to the body may not back off far
(0: the whole-body motion goes to the grasp posture directly)."""
STANCE_TRIES = 5
"""Standing locations tried per object when walking there or reaching from there fails."""
ARRIVAL = 0.02
"""How close (m) a walk's planned end must come to a stance before the last straight step."""


@dataclass(frozen=True, slots=True)
class Refinement:
    """The steps of a refined route and its measures (m, kg)."""

    steps: tuple[Step, ...]
    displaced: tuple[str, ...]
    walk_distance: float
    workload: float


def _fmt(pose: Pose2D) -> str:
    return f"[{pose.x:.3f} {pose.y:.3f} {pose.yaw:.3f}]"


def _walk(ctx: PlanningContext, start: Pose2D, goal: Pose2D | GoalRegion, *, exact: Pose2D | None = None,
          ignore: Sequence[str] = ()) -> Outcome[WalkingPath]:
    """A walking path; with ``exact``, ending exactly there (a last straight step)."""
    region = goal if isinstance(goal, GoalRegion) else GoalRegion.around(goal, ARRIVAL, 0.05)
    out = ctx.stats.call("walking-path", sample_walking_path, ctx.walking, start, region, rng=ctx.rng,
                         ignore=tuple(ignore), cache=ctx.cache, budget=WALK_BUDGET)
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


def refine_route(ctx: PlanningContext, route: Sequence[str]) -> Outcome[Refinement]:
    """Turn a route (objects to displace, in order) into plan steps, or say why not.

    The context's object poses are left as the plan leaves them; the caller rolls them
    back (`FclCollisionWorld.saved`) when the route fails.
    """
    scene, robot = ctx.scene, ctx.robot
    goal = GoalRegion.of_goal(scene.goal)
    here = scene.start
    steps: list[Step] = []
    walked = workload = 0.0
    poses = {obj.name: obj.pose for obj in scene.movable}
    remaining = list(route)
    for name in route:
        obj = scene.movable_named(name)
        rest = _walk(ctx, here, goal, ignore=remaining)
        if not rest.ok:
            return Outcome.fail(rest.failure, f"no walk to the goal even with {', '.join(remaining)} moved: "
                                              f"{rest.detail}")
        corridor = Corridor.along(rest.value, scene.robot.footprint)
        failed: list[Pose2D] = []
        for _ in range(STANCE_TRIES):
            stance = ctx.stats.call(
                "standing-location", search_standing_location, robot, ctx.area, obj.type.grasps, poses[name],
                footprint_free=lambda p, f=tuple(failed): (not ctx.collision.footprint_collides(p)
                                                           and not any(_near(p, g) for g in f)),
                collides=lambda q, n=name: ctx.posture_collisions(q, n),
                rng=ctx.rng, budget=STANCE_BUDGET, preferred_heading=_heading_towards(rest.value, poses[name]))
            if not stance.ok:
                return Outcome.fail(stance.failure, f"standing location for {name}: {stance.detail}")
            s = stance.value
            approach = _walk(ctx, here, s.pose, exact=s.pose)
            reach = approach
            if approach.ok:
                for back_off in PRE_GRASP_DISTANCES:
                    reach = ctx.stats.call(
                        "whole-body-reach", reach_motion, robot, s.pose, s.posture, s.targets,
                        valid=lambda q, n=name: not ctx.posture_collisions(q, n), rng=ctx.rng,
                        budget=MOTION_BUDGET, pre_grasp_distance=back_off, settings=MOTION_SETTINGS)
                    if reach.ok:
                        break
            if reach.ok:
                break
            failed.append(s.pose)
        if not approach.ok:
            return Outcome.fail(approach.failure, f"walk to {name}: {approach.detail}")
        if not reach.ok:
            return Outcome.fail(reach.failure, f"reach for {name}: {reach.detail}")
        grasp_q = np.array(reach.value.q[-1])
        releases: dict[Pose2D, object] = {}

        def can_release(at: Pose2D, n: str = name, q0: np.ndarray = grasp_q, st: Pose2D = s.pose,
                        targets=s.targets, source: Pose2D = poses[name]) -> bool:
            """The robot holding the object can stand at ``at`` and let go of it there."""
            held = move_configuration(q0, st, at)
            if ctx.posture_collisions(held, n):
                return False
            placed = compose_pose(source, st, at)
            moved = _moved_targets(targets, source, placed)
            with ctx.collision.saved():
                ctx.collision.set_object_pose(n, placed)
                for back_off in PRE_GRASP_DISTANCES:
                    out = ctx.stats.call(
                        "whole-body-release", release_motion, robot, at, held, moved,
                        valid=lambda q: not ctx.posture_collisions(q, n), rng=ctx.rng, budget=MOTION_BUDGET,
                        pre_grasp_distance=back_off, settings=MOTION_SETTINGS)
                    if out.ok:
                        releases[at] = out.value
                        return True
            return False

        displacement = ctx.stats.call(
            "displacing-location", search_displacement_location, obj.type.shape, poses[name], s.pose, obj.range,
            object_free=lambda p, n=name: not ctx.collision.object_footprint_collides(n, p),
            robot_free=lambda p, n=name: not ctx.collision.footprint_collides(p, ignore=(n,)),
            corridors=[corridor], budget=DISPLACEMENT_BUDGET, release_free=can_release,
            plan_carry=lambda a, b, n=name, src=poses[name], st=s.pose: _plan_carry(ctx, n, src, st, a, b))
        if not displacement.ok:
            return Outcome.fail(displacement.failure, f"displacement of {name}: {displacement.detail}")
        d = displacement.value
        release = releases[d.release_stance]
        ctx.collision.set_object_pose(name, d.to_pose)

        steps.append(WalkStep(f"(walk {_fmt(here)} {_fmt(s.pose)})", approach.value.waypoints))
        steps.append(GraspStep(f"(grasp {name} {s.grasp.name} {_fmt(s.pose)})", name, s.pose.as_tuple(),
                               tuple(map(tuple, reach.value.joints()))))
        base_path = tuple(p.as_tuple() for p in d.base_path)
        object_path = tuple(p.as_tuple() for p in d.object_path)
        steps.append(DisplaceStep(f"(displace {name} {_fmt(poses[name])} {_fmt(d.to_pose)})", name,
                                  poses[name].as_tuple(), d.to_pose.as_tuple(), base_path, object_path,
                                  (tuple(grasp_q[7:]),)))
        steps.append(ReleaseStep(f"(release {name} {_fmt(d.to_pose)})", name,
                                 tuple(map(tuple, release.joints()))))
        walked += approach.value.length_m + sum(
            d.base_path[i].distance_to(d.base_path[i + 1]) for i in range(len(d.base_path) - 1))
        workload += obj.workload
        poses[name] = d.to_pose
        here = d.release_stance
        remaining.remove(name)
    last = _walk(ctx, here, goal)
    if not last.ok:
        return Outcome.fail(last.failure, f"walk to the goal: {last.detail}")
    steps.append(WalkStep(f"(walk {_fmt(here)} goal)", last.value.waypoints))
    walked += last.value.length_m
    return Outcome.success(Refinement(tuple(steps), tuple(route), walked, workload))


CARRY_TIME_S = 10.0
"""Safety net (s) for planning one carrying motion (it stops on `CARRY_CHECKS`)."""


def _plan_carry(ctx: PlanningContext, name: str, source: Pose2D, stance: Pose2D, a: Pose2D,
                b: Pose2D) -> list[Pose2D] | None:
    """A base path from ``a`` to ``b`` along which the robot holding ``name`` (which stood
    at ``source`` when grasped from ``stance``) and the object both stay clear."""
    ungrip = relative(stance, source)

    def valid(x: float, y: float, t: float) -> bool:
        q = Pose2D(x, y, t)
        return (not ctx.collision.footprint_collides(q, ignore=(name,))
                and not ctx.collision.object_footprint_collides(name, compose(q, ungrip)))

    (lo_x, lo_y), (hi_x, hi_y) = ctx.scene.bounds
    plan = plan_se2(valid, a.as_tuple(), [b.as_tuple()], ((lo_x, lo_y), (hi_x, hi_y)),
                    time_limit_s=CARRY_TIME_S, max_checks=CARRY_CHECKS, validity_resolution_m=0.01)
    if plan.path is None:
        return None
    return [Pose2D(*row) for row in plan.path]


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

"""The motion steps the strategies share: walking to a stance, reaching, carrying, releasing.

Each is one sampler call (or a short cascade of them) on the planning context, with the
budgets below; `envmanip_tamp.strategies.refine` (the task graph's route refinement) and
`envmanip_tamp.strategies.streams` (backtrack's samplers) both build on them.

Time limit: every function here takes ``deadline``, a ``time.perf_counter()`` value (s) or
None; every sampler call gets its budget capped there (`Budget.until`), and once it has
passed the step fails with a ``BUDGET`` failure whose detail starts with `TIME_LIMIT`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from envmanip_tamp.backends.pinocchio_robot import move_configuration
from envmanip_tamp.samplers.base import TIME_LIMIT, Budget, Failure, Outcome, past
from envmanip_tamp.samplers.carry_path import carrying_body, plan_carry_path
from envmanip_tamp.samplers.displacement_location import (
    CARRY_DETOUR,
    CARRY_SLACK,
)
from envmanip_tamp.samplers.floor_raster import Body
from envmanip_tamp.samplers.motion_phases import reach_motion, release_motion
from envmanip_tamp.samplers.standing_location import Stance
from envmanip_tamp.samplers.walking_path import (
    GoalRegion,
    WalkingPath,
    check_path,
    sample_walking_path,
)
from envmanip_tamp.samplers.walking_world import WalkingValidity
from envmanip_tamp.samplers.whole_body_ik import HandWorldTarget
from envmanip_tamp.samplers.whole_body_motion import MotionSettings, PostureSequence
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.walking_modes import PATTERN
from envmanip_tamp.validation.base import HELD_REACH
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.se2 import Pose2D, body_radius, compose, relative, wrap_angle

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


def out_of_time(what: str) -> Outcome:
    return Outcome.fail(Failure.BUDGET, f"{TIME_LIMIT} {what}")


def fmt_pose(pose: Pose2D) -> str:
    return f"[{pose.x:.3f} {pose.y:.3f} {pose.yaw:.3f}]"


def walk_to(ctx: PlanningContext, start: Pose2D, goal: Pose2D | GoalRegion, *, exact: Pose2D | None = None,
          ignore: Sequence[str] = (), deadline: float | None = None, footsteps: bool = True
          ) -> Outcome[WalkingPath]:
    """A walking path; with ``exact``, ending exactly there (a last straight step).
    ``deadline``: the run's (``time.perf_counter()``), or None. ``footsteps``: with walking
    patterns, the path must have footsteps (`envmanip_tamp.strategies.walking_patterns`);
    False for a walk that only probes the floor (it never becomes a step)."""
    if past(deadline):
        return out_of_time("before a walk")
    region = goal if isinstance(goal, GoalRegion) else GoalRegion.around(goal, ARRIVAL, 0.05)
    out = ctx.stats.call("walking-path", sample_walking_path, ctx.walking, start, region, rng=ctx.rng,
                         ignore=tuple(ignore), cache=ctx.cache, budget=WALK_BUDGET.until(deadline),
                         planner=ctx.walk_planner)
    if not out.ok:
        return out
    path = out.value
    if exact is not None:
        path = WalkingPath.from_array(np.vstack([out.value.as_array(), [exact.as_tuple()]]))
        bad = check_path(path, lambda x, y, t: not ctx.collision.footprint_collides(Pose2D(x, y, t), ignore=ignore),
                         radius_m=body_radius(ctx.scene.robot.footprint))
        if bad is not None:
            return Outcome.fail(Failure.COLLISION, "the last step onto the stance collides")
    if footsteps and ctx.walking_mode == PATTERN:
        from envmanip_tamp.strategies.walking_patterns import certify_footsteps  # the walking library

        certified = certify_footsteps(ctx, path.as_array(), ignore=ignore)
        if certified is not None and not certified.ok:
            return Outcome.fail(certified.failure, certified.detail)
    return out if path is out.value else Outcome.success(path)


def heading_towards(path: WalkingPath, near: Pose2D) -> float:
    """The walking direction of ``path`` where it passes closest to ``near`` (rad)."""
    a = path.as_array()
    if len(a) < 2:
        return math.atan2(near.y - a[0, 1], near.x - a[0, 0])
    k = int(np.argmin(np.hypot(a[:, 0] - near.x, a[:, 1] - near.y)))
    k = min(max(k, 1), len(a) - 1)
    return math.atan2(a[k, 1] - a[k - 1, 1], a[k, 0] - a[k - 1, 0])


def reach_at(ctx: PlanningContext, name: str, s: Stance, budget: Budget,
           deadline: float | None) -> Outcome[tuple[PostureSequence, float]]:
    """The reach motion at stance ``s`` and its pre-grasp back-off (m), each back-off of
    `PRE_GRASP_DISTANCES` in turn."""
    reach: Outcome = out_of_time(f"before reaching for {name}")
    for back_off in PRE_GRASP_DISTANCES:
        if past(deadline):
            return out_of_time(f"while reaching for {name}")
        reach = ctx.stats.call(
            "whole-body-reach", reach_motion, ctx.robot, s.pose, s.posture, s.targets,
            valid=lambda q: not ctx.posture_collisions(q, name), rng=ctx.rng,
            budget=budget.until(deadline), pre_grasp_distance=back_off, settings=MOTION_SETTINGS)
        if reach.ok:
            return Outcome.success((reach.value, back_off))
    return reach


def starting_with(back_off: float) -> tuple[float, ...]:
    """`PRE_GRASP_DISTANCES`, the one the reach used first: the hands let go as they took hold."""
    return (back_off, *(d for d in PRE_GRASP_DISTANCES if d != back_off))


def release_at(ctx: PlanningContext, name: str, grasp_q: np.ndarray, stance: Pose2D,
                targets: Sequence[HandWorldTarget], source: Pose2D, at: Pose2D,
                deadline: float | None, back_offs: Sequence[float] = PRE_GRASP_DISTANCES) -> PostureSequence | None:
    """The release motion of the robot that grasped ``name`` (standing at ``source``) from
    ``stance`` with ``grasp_q``, carried it rigidly and stands at ``at``; None if it
    collides there or no release motion is found."""
    held = move_configuration(grasp_q, stance, at)
    if ctx.posture_collisions(held, name):
        return None
    placed = compose_pose(source, stance, at)
    moved = moved_targets(targets, source, placed)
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


def plan_carry(ctx: PlanningContext, name: str, source: Pose2D, stance: Pose2D, a: Pose2D,
                b: Pose2D, *, deadline: float | None = None,
                posture: HeldPostureCheck | None = None) -> list[Pose2D] | None:
    """A base path from ``a`` to ``b`` along which the robot holding ``name`` (which stood
    at ``source`` when grasped from ``stance``) and the object both stay clear
    (`envmanip_tamp.samplers.carry_path.plan_carry_path`); None if none is found (or before
    ``deadline``). With ``posture`` (a holding posture that leans out of the walking
    footprint) its floor silhouette is a part of the carried body and every straight move of
    the path is checked in 3-D too: a carry planned around the walking footprint alone keeps
    passing where the leaning torso or arms cannot (in `paper_lab` all twelve carries of the
    box planned so failed the 3-D check)."""
    if past(deadline):
        return None
    ungrip = relative(stance, source)
    robot_free = WalkingValidity(ctx.walking, (name,), cache=ctx.cache)  # the clearance field decides most

    def valid(x: float, y: float, t: float) -> bool:
        return (robot_free(x, y, t)
                and not ctx.collision.object_footprint_collides(name, compose(Pose2D(x, y, t), ungrip))
                and (posture is None or posture.clear_at(Pose2D(x, y, t))))

    # A carry longer than the displacement search accepts (CARRY_DETOUR x the straight one +
    # CARRY_SLACK) strays at most half that length from the straight segment: plan in that box.
    reach = (CARRY_DETOUR * a.distance_to(b) + CARRY_SLACK) / 2.0
    (lo_x, lo_y), (hi_x, hi_y) = ctx.scene.bounds
    box = ((max(lo_x, min(a.x, b.x) - reach), max(lo_y, min(a.y, b.y) - reach)),
           (min(hi_x, max(a.x, b.x) + reach), min(hi_y, max(a.y, b.y) + reach)))
    body = carrying_body(ctx.scene.robot.footprint, ctx.scene.movable_named(name).type.shape, ungrip)
    if posture is not None:
        body = Body((*body.parts, posture.silhouette))
    path = plan_carry_path(ctx.walking.obstacle_footprints(ignore=(name,)), ctx.scene.bounds, body, a, b, box,
                           valid, deadline=deadline, sampling=ctx.walking_mode != PATTERN)
    if path is not None and ctx.walking_mode == PATTERN:
        from envmanip_tamp.strategies.walking_patterns import certify_footsteps  # the walking library

        certified = certify_footsteps(ctx, np.array([p.as_tuple() for p in path]), carried=(name, ungrip))
        if certified is not None and not certified.ok:
            return None
    return path


def relative_points(frame: Pose2D, points: np.ndarray) -> np.ndarray:
    """World floor points (M, 2; m) in the frame of floor pose ``frame``."""
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    d = np.asarray(points, dtype=float) - (frame.x, frame.y)
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def carrying_tests(ctx: PlanningContext, name: str, source: Pose2D, stance: Pose2D, grasp_q: np.ndarray,
                   deadline: float | None) -> dict[str, object]:
    """The displacement search's carrying tests (`envmanip_tamp.samplers.displacement_location.
    search_displacement_location` keywords) for the robot that grasped ``name`` (standing at
    ``source``) from ``stance`` with ``grasp_q``: ``plan_carry`` (around the holding posture's
    silhouette), ``posture_free`` (`held_posture_check`) and ``walkable``
    (`carry_walking_check`)."""
    posture = held_posture_check(ctx, name, grasp_q, stance)
    return {"plan_carry": lambda a, b: plan_carry(ctx, name, source, stance, a, b, deadline=deadline,
                                                  posture=posture),
            "posture_free": posture, "walkable": carry_walking_check(ctx, name, source, grasp_q)}


def carry_walking_check(ctx: PlanningContext, name: str, source: Pose2D, held: np.ndarray):
    """The displacement search's ``walkable`` with walking patterns (the carry's whole-body
    walking motion, `envmanip_tamp.strategies.walking_patterns.carry_walkable`), else None."""
    if ctx.walking_mode != PATTERN or ctx.scene.robot.walking is None:
        return None
    from envmanip_tamp.strategies.walking_patterns import carry_walkable  # the walking library

    return lambda robot_path, object_path: carry_walkable(ctx, name, source, held, robot_path, object_path)


def bounding_octagon(points: np.ndarray) -> Footprint:
    """The convex octagon whose sides, one every 45 degrees, touch the (M, 2) floor ``points``
    (m) from outside: it contains their convex hull, with few vertices (the carrying lattice
    rasterises the body once per heading bin)."""
    angles = np.arange(8) * (math.pi / 4.0)
    normals = np.column_stack([np.cos(angles), np.sin(angles)])
    support = (np.asarray(points, dtype=float) @ normals.T).max(axis=0)  # (8,)
    vertices = []
    for k in range(8):  # where side k meets side k + 1
        a = np.array([normals[k], normals[(k + 1) % 8]])
        vertices.append(np.linalg.solve(a, [support[k], support[(k + 1) % 8]]))
    vertices = np.array(vertices)
    return Footprint((float(vertices[:, 0].mean()), float(vertices[:, 1].mean())), vertices)


def held_posture_check(ctx: PlanningContext, name: str, held: np.ndarray, stance: Pose2D
                       ) -> HeldPostureCheck | None:
    """The displacement search's ``posture_free`` for the robot holding ``name`` in ``held``
    (at ``stance``): a `HeldPostureCheck`, or None when the posture's floor silhouette stays
    inside the walking footprint (the footprint's own checks then cover the robot)."""
    length, width = ctx.scene.robot.footprint
    local = relative_points(stance, ctx.collision.robot_silhouette(held))
    if np.all(np.abs(local[:, 0]) <= length / 2.0) and np.all(np.abs(local[:, 1]) <= width / 2.0):
        return None
    walking = ctx.scene.robot.walking
    sway = walking.foot_separation / 2.0 if ctx.walking_mode == PATTERN and walking is not None else 0.0
    return HeldPostureCheck(ctx, name, held, stance, sway=sway)


class HeldPostureCheck:
    """Whether the robot in the holding configuration ``held`` (at ``stance``) keeps its links
    clear of the scene (``name`` left out) at every pose of a carry's base path, densified as
    the validator densifies a displace step's base path (`envmanip_tamp.validation.balance.
    BodyChecks.held_along`), by `envmanip_tamp.backends.fcl_collision.MovedPosture`.

    The poses nearest to where an earlier path of the same search collided are checked first
    (the failing carries of one search mostly touch the same shelf a few centimetres from the
    stance), the others in path order: the same answer, a fraction of the checks.

    ``sway`` (m): with walking patterns the robot's body swings across its base path as the
    CoM moves over each support foot (half the foot separation; up to 8 cm off a carry's path
    in `doorway_chair`): every pose but the first (where it stands still) is then checked
    moved that far to either side too."""

    MEMORY = 16
    """Colliding poses remembered."""
    YAW_WEIGHT = 0.3
    """Metres a radian of heading counts for in the distance to a remembered pose."""

    def __init__(self, ctx: PlanningContext, name: str, held: np.ndarray, stance: Pose2D, *,
                 sway: float = 0.0) -> None:
        self.moved = ctx.collision.moved_posture(held, stance)
        self.ignore = (name,)
        self.stance = stance
        self.offsets = (Pose2D(0.0, 0.0, 0.0),) if sway <= 0.0 else (
            Pose2D(0.0, 0.0, 0.0), Pose2D(0.0, sway, 0.0), Pose2D(0.0, -sway, 0.0))
        self.hits: list[tuple[float, float, float]] = []
        self.silhouette = bounding_octagon(relative_points(stance, ctx.collision.robot_silhouette(held)))
        """The floor silhouette of the posture (a convex octagon around it, in the base frame:
        the robot's centre at the origin, heading along +x): a part of the carrying lattice's
        body, so that a planned carry keeps the leaning robot clear too."""

    def clear_at(self, pose: Pose2D) -> bool:
        """Whether the robot in the posture with its base at ``pose`` keeps clear (swaying, but
        at the stance)."""
        if pose.distance_to(self.stance) < 1e-9 and abs(wrap_angle(pose.yaw - self.stance.yaw)) < 1e-9:
            return not self.moved.collisions(pose, ignore=self.ignore)
        return not any(self.moved.collisions(compose(pose, offset), ignore=self.ignore) for offset in self.offsets)

    def __call__(self, path: Sequence[Pose2D]) -> bool:
        from envmanip_tamp.world.se2 import densify

        dense = densify(np.array([p.as_tuple() for p in path], dtype=float), radius_m=HELD_REACH)
        order: Sequence[int] = range(len(dense))
        if self.hits:
            memo = np.array(self.hits)
            gap = (np.hypot(dense[:, None, 0] - memo[None, :, 0], dense[:, None, 1] - memo[None, :, 1])
                   + self.YAW_WEIGHT * np.abs(wrap_angle(dense[:, None, 2] - memo[None, :, 2])))
            order = np.argsort(gap.min(axis=1), kind="stable")
        for k in order:
            pose = Pose2D(*map(float, dense[k]))
            if not self.clear_at(pose):
                self.hits = [*self.hits[-(self.MEMORY - 1):], pose.as_tuple()]
                return False
        return True


def near(a: Pose2D, b: Pose2D) -> bool:
    """Two stances so alike that one failing says the other will."""
    return a.distance_to(b) < 0.08 and abs(wrap_angle(a.yaw - b.yaw)) < 0.2


def compose_pose(source: Pose2D, stance: Pose2D, release: Pose2D) -> Pose2D:
    """Where an object standing at ``source``, held from ``stance``, stands when the robot
    holding it stands at ``release``."""
    return compose(release, relative(stance, source))


def moved_targets(targets, source: Pose2D, target: Pose2D):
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


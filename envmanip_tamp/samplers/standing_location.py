"""The standing location search (paper VI-A): where to stand to grasp an object.

Candidates are floor poses around the object, laid out for each of its grasps in front
of the grasp (facing the way the hands close on it). A candidate is a *standing
location candidate* when every grasp point of the grasp lies in the reachable area of
its hand (paper Fig. 6); among the candidates whose walking footprint is collision-free,
those whose heading is closest to the walking direction come first, and the first one
that whole-body IK confirms (balanced, within limits, collision-free) is the standing
location.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.samplers.base import Budget, Failure, Outcome
from envmanip_tamp.samplers.reach_map import ReachableArea
from envmanip_tamp.samplers.whole_body_ik import (
    HandWorldTarget,
    Posture,
    grasp_targets,
    seed_from_area,
    solve_grasp_posture,
)
from envmanip_tamp.world.object_types import GraspSpec
from envmanip_tamp.world.shapes import Pose2D, wrap_angle

DISTANCES = tuple(np.round(np.arange(0.15, 0.651, 0.05), 3))
"""Distances (m) from the grasp centre back to the stance, along the facing direction."""
LATERAL = (0.0, -0.05, 0.05, -0.10, 0.10)
"""Sideways offsets (m) of the stance from the grasp centre's line."""
HEADINGS = tuple(math.radians(a) for a in (0, -10, 10, -20, 20, -30, 30))
"""Heading offsets (rad) from facing the grasp squarely."""
IK_BUDGET = Budget(attempts=3, time_s=2.0)
"""Restarts of whole-body IK per candidate (the time is a safety net: the count decides,
so that results do not depend on the machine's load)."""


@dataclass(frozen=True, slots=True)
class Stance:
    """A standing location: the base pose, the grasp, and the posture that takes it.

    Attributes:
        pose: the robot's base pose on the floor (m, rad).
        grasp: the grasp of the object's type the hands take.
        targets: the hands' world targets at the object's pose.
        posture: the balanced whole-body posture with the hands on the targets.
        heading_error: |heading - preferred walking direction| (rad), 0 without preference.
    """

    pose: Pose2D
    grasp: GraspSpec
    targets: tuple[HandWorldTarget, ...]
    posture: Posture
    heading_error: float


def grasp_facing(targets: Sequence[HandWorldTarget]) -> tuple[np.ndarray, float]:
    """The grasp centre (x, y) and the heading (rad) a robot facing the grasp has.

    For two hands the robot faces across the line from the right to the left hand (so the
    right hand is on its right); for one hand, along the hand's approach.
    """
    centre = np.mean([t.position[:2] for t in targets], axis=0)
    by_hand = {t.hand: t for t in targets}
    if "right" in by_hand and "left" in by_hand:
        dx, dy = np.subtract(by_hand["left"].position[:2], by_hand["right"].position[:2])
        return centre, math.atan2(-dx, dy)
    approach = targets[0].approach or (1.0, 0.0, 0.0)
    return centre, math.atan2(approach[1], approach[0])


def standing_candidates(
    grasps: Sequence[GraspSpec], object_pose: Pose2D, area: ReachableArea
) -> list[tuple[Pose2D, GraspSpec, tuple[HandWorldTarget, ...]]]:
    """Standing location candidates: poses from which every grasp point is in reach."""
    out = []
    for grasp in grasps:
        targets = grasp_targets(grasp, object_pose)
        centre, facing = grasp_facing(targets)
        poses = []
        for distance in DISTANCES:
            for lateral in LATERAL:
                for offset in HEADINGS:
                    heading = wrap_angle(facing + offset)
                    ahead = np.array([math.cos(heading), math.sin(heading)])
                    side = np.array([-ahead[1], ahead[0]])
                    x, y = centre - distance * ahead + lateral * side
                    poses.append(Pose2D(float(x), float(y), heading))
        reached = np.ones(len(poses), dtype=bool)
        for t in targets:
            reached &= area.contains_world_many(t.hand, t.position, poses)
        out += [(pose, grasp, targets) for pose, ok in zip(poses, reached) if ok]
    return out


def search_standing_location(
    robot: PinocchioRobot,
    area: ReachableArea,
    grasps: Sequence[GraspSpec],
    object_pose: Pose2D,
    *,
    footprint_free: Callable[[Pose2D], bool],
    collides: Callable[[np.ndarray], Sequence[str]] | None,
    rng: np.random.Generator,
    budget: Budget,
    preferred_heading: float | None = None,
    confirm: Callable[[Stance], Outcome] | None = None,
    heading_slack: float = 0.0,
) -> Outcome[Stance]:
    """Find where to stand to grasp an object standing at ``object_pose``.

    Args:
        grasps: the object type's grasps (scaled to the object).
        footprint_free: whether the walking footprint at a pose is collision-free (the
            object itself counts as an obstacle).
        collides: names of what a whole-body configuration collides with (the caller
            leaves out the hands touching the grasped object).
        budget: ``attempts`` is the number of candidates confirmed with IK at most.
        preferred_heading: the walking direction (rad) the stance should be closest to.
        confirm: the caller's further check of a stance IK confirmed (a reach motion from
            it); a stance it fails counts as one whose IK failed (its grasp waits behind
            the others) and the search goes on.
        heading_slack: headings within this many radians of one another, counted from the
            preferred one, are preferred alike, and among them the squarest stance (facing
            the grasp most directly) comes first; 0 keeps the strict heading order.
    """
    if budget.expired():
        return Outcome.fail(Failure.BUDGET, "time limit reached before the standing location search")
    deadline = budget.deadline()
    candidates = standing_candidates(grasps, object_pose, area)
    if not candidates:
        return Outcome.fail(Failure.UNREACHABLE, "no stance around the object has the grasp points in reach")

    def error(pose: Pose2D) -> float:
        return 0.0 if preferred_heading is None else abs(wrap_angle(pose.yaw - preferred_heading))

    facing: dict[str, float] = {}
    for _, grasp, targets in candidates:
        if grasp.name not in facing:
            facing[grasp.name] = grasp_facing(targets)[1]

    def preference(k: int) -> tuple[float, float]:
        pose, grasp, _ = candidates[k]
        if heading_slack <= 0.0:
            return round(error(pose), 6), 0.0
        return math.floor(error(pose) / heading_slack), round(abs(wrap_angle(pose.yaw - facing[grasp.name])), 6)

    free = [i for i in range(len(candidates)) if footprint_free(candidates[i][0])]
    if not free:
        return Outcome.fail(Failure.COLLISION, f"all {len(candidates)} stance candidates collide")
    # Closest heading first, then the squarest, least sideways candidate (generation order).
    # A grasp whose stances failed IK is tried again only after the other grasps: stances
    # of one grasp fail alike (its arms reach into the same wall).
    failed_grasps: dict[str, int] = {}
    failures: dict[str, int] = {}
    remaining = set(free)
    tried = 0
    while remaining and tried < budget.attempts and not (tried and time.perf_counter() > deadline):
        i = min(remaining, key=lambda k: (failed_grasps.get(candidates[k][1].name, 0), *preference(k), k))
        remaining.discard(i)
        pose, grasp, targets = candidates[i]
        tried += 1
        seed = seed_from_area(robot, area, pose, targets)
        outcome = solve_grasp_posture(robot, pose, targets, rng=rng, budget=IK_BUDGET.until(budget.stop_at),
                                      collides=collides,
                                      seed_q=seed)
        if outcome.ok:
            stance = Stance(pose, grasp, targets, outcome.value, error(pose))
            confirmed = confirm(stance) if confirm is not None else outcome
            if confirmed.ok:
                return Outcome.success(stance)
            outcome = confirmed
        failures[str(outcome.failure)] = failures.get(str(outcome.failure), 0) + 1
        failed_grasps[grasp.name] = failed_grasps.get(grasp.name, 0) + 1
    reason = max(failures, key=failures.get) if failures else str(Failure.BUDGET)
    detail = f"{tried} of {len(free)} free candidates tried with IK: " + ", ".join(
        f"{n} {k}" for k, n in sorted(failures.items()))
    return Outcome.fail(Failure(reason) if not remaining else Failure.BUDGET, detail)


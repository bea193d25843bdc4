"""The pushing-motion stream: stand behind an object, walk straight ahead, shove it along.

Candidates are the four normals of the object's sides (a box's; a cylinder's at its yaw and
every quarter turn) and push distances from `MIN_PUSH_M` to the object's range in steps of
`STEP_M`. The robot stands `GAP_M` behind the object, heading along the push. A candidate
is kept if the robot's footprint (the object left out) and the object's footprint, densified
every `CHECK_M` along the straight push, touch nothing where the context puts the objects;
a push stops at its first collision. First calls prefer places off the corridor of the walk
to the goal (every movable removed) and the shortest push; retries avoid the places found
before and accept any free place.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from envmanip_tamp.samplers.base import Failure, Outcome
from envmanip_tamp.samplers.corridor import Corridor
from envmanip_tamp.strategies.streams import ConfValue, Context, PathValue, PoseValue, StreamWorld
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Box, Pose2D

GAP_M = 0.05
"""Clearance (m) between the robot's footprint and the object where the push starts."""
MIN_PUSH_M = 0.3
"""Shortest push (m)."""
STEP_M = 0.1
"""Spacing (m) of the push distances tried."""
CHECK_M = 0.02
"""Spacing (m) of the footprint checks along a push."""
DISTINCT_M = 0.1
"""A retry's place is at least this far (m) from every place found before."""


def _half_extent(shape, side: int) -> float:
    """Half the object's extent (m) along its side normal ``side`` (0: +x, 1: +y, ...)."""
    if isinstance(shape, Box):
        return shape.size[side % 2] / 2.0
    return float(shape.radius)


def pushing_motion(world: StreamWorld, inputs: Sequence[object], context: Context, *,
                   attempt: int, previous: Sequence[tuple] = ()) -> Outcome[tuple]:
    """``pushing-motion (o p1) -> (p2 q1 q2 t)``: a straight push of ``o`` from ``p1``."""
    obj, pose = inputs
    ctx = world.ctx
    movable = ctx.scene.movable_named(obj)
    shape = movable.type.shape
    robot_length, _ = ctx.scene.robot.footprint
    start = pose.pose
    world.posed({**context, obj: start})
    before = [out[0].pose for out in previous]
    walk = world.goal_walk(ctx.scene.start)
    corridor = Corridor.along(walk, ctx.scene.robot.footprint) if walk is not None else None
    preferred, others = [], []
    for side in range(4):
        heading = start.yaw + side * math.pi / 2.0
        d = np.array([math.cos(heading), math.sin(heading)])
        back = _half_extent(shape, side) + robot_length / 2.0 + GAP_M
        q1 = Pose2D(start.x - back * d[0], start.y - back * d[1], math.atan2(d[1], d[0]))
        if ctx.collision.footprint_collides(q1, ignore=(obj,)):
            continue
        for s in np.arange(MIN_PUSH_M, movable.range + 1e-9, STEP_M):
            if not _clear(ctx, obj, start, q1, d, float(s)):
                break  # a straight push cannot pass what stops it
            p2 = Pose2D(start.x + s * d[0], start.y + s * d[1], start.yaw)
            if any(p2.distance_to(b) < DISTINCT_M for b in before):
                continue
            off = corridor is None or not corridor.overlaps(Footprint.of_shape(shape, p2))
            (preferred if off else others).append((float(s), side, q1, p2))
    candidates = sorted(preferred) + (sorted(others) if attempt > 0 else [])
    if not candidates:
        return Outcome.fail(Failure.NO_CANDIDATE, f"no straight push of {obj} is free")
    s, _, q1, p2 = candidates[0]
    q2 = Pose2D(q1.x + (p2.x - start.x), q1.y + (p2.y - start.y), q1.yaw)
    base = (q1.as_tuple(), q2.as_tuple())
    object_path = (start, p2)
    n = max(2, math.ceil(s / STEP_M) + 1)
    footprints = tuple(Footprint.of_shape(shape, Pose2D(start.x + t * (p2.x - start.x),
                                                        start.y + t * (p2.y - start.y), start.yaw))
                       for t in np.linspace(0.0, 1.0, n))
    free_of = frozenset((name, p) for name, p in context.items() if name != obj)
    path = PathValue(base, s, Corridor.along(np.array(base), ctx.scene.robot.footprint), obj, object_path,
                     footprints, free_of)
    return Outcome.success((PoseValue(obj, p2), ConfValue(q1), ConfValue(q2), path))


def _clear(ctx, obj: str, start: Pose2D, q1: Pose2D, d: np.ndarray, s: float) -> bool:
    """Whether pushing ``s`` m along ``d`` keeps robot and object off everything else."""
    for t in np.arange(0.0, s + 1e-9, CHECK_M):
        robot = Pose2D(q1.x + t * d[0], q1.y + t * d[1], q1.yaw)
        moved = Pose2D(start.x + t * d[0], start.y + t * d[1], start.yaw)
        if ctx.collision.footprint_collides(robot, ignore=(obj,)):
            return False
        if ctx.collision.object_footprint_collides(obj, moved):
            return False
    return True

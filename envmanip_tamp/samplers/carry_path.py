"""Carrying walks: the robot's base path while it holds the object it displaces (paper VI-C).

The robot and the object it holds move as one rigid body: the walking footprint and the
object's footprint where the grasp holds it (`carrying_body`). Its base path, from the stance
it grasped from to the stance it releases from, is planned in turn by

1. **the carrying lattice** (`carry_lattice_path`): the conservative configuration grid of that
   body (`envmanip_tamp.samplers.cspace_grid.build_grid` with ``body``: 2 cm cells, 64 heading
   bins, the walking lattice's) over the box the carry may stray in, searched for its shortest
   path (`envmanip_tamp.samplers.walking_lattice.grid_path`), which is then pulled taut
   (`taut`) with every straight move checked by the exact check. Deterministic, and
   within a few per cent of the shortest carry at the lattice's resolution;
2. **OMPL** (`CARRY_PLANNERS`: RRT-Connect, then AORRTC if its path detours), where the lattice
   has none: its inflation (about 3 cm, plus 2 cm at the object's far corner for the turn
   within a heading bin) closes passages the body passes with less to spare.

Every path returned passes ``valid`` at the densified spacing of the body's reach.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Callable, Sequence

import numpy as np

from envmanip_tamp.backends.ompl_planning import plan_se2
from envmanip_tamp.samplers.base import TimeLimitReached, seconds_left
from envmanip_tamp.samplers.cspace_grid import build_grid
from envmanip_tamp.samplers.floor_raster import Body, GridSpec
from envmanip_tamp.samplers.walking_lattice import (
    LATTICE_HEADINGS,
    LATTICE_RESOLUTION,
    grid_path,
    merge_runs,
)
from envmanip_tamp.samplers.walks import densify
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Pose2D, Shape

log = logging.getLogger(__name__)

Validity = Callable[[float, float, float], bool]
"""``valid(x, y, yaw)``: the robot holding the object may stand at that base pose (m, m, rad)."""
Box2D = tuple[tuple[float, float], tuple[float, float]]

CARRY_CHECKS = 10000
"""Validity checks of RRT-Connect's search for one carrying motion (reproducible)."""
CARRY_PLANNERS = (("rrtconnect", CARRY_CHECKS), ("aorrtc", 4000))
"""OMPL planners of a carrying motion the lattice has no path for, in turn: RRT-Connect's first
path (cheap), and, if it is longer than `CARRY_GOOD` times the straight distance,
asymptotically optimal RRT-Connect improving its path for a count of checks; the shorter is
taken."""
CARRY_GOOD = 1.3
"""A carrying path this many times the straight distance (+ 5 cm) needs no better one."""
CARRY_TIME_S = 10.0
"""Safety net (s) for planning one carrying motion by OMPL (it stops on its check counts)."""
LATTICE_EXPANSIONS = 200_000
"""Expansions of one carrying-lattice search (a box of a few square metres has about a
million states; the heuristic leads to the goal in far fewer)."""
TAUT_RESAMPLE_M = 0.10
"""Spacing (m) a pulled-taut carry is resampled at before it is pulled taut once more (so
that corners are cut between the lattice's waypoints too)."""


def carrying_body(robot_footprint: tuple[float, float], shape: Shape, grip: Pose2D) -> Body:
    """The robot's walking rectangle (length, width in m, centred on the base) and the footprint
    of the held object ``shape`` at ``grip`` (its pose in the robot's base frame) as one body."""
    robot = Footprint.rectangle(Pose2D(0.0, 0.0, 0.0), float(robot_footprint[0]), float(robot_footprint[1]))
    return Body((robot, Footprint.of_shape(shape, grip)))


def segment_valid(valid: Validity, a: Sequence[float], b: Sequence[float], reach: float) -> bool:
    """Whether ``valid`` holds at every pose of the straight move ``a`` -> ``b`` densified for a
    body reaching ``reach`` (m) from its centre (no point moves more than the validator's step)."""
    dense = densify(np.array([tuple(a), tuple(b)], dtype=float), radius_m=reach)
    return all(valid(float(x), float(y), float(t)) for x, y, t in dense[1:])


def taut(path: Sequence[Pose2D], valid: Validity, reach: float) -> list[Pose2D]:
    """The carrying ``path`` with the waypoints a straight move can skip left out: from each kept
    waypoint, the farthest later one whose straight move passes `segment_valid` is kept next.
    Never longer; deterministic."""
    if len(path) <= 2:
        return list(path)
    kept = [0]
    while kept[-1] < len(path) - 1:
        i = kept[-1]
        nxt = i + 1
        for j in range(len(path) - 1, i + 1, -1):
            if segment_valid(valid, path[i].as_tuple(), path[j].as_tuple(), reach):
                nxt = j
                break
        kept.append(nxt)
    return [path[k] for k in kept]


def path_length(path: Sequence[Pose2D]) -> float:
    """The xy length (m) of a path of poses."""
    return sum(p.distance_to(q) for p, q in itertools.pairwise(path))


def carry_lattice_path(obstacles: Sequence[Footprint], bounds: Box2D, body: Body, a: Pose2D, b: Pose2D,
                       box: Box2D, valid: Validity, *, deadline: float | None = None) -> list[Pose2D] | None:
    """The shortest carry from ``a`` to ``b`` on the carrying lattice of ``body`` among
    ``obstacles`` (the fixed geometry and the other objects where they stand) inside ``box``
    (the floor rectangle ``bounds`` beyond it is searched no further), pulled taut; None if the
    lattice joins no path there or ``valid`` rejects what it gives (it never should)."""
    (x0, y0), (x1, y1) = bounds
    spec = GridSpec(LATTICE_RESOLUTION, LATTICE_HEADINGS, (x0, y0), (x1, y1))
    nx, ny = spec.shape
    (bx0, by0), (bx1, by1) = box
    window = (max(math.floor((bx0 - x0) / spec.resolution), 0), min(math.ceil((bx1 - x0) / spec.resolution) + 1, nx),
              max(math.floor((by0 - y0) / spec.resolution), 0), min(math.ceil((by1 - y0) / spec.resolution) + 1, ny))
    reach = body.radius
    try:
        grid = build_grid(obstacles, spec, (0.0, 0.0), body=body, window=window, deadline=deadline)
    except TimeLimitReached:
        return None

    def joins(p: Pose2D, q: Pose2D) -> bool:
        return valid(*p.as_tuple()) and segment_valid(valid, p.as_tuple(), q.as_tuple(), reach)

    found = grid_path(grid, a, [b], joins=joins, deadline=deadline, max_expansions=LATTICE_EXPANSIONS)
    if found.path is None:
        log.debug("carrying lattice: no path in %s (%d expansions)", found.scope, found.expansions)
        return None
    poses = [Pose2D(*map(float, row)) for row in merge_runs(found.path)]
    path = taut(poses, valid, reach)
    if len(path) > 2:
        resampled = densify(np.array([p.as_tuple() for p in path]), step_m=TAUT_RESAMPLE_M, radius_m=0.0)
        path = taut([Pose2D(*map(float, row)) for row in resampled], valid, reach)
    if not all(segment_valid(valid, p.as_tuple(), q.as_tuple(), reach) for p, q in itertools.pairwise(path)):
        log.warning("carrying lattice: a lattice move failed the exact check; using OMPL")
        return None
    return path


def plan_carry_path(obstacles: Sequence[Footprint], bounds: Box2D, body: Body, a: Pose2D, b: Pose2D,
                    box: Box2D, valid: Validity, *, deadline: float | None = None,
                    sampling: bool = True) -> list[Pose2D] | None:
    """A carrying base path from ``a`` to ``b`` inside ``box``: the carrying lattice's, else
    (``sampling``) the shorter of OMPL's (`CARRY_PLANNERS`); None if neither finds one (or
    ``deadline`` passes). A caller whose ``valid`` is dear (a 3-D check of the swaying robot's
    posture at three poses, with walking patterns) passes ``sampling=False``: OMPL's thousands
    of checks would cost seconds a carry."""
    if seconds_left(deadline) <= 0.0:
        return None
    path = carry_lattice_path(obstacles, bounds, body, a, b, box, valid, deadline=deadline)
    if path is not None or not sampling:
        return path
    reach = body.radius
    best: list[Pose2D] | None = None
    for planner, checks in CARRY_PLANNERS:
        if seconds_left(deadline) <= 0.0:
            break
        plan = plan_se2(valid, a.as_tuple(), [b.as_tuple()], box,
                        time_limit_s=min(CARRY_TIME_S, seconds_left(deadline)), max_checks=checks,
                        validity_resolution_m=0.01, planner=planner)
        if plan.path is not None:
            candidate = taut([Pose2D(*map(float, row)) for row in plan.path], valid, reach)
            if best is None or path_length(candidate) < path_length(best):
                best = candidate
        if best is not None and path_length(best) <= CARRY_GOOD * a.distance_to(b) + 0.05:
            break
    return best

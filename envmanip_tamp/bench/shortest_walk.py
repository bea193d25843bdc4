"""The shortest walk from start to goal with every movable object removed.

This is the numerator of a run's *path efficiency* (shortest walk / walk taken): how much
farther the robot walked, approaches and carrying included, than it would have in the
room emptied of everything movable.

The walk is measured on the same optimistic configuration grid as the planner's complete
check (`envmanip_tamp.samplers.cspace_grid`, 2 cm cells and 64 heading bins by default):
the fixed geometry only, the footprint tested at each bin's centre heading, obstacles
not inflated. Turning on the spot costs nothing (the plan's walking distance counts the
base's travel on the floor, not its turning), so the graph's nodes are the runs of
consecutive free heading bins at each cell ("arcs"), joined where two neighbouring cells
share a free bin. Moves go to the 16 neighbours (the 8 adjacent cells and the 8 knight's
moves, whose two crossed cells must be free too), each costing the distance between cell
centres. So:

* every walk that keeps the grid's clearance (`ConfigurationGrid.clearance`, 3.2 cm at
  the defaults) away from the start and goal has a grid route at most about 2.7 % longer
  (the worst ratio of a 16-neighbour route to the straight segment it follows), plus a
  cell or so at each end: the value is an upper bound on that shortest walk within a few
  per cent, and
* it is never below the straight-line distance from the start to the goal region.

Cost: building the grid (about 0.2 s for a 10 m x 8 m floor) and a Dijkstra search over
the arcs (a few hundred thousand nodes: well under a second).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from envmanip_tamp.samplers.cspace_grid import ConfigurationGrid, GridSpec, build_grid
from envmanip_tamp.world.footprint import Footprint

SHORTEST_WALK_RESOLUTION = 0.02
"""Cell size (m) of the grid the shortest walk is measured on (the complete check's)."""
SHORTEST_WALK_HEADINGS = 64
"""Heading bins of that grid (the complete check's)."""
END_RADIUS = 0.10
"""Around the start and the goal region (m), a route may begin or end at any free cell,
paying the straight distance to it: the exact start pose need not be a free grid cell."""

_MOVES = ((1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2))
"""The undirected moves (di, dj): the 8 neighbours and the knight's moves."""


@dataclass(frozen=True, slots=True)
class ShortestWalk:
    """The shortest walk of a scene with its movable objects removed.

    Attributes:
        distance_m: its length (m), or None if the grid has no route at all.
        resolution_m: the grid's cell size (m).
        headings: the grid's heading bins.
        clearance_m: walks keeping this clearance (m) are all represented on the grid.
        time_s: wall-clock seconds the computation took.
    """

    distance_m: float | None
    resolution_m: float
    headings: int
    clearance_m: float
    time_s: float


def shortest_walk(
    scene,
    *,
    resolution: float = SHORTEST_WALK_RESOLUTION,
    headings: int = SHORTEST_WALK_HEADINGS,
    end_radius_m: float = END_RADIUS,
) -> ShortestWalk:
    """The shortest walk from ``scene``'s start to its goal region among its fixed geometry
    only (every movable object removed); see the module's docstring for what it bounds.

    Args:
        scene: a `envmanip_tamp.world.scene.Scene`.
        resolution: grid cell size (m).
        headings: heading bins of the grid.
        end_radius_m: how far (m) from the start, and beyond the goal's position tolerance,
            a route may begin or end.
    """
    started = time.perf_counter()
    obstacles = [Footprint.of_shape(f.shape, f.pose) for f in scene.fixed]
    lower, upper = scene.bounds
    spec = GridSpec(resolution, headings, tuple(lower), tuple(upper))
    grid = build_grid(obstacles, spec, tuple(scene.robot.footprint), mode="optimistic")
    goal = scene.goal
    distance = grid_walk_distance(
        grid,
        (scene.start.x, scene.start.y),
        (goal.x, goal.y),
        goal_tolerance_m=goal.position_tolerance,
        end_radius_m=end_radius_m,
    )
    return ShortestWalk(distance, resolution, headings, grid.clearance, time.perf_counter() - started)


def grid_walk_distance(
    grid: ConfigurationGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    *,
    goal_tolerance_m: float = 0.0,
    end_radius_m: float = END_RADIUS,
) -> float | None:
    """The length (m) of the shortest route on ``grid`` from ``start`` (x, y) to within
    ``goal_tolerance_m`` of ``goal`` (x, y), turning being free; None if there is none.

    A route begins at a free cell within ``end_radius_m`` of ``start`` (paying the straight
    distance to its centre) and ends at a free cell within ``end_radius_m`` plus the
    tolerance of ``goal`` (paying its distance beyond the tolerance).
    """
    free = grid.free
    arcs, count = _heading_arcs(free)
    if count == 0:
        return None
    rows, cols, weights = _arc_edges(free, arcs, count, grid.spec.resolution)
    xs, ys = grid.spec.cell_centres()
    source, sink = count, count + 1
    for node, (x, y), radius, slack in (
        (source, start, end_radius_m, 0.0),
        (sink, goal, end_radius_m + goal_tolerance_m, goal_tolerance_m),
    ):
        gap = np.hypot(xs[:, None] - x, ys[None, :] - y)
        near = (gap <= radius)[None, :, :] & free
        ends = arcs[near]
        cost = np.broadcast_to(gap, free.shape)[near]
        ends, first = np.unique(ends, return_index=True)  # one arc: one cell, one cost
        rows.append(np.full(ends.size, node, dtype=np.int64))
        cols.append(ends.astype(np.int64))
        weights.append(np.maximum(cost[first] - slack, 1e-9))  # explicit zeros would be no edge
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(count + 2, count + 2)
    ).tocsr()
    found = float(dijkstra(graph, directed=False, indices=source)[sink])
    return found if math.isfinite(found) else None


def _heading_arcs(free: np.ndarray) -> tuple[np.ndarray, int]:
    """Label each free cell ``(h, ix, iy)`` with its arc: the run of consecutive free heading
    bins at ``(ix, iy)`` it belongs to, headings wrapping around. Returns the labels (int32:
    -1 where blocked, else 0..count-1) and the number of arcs."""
    starts = free & ~np.roll(free, 1, axis=0)
    full = free.all(axis=0)
    starts[0] |= full  # a column free at every heading is one arc
    per_cell = starts.sum(axis=0, dtype=np.int32)
    local = np.cumsum(starts, axis=0, dtype=np.int32)
    # bins before a column's first start belong to the arc that wraps around: its last one
    local = np.where(local == 0, per_cell[None, :, :], local)
    offset = (np.cumsum(per_cell.ravel()) - per_cell.ravel()).astype(np.int32)
    labels = offset.reshape(per_cell.shape)[None, :, :] + local - 1
    labels[~free] = -1
    return labels, int(per_cell.sum())


def _arc_edges(
    free: np.ndarray, arcs: np.ndarray, count: int, resolution: float
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """Edges between arcs of neighbouring cells sharing a free heading bin, one per pair,
    weighted by the distance (m) between the cells' centres."""
    _, nx, ny = free.shape
    rows, cols, weights = [], [], []
    for di, dj in _MOVES:
        xa = slice(0, nx - di)
        ya = slice(max(0, -dj), ny - max(0, dj))
        both = _shifted(free, 0, 0, xa, ya) & _shifted(free, di, dj, xa, ya)
        if abs(di) + abs(dj) == 3:  # a knight's move: the two cells it crosses must be free too
            s = 1 if dj > 0 else -1
            for si, sj in ((1, 0), (1, s)) if di == 2 else ((0, s), (1, s)):
                both &= _shifted(free, si, sj, xa, ya)
        a, b = _shifted(arcs, 0, 0, xa, ya), _shifted(arcs, di, dj, xa, ya)
        # one entry where a pair of arcs begins to share bins (and at bin 0): the rest repeat it
        repeat = np.roll(both, 1, axis=0) & (np.roll(a, 1, axis=0) == a) & (np.roll(b, 1, axis=0) == b)
        repeat[0] = False
        new = both & ~repeat
        keys = np.unique(a[new].astype(np.int64) * count + b[new])
        rows.append(keys // count)
        cols.append(keys % count)
        weights.append(np.full(keys.size, resolution * math.hypot(di, dj)))
    return rows, cols, weights


def _shifted(cells: np.ndarray, si: int, sj: int, xa: slice, ya: slice) -> np.ndarray:
    """``cells[:, ix + si, iy + sj]`` for the cells ``(ix, iy)`` of the slices ``xa, ya``."""
    return cells[:, xa.start + si : xa.stop + si, ya.start + sj : ya.stop + sj]

"""The complete check of the walking space: can any walk join a start to a goal at all?

`path_exists_proof` builds the optimistic configuration grid (`envmanip_tamp.samplers.
cspace_grid`) on windows of the floor around the ends, then on the whole floor if no window
decides, and states a proof (`PathProof`) when start and goal lie in different free components:
"unsolvable" is then a proof, not a timeout. A coarse conservative grid (the *witness*) that
joins them shows first, cheaply, that the check cannot rule a path out.
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.samplers.cspace_grid import ConfigurationGrid, build_grid, window_around
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.walking_cache import WalkingCache
from envmanip_tamp.samplers.walking_world import WalkingWorld
from envmanip_tamp.samplers.walks import Goal, GoalRegion
from envmanip_tamp.world.shapes import Pose2D

PROOF_RESOLUTION = 0.02
"""Cell size (m) of the complete check's grid."""
PROOF_HEADINGS = 64
"""Heading bins of the complete check's grid."""
PROOF_END_RADIUS = 0.10
"""Around the start and the goal region (m), the complete check asks for no clearance."""
PROOF_WINDOWS = (4.0, 10.0)
"""Half sides (m) of the square floor windows around the start, then the goal, on which the
complete check is tried before the whole floor (see `path_exists_proof`)."""
PROOF_WINDOW_SHARE = 0.5
"""A window covering more than this share of the floor's cells is skipped for the whole floor."""
WITNESS_RESOLUTION = 0.04
"""Cell size (m) of the coarse conservative grid whose start-goal connection shows, before
the whole floor is labelled, that the complete check cannot rule a path out."""
WITNESS_HEADINGS = 32
"""Heading bins of that grid."""




@dataclass(frozen=True, slots=True)
class PathProof:
    """The verdict of the complete check.

    ``no_path`` True is a proof: no walking path from the start to the goal region keeps a
    clearance of at least ``clearance_m`` (m) from every obstacle and the bounds at the poses
    farther than ``end_radius_m`` (m) from the start and the goal region (near its ends a
    path may come as close as it likes). It follows from the optimistic configuration grid
    (``resolution_m`` cells, ``headings`` bins): the cells within ``end_radius_m`` of the
    start and those of the goal region fall in different free components. ``no_path`` False
    says only that the grid does not rule a path out. ``detail`` says which in words.
    """

    no_path: bool
    clearance_m: float
    resolution_m: float
    headings: int
    end_radius_m: float
    detail: str
    time_s: float = 0.0


def _as_region(goal: Goal) -> GoalRegion:
    if isinstance(goal, GoalRegion):
        return goal
    return GoalRegion(goal.x, goal.y, 0.0, goal.yaw, 0.0)


def _proof_spec(world: WalkingWorld, resolution: float, headings: int) -> GridSpec:
    lower, upper = world.bounds
    return GridSpec(resolution, headings, tuple(lower), tuple(upper))


def path_exists_proof(
    world: WalkingWorld,
    start: Pose2D,
    goal: Goal,
    *,
    ignore: Collection[str] = (),
    resolution: float = PROOF_RESOLUTION,
    headings: int = PROOF_HEADINGS,
    end_radius_m: float = PROOF_END_RADIUS,
    cache: WalkingCache | None = None,
    deadline: float | None = None,
) -> PathProof:
    """The complete check at a stated resolution: can a walking path from ``start`` to
    ``goal`` exist with ``ignore`` absent? See `PathProof` for what a proof states.

    The optimistic grid is built and labelled on windows of the floor first (`PROOF_WINDOWS`
    around the start, then around the goal; `build_grid` with ``window``: the same free cells
    as the whole floor's grid there), and on the whole floor only if no window decides. A
    window decides exactly what the whole floor would: start and goal connected inside it
    are connected; free components near one end that touch none of the window's open edges
    (`ConfigurationGrid.border_labels`) are whole components, which reach the other end
    only if they do so inside the window. A start shut in a room costs a grid of about the
    room, whatever the floor.

    Cost: at most building the optimistic grid of the floor and labelling its components,
    about 0.4 s for a 10 m x 8 m floor at the default 2 cm and 64 bins (cached in ``cache`` by
    obstacle geometry and window); cheap when the grid is cached.

    Raises:
        TimeLimitReached: ``deadline`` (a ``time.perf_counter()`` value) passed while a
            grid was built, or before its components were labelled.
    """
    t0 = time.perf_counter()
    region = _as_region(goal)
    spec = _proof_spec(world, resolution, headings)
    obstacles = world.obstacle_footprints(ignore=frozenset(ignore))
    footprint = tuple(world.footprint)
    close = _too_close(spec, footprint, start, region, end_radius_m, t0)
    if close is not None:
        return close
    nx, ny = spec.shape
    windows: list[tuple[int, int, int, int]] = []
    for half_side in PROOF_WINDOWS:
        for x, y in ((start.x, start.y), (region.x, region.y)):
            w = window_around(spec, x, y, half_side)
            if (w[1] - w[0]) * (w[3] - w[2]) <= PROOF_WINDOW_SHARE * nx * ny and w not in windows:
                windows.append(w)
    for window in windows:
        grid = (cache.grid(obstacles, spec, footprint, "optimistic", deadline=deadline, window=window)
                if cache is not None
                else build_grid(obstacles, spec, footprint, mode="optimistic", deadline=deadline, window=window))
        grid.label(deadline)
        verdict = _verdict(grid, start, region, end_radius_m, t0, spec)
        if verdict is not None:
            return verdict
    near_ends = [window_around(spec, x, y, PROOF_WINDOWS[0]) if PROOF_WINDOWS else None
                 for x, y in ((start.x, start.y), (region.x, region.y))]
    ends = [(cache.cached_grid(obstacles, spec, footprint, "optimistic", window=w)
             if cache is not None and w in windows else None) for w in near_ends]
    witness = _witness(obstacles, spec, footprint, start, region, end_radius_m, cache, deadline, ends)
    if witness is not None:
        return PathProof(False, _clearance_of(spec, footprint), spec.resolution, spec.headings, end_radius_m,
                         f"a conservative grid at {witness.resolution:g} m x {witness.headings} headings joins "
                         f"start and goal keeping {_clearance_of(spec, footprint):.3f} m, so the optimistic grid "
                         f"(at {spec.resolution:g} m x {spec.headings} headings) connects them too",
                         time.perf_counter() - t0)
    grid = (cache.grid(obstacles, spec, footprint, "optimistic", deadline=deadline) if cache is not None
            else build_grid(obstacles, spec, footprint, mode="optimistic", deadline=deadline))
    grid.label(deadline)
    return _verdict(grid, start, region, end_radius_m, t0, spec)


def _witness(obstacles, spec: GridSpec, footprint: tuple[float, float], start: Pose2D, region: GoalRegion,
             end_radius_m: float, cache: WalkingCache | None, deadline: float | None,
             ends: Sequence[ConfigurationGrid | None] = (None, None)) -> GridSpec | None:
    """The spec of a coarse conservative grid that joins start and goal, or None.

    A conservative grid built to keep the optimistic grid's clearance (`_clearance_of`) gives,
    between cell centres, real walks that keep that clearance; the optimistic grid is complete
    for such walks, so the fine free cells along one are connected. A walk from a coarse cell
    centre within ``end_radius_m`` of the start to one within the goal radius then joins a
    seed cell of the complete check to a target cell: the check would find them connected.
    Costs a grid of `WITNESS_RESOLUTION` cells (a ninth or less of the fine grid's work).

    ``ends``: labelled optimistic grids of windows around the start and the goal (or None),
    which let the walk begin and end farther from them: a coarse cell centre whose fine cell
    lies, in such a window, in a component of the seed (target) cells, is joined to them
    inside the window (a stance close to an object has no coarse free cell near it)."""
    coarse = GridSpec(WITNESS_RESOLUTION, WITNESS_HEADINGS, spec.lower, spec.upper)
    keep = _clearance_of(spec, footprint) + 1e-6
    grid = (cache.grid(obstacles, coarse, footprint, "conservative", deadline=deadline, clearance=keep)
            if cache is not None
            else build_grid(obstacles, coarse, footprint, mode="conservative", deadline=deadline, clearance=keep))
    grid.label(deadline)
    xs, ys = coarse.cell_centres()

    def centres_within(x: float, y: float, radius: float) -> np.ndarray:
        return (xs[:, None] - x) ** 2 + (ys[None, :] - y) ** 2 <= radius ** 2

    def joined(x: float, y: float, radius: float, fine: ConfigurationGrid | None) -> set[int]:
        found = grid.labels_in(centres_within(x, y, radius))
        if fine is None or fine.spec.headings % coarse.headings:
            return found
        components = fine.labels_in(fine.cells_near(x, y, radius))
        if not components:
            return found
        # the coarse cells inside the window, and the fine cell holding each one's centre pose
        # (the same floor point; the coarse bin's centre heading is a fine bin's)
        wx, wy = fine.spec.shape
        (fx0, fy0), res = fine.spec.lower, fine.spec.resolution
        i0 = max(int((fx0 - coarse.lower[0]) / coarse.resolution), 0)
        i1 = min(int((fx0 + wx * res - coarse.lower[0]) / coarse.resolution) + 1, len(xs))
        j0 = max(int((fy0 - coarse.lower[1]) / coarse.resolution), 0)
        j1 = min(int((fy0 + wy * res - coarse.lower[1]) / coarse.resolution) + 1, len(ys))
        h, ix, iy = np.nonzero(grid.free[:, i0:i1, j0:j1])
        ix, iy = ix + i0, iy + j0
        fx = np.floor((xs[ix] - fx0) / res).astype(np.int64)
        fy = np.floor((ys[iy] - fy0) / res).astype(np.int64)
        inside = (fx >= 0) & (fx < wx) & (fy >= 0) & (fy < wy)
        h, ix, iy, fx, fy = h[inside], ix[inside], iy[inside], fx[inside], fy[inside]
        hit = np.isin(fine.labels_at(h * (fine.spec.headings // coarse.headings), fx, fy), list(components))
        return found | {int(v) for v in np.unique(grid.labels_at(h[hit], ix[hit], iy[hit])) if v}

    seeds = joined(start.x, start.y, end_radius_m, ends[0])
    if not seeds:
        return None
    targets = joined(region.x, region.y, end_radius_m + region.position_tolerance, ends[1])
    return coarse if seeds & targets else None


def _clearance_of(spec: GridSpec, footprint: tuple[float, float]) -> float:
    """The clearance (m) for which the optimistic grid of ``spec`` is complete (as `build_grid`)."""
    return spec.resolution * math.sqrt(2.0) / 2.0 + math.hypot(*footprint) / 2.0 * spec.heading_step / 2.0


def _too_close(spec: GridSpec, footprint: tuple[float, float], start: Pose2D, region: GoalRegion,
               end_radius_m: float, t0: float) -> PathProof | None:
    """The check's refusal when start and goal are too close for it to say anything."""
    goal_radius = end_radius_m + region.position_tolerance
    gap = math.hypot(region.x - start.x, region.y - start.y)
    if gap > end_radius_m + goal_radius:
        return None
    return PathProof(False, _clearance_of(spec, footprint), spec.resolution, spec.headings, end_radius_m,
                     f"start and goal are {gap:.3f} m apart, too close for the complete check "
                     f"(it needs more than {end_radius_m + goal_radius:.3f} m)", time.perf_counter() - t0)


def _covers(grid: ConfigurationGrid, floor: GridSpec, x: float, y: float, radius: float) -> bool:
    """True if every cell of ``floor`` whose closure comes within ``radius`` of ``(x, y)`` is
    one of the (window) grid's cells."""
    if not any(grid.open_sides):
        return True
    i0, i1, j0, j1 = window_around(floor, x, y, radius)
    lx = round((grid.spec.lower[0] - floor.lower[0]) / floor.resolution)
    ly = round((grid.spec.lower[1] - floor.lower[1]) / floor.resolution)
    wx, wy = grid.spec.shape
    return lx <= i0 and i1 <= lx + wx and ly <= j0 and j1 <= ly + wy


def _verdict(grid: ConfigurationGrid, start: Pose2D, region: GoalRegion, end_radius_m: float,
             t0: float, floor: GridSpec | None = None) -> PathProof | None:
    """The proof the (window) ``grid`` of the ``floor``'s grid gives, or None if it is a
    window that cannot decide (see `path_exists_proof`). A whole-floor grid always decides."""
    spec = grid.spec
    floor = floor or spec

    def proof(no_path: bool, detail: str) -> PathProof:
        return PathProof(no_path, grid.clearance, spec.resolution, spec.headings, end_radius_m, detail,
                         time.perf_counter() - t0)

    goal_radius = end_radius_m + region.position_tolerance
    gap = math.hypot(region.x - start.x, region.y - start.y)
    if gap <= end_radius_m + goal_radius:
        return proof(False, f"start and goal are {gap:.3f} m apart, too close for the complete check "
                            f"(it needs more than {end_radius_m + goal_radius:.3f} m)")
    seeds = grid.labels_in(grid.cells_near(start.x, start.y, end_radius_m))
    targets = grid.labels_in(grid.cells_near(region.x, region.y, goal_radius))
    windowed = any(grid.open_sides)
    where = (f"at {spec.resolution:g} m x {spec.headings} headings, ignoring {end_radius_m:g} m "
             f"around the start and the goal")
    if windowed:
        wx, wy = spec.shape
        where += f"; decided on a {wx * spec.resolution:g} m x {wy * spec.resolution:g} m window"
    if seeds & targets:
        return proof(False, f"the optimistic grid connects start and goal ({where})")
    if windowed:
        border = grid.border_labels()
        start_shut = _covers(grid, floor, start.x, start.y, end_radius_m) and not (seeds & border)
        goal_shut = _covers(grid, floor, region.x, region.y, goal_radius) and not (targets & border)
        if not (start_shut or goal_shut):
            return None
        what = ("no free cell near the start" if start_shut and not seeds else
                "no free cell near the goal" if goal_shut and not targets else
                "start and goal lie in different free components")
    else:
        what = ("no free cell near the start" if not seeds else
                "no free cell near the goal" if not targets else
                "start and goal lie in different free components")
    return proof(True, f"no walking path with clearance >= {grid.clearance:.3f} m exists: {what} of the "
                       f"optimistic grid ({where})")


def _cached_proof(world: WalkingWorld, start: Pose2D, region: GoalRegion, ignore: frozenset[str],
                  cache: WalkingCache | None) -> PathProof | None:
    """The complete check if a grid (of the floor or a window) already in ``cache`` decides
    it, else None."""
    if cache is None:
        return None
    spec = _proof_spec(world, PROOF_RESOLUTION, PROOF_HEADINGS)
    obstacles = world.obstacle_footprints(ignore=ignore)
    t0 = time.perf_counter()
    for grid in cache.cached_grids(obstacles, spec, tuple(world.footprint), "optimistic"):
        if not grid.labelled:
            continue
        verdict = _verdict(grid, start, region, PROOF_END_RADIUS, t0, spec)
        if verdict is not None:
            return verdict
    return None



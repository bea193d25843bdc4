"""Walking paths of the robot in its (x, y, theta) space (paper VI-B) and the proof of none.

The robot is its walking footprint, a ``length`` (along the heading) x ``width`` rectangle
centred on its floor pose; it walks holonomically: forwards, sideways (so it passes gaps
narrower than its width) and turning on the spot. `sample_walking_path`:

1. checks the start and the goal poses, then the straight walk to the goal;
2. plans with OMPL (`envmanip_tamp.backends.ompl_planning`, RRT-Connect by default) and
   shortcuts the path: first on the clearance field alone (no collision queries; paths that
   keep a few cm of clearance), then with collision queries near obstacles, restarting the
   planner on a fresh tree with a doubled check budget after each failed run;
3. certifies the result (`WalkingValidity.motion_certified`: from each checked pose the
   next is as far as that pose's clearance allows, so no footprint point can touch an
   obstacle in between); a path that fails is never returned; a certified path is pulled
   taut (`pulled_taut`: waypoints a certified straight move can skip are left out);
4. on failure, runs the complete check (`path_exists_proof`, the optimistic configuration
   grid of `envmanip_tamp.samplers.cspace_grid`) to tell a proof that no path exists
   (``PROVEN_NO_PATH``) from a planner that ran out of budget (``NO_PATH``).

The world is a small `WalkingWorld` protocol: `FclWalkingWorld` adapts the FCL backend,
`FootprintWalkingWorld` is an exact pure-Python world for tests. Validity checks go through
`WalkingValidity`, which decides most of them from a cached clearance field and asks the
world only about poses close to obstacles.

Determinism: goal poses in a region are drawn from the caller's ``rng``; OMPL draws from its
process-wide seed (`envmanip_tamp.backends.ompl_planning.seed_ompl`; OMPL 2 cannot be
re-seeded per call), so the same seed and the same sequence of calls give the same paths.
Planner runs stop after a number of validity checks, not after a time, so they are
reproducible; only the wall-clock limit (``budget.time_s``, a safety net) can make a run
differ from another, when it cuts planning short.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.backends.ompl_planning import SE2_PLANNERS, plan_se2
from envmanip_tamp.samplers.base import Budget, Failure, Outcome, TimeLimitReached
from envmanip_tamp.samplers.cspace_grid import ConfigurationGrid, GridSpec, build_grid, window_around
from envmanip_tamp.samplers.walking_lattice import (
    EXACT_EXPANSIONS,
    LATTICE_HEADINGS,
    LATTICE_RESOLUTION,
    lattice_walk,
    merge_runs,
)
from envmanip_tamp.samplers.walking_lattice_grid import IncrementalGrid
from envmanip_tamp.samplers.walking_world import (
    CHECK_STEP,
    FclWalkingWorld,
    FootprintWalkingWorld,
    WalkingCache,
    WalkingValidity,
    WalkingWorld,
    disk_reachability,
)
from envmanip_tamp.world.shapes import Pose2D, wrap_angle

__all__ = [
    "CHECK_STEP", "FclWalkingWorld", "FootprintWalkingWorld", "GoalRegion", "PathProof", "WalkingCache",
    "WalkingPath", "WalkingValidity", "WalkingWorld", "check_path", "densify", "path_exists_proof",
    "pulled_taut", "sample_walking_path",
]

log = logging.getLogger(__name__)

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
FIRST_ATTEMPT_CHECKS = 2000
"""Validity checks (pose or motion checks) of the first planner run with collision queries;
each further run, on a fresh tree, gets twice as many as the one before (restarts cut the
heavy tail of RRT-Connect's run time)."""
STRICT_CHECKS = 4000
"""Validity checks of each planner run on the clearance field alone (cheap ones)."""
STRICT_ATTEMPTS = 2
"""Planner runs on the clearance field alone (`WalkingValidity.strict`) before those that
ask the world about poses close to obstacles."""
PROVE_AFTER_ATTEMPTS = 2
"""Failed planner runs with collision checks after which the complete check is consulted."""
PLANNER_RANGE = 1.0
"""The planner's extension step (m, SE(2) distance)."""
WALKING_BUDGET = Budget(attempts=8, time_s=1.0)
"""Default budget of `sample_walking_path`."""
GOAL_CANDIDATES = 12
"""Goal poses sampled in a goal region and handed to the planner."""


# --- goals and paths ----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GoalRegion:
    """Where a walk may end: within ``position_tolerance`` (m) of ``(x, y)`` and, unless
    ``yaw`` is None (any heading), within ``heading_tolerance`` (rad) of ``yaw``."""

    x: float
    y: float
    position_tolerance: float = 0.05
    yaw: float | None = None
    heading_tolerance: float = 0.10

    @classmethod
    def around(cls, pose: Pose2D, position_tolerance: float = 0.05,
               heading_tolerance: float | None = 0.10) -> "GoalRegion":
        """Around a pose; ``heading_tolerance=None`` leaves the heading free."""
        if heading_tolerance is None:
            return cls(pose.x, pose.y, position_tolerance, None)
        return cls(pose.x, pose.y, position_tolerance, pose.yaw, heading_tolerance)

    @classmethod
    def of_goal(cls, goal) -> "GoalRegion":
        """The region of a scene's `envmanip_tamp.world.scene.Goal`."""
        return cls(goal.x, goal.y, goal.position_tolerance, goal.yaw, goal.heading_tolerance)

    def contains(self, pose: Pose2D, slack: float = 1e-9) -> bool:
        if math.hypot(pose.x - self.x, pose.y - self.y) > self.position_tolerance + slack:
            return False
        return self.yaw is None or abs(wrap_angle(pose.yaw - self.yaw)) <= self.heading_tolerance + slack

    def candidates(self, rng: np.random.Generator, count: int, prefer_yaw: float = 0.0) -> list[Pose2D]:
        """``count`` poses in the region: its centre first (at ``yaw``, or at ``prefer_yaw``
        and turned by quarter turns when the heading is free), then uniform samples."""
        if self.yaw is not None:
            poses = [Pose2D(self.x, self.y, wrap_angle(self.yaw))]
        else:
            poses = [Pose2D(self.x, self.y, wrap_angle(prefer_yaw + k * math.pi / 2)) for k in range(4)]
        while len(poses) < count:
            r = self.position_tolerance * math.sqrt(rng.random())
            a = 2.0 * math.pi * rng.random()
            if self.yaw is None:
                yaw = 2.0 * math.pi * rng.random()
            else:
                yaw = self.yaw + self.heading_tolerance * (2.0 * rng.random() - 1.0)
            poses.append(Pose2D(self.x + r * math.cos(a), self.y + r * math.sin(a), wrap_angle(yaw)))
        return poses[:count]


Goal = Pose2D | GoalRegion


@dataclass(frozen=True, slots=True)
class WalkingPath:
    """A walking path: ``waypoints`` ``(x, y, yaw)`` (m, m, rad) joined by straight moves
    (the heading turning the short way), ``length_m`` its arc length on the floor (m) and
    ``turning_rad`` the total turning (rad)."""

    waypoints: tuple[tuple[float, float, float], ...]
    length_m: float
    turning_rad: float = 0.0

    @classmethod
    def from_array(cls, array: np.ndarray) -> "WalkingPath":
        a = np.asarray(array, dtype=float).reshape(-1, 3)
        steps = np.diff(a, axis=0)
        length = float(np.hypot(steps[:, 0], steps[:, 1]).sum()) if len(a) > 1 else 0.0
        turning = float(np.abs(_wrap(steps[:, 2])).sum()) if len(a) > 1 else 0.0
        waypoints = tuple((float(x), float(y), wrap_angle(float(t))) for x, y, t in a)
        return cls(waypoints, length, turning)

    def as_array(self) -> np.ndarray:
        return np.array(self.waypoints, dtype=float).reshape(-1, 3)

    @property
    def start(self) -> Pose2D:
        return Pose2D(*self.waypoints[0])

    @property
    def end(self) -> Pose2D:
        return Pose2D(*self.waypoints[-1])

    def weighted_length(self, heading_weight_m: float) -> float:
        """Length (m) counting each radian of turning as ``heading_weight_m`` metres."""
        return self.length_m + heading_weight_m * self.turning_rad


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def densify(path: WalkingPath | np.ndarray, step_m: float = CHECK_STEP, radius_m: float = 0.36) -> np.ndarray:
    """The (N, 3) poses of ``path`` so close that no point within ``radius_m`` (m) of the
    robot's centre moves more than ``step_m`` (m) from one to the next: each straight move
    is split in ``ceil((|dxy| + radius_m |dyaw|) / step_m)`` equal steps, the heading turning
    the short way. The waypoints are among the poses; yaw is wrapped into [-pi, pi)."""
    a = path.as_array() if isinstance(path, WalkingPath) else np.asarray(path, dtype=float).reshape(-1, 3)
    if len(a) < 2:
        return a.copy()
    pieces = [a[:1]]
    for p, q in zip(a[:-1], a[1:]):
        dyaw = float(_wrap(np.array(q[2] - p[2])))
        d = math.hypot(q[0] - p[0], q[1] - p[1]) + radius_m * abs(dyaw)
        n = max(1, math.ceil(d / step_m - 1e-9))
        t = np.arange(1, n + 1)[:, None] / n
        seg = p + t * np.array([q[0] - p[0], q[1] - p[1], dyaw])
        pieces.append(seg)
    out = np.concatenate(pieces)
    out[:, 2] = _wrap(out[:, 2])
    return out


def check_path(path: WalkingPath | np.ndarray, is_valid: Callable[[float, float, float], bool],
               step_m: float = CHECK_STEP, radius_m: float = 0.36) -> int | None:
    """Dense validation: the index into ``densify(path, step_m, radius_m)`` of the first pose
    where ``is_valid(x, y, yaw)`` is False, or None if every pose is valid."""
    for i, (x, y, yaw) in enumerate(densify(path, step_m, radius_m)):
        if not is_valid(float(x), float(y), float(yaw)):
            return i
    return None


# --- the complete check -------------------------------------------------------------------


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


# --- the sampler --------------------------------------------------------------------------

LATTICE = "lattice"
"""The walking planner on the configuration lattice (`envmanip_tamp.samplers.walking_lattice`)."""


def walk_planners() -> tuple[str, ...]:
    """The walking planners `sample_walking_path` knows: the lattice, then OMPL's SE(2) planners."""
    return (LATTICE, *sorted(SE2_PLANNERS))


@dataclass(frozen=True, slots=True)
class _LatticeFound:
    path: np.ndarray | None
    how: str
    stopped: bool = False


def _lattice_walk(world: WalkingWorld, start: Pose2D, goals: Sequence[Pose2D], validity: WalkingValidity,
                  cache: WalkingCache | None, budget: Budget, ignore: frozenset[str], exact: bool,
                  deadline: float) -> _LatticeFound:
    """The shortest lattice path (``exact``: narrow passages checked exactly), merged and pulled
    taut, certified; or why there is none. ``deadline``: the sampler call's (its budget's
    ``time_s`` from the call's start, or the hard deadline)."""
    spec = GridSpec(LATTICE_RESOLUTION, LATTICE_HEADINGS, *map(tuple, world.bounds))
    lattice = (cache.lattice(world, spec, deadline=budget.stop_at) if cache is not None else
               IncrementalGrid(spec, world.footprint, world.fixed_footprints(), world.movable_footprints(),
                               deadline=budget.stop_at))
    present = world.movable_footprints(ignore=ignore)

    def certified(a: Pose2D, b: Pose2D) -> bool:
        return validity.motion_certified(a.as_tuple(), b.as_tuple())

    def sampled(a: Pose2D, b: Pose2D) -> bool:
        return validity.motion_valid(a.as_tuple(), b.as_tuple())

    # the exact search checks its moves by samples first (mostly decided by the clearance field,
    # cheap); only if the path it finds fails certification is it searched again certifying each
    # move (a sampled move may graze an obstacle between its samples)
    tiers = (sampled, certified) if exact else (certified,)
    what = "no search"
    for joins in tiers:
        found = lattice_walk(lattice, present, start, goals, joins=joins, deadline=deadline,
                             field=validity.filter.field if exact else None,
                             radius=min(world.footprint) / 2.0 - world.tolerance,
                             max_expansions=EXACT_EXPANSIONS if exact else None)
        what = f"{found.expansions} expansions on {found.scope}"
        if found.path is None:
            return _LatticeFound(None, f"no lattice path ({what})", found.stopped)
        merged = merge_runs(found.path)
        for path, how in ((smoothed(validity, merged), "smoothed"), (merged, "as searched")):
            if validity.path_certified(path):
                return _LatticeFound(path, f"shortest lattice path, {how} ({what})")
    return _LatticeFound(None, f"the lattice path failed certification ({what})")


PULL_TRIES = 8
"""Farther waypoints tried per waypoint when a certified path is pulled taut."""


SMOOTHING_STEPS = (0.25, 0.10)
"""Spacing (m) of the points a pulled-taut path is resampled at before each further pull."""


def smoothed(validity: WalkingValidity, path: np.ndarray) -> np.ndarray:
    """A certified ``path`` pulled taut (`pulled_taut`), then resampled every
    `SMOOTHING_STEPS` metres and pulled taut again, so that corners are cut between waypoints
    too (a lattice path's corners lie on cell centres). Certified, never longer, deterministic."""
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    out = pulled_taut(validity, path)
    for step in SMOOTHING_STEPS:
        out = pulled_taut(validity, densify(out, step_m=step, radius_m=0.0))
    out = out.copy()
    out[0], out[-1] = path[0], path[-1]  # the ends exactly (resampling rounds them in the last bit)
    return out


def pulled_taut(validity: WalkingValidity, path: np.ndarray) -> np.ndarray:
    """A certified (N, 3) ``path`` with the waypoints it can skip left out: from each kept
    waypoint, the farthest of up to `PULL_TRIES` later ones (evenly spread, the last
    first) that a certified straight motion reaches is kept next. The result is certified
    (every move is a certified motion) and never longer; it has no random choice."""
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    if len(path) <= 2:
        return path
    kept = [0]
    i = 0
    last = len(path) - 1
    while i < last:
        farther = np.unique(np.linspace(i + 2, last, PULL_TRIES).round().astype(int))[::-1] if i + 2 <= last else ()
        # the sampled check first (mostly decided by the clearance field): a blocked candidate
        # fails it at once, while certifying it would creep along the obstacle first
        nxt = next((int(j) for j in farther
                    if validity.motion_valid(path[i], path[j]) and validity.motion_certified(path[i], path[j])), i + 1)
        kept.append(nxt)
        i = nxt
    return path[kept]


def sample_walking_path(
    world: WalkingWorld,
    start: Pose2D,
    goal: Goal,
    *,
    rng: np.random.Generator,
    budget: Budget = WALKING_BUDGET,
    ignore: Collection[str] = (),
    planner: str = LATTICE,
    cache: WalkingCache | None = None,
    prove: bool = True,
    step_m: float = CHECK_STEP,
) -> Outcome[WalkingPath]:
    """A collision-free walking path from ``start`` to ``goal`` (a pose, or a `GoalRegion`)
    with the objects ``ignore`` absent.

    Args:
        world: the `WalkingWorld`.
        rng: draws the goal poses tried in a goal region.
        budget: ``attempts`` planner runs at most (see `FIRST_ATTEMPT_CHECKS`); ``time_s``
            wall-clock seconds for planning (the complete check, when it runs, comes on top).
        planner: `LATTICE` (the shortest path on the configuration lattice; where the lattice
            has none and the complete check does not rule a walk out, RRT-Connect looks for
            it), or a name in `envmanip_tamp.backends.ompl_planning.SE2_PLANNERS`.
        cache: clearance fields and grids shared between calls (see `WalkingCache`).
        prove: run the complete check when planning fails.
        step_m: the planner's motion check step (m, SE(2) distance); the returned path is
            certified collision-free between its checked poses, not only at them.

    Returns:
        The path (its waypoints start at ``start`` and end in the goal region), or a failure:
        ``COLLISION`` (the start collides), ``PROVEN_NO_PATH`` (with the proof's statement in
        the detail), ``NO_PATH`` (the budget ran out; the grid did not rule a path out),
        ``BUDGET`` (the budget's hard deadline, `Budget.stop_at`, passed first).
    """
    if budget.expired():
        return Outcome.fail(Failure.BUDGET, "time limit reached before planning a walk")
    try:
        return _sample_walking_path(world, start, goal, rng=rng, budget=budget, ignore=ignore, planner=planner,
                                    cache=cache, prove=prove, step_m=step_m)
    except TimeLimitReached as stop:
        return Outcome.fail(Failure.BUDGET, str(stop))


def _sample_walking_path(world: WalkingWorld, start: Pose2D, goal: Goal, *, rng: np.random.Generator,
                         budget: Budget, ignore: Collection[str], planner: str, cache: WalkingCache | None,
                         prove: bool, step_m: float) -> Outcome[WalkingPath]:
    t0 = time.perf_counter()
    deadline = budget.deadline()
    ignore = frozenset(ignore)
    region = _as_region(goal)
    validity = WalkingValidity(world, ignore, cache=cache)
    radius = validity.radius

    def prove_now() -> PathProof:
        return path_exists_proof(world, start, region, ignore=ignore, cache=cache, deadline=budget.stop_at)

    def failed(failure: Failure, detail: str) -> Outcome[WalkingPath]:
        return Outcome.fail(failure, f"{detail} [{validity.checks} checks, {time.perf_counter() - t0:.3f} s]")

    def done(path: np.ndarray, how: str) -> Outcome[WalkingPath]:
        return Outcome(WalkingPath.from_array(path),
                       detail=f"{how} [{validity.checks} checks, {time.perf_counter() - t0:.3f} s]")

    if not validity(start.x, start.y, start.yaw):
        return failed(Failure.COLLISION, "the robot collides at the start pose")
    if isinstance(goal, Pose2D) or (region.position_tolerance == 0.0 and region.yaw is not None):
        candidates = [Pose2D(region.x, region.y, wrap_angle(region.yaw if region.yaw is not None else 0.0))]
    else:
        candidates = region.candidates(rng, GOAL_CANDIDATES, prefer_yaw=start.yaw)
    goals = [g for g in candidates if validity(g.x, g.y, g.yaw)]
    cached = _cached_proof(world, start, region, ignore, cache) if prove else None
    if cached is not None and cached.no_path:
        return failed(Failure.PROVEN_NO_PATH, cached.detail)
    if not goals:
        proof = cached or (prove_now() if prove else None)
        if proof is not None and proof.no_path:
            return failed(Failure.PROVEN_NO_PATH, proof.detail)
        return failed(Failure.NO_PATH, f"none of {len(candidates)} goal poses tried is collision-free")

    s = np.array(start.as_tuple())
    for g in goals[:1]:
        straight = np.array([s, g.as_tuple()])
        if validity.path_valid(straight, step_m) and validity.path_certified(straight):
            return done(straight, "straight walk")

    proof = cached
    if planner == LATTICE:
        # the conservative lattice; if it holds no path on the whole floor (and the inscribed disc
        # can pass), the lattice with the passages the conservative grid closes checked exactly;
        # then the complete check, which may prove that no walk exists; then RRT-Connect
        for exact in (False, True):
            found = _lattice_walk(world, start, goals, validity, cache, budget, ignore, exact, deadline)
            if found.path is not None:
                return done(found.path, found.how)
            log.debug("walk %s -> %s: %s", start, goals[0], found.how)
            if budget.expired():
                return failed(Failure.BUDGET, f"time limit reached while searching the walking lattice ({found.how})")
            if found.stopped and time.perf_counter() >= deadline:
                return failed(Failure.NO_PATH, f"the walking lattice ran out of its budget ({found.how})")
            if prove and not exact and not any(map(disk_reachability(world, start, ignore=ignore, cache=cache),
                                                   goals)):
                return failed(Failure.PROVEN_NO_PATH,
                              f"no walking path exists: the disc inscribed in the robot's footprint "
                              f"(radius {min(world.footprint) / 2.0:g} m) cannot get from the start to the goal")
            if prove and exact and proof is None:
                # the complete check only once the exact lattice found nothing either: the usual
                # reason the conservative grid has no path is a stance it shuts in, which the
                # exact lattice walks out of at less than the check's cost
                proof = prove_now()
                if proof.no_path:
                    return failed(Failure.PROVEN_NO_PATH, proof.detail)
        planner = "rrtconnect"
    resolution = step_m
    goal_list = [g.as_tuple() for g in goals]
    validity.exempt = ((start.x, start.y), *((g.x, g.y) for g in goals))
    for attempt in range(max(1, budget.attempts)):
        remaining = deadline - time.perf_counter()
        if remaining <= 0.0 and attempt > 0:
            break
        # the first runs plan on the clearance field alone (strict), later ones ask the world
        validity.strict = attempt < STRICT_ATTEMPTS
        cap = (STRICT_CHECKS if validity.strict
               else FIRST_ATTEMPT_CHECKS * 2 ** (attempt - STRICT_ATTEMPTS))
        plan = plan_se2(validity, start.as_tuple(), goal_list, world.bounds, planner=planner,
                        time_limit_s=max(remaining, 0.0), max_checks=cap,
                        validity_resolution_m=resolution, heading_weight_m=radius, range_m=PLANNER_RANGE,
                        motion_valid=lambda a, b: validity.motion_valid(a, b, resolution))
        validity.strict = False
        if plan.exact:
            for path, how in ((plan.path, "planned, shortcut"), (plan.raw_path, "planned")):
                if validity.path_certified(path):
                    mode = "clearance field" if attempt < STRICT_ATTEMPTS else "collision checks"
                    return done(pulled_taut(validity, path), f"{how}, pulled taut ({plan.planner} on the {mode}, "
                                                             f"run {attempt + 1})")
            resolution /= 2.0  # it failed validation: plan again, checking motions finer
            continue
        if prove and proof is None and attempt + 1 >= STRICT_ATTEMPTS + PROVE_AFTER_ATTEMPTS:
            proof = prove_now()
            if proof.no_path:
                return failed(Failure.PROVEN_NO_PATH, proof.detail)
    if prove and proof is None:
        proof = prove_now()
        if proof.no_path:
            return failed(Failure.PROVEN_NO_PATH, proof.detail)
    why = f"; {proof.detail}" if proof is not None else ""
    if budget.expired():
        return failed(Failure.BUDGET, f"time limit reached while planning a walk{why}")
    return failed(Failure.NO_PATH, f"the planner found no path within its budget{why}")

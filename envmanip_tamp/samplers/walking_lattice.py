"""Shortest walking paths on the configuration lattice (paper VI-B), complete at its resolution.

The lattice is the conservative configuration grid of the walking space
(`envmanip_tamp.samplers.walking_lattice_grid.IncrementalGrid`: cells of `LATTICE_RESOLUTION`
m, `LATTICE_HEADINGS` heading bins, the same grid the task graph's regions and the complete
check's witness are built on). Its moves are the robot's own: a step to any of the 8
neighbouring cells at the same heading (forwards, sideways, diagonally: the robot sidesteps
through gaps narrower than its width) and a turn on the spot to the neighbouring heading bin.
A move costs its SE(2) length: the distance walked (m) plus `heading_weight` (m/rad) times the
angle turned. Every move between free cells is collision-free (the conservative grid's
guarantee), so a lattice path is a real walk.

`lattice_walk` finds a cheap lattice path by weighted A* (`EPSILON`): its heuristic is a lower
bound on the cost still to go, the 2-D geodesic distance to the goal cells through the cells
free at some heading (a Dijkstra on blocks of 3 x 3 cells, less a block diagonal), which no
lattice path can beat (it drops the turns and the heading constraint), plus the turn still
needed to reach a goal heading. The heuristic is admissible but not consistent (it is flat
inside a block), so a state reached more cheaply after its expansion is expanded again
(reopened): the path found costs at most ``epsilon`` times the lattice's shortest (with
``epsilon=1``, exactly the shortest). The walk's ends need not be cell centres: a start or
goal pose inside a free cell joins its centre within the cell; one inside a blocked cell (a
stance next to an object) joins the free cells around it by certified straight moves.

The lattice path is then smoothed: runs of equal moves are merged and the path is pulled
taut (`envmanip_tamp.samplers.walking_path.pulled_taut`, whose every straight move the exact
check certifies); the result is certified once more as a whole before it is returned.

Search scope: a window of the floor around the start and the goal (`WINDOW_MARGIN`) first,
the whole floor if the window holds no path. The search is complete at the lattice's
resolution: where the conservative grid joins the start's cell to a goal cell, a path is
returned; "no lattice path" on the whole floor is reported as such (the caller then runs the
complete check, which may prove that no walk exists at all).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.samplers.clearance import ClearanceField
from envmanip_tamp.samplers.cspace_grid import ConfigurationGrid, window_around
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.walking_heuristic import coarse_geodesic
from envmanip_tamp.samplers.walking_lattice_grid import IncrementalGrid, Window
from envmanip_tamp.world.shapes import Pose2D, wrap_angle

LATTICE_RESOLUTION = 0.02
"""Cell size (m) of the walking lattice (the task graph's grid)."""
LATTICE_HEADINGS = 64
"""Heading bins of the walking lattice."""
WINDOW_MARGIN = 3.0
"""Margin (m) around the start and the goal of the first window searched."""
ATTACH_RADIUS = 0.30
"""A walk end in a blocked cell joins free cells whose centre lies this close (m)."""
ATTACH_TRIES = 48
"""Straight moves tried per blocked walk end to join it to the lattice."""
ATTACH_KEEP = 8
"""Free cells kept per blocked walk end once joined."""
TURN_WEIGHT = 0.1
"""Metres of walking one radian of turning on the spot costs on the lattice. Turning is cheap for
a humanoid, and a small weight keeps the heuristic, which knows nothing of turns, close."""
EPSILON = 1.5
"""Heuristic weight of the search (weighted A*): the lattice path costs at most this many times
the lattice's shortest (in practice within a few per cent: smoothing takes the rest), for an
order of magnitude fewer expansions than plain A* (which is ``epsilon=1``)."""
DEADLINE_EVERY = 2048
"""Expansions between two looks at the clock (and at the expansion budget)."""
DEADLINE_EVERY_EXACT = 64
"""The same in an exact search (each expansion may check ten moves exactly)."""
CONNECTIVITY_AFTER = 8 * DEADLINE_EVERY
"""Expansions after which a search of the conservative grid asks whether the start's and the
goal's cells are connected at all (labelling the window's grid, a fraction of a second): where
the cells free at some heading join them but the grid does not, A* would otherwise look at
every state of the start's component before it gives up."""
EXACT_EXPANSIONS = 20_000
"""Expansions of a search whose narrow passages are checked exactly (each check costs)."""

_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


@dataclass(frozen=True, slots=True)
class LatticeResult:
    """A lattice search's outcome: the path's poses (``None`` if none was found), the lattice
    cost (m, SE(2) length), the expansions it took, and what it searched."""

    path: np.ndarray | None
    cost: float
    expansions: int
    scope: str
    stopped: bool = False
    """True if the deadline cut the search short (no verdict)."""


def search_window(spec: GridSpec, start: Pose2D, goals: Sequence[Pose2D], margin: float = WINDOW_MARGIN) -> Window:
    """The cell range of the rectangle around ``start`` and ``goals`` grown by ``margin`` (m)."""
    xs = [start.x, *(g.x for g in goals)]
    ys = [start.y, *(g.y for g in goals)]
    cx, cy = (min(xs) + max(xs)) / 2.0, (min(ys) + max(ys)) / 2.0
    half = max(max(xs) - min(xs), max(ys) - min(ys)) / 2.0 + margin
    return window_around(spec, cx, cy, half)


def _seeds(grid: ConfigurationGrid, pose: Pose2D, heading_weight: float, joins,
           lazy: bool = False) -> list[tuple[int, int, int, float]]:
    """Cells ``(h, ix, iy, cost)`` of the (window) ``grid`` that ``pose`` joins: its own cell
    if free (cost 0), else (with ``lazy``, its own cell if the straight move ``joins(pose,
    cell_pose)`` connects it, and) up to `ATTACH_KEEP` free cells within `ATTACH_RADIUS` that
    such a move connects, nearest first (cost: the SE(2) length)."""
    spec = grid.spec
    wx, wy = spec.shape
    rx = (pose.x - spec.lower[0]) / spec.resolution
    ry = (pose.y - spec.lower[1]) / spec.resolution
    if not (0 <= rx < wx and 0 <= ry < wy):
        return []
    h, ix, iy = spec.index_of(pose)
    if grid.free[h, ix, iy]:
        return [(h, ix, iy, 0.0)]
    own: list[tuple[int, int, int, float]] = []
    if lazy and 0 < ix < wx - 1 and 0 < iy < wy - 1:
        centre = spec.pose_of(h, ix, iy)
        if joins(pose, centre):
            gap = math.hypot(centre.x - pose.x, centre.y - pose.y)
            # the exact search moves on from its own cell: no other needed
            return [(h, ix, iy, gap + heading_weight * abs(wrap_angle(centre.yaw - pose.yaw)))]
    r = math.ceil(ATTACH_RADIUS / spec.resolution)
    i0, i1 = max(ix - r, 0), min(ix + r + 1, wx)
    j0, j1 = max(iy - r, 0), min(iy + r + 1, wy)
    hs, xs, ys = np.nonzero(grid.free[:, i0:i1, j0:j1])
    if hs.size == 0:
        return own
    xs, ys = xs + i0, ys + j0
    cx = spec.lower[0] + (xs + 0.5) * spec.resolution
    cy = spec.lower[1] + (ys + 0.5) * spec.resolution
    d = np.hypot(cx - pose.x, cy - pose.y)
    turn = np.abs(wrap_angle(hs * spec.heading_step - pose.yaw))
    cost = d + heading_weight * turn
    keep = d <= ATTACH_RADIUS
    order = np.flatnonzero(keep)[np.argsort(cost[keep], kind="stable")]
    out: list[tuple[int, int, int, float]] = list(own)
    tried = 0
    for k in order:
        if tried >= ATTACH_TRIES or len(out) >= ATTACH_KEEP:
            break
        # skip cells next to one already joined: they add nothing
        if any(abs(int(xs[k]) - o[1]) <= 1 and abs(int(ys[k]) - o[2]) <= 1 and abs(int(hs[k]) - o[0]) <= 1
               for o in out):
            continue
        tried += 1
        target = Pose2D(float(cx[k]), float(cy[k]), wrap_angle(float(hs[k]) * spec.heading_step))
        if joins(pose, target):
            out.append((int(hs[k]), int(xs[k]), int(ys[k]), float(cost[k])))
    return out


def _astar(grid: ConfigurationGrid, starts, targets: dict[int, tuple[int, float]], heuristic: np.ndarray,
           heading_weight: float, deadline: float | None, epsilon: float = EPSILON, *,
           motion=None, open_cells: np.ndarray | None = None, max_expansions: int | None = None,
           disconnected=None) -> tuple[list[int] | None, float, int, bool, int]:
    """A* over the lattice of the window ``grid``. States are flat indices
    ``(h * wx + ix) * wy + iy``; a move between two cells the conservative grid frees needs no
    check. With ``motion`` (``motion(a, b)``: the straight move between the poses ``(x, y, yaw)``
    is collision-free), a move into or out of a cell the conservative grid blocks is checked
    exactly, if the cell is in ``open_cells`` ((wx, wy) bool: where a walk may pass at all).

    ``disconnected()``, asked once after `CONNECTIVITY_AFTER` expansions, ends a search that no
    path can end (True: the start and the goal lie in different components).

    Returns the path's states, its cost, the expansions, whether the deadline stopped it, and
    the index of the goal it reached (into the caller's goal list)."""
    spec = grid.spec
    H, wx, wy = grid.free.shape
    plane = wx * wy
    # a rectangle turned by pi is itself: heading bins h and h + H/2 have the same free cells, and
    # only the first half is looked up (state h * plane + rest reads cell (h mod bins) * plane + rest)
    bins = H // 2 if H % 2 == 0 and np.array_equal(grid.free[:H // 2], grid.free[H // 2:]) else H
    half = grid.free[:bins].copy()
    # a ring of blocked cells round each heading plane keeps planar moves inside their plane
    ring = np.ones((wx, wy), dtype=bool)
    ring[1:-1, 1:-1] = False
    half[:, ring] = False
    free = half.tobytes()
    fold = bins * plane
    lazy = motion is not None and open_cells is not None
    openb = (open_cells & ~ring).tobytes() if lazy else bytes(plane)
    x0 = spec.lower[0] + 0.5 * spec.resolution
    y0 = spec.lower[1] + 0.5 * spec.resolution
    step = spec.heading_step
    hflat = (heuristic.ravel() * epsilon).tolist()
    res = spec.resolution
    moves = [(di * wy + dj, res * math.hypot(di, dj)) for di, dj in _MOVES]
    turn = heading_weight * spec.heading_step
    # the turn still needed: at least the bins between a state's heading and the nearest
    # heading of a goal cell (consistent with the turns' cost, as the 2-D part is with the steps)
    goal_bins = {t // plane for t in targets}
    hturn = [epsilon * turn * min(min(abs(h - b), H - abs(h - b)) for b in goal_bins) for h in range(H)]
    g: dict[int, float] = {}
    parent: dict[int, int] = {}
    heap: list[tuple[float, float, int]] = []
    inf = math.inf

    def pose(state: int) -> tuple[float, float, float]:
        h, rest = divmod(state, plane)
        ix, iy = divmod(rest, wy)
        yaw = wrap_angle(h * step)
        return (x0 + ix * res, y0 + iy * res, yaw)

    for h, ix, iy, cost in starts:
        s = (h * wx + ix) * wy + iy
        hv = hflat[s % plane] + hturn[h]
        if hv == inf:
            continue
        if cost < g.get(s, inf):
            g[s] = cost
            parent[s] = -1
            heapq.heappush(heap, (cost + hv, hv, s))
    expansions = 0
    # an exact search checks moves as it expands: it looks at the clock more often
    every = DEADLINE_EVERY_EXACT if lazy else DEADLINE_EVERY
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        f, hv, s = pop(heap)
        gs = g[s]
        if f > gs + hv + 1e-9:
            continue  # a stale entry: the state was reached more cheaply since (and reopened)
        target = targets.get(s)
        if target is not None:
            path = [s]
            while parent[path[-1]] >= 0:
                path.append(parent[path[-1]])
            path.reverse()
            return path, gs + target[1], expansions, False, target[0]
        expansions += 1
        if expansions % every == 0:
            if ((deadline is not None and time.perf_counter() >= deadline)
                    or (max_expansions is not None and expansions >= max_expansions)):
                return None, inf, expansions, True, -1
            if expansions == CONNECTIVITY_AFTER and disconnected is not None and disconnected():
                return None, inf, expansions, False, -1
        h = s // plane
        rest = s - h * plane
        shift = fold if h >= bins else 0
        here_free = free[s - shift]
        here = None if here_free else pose(s)
        here_turn = hturn[h]
        for offset, cost in moves:
            t = s + offset
            gt = gs + cost
            if gt >= g.get(t, inf):
                continue
            ht = hflat[rest + offset]
            if ht == inf:
                continue
            if not (here_free and free[t - shift]):
                if not (lazy and openb[rest + offset]):
                    continue
                if here is None:
                    here = pose(s)
                if not motion(here, pose(t)):
                    continue
            ht += here_turn
            g[t] = gt
            parent[t] = s
            push(heap, (gt + ht, ht, t))
        planar = hv - here_turn
        for dh in (1, -1):
            nh = (h + dh) % H
            t = nh * plane + rest
            gt = gs + turn
            if gt >= g.get(t, inf):
                continue
            if not (here_free and free[(nh % bins) * plane + rest]):
                if not lazy:
                    continue
                if here is None:
                    here = pose(s)
                if not motion(here, pose(t)):
                    continue
            ht = planar + hturn[nh]
            g[t] = gt
            parent[t] = s
            push(heap, (gt + ht, ht, t))
    return None, inf, expansions, False, -1


def open_cells(field: ClearanceField, spec: GridSpec, radius: float) -> np.ndarray:
    """(nx, ny) cells of ``spec`` whose centre may carry the robot's centre at all: at least
    ``radius`` (m, the inscribed disc of its footprint) from the obstacles by the clearance
    ``field``, less its slack (a superset of the cells any collision-free pose occupies)."""
    xs, ys = spec.cell_centres()
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    d = field.lookup(np.stack([gx, gy], axis=-1))
    return d >= radius - field.slack - 1e-9


def lattice_walk(lattice: IncrementalGrid, present, start: Pose2D, goals: Sequence[Pose2D], *,
                 joins, heading_weight: float = TURN_WEIGHT, deadline: float | None = None,
                 windows: Sequence[Window | None] | None = None, epsilon: float = EPSILON,
                 field: ClearanceField | None = None, radius: float = 0.0,
                 max_expansions: int | None = None) -> LatticeResult:
    """The shortest lattice path from ``start`` to any of ``goals`` (poses, each free).

    Args:
        lattice: the conservative grid counts of the run.
        present: the movable objects standing (name -> footprint), as the walk sees them.
        joins: ``joins(a, b)`` is True if the straight move from pose ``a`` to pose ``b`` is
            collision-free (used only to join walk ends in blocked cells to the lattice).
        heading_weight: metres a radian of turning costs (the SE(2) metric's weight).
        deadline: a ``time.perf_counter()`` value; past it the search stops (``stopped``).
        windows: the cell ranges searched in turn (None: the whole floor); default a window
            around the ends (`search_window`), then the whole floor.
        epsilon: the heuristic's weight (`EPSILON`).
        field, radius: with the clearance field of the walk's obstacles and the radius (m) of
            the disc inscribed in the robot's footprint, cells the conservative grid blocks
            but where the disc fits (`open_cells`) are searched too, each move into or out of
            one checked exactly by ``joins``: narrow passages the conservative grid closes
            (its inflation is a few cm) stay open.
        max_expansions: the search stops there (``stopped``), a budget on counts.

    Returns:
        The poses of the path (start and the goal reached included; not yet smoothed), or no
        path with the scope searched.
    """
    spec = lattice.spec
    if windows is None:
        first = search_window(spec, start, goals)
        nx, ny = spec.shape
        windows = [first, None] if first != (0, nx, 0, ny) else [None]
    expansions = 0
    scope = "no window"
    # the conservative grid alone (no check at all), or with the cells it blocks checked exactly
    # where needed (narrow passages; far slower)
    lazy = field is not None
    for window in windows:
        grid = lattice.grid(present, window)
        scope = "the whole floor" if window is None else (
            f"a {grid.spec.shape[0] * spec.resolution:.1f} m x {grid.spec.shape[1] * spec.resolution:.1f} m window")
        if lazy:
            scope += ", narrow passages checked exactly"
        starts = _seeds(grid, start, heading_weight, joins, lazy)
        if not starts:
            continue
        wx, wy = grid.spec.shape
        targets, sources = _goal_targets(grid, goals, heading_weight, joins, lazy)
        if not targets:
            continue
        if lazy:
            cells = open_cells(field, grid.spec, radius) | grid.free.any(axis=0)

            def motion(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
                return joins(Pose2D(*a), Pose2D(*b))
        else:
            cells, motion = grid.free.any(axis=0), None
        heuristic = coarse_geodesic(cells, sources, spec.resolution)
        left = None if max_expansions is None else max(max_expansions - expansions, 0)

        def disconnected(grid=grid, starts=starts, targets=targets, wx=wx, wy=wy) -> bool:
            grid.label(deadline)
            ends = {int(grid.labels_at(np.array([h]), np.array([ix]), np.array([iy]))[0])
                    for h, ix, iy, _ in starts}
            plane = wx * wy
            goal_labels = set()
            for t in targets:
                h, rest = divmod(t, plane)
                ix, iy = divmod(rest, wy)
                goal_labels.add(int(grid.labels_at(np.array([h]), np.array([ix]), np.array([iy]))[0]))
            return not ((ends - {0}) & (goal_labels - {0}))

        states, cost, n, stopped, reached = _astar(grid, starts, targets, heuristic, heading_weight, deadline,
                                                   epsilon, motion=motion, open_cells=cells if lazy else None,
                                                   max_expansions=left, disconnected=None if lazy else disconnected)
        expansions += n
        if stopped:
            return LatticeResult(None, math.inf, expansions, scope, stopped=True)
        if states is None:
            continue
        return LatticeResult(_path_poses(grid, states, start, goals[reached]), cost, expansions, scope)
    return LatticeResult(None, math.inf, expansions, scope)


def grid_path(grid: ConfigurationGrid, start: Pose2D, goals: Sequence[Pose2D], *, joins,
              heading_weight: float = TURN_WEIGHT, deadline: float | None = None, epsilon: float = EPSILON,
              max_expansions: int | None = None) -> LatticeResult:
    """The lattice path from ``start`` to any of ``goals`` on one conservative ``grid`` of any
    body (a window of the floor: `envmanip_tamp.samplers.cspace_grid.build_grid`), by the search
    of `lattice_walk` (ends in blocked cells joined by ``joins``; ``max_expansions``: a budget)."""
    starts = _seeds(grid, start, heading_weight, joins)
    targets, sources = _goal_targets(grid, goals, heading_weight, joins)
    if not starts or not targets:
        return LatticeResult(None, math.inf, 0, "no lattice cell joins an end")
    heuristic = coarse_geodesic(grid.free.any(axis=0), sources, grid.spec.resolution)
    states, cost, n, stopped, reached = _astar(grid, starts, targets, heuristic, heading_weight, deadline,
                                               epsilon, max_expansions=max_expansions)
    if states is None:
        return LatticeResult(None, math.inf, n, "the window", stopped=stopped)
    return LatticeResult(_path_poses(grid, states, start, goals[reached]), cost, n, "the window")


def _goal_targets(grid: ConfigurationGrid, goals: Sequence[Pose2D], heading_weight: float, joins,
                  lazy: bool = False) -> tuple[dict[int, tuple[int, float]], dict[tuple[int, int], float]]:
    """The goal states of a search of ``grid``: flat state -> (goal index, cost to join it), and
    the 2-D cells they lie in -> that cost (the heuristic's sources); see `_seeds`."""
    wx, wy = grid.spec.shape
    targets: dict[int, tuple[int, float]] = {}
    sources: dict[tuple[int, int], float] = {}
    for k, goal in enumerate(goals):
        for h, ix, iy, cost in _seeds(grid, goal, heading_weight, lambda a, b: joins(b, a), lazy):
            s = (h * wx + ix) * wy + iy
            if s not in targets or cost < targets[s][1]:
                targets[s] = (k, cost)
            sources[(ix, iy)] = min(cost, sources.get((ix, iy), math.inf))
    return targets, sources


def _path_poses(grid: ConfigurationGrid, states: Sequence[int], start: Pose2D, goal: Pose2D) -> np.ndarray:
    """The (N, 3) poses of a search's ``states`` (cell centres), ``start`` and ``goal`` added."""
    wx, wy = grid.spec.shape
    plane = wx * wy
    poses = [start.as_tuple()]
    for s in states:
        h, rest = divmod(s, plane)
        ix, iy = divmod(rest, wy)
        p = grid.spec.pose_of(h, ix, iy)
        poses.append((p.x, p.y, p.yaw))
    poses.append(goal.as_tuple())
    return np.array(poses, dtype=float)


def merge_runs(path: np.ndarray) -> np.ndarray:
    """The (N, 3) ``path`` without the waypoints inside runs of equal moves (the same straight
    move repeated): the same motion, fewer waypoints."""
    path = np.asarray(path, dtype=float).reshape(-1, 3)
    if len(path) <= 2:
        return path
    steps = np.diff(path, axis=0)
    steps[:, 2] = wrap_angle(steps[:, 2])
    keep = [0]
    for k in range(1, len(path) - 1):
        if not np.allclose(steps[k - 1], steps[k], atol=1e-9):
            keep.append(k)
    keep.append(len(path) - 1)
    return path[keep]

"""The environment manipulation task graph (paper section V), built from free-space regions.

Nodes are every movable object plus ``start`` and ``goal``; an arc joins two nodes when a
collision-free walk exists between them with the other movables as obstacles. Instead of
one path query per pair, one conservative `ConfigurationGrid` is built with the fixed
geometry and *every* movable present, and its connected components (the *regions*) are
labelled once. A node *touches* a region if the robot can stand in that region next to it:

* ``start``: the region of the start cell (if that cell is blocked in the conservative grid,
  the regions of the cells within `ANCHOR_RADIUS` at every heading);
* ``goal``: the regions of the cells within the goal's position tolerance (at least
  `ANCHOR_RADIUS`), at every heading if the goal leaves it free, else at the heading bins
  within its heading tolerance (at least the nearest bin);
* an object: the regions of the free cells (any heading) whose centre lies within
  `STANDING_REACH` of its footprint and joins it across floor not covered by fixed
  geometry (8-connected cells of the reach disk, seeded next to the footprint: no touching
  through a wall), rasterised in a local window around it (cheap for hundreds of objects;
  the window scales with the object, not the floor).

Two nodes are joined iff they touch a common region: the robot, standing next to one, can
walk inside that region to stand next to the other, with every other movable in place
(a walk in the conservative grid is a real collision-free walk). Arcs are directed: none
enters ``start`` and none leaves ``goal``.

Arc weights, one per cost criterion of `envmanip_tamp.symbolic.costs.COSTS`:

* ``distance``: the walk between the nodes' anchors (object centre, start, goal), estimated
  as a geodesic on a coarse (`DISTANCE_RESOLUTION`) 8-connected 2-D grid of the floor with
  only the fixed geometry as obstacles (movables passable, since the route displaces the
  ones in its way), by `scipy.sparse.csgraph.dijkstra` from the node anchors. Pairs the
  coarse grid does not connect fall back to the Euclidean distance.
* ``workload``: the workload (kg) of the arc's head object (0 for ``goal``), plus
  `TIE_BREAK` x distance.
* ``objects``: 1 for each object node entered (0 for ``goal``), plus `TIE_BREAK` x distance.
* ``time``: `WALK_SECONDS_PER_M` x distance, plus `MANIPULATION_SECONDS` for each object node
  entered: the domain's execution-time estimate.

`routes` enumerates simple paths ``start`` -> ``goal`` in nondecreasing cost
(`envmanip_tamp.strategies.task_graph_routes.RouteSearch`: a best-first search over partial
routes that never builds a route with a chord, so the next route comes in bounded time). By
default it keeps only *chordless* routes: a route whose nodes ``u`` and ``w`` (not consecutive) are
themselves joined could skip the objects between them, which are then on no route in the
sense of the scene catalogue (their removal connects nothing). Under the shipped criteria
the skipping route is never costlier, so the first route is unchanged by this filter.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from envmanip_tamp.errors import EnvmanipError
from envmanip_tamp.samplers.base import stop_if_past
from envmanip_tamp.samplers.clearance import signed_distance
from envmanip_tamp.samplers.cspace_grid import ConfigurationGrid, build_grid, floor_graph_edges
from envmanip_tamp.samplers.floor_raster import GridSpec, rasterise
from envmanip_tamp.strategies.task_graph_routes import RouteSearch
from envmanip_tamp.symbolic.costs import COSTS, UnknownCostError, cost_criterion
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.scene import MovableObject, Scene
from envmanip_tamp.world.shapes import Pose2D, wrap_angle

if TYPE_CHECKING:  # networkx (0.13 s to import) is loaded when a graph is first made
    import networkx as nx

__all__ = [
    "ANCHOR_RADIUS",
    "ARC_COSTS",
    "DISTANCE_RESOLUTION",
    "GOAL",
    "STANDING_REACH",
    "START",
    "TIE_BREAK",
    "Route",
    "TaskGraph",
    "build_task_graph",
    "routes",
]

START, GOAL = "start", "goal"
STANDING_REACH = 0.55
"""How far (m) from an object's footprint the robot's centre may stand to manipulate it:
the robot's half length (0.18 m for HRP-2) plus an arm's useful reach of about 0.37 m."""
ANCHOR_RADIUS = 0.05
"""Radius (m) of the cells searched around the start (only if its own cell is blocked) and,
at least, around the goal."""
DISTANCE_RESOLUTION = 0.1
"""Cell size (m) of the coarse floor grid on which walking distances are estimated."""
DISTANCE_LIMIT = 2.0
"""Each anchor's distance search first stops at this many times the straight distance to its
farthest partner (plus 1 m); partners it has not reached by then are searched for again
without a limit (the distances are exact either way)."""
TIE_BREAK = 1e-3
"""Weight per metre of walking distance in the ``workload`` and ``objects`` arc costs."""
WALK_SECONDS_PER_M = 4.0
"""The ``time`` arc weight per metre walked (s/m): the estimate of ``domains/envmanip.pddl``."""
MANIPULATION_SECONDS = 8.0
"""The ``time`` arc weight of displacing the arc's head object (s): its reach and release
motions, the domain's estimate (its carry is not known before refinement)."""
ARC_COSTS = tuple(COSTS)
"""The cost criteria each arc carries a weight for (edge attributes of the same name)."""


@dataclass(frozen=True, slots=True)
class Route:
    """A route of the task graph: the objects displaced, in order, and its total cost
    under the criterion it was enumerated with (units of that criterion)."""

    objects: tuple[str, ...]
    cost: float


@dataclass(frozen=True, slots=True, eq=False)
class TaskGraph:
    """The environment manipulation task graph of a scene.

    Attributes:
        nodes: ``start``, the movable objects' names (scene order), ``goal``.
        graph: arcs with one weight per criterion of `ARC_COSTS` and ``walk`` (m, the
            distance estimate).
        regions: for each node, the labels of the free-space regions it touches.
        anchors: for each node, the floor point (m) walking distances are measured from.
        grid: the conservative grid (every movable present) the regions label.
    """

    nodes: tuple[str, ...]
    graph: nx.DiGraph
    regions: Mapping[str, frozenset[int]]
    anchors: Mapping[str, tuple[float, float]]
    grid: ConfigurationGrid


def build_task_graph(scene: Scene, *, resolution: float = 0.02, headings: int = 64,
                     deadline: float | None = None, grid: ConfigurationGrid | None = None) -> TaskGraph:
    """The task graph of ``scene`` on a conservative grid of ``resolution`` (m) and
    ``headings`` heading bins (``grid``: that grid, with every movable where the scene puts
    it, already built, e.g. by the walking lattice). Raises `EnvmanipError` if a movable is
    called ``start`` or ``goal``, and `envmanip_tamp.samplers.base.TimeLimitReached` if
    ``deadline`` (a ``time.perf_counter()`` value) passes while the grid is built or before
    its regions are labelled."""
    names = [obj.name for obj in scene.movable]
    clash = sorted({START, GOAL} & set(names))
    if clash:
        raise EnvmanipError(f"movable objects may not be called {', '.join(clash)}: "
                            "reserved task-graph nodes")
    fixed = [Footprint.of_shape(f.shape, f.pose) for f in scene.fixed]
    spec = GridSpec(resolution, headings, *scene.bounds)
    if grid is None or grid.spec != spec or grid.mode != "conservative":
        grid = build_grid(fixed + [obj.footprint() for obj in scene.movable], spec, scene.robot.footprint,
                          deadline=deadline)
    grid.label(deadline)

    regions = _node_regions(scene, grid, fixed, spec, deadline)

    anchors: dict[str, tuple[float, float]] = {START: (scene.start.x, scene.start.y)}
    anchors.update({obj.name: (obj.pose.x, obj.pose.y) for obj in scene.movable})
    anchors[GOAL] = (scene.goal.x, scene.goal.y)
    nodes = (START, *names, GOAL)
    pairs = _sharing_pairs(nodes, regions)
    walk = _walking_distances(fixed, scene.bounds, [anchors[n] for n in nodes], pairs=pairs,
                              radius=min(scene.robot.footprint) / 2.0, deadline=deadline)

    graph = _arcs(nodes, pairs, walk, {obj.name: obj.workload for obj in scene.movable})
    frozen = MappingProxyType(dict(regions))
    return TaskGraph(nodes, graph, frozen, MappingProxyType(anchors), grid)


def _node_regions(scene: Scene, grid: ConfigurationGrid, fixed: list[Footprint], spec: GridSpec,
                  deadline: float | None) -> dict[str, frozenset[int]]:
    """The grid regions (component labels) each node touches: the start's, each object's, the goal's."""
    regions: dict[str, frozenset[int]] = {START: _start_regions(grid, scene.start)}
    floor = ~rasterise(fixed, spec)
    for obj in scene.movable:
        stop_if_past(deadline, "finding the regions the task graph's objects touch")
        regions[obj.name] = _object_regions(grid, floor, obj)
    stop_if_past(deadline, "estimating the task graph's walking distances")
    regions[GOAL] = _goal_regions(grid, scene)
    return regions


def _sharing_pairs(nodes: tuple[str, ...], regions: Mapping[str, frozenset[int]]) -> set[tuple[int, int]]:
    """The index pairs ``i < j`` of nodes that touch a common region."""
    by_region: dict[int, list[int]] = {}
    for i, n in enumerate(nodes):
        for label in regions[n]:
            by_region.setdefault(label, []).append(i)
    return {(i, j) for members in by_region.values() for i in members for j in members if i < j}


def _arcs(nodes: tuple[str, ...], pairs: set[tuple[int, int]], walk: np.ndarray,
          workload: Mapping[str, float]) -> nx.DiGraph:
    """The task graph's arcs both ways between the nodes of each pair (none into the start or
    out of the goal), weighted for each cost criterion."""
    import networkx as nx

    graph = nx.DiGraph()
    graph.add_nodes_from(nodes)
    for i, j in sorted(pairs):
        for u, v in ((i, j), (j, i)):
            head, tail = nodes[v], nodes[u]
            if tail == GOAL or head == START:
                continue
            d = float(walk[u, v])
            graph.add_edge(
                tail, head,
                walk=d,
                distance=d,
                workload=workload.get(head, 0.0) + TIE_BREAK * d,
                objects=(0.0 if head == GOAL else 1.0) + TIE_BREAK * d,
                time=WALK_SECONDS_PER_M * d + (0.0 if head == GOAL else MANIPULATION_SECONDS),
            )
    return graph


def routes(task_graph: TaskGraph, cost: str, *, chordless: bool = True) -> Iterator[Route]:
    """Simple routes ``start`` -> ``goal`` of ``task_graph`` in nondecreasing ``cost`` (a
    criterion name of `ARC_COSTS`); with ``chordless``, only routes that cannot skip any
    of their objects (see the module docstring). Yields nothing if no route exists.

    Raises:
        UnknownCostError: ``cost`` is not a known criterion.
    """
    search = route_search(task_graph, cost, chordless=chordless)
    for objects, total in search:
        yield Route(objects, float(total))


def route_search(task_graph: TaskGraph, cost: str, *, chordless: bool = True,
                 deadline: float | None = None) -> RouteSearch:
    """The `RouteSearch` over ``task_graph``'s routes under ``cost`` (see `routes`), whose
    `RouteSearch.reject` rules out routes by prefix while it runs.

    Raises:
        UnknownCostError: ``cost`` is not a known criterion.
    """
    cost_criterion(cost)  # raises for names outside the registry, listing the known ones
    if cost not in ARC_COSTS:
        raise UnknownCostError(f"the task graph has no arc weight for cost {cost!r}; "
                               f"known: [{', '.join(ARC_COSTS)}]")
    return RouteSearch(task_graph.graph, cost, chordless=chordless, deadline=deadline)


def _start_regions(grid: ConfigurationGrid, start: Pose2D) -> frozenset[int]:
    label = grid.label_of(start)
    if label:
        return frozenset({label})
    return frozenset(grid.labels_in(grid.cells_near(start.x, start.y, ANCHOR_RADIUS)))


def _goal_regions(grid: ConfigurationGrid, scene: Scene) -> frozenset[int]:
    goal, spec = scene.goal, grid.spec
    cells = grid.cells_near(goal.x, goal.y, max(goal.position_tolerance, ANCHOR_RADIUS))
    if goal.yaw is None:
        return frozenset(grid.labels_in(cells))
    bins = np.arange(spec.headings)
    gap = np.abs([wrap_angle(h * spec.heading_step - goal.yaw) for h in bins])
    chosen = (gap <= goal.heading_tolerance) | (gap == gap.min())
    mask = chosen[:, None, None] & cells[None, :, :]
    return frozenset(grid.labels_in(mask))


def _object_regions(grid: ConfigurationGrid, floor: np.ndarray, obj: MovableObject) -> frozenset[int]:
    """Regions of the free cells whose centre is within `STANDING_REACH` of the footprint
    and joined to it through cells of ``floor`` (not fixed geometry) within that reach."""
    spec = grid.spec
    fp = obj.footprint()
    xmin, ymin, xmax, ymax = fp.bounds()
    nx_, ny_ = spec.shape
    reach = STANDING_REACH + spec.resolution
    i0 = max(math.floor((xmin - reach - spec.lower[0]) / spec.resolution), 0)
    i1 = min(math.ceil((xmax + reach - spec.lower[0]) / spec.resolution) + 1, nx_)
    j0 = max(math.floor((ymin - reach - spec.lower[1]) / spec.resolution), 0)
    j1 = min(math.ceil((ymax + reach - spec.lower[1]) / spec.resolution) + 1, ny_)
    if i0 >= i1 or j0 >= j1:
        return frozenset()
    xs = spec.lower[0] + (np.arange(i0, i1) + 0.5) * spec.resolution
    ys = spec.lower[1] + (np.arange(j0, j1) + 0.5) * spec.resolution
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    gap = signed_distance(fp, np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(gx.shape)
    open_floor = floor[i0:i1, j0:j1]
    within = (gap <= STANDING_REACH) & open_floor
    seed = within & (gap <= spec.resolution)
    near = ndimage.binary_propagation(seed, structure=np.ones((3, 3), dtype=bool), mask=within)
    return frozenset(grid.labels_in(near, offset=(i0, j0)))


def _walking_distances(
    fixed: list[Footprint],
    bounds: tuple[tuple[float, float], tuple[float, float]],
    anchors: list[tuple[float, float]],
    *,
    pairs: Collection[tuple[int, int]] | None = None,
    radius: float = 0.0,
    deadline: float | None = None,
) -> np.ndarray:
    """(k, k) walking distances (m) between ``anchors``: geodesics on the coarse floor grid
    of the floor points at least ``radius`` (m; the disc inscribed in the robot's footprint,
    the measure the walking lattice's heuristic and the plans' walk efficiency use) from the
    fixed geometry, and at least half a cell diagonal (so thin walls do not leak diagonally),
    each anchor snapped to its nearest free cell; Euclidean where the grid has no path.

    ``pairs`` ``(i, j)``: only these entries (and their mirror images) are needed; the others
    are left Euclidean. Each anchor's search then stops beyond its farthest partner (see
    `DISTANCE_LIMIT`), so its cost follows its partners' spread, not the floor's area.
    ``deadline`` is checked between anchors (`TimeLimitReached`)."""
    spec = GridSpec(DISTANCE_RESOLUTION, 1, *bounds)
    half_diagonal = DISTANCE_RESOLUTION * math.sqrt(2.0) / 2.0
    blocked = rasterise(fixed, spec, max(radius - half_diagonal, half_diagonal),
                        bounds=bounds if radius > half_diagonal else None)
    ny_ = spec.shape[1]
    points = np.asarray(anchors, dtype=float)
    euclid = np.hypot(points[:, None, 0] - points[None, :, 0], points[:, None, 1] - points[None, :, 1])
    free = np.flatnonzero(~blocked.ravel())
    if free.size == 0:
        return euclid
    _, rows, cols, weights = floor_graph_edges(~blocked, DISTANCE_RESOLUTION)
    n = free.size
    adjacency = coo_matrix((weights, (rows, cols)), shape=(n, n)).tocsr()
    xs, ys = spec.cell_centres()
    fx, fy = xs[free // ny_], ys[free % ny_]
    from scipy.spatial import cKDTree

    snapped = cKDTree(np.stack([fx, fy], axis=1)).query(np.asarray(anchors, dtype=float).reshape(-1, 2))[1]
    snapped = np.asarray(snapped, dtype=np.int64)
    if pairs is None:
        dist = dijkstra(adjacency, directed=False, indices=snapped)[:, snapped]
        return np.where(np.isfinite(dist), dist, euclid)
    out = euclid.copy()
    partners: dict[int, list[int]] = {}
    for i, j in pairs:
        partners.setdefault(min(i, j), []).append(max(i, j))
    for i, js in sorted(partners.items()):
        stop_if_past(deadline, "estimating the task graph's walking distances")
        targets = snapped[js]
        # the grid distance between two anchors is at least their cells' distance, less a
        # cell diagonal for the snapping; searching to a multiple of it finds most at once
        limit = DISTANCE_LIMIT * float(euclid[i, js].max()) + 2.0 * DISTANCE_RESOLUTION + 1.0
        row = dijkstra(adjacency, directed=False, indices=int(snapped[i]), limit=limit)[targets]
        if not np.isfinite(row).all():
            row = dijkstra(adjacency, directed=False, indices=int(snapped[i]))[targets]
        d = np.where(np.isfinite(row), row, euclid[i, js])
        out[i, js] = d
        out[js, i] = d
    return out

"""A lower bound on the length of each walk of a plan, and the plan's walk efficiency.

**What is computed** (lengths in m). A *walk* is a plan's ``walk`` step or the robot's base
path during a ``displace`` step. Its *bound* is the length of the shortest path, between
the walk's own first and last base positions (x, y; the heading plays no part), of the
disc inscribed in the robot's walking footprint (radius half the footprint's smaller side:
0.18 m for HRP-2's 0.36 m x 0.62 m, read from ``scene.robot.footprint``) among

* the fixed geometry,
* the movable objects where they stand when the walk begins (the plan's earlier
  displacements applied), except, for a ``displace`` step, the object being displaced,
* the floor beyond the scene's bounds.

The plan's *walk efficiency* is the distance walked (the summed xy lengths of the walks'
paths: the plan's ``walk_distance``) divided by the summed bounds, so it is at least 1,
and 1 exactly when every walk is a shortest one; None when the summed bound is 0. The
*worst walk* is the largest single walk's walked length over its bound, walks whose bound
is under `MIN_BOUND_M` left out (their ratio says nothing).

**Why it is a lower bound.** A valid walk keeps the robot's footprint off these obstacles
(up to the validator's 1 mm of allowed penetration), and the footprint, centred on the
base position, contains the inscribed disc: so the base position stays in the free set
F = {p : the disc at p misses the obstacles}, and the walk is a path in F, at least as
long as the shortest one. The shortest path is computed exactly in a set S that contains F,
so it is never longer than the shortest path in F:

* the disc's radius is reduced by `RADIUS_SLACK_M` (the validator's tolerance, and the
  straight moves between the poses it checks);
* every obstacle grown by that radius (a polygon with rounded corners, or a disc) is
  replaced by a convex polygon *inscribed* in it: its vertices lie on the grown boundary,
  at most `ARC_SAGITTA_M` from the arcs, and its edges inside, so the obstacles only
  shrink; each is shrunk further by `EPS_M` so that a path touching it is not blocked;
* an obstacle containing the walk's first or last position is left out (it cannot happen
  for a valid plan, bar rounding; leaving it out only lowers the bound).

The bound is tight: it differs from the disc's true shortest path only by the inscribed
polygons' chords and the radius slack (together up to about 5 mm per right angle turned
round an obstacle; a straight free walk's bound is its length).

**How.** The obstacles of S are convex polygons (possibly overlapping) inside a rectangle
(the bounds shrunk by the radius), so a shortest path in S is a taut string: a polyline
that bends only at polygon vertices, round the polygon, tangent to it there. A* with the
straight-line distance to the end as heuristic searches the visibility graph whose nodes
are the two end positions and the polygon vertices inside the rectangle and inside no other
polygon, an edge joining two nodes whose segment crosses no polygon's interior and is
tangent to the polygon of each vertex it ends at, and leaving a vertex only on the side it
arrived with, turning round its polygon (a shortest path is taut at every bend). Edges are
generated lazily, from each expanded node towards the nodes it would improve, and tested
against the polygons whose bounding box and circle the segment meets (Cyrus-Beck clipping,
vectorised with numpy). The walk
itself is a path in S, so no point of the shortest path lies outside the ellipse
``|p - a| + |p - b| <= walked``: the search keeps only the polygons and vertices within it
(if that finds nothing, it searches everything again; if even that finds nothing, which a
valid plan cannot cause, the straight line is the bound and a warning is logged). Cost, on
two cores: 0.03-0.05 s for a whole plan of ``paper_lab`` (5-7 walks); 0.5 s for a plan of 7
walks, 55 m, in ``scaling/clutter_300.yaml``; about 1 s for a single 40-60 m walk across that
building.
"""

from __future__ import annotations

import heapq
import logging
import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.plan.model import MOVING_STEPS, BasePath, Plan, WalkStep
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Pose2D

log = logging.getLogger(__name__)

RADIUS_SLACK_M = 0.002
"""How much (m) the inscribed disc's radius is reduced: the validator's 1 mm of allowed
penetration (`envmanip_tamp.backends.fcl_collision.TOLERANCE`), and 1 mm for the straight
moves between the poses it checks (at most 0.3 mm deeper than those poses)."""
ARC_SAGITTA_M = 0.004
"""The largest distance (m) between an arc of a grown obstacle and the chord of its
inscribed polygon."""
EPS_M = 1e-7
"""Each polygon is shrunk by this much (m), so that a segment along its boundary or
touching it is free (floating-point safety)."""
MIN_BOUND_M = 0.05
"""Walks whose bound is shorter (m) are left out of the worst walk's ratio."""


# --- the obstacles -------------------------------------------------------------------------


def _arc_steps(angle: float, radius: float, sagitta: float) -> int:
    """Chords for an arc of ``angle`` (rad) and ``radius`` (m), each within ``sagitta`` of it."""
    if angle <= 1e-12:
        return 0
    if sagitta >= radius:
        return max(1, math.ceil(angle / (math.pi / 2)))
    step = 2.0 * math.acos(1.0 - sagitta / radius)
    return max(1, math.ceil(angle / step - 1e-9))


def inflated_polygon(fp: Footprint, radius: float, sagitta: float = ARC_SAGITTA_M) -> np.ndarray:
    """The vertices (K, 2; m; counter-clockwise) of a convex polygon inscribed in ``fp`` grown
    by ``radius`` (m): every vertex on the grown boundary, every edge inside it, within
    ``sagitta`` (m) of its arcs."""
    if fp.vertices is None:
        grown = float(fp.radius) + radius
        count = max(8, _arc_steps(2.0 * math.pi, grown, sagitta))
        angles = np.arange(count) * (2.0 * math.pi / count)
        return np.stack([fp.centre[0] + grown * np.cos(angles), fp.centre[1] + grown * np.sin(angles)],
                        axis=1)
    v = np.asarray(fp.vertices, dtype=float)
    if radius <= 0.0:
        return v.copy()
    edges = np.roll(v, -1, axis=0) - v
    out_angles = np.arctan2(-edges[:, 0], edges[:, 1])  # outward normal (ey, -ex) of each edge
    points = []
    for i in range(len(v)):
        a0 = out_angles[i - 1]
        turn = (out_angles[i] - a0) % (2.0 * math.pi)
        steps = _arc_steps(turn, radius, sagitta)
        angles = a0 + turn * np.arange(steps + 1) / max(steps, 1)
        points.append(v[i] + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1))
    poly = np.concatenate(points)
    keep = np.ones(len(poly), dtype=bool)  # drop repeats (collinear corners)
    keep[1:] = np.hypot(*(poly[1:] - poly[:-1]).T) > 1e-12
    if np.hypot(*(poly[-1] - poly[0])) <= 1e-12:
        keep[-1] = False
    return poly[keep]


@dataclass(frozen=True, slots=True, eq=False)
class _Polygons:
    """Convex polygons as padded arrays: ``normals`` (P, K, 2) unit outward edge normals and
    ``offsets`` (P, K) with ``normals . x <= offsets`` inside (shorter polygons repeat their
    last edge), ``boxes`` (P, 4) their bounds ``xmin, ymin, xmax, ymax``."""

    vertices: tuple[np.ndarray, ...]
    normals: np.ndarray
    offsets: np.ndarray
    boxes: np.ndarray
    centres: np.ndarray
    radii: np.ndarray

    @classmethod
    def of(cls, polygons: Sequence[np.ndarray]) -> _Polygons:
        polygons = tuple(polygons)
        width = max((len(p) for p in polygons), default=1)
        normals = np.zeros((len(polygons), width, 2))
        offsets = np.zeros((len(polygons), width))
        boxes = np.zeros((len(polygons), 4))
        centres = np.zeros((len(polygons), 2))
        radii = np.zeros(len(polygons))
        for i, v in enumerate(polygons):
            e = np.roll(v, -1, axis=0) - v
            n = np.stack([e[:, 1], -e[:, 0]], axis=1)
            n /= np.linalg.norm(n, axis=1, keepdims=True)
            c = np.einsum("kd,kd->k", n, v) - EPS_M
            normals[i, : len(v)], normals[i, len(v):] = n, n[-1]
            offsets[i, : len(v)], offsets[i, len(v):] = c, c[-1]
            boxes[i] = (*v.min(axis=0), *v.max(axis=0))
            centres[i] = (boxes[i, :2] + boxes[i, 2:]) / 2.0
            radii[i] = np.hypot(*(v - centres[i]).T).max()
        return cls(polygons, normals, offsets, boxes, centres, radii)

    def __len__(self) -> int:
        return len(self.vertices)

    def containing(self, points: np.ndarray, owner: np.ndarray | None = None) -> np.ndarray:
        """For (N, 2) points, whether each lies in the interior of some polygon (other than
        its ``owner``, an index per point, -1 for none)."""
        inside = np.zeros(len(points), dtype=bool)
        if not len(self) or not len(points):
            return inside
        b = self.boxes
        for start in range(0, len(points), 2048):
            pts = points[start:start + 2048]
            meet = ((pts[:, None, 0] > b[None, :, 0]) & (pts[:, None, 0] < b[None, :, 2])
                    & (pts[:, None, 1] > b[None, :, 1]) & (pts[:, None, 1] < b[None, :, 3]))
            if owner is not None:
                own = owner[start:start + 2048]
                meet[own >= 0, own[own >= 0]] = False
            i, p = np.nonzero(meet)
            if not i.size:
                continue
            depth = np.einsum("qkd,qd->qk", self.normals[p], pts[i]) - self.offsets[p]
            hit = np.all(depth < 0.0, axis=1)
            inside[start + i[hit]] = True
        return inside

    def blocked(self, a: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """For segments from ``a`` (2,) to each of (M, 2) ``targets``, whether it crosses the
        interior of some polygon."""
        out = np.zeros(len(targets), dtype=bool)
        if not len(self) or not len(targets):
            return out
        lo, hi = np.minimum(a, targets), np.maximum(a, targets)
        b = self.boxes
        meet = ((lo[:, None, 0] < b[None, :, 2]) & (hi[:, None, 0] > b[None, :, 0])
                & (lo[:, None, 1] < b[None, :, 3]) & (hi[:, None, 1] > b[None, :, 1]))
        j, p = np.nonzero(meet)
        if not j.size:
            return out
        # ... and that pass within its bounding circle
        d = targets[j] - a
        rel = self.centres[p] - a
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.nan_to_num(np.einsum("qd,qd->q", rel, d) / np.einsum("qd,qd->q", d, d))
        t = np.clip(t, 0.0, 1.0)
        gap = rel - t[:, None] * d
        near = np.einsum("qd,qd->q", gap, gap) < self.radii[p] ** 2
        j, p, d = j[near], p[near], d[near]
        if not j.size:
            return out
        # points a + t (target - a), t in [0, 1], inside polygon p: num > t den on every edge
        num = self.offsets[p] - self.normals[p] @ a
        den = np.einsum("qkd,qd->qk", self.normals[p], d)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = num / den
        t_lo = np.max(np.where(den < 0.0, ratio, -np.inf), axis=1, initial=0.0)
        t_hi = np.min(np.where(den > 0.0, ratio, np.inf), axis=1, initial=1.0)
        parallel_ok = np.all((den != 0.0) | (num > 0.0), axis=1)
        hit = parallel_ok & (t_lo < t_hi)
        out[j[hit]] = True
        return out


# --- the shortest path -----------------------------------------------------------------------


def disc_shortest_path(
    polygons: Sequence[np.ndarray],
    start: Sequence[float],
    end: Sequence[float],
    *,
    limits: tuple[tuple[float, float], tuple[float, float]] | None = None,
    within: float | None = None,
    deadline: float | None = None,
) -> float | None:
    """The length (m) of the shortest path from ``start`` to ``end`` (x, y; m) that crosses
    the interior of none of the convex ``polygons`` (each (K, 2) vertices, counter-clockwise)
    and bends only inside ``limits`` ``((xmin, ymin), (xmax, ymax))``; None if there is none.

    Polygons containing ``start`` or ``end`` are left out. With ``within`` (m), only paths
    no longer than it are searched (None if there is none that short).

    Raises:
        TimeoutError: ``deadline`` (a ``time.perf_counter()`` value) passed first.
    """
    a = np.asarray(start, dtype=float)[:2]
    b = np.asarray(end, dtype=float)[:2]
    straight = float(np.hypot(*(b - a)))
    if straight <= 1e-12:
        return 0.0
    limit = math.inf if within is None else float(within)
    if straight > limit:
        return None
    polys = _Polygons.of(polygons)
    keep = np.ones(len(polys), dtype=bool)
    if len(polys):
        for point in (a, b):
            meet = ((point[0] > polys.boxes[:, 0]) & (point[0] < polys.boxes[:, 2])
                    & (point[1] > polys.boxes[:, 1]) & (point[1] < polys.boxes[:, 3]))
            for p in np.flatnonzero(meet):
                if np.all(polys.normals[p] @ point - polys.offsets[p] < 0.0):
                    keep[p] = False
        if math.isfinite(limit):  # polygons whose box misses the ellipse cannot matter
            keep &= _box_distance(polys.boxes, a) + _box_distance(polys.boxes, b) <= limit
    if not keep.all():
        polys = _Polygons.of([v for v, k in zip(polys.vertices, keep) if k])
    if not polys.blocked(a, b[None])[0]:
        return straight
    nodes, prev, nxt = _vertices(polys, a, b, limits, limit)
    return _astar(polys, nodes, prev, nxt, limit, deadline)


def _box_distance(boxes: np.ndarray, point: np.ndarray) -> np.ndarray:
    dx = np.maximum(np.maximum(boxes[:, 0] - point[0], point[0] - boxes[:, 2]), 0.0)
    dy = np.maximum(np.maximum(boxes[:, 1] - point[1], point[1] - boxes[:, 3]), 0.0)
    return np.hypot(dx, dy)


def _vertices(polys: _Polygons, a: np.ndarray, b: np.ndarray, limits, limit: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The graph's nodes (N + 2, 2): the polygon vertices a shortest path may bend at, then
    ``a`` and ``b``; and each vertex's neighbours on its polygon (N, 2) twice."""
    if not len(polys):
        empty = np.zeros((0, 2))
        return np.stack([a, b]), empty, empty
    points = np.concatenate(polys.vertices)
    prev = np.concatenate([np.roll(v, 1, axis=0) for v in polys.vertices])
    nxt = np.concatenate([np.roll(v, -1, axis=0) for v in polys.vertices])
    owner = np.repeat(np.arange(len(polys)), [len(v) for v in polys.vertices])
    keep = np.ones(len(points), dtype=bool)
    if limits is not None:
        (x0, y0), (x1, y1) = limits
        keep &= ((points[:, 0] >= x0 - 1e-9) & (points[:, 0] <= x1 + 1e-9)
                 & (points[:, 1] >= y0 - 1e-9) & (points[:, 1] <= y1 + 1e-9))
    if math.isfinite(limit):
        keep &= np.hypot(*(points - a).T) + np.hypot(*(points - b).T) <= limit
    idx = np.flatnonzero(keep)
    idx = idx[~polys.containing(points[idx], owner[idx])]
    return np.concatenate([points[idx], a[None], b[None]]), prev[idx], nxt[idx]


def _astar(polys: _Polygons, nodes: np.ndarray, prev: np.ndarray, nxt: np.ndarray, limit: float,
           deadline: float | None) -> float | None:
    """A* over the lazily built, tangent-pruned visibility graph of ``nodes`` (the vertices,
    then the start, then the end); the end's distance, or None."""
    count = len(nodes)
    start, end = count - 2, count - 1
    vertex_count = count - 2
    to_prev, to_next = prev - nodes[:vertex_count], nxt - nodes[:vertex_count]
    heuristic = np.hypot(*(nodes - nodes[end]).T)
    cost = np.full(count, np.inf)
    cost[start] = 0.0
    parent = np.full(count, -1)
    closed = np.zeros(count, dtype=bool)
    heap = [(heuristic[start], start)]
    slack = 1e-9 * max(1.0, heuristic[start])
    expanded = 0
    while heap:
        _, u = heapq.heappop(heap)
        if closed[u]:
            continue
        if u == end:
            return float(cost[end])
        closed[u] = True
        expanded += 1
        if deadline is not None and expanded % 64 == 0 and time.perf_counter() >= deadline:
            raise TimeoutError(f"walk bound: time limit reached after {expanded} expansions")
        d = nodes - nodes[u]
        dist = np.hypot(d[:, 0], d[:, 1])
        reach = cost[u] + dist
        open_ = ~closed & (reach < cost - slack) & (reach + heuristic <= limit + slack)
        # a shortest path leaves a vertex tangent to its polygon, turning round it: the
        # polygon on the side it arrived with, on the inside of the turn (every shortest
        # path is taut; of two equally short arrivals the other is taut too)
        if u < vertex_count:
            cross_p = d[:, 0] * to_prev[u, 1] - d[:, 1] * to_prev[u, 0]
            cross_n = d[:, 0] * to_next[u, 1] - d[:, 1] * to_next[u, 0]
            arrive = nodes[u] - nodes[parent[u]]
            side = np.sign(arrive[0] * to_prev[u, 1] - arrive[1] * to_prev[u, 0]
                           + arrive[0] * to_next[u, 1] - arrive[1] * to_next[u, 0])
            if side != 0.0:
                turn = arrive[0] * d[:, 1] - arrive[1] * d[:, 0]
                open_ &= (cross_p * side >= -1e-12) & (cross_n * side >= -1e-12) & (turn * side >= -1e-12)
            else:
                open_ &= cross_p * cross_n >= -1e-12
        # ... and reaches one tangent to its polygon
        cross_p = d[:vertex_count, 0] * to_prev[:, 1] - d[:vertex_count, 1] * to_prev[:, 0]
        cross_n = d[:vertex_count, 0] * to_next[:, 1] - d[:vertex_count, 1] * to_next[:, 0]
        open_[:vertex_count] &= cross_p * cross_n >= -1e-12
        candidates = np.flatnonzero(open_)
        if not candidates.size:
            continue
        seen = candidates[~polys.blocked(nodes[u], nodes[candidates])]
        cost[seen] = reach[seen]
        parent[seen] = u
        for node, f in zip(seen.tolist(), (reach[seen] + heuristic[seen]).tolist()):
            heapq.heappush(heap, (f, node))
    return None


# --- the plan's walks -----------------------------------------------------------------------


def inscribed_radius(footprint: tuple[float, float]) -> float:
    """The radius (m) of the disc inscribed in a ``length`` x ``width`` walking footprint."""
    return min(float(footprint[0]), float(footprint[1])) / 2.0


def path_length(path: BasePath) -> float:
    """The xy length (m) of a base path's straight pieces."""
    xy = np.asarray(path, dtype=float)[:, :2]
    return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


@dataclass(frozen=True, slots=True)
class WalkBound:
    """One walk of a plan.

    Attributes:
        step: its index in ``plan.steps``.
        walked_m: the xy length of its path (m).
        bound_m: the lower bound on it (m).
    """

    step: int
    walked_m: float
    bound_m: float

    @property
    def ratio(self) -> float | None:
        """``walked_m / bound_m``, or None for a walk whose bound is under `MIN_BOUND_M`."""
        return self.walked_m / self.bound_m if self.bound_m >= MIN_BOUND_M else None


@dataclass(frozen=True, slots=True)
class WalkEfficiency:
    """The walks of a plan and their bounds.

    Attributes:
        walks: each walk, in plan order.
        time_s: wall-clock seconds the bounds took.
    """

    walks: tuple[WalkBound, ...]
    time_s: float = 0.0

    @property
    def walked_m(self) -> float:
        return sum(w.walked_m for w in self.walks)

    @property
    def bound_m(self) -> float:
        return sum(w.bound_m for w in self.walks)

    @property
    def efficiency(self) -> float | None:
        """Summed walked lengths / summed bounds (>= 1), None when the bound is 0."""
        bound = self.bound_m
        return self.walked_m / bound if bound > 0.0 else None

    @property
    def worst(self) -> float | None:
        """The largest ratio of a walk whose bound is at least `MIN_BOUND_M`, or None."""
        ratios = [w.ratio for w in self.walks if w.ratio is not None]
        return max(ratios) if ratios else None


def walk_efficiency(plan: Plan, scene, *, radius: float | None = None,
                    deadline: float | None = None) -> WalkEfficiency:
    """The bound of every walk of a solved ``plan`` in ``scene`` (see the module's docstring).

    Args:
        plan: the plan; its displacements move the objects for the walks after them.
        scene: the `envmanip_tamp.world.scene.Scene` it was made for.
        radius: the disc's radius (m); default: inscribed in ``scene.robot.footprint``.
        deadline: a ``time.perf_counter()`` value to stop at.

    Raises:
        TimeoutError: ``deadline`` passed first.
    """
    started = time.perf_counter()
    disc = (inscribed_radius(scene.robot.footprint) if radius is None else float(radius)) - RADIUS_SLACK_M
    disc = max(disc, 0.0)
    fixed = [inflated_polygon(Footprint.of_shape(f.shape, f.pose), disc) for f in scene.fixed]
    (x0, y0), (x1, y1) = scene.bounds
    limits = ((x0 + disc, y0 + disc), (x1 - disc, y1 - disc))
    poses = {obj.name: tuple(obj.pose.as_tuple()) for obj in scene.movable}
    grown: dict[tuple[str, tuple[float, float, float]], np.ndarray] = {}

    def movable(ignore: str | None) -> Iterable[np.ndarray]:
        for obj in scene.movable:
            if obj.name == ignore:
                continue
            key = (obj.name, poses[obj.name])
            if key not in grown:
                grown[key] = inflated_polygon(obj.footprint(Pose2D.of(poses[obj.name])), disc)
            yield grown[key]

    walks = []
    for i, step in enumerate(plan.steps):
        if not isinstance(step, (WalkStep, *MOVING_STEPS)):
            continue
        carried = step.object if isinstance(step, MOVING_STEPS) else None
        walked = path_length(step.path)
        polygons = [*fixed, *movable(carried)]
        first, last = step.path[0][:2], step.path[-1][:2]
        margin = 1e-3 + 1e-3 * walked  # the walk is a path of S; a little room for rounding
        bound = disc_shortest_path(polygons, first, last, limits=limits, within=walked + margin,
                                   deadline=deadline)
        if bound is None:
            bound = disc_shortest_path(polygons, first, last, limits=limits, deadline=deadline)
        if bound is None:
            bound = math.hypot(last[0] - first[0], last[1] - first[1])
            log.warning("walk bound: no path for step %d in the grown obstacles; the straight line "
                        "(%.3f m) is its bound", i, bound)
        walks.append(WalkBound(i, walked, bound))
        if isinstance(step, MOVING_STEPS):
            poses[step.object] = tuple(step.to_pose)
    return WalkEfficiency(tuple(walks), time.perf_counter() - started)

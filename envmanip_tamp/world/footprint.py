"""Exact 2-D footprints on the floor and their overlap tests, in pure Python.

Footprints are convex polygons (boxes, the robot's walking rectangle) or disks
(cylinders). Overlap is decided by the separating axis theorem. This module is
what scene validation uses, and the geometry of the pure-Python test world; the
planner's fast queries go through the FCL backend, which agrees with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.world.shapes import Box, Cylinder, Pose2D, Shape


@dataclass(frozen=True, slots=True, eq=False)
class Footprint:
    """A convex region of the floor: a polygon (``vertices``, CCW) or a disk.

    Exactly one of ``vertices`` (an (N, 2) array) or ``radius`` is set; ``centre``
    is the polygon's or disk's centre (m).
    """

    centre: tuple[float, float]
    vertices: np.ndarray | None = None
    radius: float | None = None

    @classmethod
    def rectangle(cls, pose: Pose2D, length: float, width: float) -> Footprint:
        """A ``length`` (along ``pose.yaw``) x ``width`` rectangle centred on the pose."""
        corners = Box((length, width, 1.0)).footprint_corners()
        return cls((pose.x, pose.y), pose.transform_points(corners))

    @classmethod
    def disk(cls, x: float, y: float, radius: float) -> Footprint:
        return cls((x, y), radius=radius)

    @classmethod
    def of_shape(cls, shape: Shape, pose: Pose2D) -> Footprint:
        """The floor footprint of a shape standing at ``pose``."""
        if isinstance(shape, Cylinder):
            return cls.disk(pose.x, pose.y, shape.radius)
        return cls.rectangle(pose, shape.size[0], shape.size[1])

    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds ``(xmin, ymin, xmax, ymax)`` (m)."""
        if self.vertices is None:
            x, y = self.centre
            r = float(self.radius)
            return (x - r, y - r, x + r, y + r)
        lo = self.vertices.min(axis=0)
        hi = self.vertices.max(axis=0)
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def inside_rectangle(self, lower: tuple[float, float], upper: tuple[float, float], tol: float = 1e-6) -> bool:
        """True if the footprint lies within the axis-aligned rectangle."""
        xmin, ymin, xmax, ymax = self.bounds()
        return (
            xmin >= lower[0] - tol and ymin >= lower[1] - tol and xmax <= upper[0] + tol and ymax <= upper[1] + tol
        )

    def contains_points(self, points: np.ndarray) -> np.ndarray:
        """For (N, 2) points (m), a boolean array: which lie in the footprint."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if self.vertices is None:
            return np.hypot(points[:, 0] - self.centre[0], points[:, 1] - self.centre[1]) <= float(self.radius)
        v = self.vertices
        edges = np.roll(v, -1, axis=0) - v
        rel = points[:, None, :] - v[None, :, :]
        cross = edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]
        return np.all(cross >= -1e-12, axis=1)

    def contains_point(self, x: float, y: float) -> bool:
        return bool(self.contains_points(np.array([[x, y]]))[0])


def _axes(vertices: list[list[float]]) -> list[tuple[float, float]]:
    """Unit edge normals of a polygon (plain floats: faster than numpy for a few vertices)."""
    out = []
    n = len(vertices)
    for k in range(n):
        x0, y0 = vertices[k]
        x1, y1 = vertices[(k + 1) % n]
        ex, ey = x1 - x0, y1 - y0
        norm = math.hypot(ex, ey)
        if norm > 1e-12:
            out.append((ey / norm, -ex / norm))
    return out


def _interval(fp: Footprint, verts: list[list[float]] | None, ax: float, ay: float) -> tuple[float, float]:
    if verts is None:
        c = fp.centre[0] * ax + fp.centre[1] * ay
        r = float(fp.radius)
        return c - r, c + r
    proj = [x * ax + y * ay for x, y in verts]
    return min(proj), max(proj)


def separation(a: Footprint, b: Footprint) -> float:
    """A lower bound on the distance between two footprints; <= 0 means they overlap.

    For two disks it is the exact distance; for polygons it is the largest gap along
    a separating axis (exact distance when the closest features are edges, and never
    larger than the true distance), so ``separation > tol`` proves clearance ``tol``.
    """
    if a.vertices is None and b.vertices is None:
        d = math.hypot(a.centre[0] - b.centre[0], a.centre[1] - b.centre[1])
        return d - float(a.radius) - float(b.radius)
    va = a.vertices.tolist() if a.vertices is not None else None
    vb = b.vertices.tolist() if b.vertices is not None else None
    axes: list[tuple[float, float]] = []
    for verts in (va, vb):
        if verts is not None:
            axes.extend(_axes(verts))
    if va is None or vb is None:
        # the axis from the disk's centre to the polygon's closest vertex
        disk, verts = (a, vb) if va is None else (b, va)
        cx, cy = disk.centre
        px, py = min(verts, key=lambda v: (v[0] - cx) ** 2 + (v[1] - cy) ** 2)
        n = math.hypot(px - cx, py - cy)
        if n > 1e-12:
            axes.append(((px - cx) / n, (py - cy) / n))
    best = -math.inf
    for ax, ay in axes:
        amin, amax = _interval(a, va, ax, ay)
        bmin, bmax = _interval(b, vb, ax, ay)
        best = max(best, bmin - amax, amin - bmax)
    return best


def rectangle_gaps(centres: np.ndarray, axes: np.ndarray, half: np.ndarray, corners: np.ndarray, *,
                   disk_centres: np.ndarray | None = None, radius: float = 0.0,
                   vertices: np.ndarray | None = None) -> np.ndarray:
    """`separation`, vectorised over pairs: the largest separating-axis gap (m; <= 0 when they
    overlap) between each of ``n`` rectangles and its partner, a disk or a convex polygon.

    Rectangles: ``centres`` (n, 2), unit ``axes`` (n, 2, 2) (rows: along, across), ``half``
    its half extents (2,), ``corners`` (n, 4, 2). Partners: disks of ``radius`` at
    ``disk_centres`` (n, 2), or polygons of ``vertices`` (n, K, 2), counter-clockwise. The axes
    are `separation`'s: both shapes' edge normals, and for a disk the axis to the rectangle's
    nearest corner (left out where the disk's centre is on that corner)."""

    def rect_interval(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        centre = np.einsum("nd,nkd->nk", centres, axis)
        reach = (half[0] * np.abs(np.einsum("nd,nkd->nk", axes[:, 0], axis))
                 + half[1] * np.abs(np.einsum("nd,nkd->nk", axes[:, 1], axis)))
        return centre - reach, centre + reach

    if vertices is None:
        diffs = corners - disk_centres[:, None, :]
        closest = diffs[np.arange(len(centres)), np.argmin(np.einsum("nid,nid->ni", diffs, diffs), axis=1)]
        norm = np.linalg.norm(closest, axis=1, keepdims=True)
        extra = np.where(norm > 1e-12, closest / np.maximum(norm, 1e-300), axes[:, 0])
        axis = np.concatenate([axes, extra[:, None, :]], axis=1)  # (n, 3, 2)
        amin, amax = rect_interval(axis)
        c = np.einsum("nd,nkd->nk", disk_centres, axis)
        gap = np.maximum(c - radius - amax, amin - (c + radius))
        if np.any(norm <= 1e-12):  # the disk's centre on a corner: the rectangle's own axes only
            gap[norm[:, 0] <= 1e-12, 2] = -np.inf
        return gap.max(axis=1)
    edges = np.roll(vertices, -1, axis=1) - vertices
    normals = np.stack([edges[..., 1], -edges[..., 0]], axis=2)
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    axis = np.concatenate([axes, normals], axis=1)  # (n, 2 + K, 2)
    amin, amax = rect_interval(axis)
    proj = np.einsum("nmd,nkd->nkm", vertices, axis)
    return np.maximum(proj.min(axis=2) - amax, amin - proj.max(axis=2)).max(axis=1)


def overlaps(a: Footprint, b: Footprint, tol: float = 1e-3) -> bool:
    """True if the footprints overlap by more than ``tol`` (m); touching is allowed."""
    return separation(a, b) < -tol


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points (m), counter-clockwise, collinear points dropped (the one hull
    of the package: support polygons, ZMP polygons, carried bodies' turned parts).

    Andrew's monotone chain; ``points`` has shape (N, 2).
    """
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, dtype=float)})
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o, a, b) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(sequence):
        hull: list[tuple[float, float]] = []
        for p in sequence:
            while len(hull) >= 2 and cross(hull[-2], hull[-1], p) <= 0.0:
                hull.pop()
            hull.append(p)
        return hull

    lower, upper = chain(pts), chain(reversed(pts))
    return np.array(lower[:-1] + upper[:-1], dtype=float)

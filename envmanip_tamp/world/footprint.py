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
    def rectangle(cls, pose: Pose2D, length: float, width: float) -> "Footprint":
        """A ``length`` (along ``pose.yaw``) x ``width`` rectangle centred on the pose."""
        corners = Box((length, width, 1.0)).footprint_corners()
        return cls((pose.x, pose.y), pose.transform_points(corners))

    @classmethod
    def disk(cls, x: float, y: float, radius: float) -> "Footprint":
        return cls((x, y), radius=radius)

    @classmethod
    def of_shape(cls, shape: Shape, pose: Pose2D) -> "Footprint":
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


def _project(fp: Footprint, axis: np.ndarray) -> tuple[float, float]:
    if fp.vertices is None:
        c = float(np.dot(fp.centre, axis))
        return c - float(fp.radius), c + float(fp.radius)
    p = fp.vertices @ axis
    return float(p.min()), float(p.max())


def _edge_normals(vertices: np.ndarray) -> np.ndarray:
    edges = np.roll(vertices, -1, axis=0) - vertices
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    return normals / np.linalg.norm(normals, axis=1, keepdims=True)


def separation(a: Footprint, b: Footprint) -> float:
    """A lower bound on the distance between two footprints; <= 0 means they overlap.

    For two disks it is the exact distance; for polygons it is the largest gap along
    a separating axis (exact distance when the closest features are edges, and never
    larger than the true distance), so ``separation > tol`` proves clearance ``tol``.
    """
    if a.vertices is None and b.vertices is None:
        d = math.hypot(a.centre[0] - b.centre[0], a.centre[1] - b.centre[1])
        return d - float(a.radius) - float(b.radius)
    axes = []
    for fp in (a, b):
        if fp.vertices is not None:
            axes.append(_edge_normals(fp.vertices))
    polygon = a if a.vertices is not None else b
    other = b if polygon is a else a
    if other.vertices is None:
        # The axis from the disk centre to the polygon's closest vertex.
        diffs = polygon.vertices - np.array(other.centre)
        closest = diffs[np.argmin(np.einsum("ij,ij->i", diffs, diffs))]
        n = np.linalg.norm(closest)
        if n > 1e-12:
            axes.append((closest / n)[None, :])
    best = -math.inf
    for axis in np.concatenate(axes):
        amin, amax = _project(a, axis)
        bmin, bmax = _project(b, axis)
        gap = max(bmin - amax, amin - bmax)
        best = max(best, gap)
    return best


def overlaps(a: Footprint, b: Footprint, tol: float = 1e-3) -> bool:
    """True if the footprints overlap by more than ``tol`` (m); touching is allowed."""
    return separation(a, b) < -tol

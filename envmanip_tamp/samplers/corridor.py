"""The floor the robot sweeps walking along a path: its corridor (paper VII-A).

A displaced object must not land on the walking path it was moved to clear (the paper keeps
goal locations of displaced objects off the collision-free walking path), nor on the paths
later steps of the plan walk. `Corridor` answers "does this footprint touch the floor the
robot sweeps along this path?": the ``path-collides`` test of the symbolic layer and the
filter of the displacement location search.

The corridor is the robot's footprint rectangle at poses sampled along the path so densely
that no footprint point moves more than ``step_m`` between two of them
(`envmanip_tamp.samplers.walking_path.densify`), each rectangle grown by ``margin_m +
step_m / 2`` on every side. Every point the robot sweeps lies within ``step_m / 2`` of a
sampled footprint, so the corridor contains the swept floor grown by ``margin_m``.

Overlap is the separating axis test of `envmanip_tamp.world.footprint` (same axes, same
tolerance), vectorised over the sampled rectangles after a bounding-box prefilter.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.samplers.base import Outcome
from envmanip_tamp.samplers.walking_path import CHECK_STEP, WalkingPath, densify
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Box, Cylinder, Pose2D, Shape

OVERLAP_TOLERANCE = 1e-3
"""Footprints may touch the corridor or overlap it by up to this much (m), as in scene
validation (`envmanip_tamp.world.footprint.overlaps`)."""


@dataclass(frozen=True, slots=True, eq=False)
class Corridor:
    """The robot's footprint (``length`` along the heading x ``width``, m, already grown by
    ``margin_m + step_m / 2``) at the (N, 3) ``poses`` ``(x, y, yaw)`` along a path.

    Build it with `Corridor.along`. ``centres`` (N, 2), ``axes`` (N, 2, 2) (heading and
    across, unit rows), ``corners`` (N, 4, 2) and ``boxes`` (N, 4) ``(xmin, ymin, xmax,
    ymax)`` are precomputed for the overlap tests.
    """

    poses: np.ndarray
    length: float
    width: float
    margin_m: float
    step_m: float
    centres: np.ndarray
    axes: np.ndarray
    corners: np.ndarray
    boxes: np.ndarray

    @classmethod
    def along(
        cls,
        path: WalkingPath | np.ndarray,
        footprint: tuple[float, float],
        *,
        margin_m: float = 0.0,
        step_m: float = CHECK_STEP,
    ) -> Corridor:
        """The corridor of ``path`` for a ``(length, width)`` (m) footprint, grown by
        ``margin_m`` (m), sampled every ``step_m`` (m) of footprint motion."""
        length, width = float(footprint[0]), float(footprint[1])
        radius = math.hypot(length, width) / 2.0
        return cls.of_poses(densify(path, step_m, radius), (length, width), margin_m=margin_m, step_m=step_m)

    @classmethod
    def of_poses(cls, poses: np.ndarray, footprint: tuple[float, float], *, margin_m: float = 0.0,
                 step_m: float = CHECK_STEP) -> Corridor:
        """The corridor of already dense (N, 3) ``poses`` (see the module docstring)."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        grow = margin_m + step_m / 2.0
        length, width = float(footprint[0]) + 2.0 * grow, float(footprint[1]) + 2.0 * grow
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        u = np.stack([c, s], axis=1)
        v = np.stack([-s, c], axis=1)
        centres = poses[:, :2].copy()
        hx, hy = length / 2.0, width / 2.0
        signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])  # CCW, as Box corners
        corners = (centres[:, None, :] + signs[None, :, 0:1] * hx * u[:, None, :]
                   + signs[None, :, 1:2] * hy * v[:, None, :])
        boxes = np.concatenate([corners.min(axis=1), corners.max(axis=1)], axis=1)
        return cls(poses, length, width, float(margin_m), float(step_m), centres, np.stack([u, v], axis=1),
                   corners, boxes)

    @classmethod
    def merged(cls, corridors: Sequence[Corridor]) -> Corridor:
        """One corridor of several with the same footprint and growth (a plan's later walks)."""
        if not corridors:
            raise ValueError("merged() needs at least one corridor")
        first = corridors[0]
        for other in corridors[1:]:
            if (other.length, other.width) != (first.length, first.width):
                raise ValueError("corridors of different footprints or margins cannot be merged")
        def joined(attribute: str) -> np.ndarray:
            return np.concatenate([getattr(c, attribute) for c in corridors])

        return cls(joined("poses"), first.length, first.width, first.margin_m, first.step_m,
                   joined("centres"), joined("axes"), joined("corners"), joined("boxes"))

    def __len__(self) -> int:
        return len(self.poses)

    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds ``(xmin, ymin, xmax, ymax)`` (m) of the whole corridor."""
        lo = self.boxes[:, :2].min(axis=0)
        hi = self.boxes[:, 2:].max(axis=0)
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def footprints(self) -> list[Footprint]:
        """The corridor's rectangles as footprints (for drawing and brute-force checks)."""
        return [Footprint.rectangle(Pose2D(float(x), float(y), float(t)), self.length, self.width)
                for x, y, t in self.poses]

    def separations(self, footprint: Footprint) -> np.ndarray:
        """`envmanip_tamp.world.footprint.separation` of ``footprint`` from each rectangle
        (m; <= 0 overlapping), +inf for rectangles the bounding boxes already separate."""
        out = np.full(len(self.poses), np.inf)
        xmin, ymin, xmax, ymax = footprint.bounds()
        b = self.boxes
        near = np.flatnonzero((b[:, 0] <= xmax) & (b[:, 2] >= xmin) & (b[:, 1] <= ymax) & (b[:, 3] >= ymin))
        if near.size:
            out[near] = _separations(self, near, footprint)
        return out

    def overlapping(self, footprint: Footprint, tol: float = OVERLAP_TOLERANCE) -> np.ndarray:
        """Indices of the corridor's poses whose rectangle ``footprint`` overlaps by more than
        ``tol`` (m)."""
        return np.flatnonzero(self.separations(footprint) < -tol)

    def overlaps(self, footprint: Footprint, tol: float = OVERLAP_TOLERANCE) -> bool:
        """Whether ``footprint`` overlaps the corridor by more than ``tol`` (m)."""
        return bool(np.any(self.separations(footprint) < -tol))


NEAREST_FIRST = 4
"""Corridor rectangles nearest to a footprint tested before all those within reach."""


def shape_overlaps(corridor: Corridor, shape: Shape, poses: np.ndarray, tol: float = OVERLAP_TOLERANCE,
                   tree=None) -> np.ndarray:
    """For (M, 3) object poses ``(x, y, yaw)``, whether ``shape``'s footprint there overlaps
    ``corridor`` by more than ``tol`` (m): `Corridor.overlaps` of each footprint, in one
    vectorised pass (only the corridor rectangles whose centres are near enough to touch are
    tested). ``tree``: a `scipy.spatial.cKDTree` of ``corridor.centres``, if the caller keeps one."""
    from scipy.spatial import cKDTree

    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    out = np.zeros(len(poses), dtype=bool)
    if not len(poses) or not len(corridor):
        return out
    tree = cKDTree(corridor.centres) if tree is None else tree
    reach = math.hypot(corridor.length, corridor.width) / 2.0 + shape.footprint_radius() + 1e-3
    # Most footprints that touch the corridor touch one of its nearest rectangles: test
    # those first, then every rectangle within reach for the footprints still clear.
    k = min(NEAREST_FIRST, len(corridor))
    _, nearest = tree.query(poses[:, :2], k=k)
    nearest = np.asarray(nearest).reshape(len(poses), k)
    ci = np.repeat(np.arange(len(poses)), k)
    out[np.unique(ci[_pair_overlaps(corridor, shape, poses, ci, nearest.ravel(), tol)])] = True
    rest = np.flatnonzero(~out)
    if not rest.size:
        return out
    pairs = cKDTree(poses[rest, :2]).sparse_distance_matrix(tree, reach, output_type="ndarray")
    if not len(pairs):
        return out
    ci, ri = rest[pairs["i"].astype(np.int64)], pairs["j"].astype(np.int64)
    out[np.unique(ci[_pair_overlaps(corridor, shape, poses, ci, ri, tol)])] = True
    return out


def _pair_overlaps(corridor: Corridor, shape: Shape, poses: np.ndarray, ci: np.ndarray, ri: np.ndarray,
                   tol: float) -> np.ndarray:
    """For pairs (footprint ``ci`` at ``poses[ci]``, corridor rectangle ``ri``), whether they
    overlap by more than ``tol`` (the separating axes of `_separations`)."""
    centres, axes, corners = corridor.centres[ri], corridor.axes[ri], corridor.corners[ri]
    half = np.array([corridor.length / 2.0, corridor.width / 2.0])

    def rect_interval(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        centre = np.einsum("nd,nkd->nk", centres, axis)
        reach_ = (half[0] * np.abs(np.einsum("nd,nkd->nk", axes[:, 0], axis))
                  + half[1] * np.abs(np.einsum("nd,nkd->nk", axes[:, 1], axis)))
        return centre - reach_, centre + reach_

    if isinstance(shape, Cylinder):
        centre = poses[ci, :2]
        diffs = corners - centre[:, None, :]
        closest = diffs[np.arange(len(ci)), np.argmin(np.einsum("nid,nid->ni", diffs, diffs), axis=1)]
        norm = np.linalg.norm(closest, axis=1, keepdims=True)
        extra = np.where(norm > 1e-12, closest / np.maximum(norm, 1e-300), axes[:, 0])
        axis = np.concatenate([axes, extra[:, None, :]], axis=1)
        amin, amax = rect_interval(axis)
        c = np.einsum("nd,nkd->nk", centre, axis)
        gap = np.maximum(c - shape.radius - amax, amin - (c + shape.radius))
        if np.any(norm <= 1e-12):
            gap[norm[:, 0] <= 1e-12, 2] = -np.inf
    else:
        local = Box(shape.size).footprint_corners()                      # (4, 2), CCW
        yaw = poses[:, 2]
        cos, sin = np.cos(yaw), np.sin(yaw)
        rotation = np.stack([np.stack([cos, -sin], axis=1), np.stack([sin, cos], axis=1)], axis=1)
        vertices = np.einsum("kd,med->mke", local, rotation) + poses[:, None, :2]   # (M, 4, 2)
        v = vertices[ci]
        edges = np.roll(v, -1, axis=1) - v
        normals = np.stack([edges[..., 1], -edges[..., 0]], axis=2)
        normals /= np.linalg.norm(normals, axis=2, keepdims=True)
        axis = np.concatenate([axes, normals], axis=1)                    # (n, 6, 2)
        amin, amax = rect_interval(axis)
        proj = np.einsum("nmd,nkd->nkm", v, axis)
        gap = np.maximum(proj.min(axis=2) - amax, amin - proj.max(axis=2))
    return gap.max(axis=1) < -tol


def _separations(corridor: Corridor, idx: np.ndarray, fp: Footprint) -> np.ndarray:
    """Separating-axis gaps (the axes `envmanip_tamp.world.footprint.separation` uses) between
    ``fp`` and the corridor rectangles ``idx``."""
    centres = corridor.centres[idx]
    axes = corridor.axes[idx]  # (n, 2, 2): rows u, v
    half = np.array([corridor.length / 2.0, corridor.width / 2.0])
    corners = corridor.corners[idx]

    def rect_interval(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # axis (n, k, 2) -> projections of each rectangle (n, k)
        centre = np.einsum("nd,nkd->nk", centres, axis)
        reach = (half[0] * np.abs(np.einsum("nd,nkd->nk", axes[:, 0], axis))
                 + half[1] * np.abs(np.einsum("nd,nkd->nk", axes[:, 1], axis)))
        return centre - reach, centre + reach

    if fp.vertices is None:
        centre = np.asarray(fp.centre, dtype=float)
        diffs = corners - centre
        closest = diffs[np.arange(len(idx)), np.argmin(np.einsum("nid,nid->ni", diffs, diffs), axis=1)]
        norm = np.linalg.norm(closest, axis=1, keepdims=True)
        extra = np.where(norm > 1e-12, closest / np.maximum(norm, 1e-300), axes[:, 0])
        axis = np.concatenate([axes, extra[:, None, :]], axis=1)  # (n, 3, 2)
        amin, amax = rect_interval(axis)
        c = np.einsum("d,nkd->nk", centre, axis)
        bmin, bmax = c - float(fp.radius), c + float(fp.radius)
        gap = np.maximum(bmin - amax, amin - bmax)
        if np.any(norm <= 1e-12):  # disk centre on a corner: only the rectangle's own axes
            gap[norm[:, 0] <= 1e-12, 2] = -np.inf
        return gap.max(axis=1)
    v = np.asarray(fp.vertices, dtype=float)
    edges = np.roll(v, -1, axis=0) - v
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    axis = np.concatenate([axes, np.broadcast_to(normals, (len(idx), len(normals), 2))], axis=1)
    amin, amax = rect_interval(axis)
    proj = np.einsum("md,nkd->nkm", v, axis)
    gap = np.maximum(proj.min(axis=2) - amax, amin - proj.max(axis=2))
    return gap.max(axis=1)


def sample_path_collides(corridor: Corridor, footprint: Footprint,
                         tol: float = OVERLAP_TOLERANCE) -> Outcome[bool]:
    """The ``path-collides`` test: whether an object standing on ``footprint`` touches the
    floor the robot sweeps along the corridor's path (always a value, never a failure)."""
    return Outcome.success(corridor.overlaps(footprint, tol))

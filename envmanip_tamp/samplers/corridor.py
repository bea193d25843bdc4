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
from envmanip_tamp.world.footprint import Footprint, rectangle_gaps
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
    overlap by more than ``tol`` (`envmanip_tamp.world.footprint.rectangle_gaps`)."""
    rects = (corridor.centres[ri], corridor.axes[ri], np.array([corridor.length / 2.0, corridor.width / 2.0]),
             corridor.corners[ri])
    if isinstance(shape, Cylinder):
        return rectangle_gaps(*rects, disk_centres=poses[ci, :2], radius=shape.radius) < -tol
    local = Box(shape.size).footprint_corners()  # (4, 2), CCW
    yaw = poses[ci, 2]
    cos, sin = np.cos(yaw), np.sin(yaw)
    rotation = np.stack([np.stack([cos, -sin], axis=1), np.stack([sin, cos], axis=1)], axis=1)
    vertices = np.einsum("kd,med->mke", local, rotation) + poses[ci, None, :2]  # (n, 4, 2)
    return rectangle_gaps(*rects, vertices=vertices) < -tol


def _separations(corridor: Corridor, idx: np.ndarray, fp: Footprint) -> np.ndarray:
    """Separating-axis gaps (`envmanip_tamp.world.footprint.separation`'s) between ``fp`` and
    the corridor rectangles ``idx``."""
    rects = (corridor.centres[idx], corridor.axes[idx], np.array([corridor.length / 2.0, corridor.width / 2.0]),
             corridor.corners[idx])
    if fp.vertices is None:
        centre = np.broadcast_to(np.asarray(fp.centre, dtype=float), (len(idx), 2))
        return rectangle_gaps(*rects, disk_centres=centre, radius=float(fp.radius))
    v = np.asarray(fp.vertices, dtype=float)
    return rectangle_gaps(*rects, vertices=np.broadcast_to(v, (len(idx), *v.shape)))


def sample_path_collides(corridor: Corridor, footprint: Footprint,
                         tol: float = OVERLAP_TOLERANCE) -> Outcome[bool]:
    """The ``path-collides`` test: whether an object standing on ``footprint`` touches the
    floor the robot sweeps along the corridor's path (always a value, never a failure)."""
    return Outcome.success(corridor.overlaps(footprint, tol))

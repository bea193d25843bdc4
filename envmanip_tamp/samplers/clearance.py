"""The clearance field: the cheap companion of the configuration grids used by the
walking-path sampler. `ClearanceField` is the exact distance to the obstacles sampled on a
raster, which bounds every floor point's distance from below and above, so that most validity
checks of the robot's footprint are decided without a collision query (`FootprintFilter`).
`signed_distance` is the exact distance of points to one footprint. Units: m.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from envmanip_tamp.world.footprint import Footprint

CLEARANCE_CAP = 0.6
"""Distances (m) in a `ClearanceField` are capped here: farther counts as this far."""


@dataclass(frozen=True, slots=True, eq=False)
class ClearanceField:
    """Bounds on how far (m) floor points are from the obstacles, the floor outside the
    bounds counting as obstacle.

    ``distance[ix, iy]`` is the exact signed distance (m; negative inside an obstacle, capped
    at `CLEARANCE_CAP`) from the centre of cell ``(ix, iy)`` to the obstacles; cell ``(0, 0)``
    has its lower corner at ``lower``. The distance is 1-Lipschitz, so for any point of a
    cell the true value lies within half a cell diagonal (`slack`) of the cell's.
    """

    lower: tuple[float, float]
    resolution: float
    distance: np.ndarray
    _memo: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def as_list(self) -> list[float]:
        """``distance`` flattened (row ``ix``, then ``iy``) into a Python list, for fast
        scalar lookups; computed once per field."""
        if "list" not in self._memo:
            self._memo["list"] = self.distance.ravel().tolist()
        return self._memo["list"]

    @property
    def slack(self) -> float:
        """The largest error (m) of a distance read from the field: half a cell diagonal."""
        return self.resolution * math.sqrt(2.0) / 2.0

    def lookup(self, points: np.ndarray) -> np.ndarray:
        """The field's distances (m) at (..., 2) points (clamped to the raster)."""
        points = np.asarray(points, dtype=float)
        nx, ny = self.distance.shape
        ix = np.clip(((points[..., 0] - self.lower[0]) / self.resolution).astype(np.int64), 0, nx - 1)
        iy = np.clip(((points[..., 1] - self.lower[1]) / self.resolution).astype(np.int64), 0, ny - 1)
        return self.distance[ix, iy]

    def clearance_bounds(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds (m) on the signed distance from (..., 2) points to the
        obstacles (an upper bound at the cap means only "at least the cap")."""
        d = self.lookup(points)
        return d - self.slack, d + self.slack


def signed_distance(fp: Footprint, points: np.ndarray) -> np.ndarray:
    """Exact signed distance (m) from (N, 2) points to a footprint: negative inside (minus
    the depth below the boundary)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if fp.vertices is None:
        return np.hypot(points[:, 0] - fp.centre[0], points[:, 1] - fp.centre[1]) - float(fp.radius)
    frame = _rectangle_frame(fp.vertices)
    if frame is not None:
        centre, ux, half = frame
        rel = points - centre
        lx = np.abs(rel @ ux) - half[0]
        ly = np.abs(rel[:, 0] * -ux[1] + rel[:, 1] * ux[0]) - half[1]
        outside = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
        return np.where((lx > 0.0) | (ly > 0.0), outside, np.maximum(lx, ly))
    v = fp.vertices
    edges = np.roll(v, -1, axis=0) - v
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    rel = points[:, None, :] - v[None, :, :]
    outside = np.einsum("nkd,kd->nk", rel, normals).max(axis=1)
    out = outside.copy()
    far = np.flatnonzero(outside > 0.0)
    if far.size:
        r = rel[far]
        t = np.clip(np.einsum("nkd,kd->nk", r, edges) / np.einsum("kd,kd->k", edges, edges), 0.0, 1.0)
        gap = r - t[..., None] * edges[None]
        out[far] = np.sqrt(np.einsum("nkd,nkd->nk", gap, gap).min(axis=1))
    return out


def _rectangle_frame(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Centre, unit first-edge direction and half extents of a 4-vertex rectangle, or None."""
    if len(v) != 4:
        return None
    e0, e1 = v[1] - v[0], v[2] - v[1]
    l0, l1 = float(np.hypot(*e0)), float(np.hypot(*e1))
    if l0 < 1e-12 or l1 < 1e-12 or abs(float(e0 @ e1)) > 1e-9 * l0 * l1:
        return None
    if not np.allclose(v[2] - v[3], e0, atol=1e-9):
        return None
    return v.mean(axis=0), e0 / l0, np.array([l0 / 2.0, l1 / 2.0])


def _distance_patch(fp: Footprint, lower: tuple[float, float], resolution: float, shape: tuple[int, int],
                    cap: float) -> tuple[int, int, np.ndarray] | None:
    """The capped signed distance to ``fp`` on the cells within ``cap`` of its bounds: the
    patch's first cell ``(i0, j0)`` and its values; None if it misses the raster."""
    xmin, ymin, xmax, ymax = fp.bounds()
    nx, ny = shape
    i0 = max(math.floor((xmin - cap - lower[0]) / resolution), 0)
    i1 = min(math.ceil((xmax + cap - lower[0]) / resolution) + 1, nx)
    j0 = max(math.floor((ymin - cap - lower[1]) / resolution), 0)
    j1 = min(math.ceil((ymax + cap - lower[1]) / resolution) + 1, ny)
    if i0 >= i1 or j0 >= j1:
        return None
    xs = lower[0] + (np.arange(i0, i1) + 0.5) * resolution
    ys = lower[1] + (np.arange(j0, j1) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    d = signed_distance(fp, np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(gx.shape)
    return i0, j0, np.minimum(d, cap)


def build_clearance_field(
    obstacles: Iterable[Footprint],
    bounds: tuple[tuple[float, float], tuple[float, float]],
    *,
    resolution: float = 0.02,
    margin: float = 0.5,
    cap: float = CLEARANCE_CAP,
    patches: dict | None = None,
) -> ClearanceField:
    """The `ClearanceField` of ``obstacles`` on the floor rectangle ``bounds`` ``(lower,
    upper)`` (m), at ``resolution`` (m), extending ``margin`` (m) beyond it.

    ``patches``, a dict, caches each obstacle's distance patch by its geometry across calls
    (fields of scenes that differ by a few objects then cost a few array minima)."""
    (x0, y0), (x1, y1) = bounds
    lower = (x0 - margin, y0 - margin)
    nx = math.ceil((x1 - x0 + 2 * margin) / resolution)
    ny = math.ceil((y1 - y0 + 2 * margin) / resolution)
    xs = lower[0] + (np.arange(nx) + 0.5) * resolution
    ys = lower[1] + (np.arange(ny) + 0.5) * resolution
    inside_x = np.minimum(xs - x0, x1 - xs)
    inside_y = np.minimum(ys - y0, y1 - ys)
    distance = np.minimum(np.minimum(inside_x[:, None], inside_y[None, :]), cap)
    for fp in obstacles:
        key = None
        if patches is not None:
            shape = fp.vertices.round(9).tobytes() if fp.vertices is not None else round(float(fp.radius), 9)
            key = (round(fp.centre[0], 9), round(fp.centre[1], 9), shape, lower, resolution, (nx, ny), cap)
            patch = patches.get(key)
        if key is None or patch is None:
            patch = _distance_patch(fp, lower, resolution, (nx, ny), cap)
            if key is not None:
                patches[key] = patch
        if patch is None:
            continue
        i0, j0, values = patch
        view = distance[i0:i0 + values.shape[0], j0:j0 + values.shape[1]]
        np.minimum(view, values, out=view)
    return ClearanceField(lower, resolution, distance)


@dataclass(frozen=True, slots=True, eq=False)
class FootprintFilter:
    """Decides most validity checks of a ``length`` x ``width`` (m) rectangle footprint from a
    `ClearanceField`, without a collision query.

    The rectangle is covered by a row of disks along its longer side: a pose is certainly
    free when every disk lies farther than the field's slack from the obstacles. It
    certainly collides when an obstacle reaches deeper than ``tolerance`` (m) into one of
    the disks inscribed in the rectangle (so a check that allows ``tolerance`` of
    penetration agrees). Other poses are undecided.
    """

    field: ClearanceField
    length: float
    width: float
    tolerance: float = 1e-3
    cover: np.ndarray = field(init=False)
    cover_radius: float = field(init=False)
    inner: np.ndarray = field(init=False)
    inner_radius: float = field(init=False)
    _offsets: np.ndarray = field(init=False, repr=False)
    _free_at: float = field(init=False, repr=False)
    _blocked_at: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        long_side, short_side = max(self.length, self.width), min(self.length, self.width)
        k = max(1, math.ceil(1.5 * long_side / short_side - 1e-9))
        cover = -long_side / 2.0 + (np.arange(k) + 0.5) * long_side / k
        inner_span = (long_side - short_side) / 2.0
        inner = np.linspace(-inner_span, inner_span, k) if k > 1 else np.zeros(1)
        object.__setattr__(self, "cover", cover)
        object.__setattr__(self, "cover_radius", math.hypot(long_side / (2.0 * k), short_side / 2.0))
        object.__setattr__(self, "inner", inner)
        object.__setattr__(self, "inner_radius", short_side / 2.0)
        object.__setattr__(self, "_offsets", np.concatenate([cover, inner])[None, :])
        slack = self.field.slack
        object.__setattr__(self, "_free_at", self.cover_radius + slack + 1e-9)
        object.__setattr__(self, "_blocked_at", self.inner_radius - self.tolerance - slack - 1e-9)

    def classify(self, poses: np.ndarray) -> np.ndarray:
        """For (N, 3) poses ``(x, y, yaw)``, an int8 array: 1 certainly free, 0 certainly
        colliding, -1 undecided."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        f = self.field
        yaw = poses[:, 2:3]
        if self.length >= self.width:  # the long side runs along the heading
            dx, dy = np.cos(yaw), np.sin(yaw)
        else:
            dx, dy = -np.sin(yaw), np.cos(yaw)
        offsets = self._offsets
        inv = 1.0 / f.resolution
        nx, ny = f.distance.shape
        ix = ((poses[:, 0:1] + offsets * dx - f.lower[0]) * inv).astype(np.int64)
        iy = ((poses[:, 1:2] + offsets * dy - f.lower[1]) * inv).astype(np.int64)
        np.minimum(np.maximum(ix, 0, out=ix), nx - 1, out=ix)
        np.minimum(np.maximum(iy, 0, out=iy), ny - 1, out=iy)
        d = f.distance.ravel()[ix * ny + iy]
        k = len(self.cover)
        free = (d[:, :k] > self._free_at).all(axis=1)
        blocked = (d[:, k:] < self._blocked_at).any(axis=1)
        out = np.where(free, 1, np.where(blocked, 0, -1)).astype(np.int8)
        return out

"""The floor rasteriser under the configuration grids: the discretisation (`GridSpec`), floor
rasters of footprints (`rasterise`), the footprint kernels of a heading bin (`footprint_kernel`,
`Body` for a robot carrying a load) and the FFT convolution that sweeps a kernel over a raster
(`Convolution`). Units: m, rad."""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy import fft as sp_fft

from envmanip_tamp.world.footprint import Footprint, convex_hull
from envmanip_tamp.world.shapes import Pose2D, wrap_angle

BIN_SAMPLES = 9
"""Headings sampled inside a bin to form the union of footprints over the bin."""


@dataclass(frozen=True, slots=True)
class GridSpec:
    """The discretisation: cell size (m), number of heading bins, and the floor
    rectangle ``lower``-``upper`` (m) that the grid covers."""

    resolution: float
    headings: int
    lower: tuple[float, float]
    upper: tuple[float, float]

    @property
    def shape(self) -> tuple[int, int]:
        nx = math.ceil((self.upper[0] - self.lower[0]) / self.resolution)
        ny = math.ceil((self.upper[1] - self.lower[1]) / self.resolution)
        return nx, ny

    @property
    def heading_step(self) -> float:
        return 2.0 * math.pi / self.headings

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """The x (nx,) and y (ny,) coordinates of cell centres (m)."""
        nx, ny = self.shape
        xs = self.lower[0] + (np.arange(nx) + 0.5) * self.resolution
        ys = self.lower[1] + (np.arange(ny) + 0.5) * self.resolution
        return xs, ys

    def index_of(self, pose: Pose2D) -> tuple[int, int, int]:
        """The ``(heading, ix, iy)`` cell containing ``pose`` (clamped to the grid)."""
        nx, ny = self.shape
        ix = min(max(int((pose.x - self.lower[0]) / self.resolution), 0), nx - 1)
        iy = min(max(int((pose.y - self.lower[1]) / self.resolution), 0), ny - 1)
        h = round(wrap_angle(pose.yaw) / self.heading_step) % self.headings
        return h, ix, iy

    def pose_of(self, h: int, ix: int, iy: int) -> Pose2D:
        """The pose at the centre of cell ``(h, ix, iy)``."""
        return Pose2D(
            self.lower[0] + (ix + 0.5) * self.resolution,
            self.lower[1] + (iy + 0.5) * self.resolution,
            wrap_angle(h * self.heading_step),
        )


def rasterise(
    footprints: Iterable[Footprint],
    spec: GridSpec,
    inflate: float = 0.0,
    bounds: tuple[tuple[float, float], tuple[float, float]] | None = None,
    cells: tuple[int, int, int, int] | None = None,
) -> np.ndarray:
    """A boolean (nx, ny) floor raster: cells whose centre lies within ``inflate`` (m,
    may be negative) of a footprint, or, with ``bounds`` ``(lower, upper)``, within
    ``inflate`` of the floor outside that rectangle (strictly outside for ``inflate`` <= 0).

    ``cells`` ``(i0, i1, j0, j1)`` rasterises only the cells ``i0 <= ix < i1``, ``j0 <= iy < j1``
    of ``spec`` (the range may reach beyond the grid; those cells are computed alike): the
    result is that slice of the whole raster, of shape ``(i1 - i0, j1 - j0)``."""
    nx, ny = spec.shape
    i_lo, i_hi, j_lo, j_hi = cells if cells is not None else (0, nx, 0, ny)
    xs = spec.lower[0] + (np.arange(i_lo, i_hi) + 0.5) * spec.resolution
    ys = spec.lower[1] + (np.arange(j_lo, j_hi) + 0.5) * spec.resolution
    raster = np.zeros((i_hi - i_lo, j_hi - j_lo), dtype=bool)
    if bounds is not None:
        (bx0, by0), (bx1, by1) = bounds
        d = max(inflate, 0.0)
        out_x = (xs < bx0 + d) | (xs > bx1 - d) if d > 0 else (xs < bx0) | (xs > bx1)
        out_y = (ys < by0 + d) | (ys > by1 - d) if d > 0 else (ys < by0) | (ys > by1)
        raster |= out_x[:, None] | out_y[None, :]
    margin = max(inflate, 0.0) + spec.resolution
    for fp in footprints:
        xmin, ymin, xmax, ymax = fp.bounds()
        i0 = max(math.floor((xmin - margin - spec.lower[0]) / spec.resolution), i_lo)
        i1 = min(math.floor((xmax + margin - spec.lower[0]) / spec.resolution) + 1, i_hi)
        j0 = max(math.floor((ymin - margin - spec.lower[1]) / spec.resolution), j_lo)
        j1 = min(math.floor((ymax + margin - spec.lower[1]) / spec.resolution) + 1, j_hi)
        if i0 >= i1 or j0 >= j1:
            continue
        gx, gy = np.meshgrid(xs[i0 - i_lo:i1 - i_lo], ys[j0 - j_lo:j1 - j_lo], indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        inside = _within(fp, pts, inflate).reshape(gx.shape)
        raster[i0 - i_lo:i1 - i_lo, j0 - j_lo:j1 - j_lo] |= inside
    return raster


def _within(fp: Footprint, pts: np.ndarray, inflate: float) -> np.ndarray:
    """Points within signed distance ``inflate`` of a convex footprint."""
    if fp.vertices is None:
        d = np.hypot(pts[:, 0] - fp.centre[0], pts[:, 1] - fp.centre[1])
        return d <= float(fp.radius) + inflate
    v = fp.vertices
    edges = np.roll(v, -1, axis=0) - v
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    # signed distance to each edge's supporting line (positive outside)
    side = (pts[:, None, :] - v[None, :, :]) @ np.eye(2)
    dist_lines = np.einsum("nkd,kd->nk", side, normals)
    outside = dist_lines.max(axis=1)
    if inflate <= 0.0:
        return outside <= inflate
    # rounded corners for a positive inflation: exact Euclidean distance outside
    near = outside <= inflate
    candidates = np.nonzero(near & (outside > 0))[0]
    if candidates.size:
        p = pts[candidates]
        seg = edges[None, :, :]
        along = np.einsum("nkd,kd->nk", p[:, None, :] - v[None], edges)
        t = np.clip(along / np.einsum("kd,kd->k", edges, edges), 0, 1)
        closest = v[None] + t[..., None] * seg
        d = np.linalg.norm(p[:, None, :] - closest, axis=2).min(axis=1)
        near[candidates] = d <= inflate
    return near


@functools.lru_cache(maxsize=512)
def rectangle_kernel(
    length: float, width: float, spec: GridSpec, h: int, inflate: float, union_over_bin: bool
) -> np.ndarray:
    """The footprint at heading bin ``h`` (turned through the whole bin, or at its
    centre heading only), inflated by ``inflate`` (m), rasterised around the origin.

    A pure function of its arguments, memoised (read-only arrays): every grid of a run, and
    of the runs of one process, uses the same few dozen kernels."""
    kernel = _rasterised_footprint(length, width, spec, h, inflate, union_over_bin)
    kernel.setflags(write=False)
    return kernel


def _rasterised_footprint(
    length: float, width: float, spec: GridSpec, h: int, inflate: float, union_over_bin: bool
) -> np.ndarray:
    return Body((Footprint.rectangle(Pose2D(0.0, 0.0, 0.0), length, width),)).kernel(spec, h, inflate, union_over_bin)


@dataclass(frozen=True, slots=True, eq=False)
class Body:
    """A rigid body on the floor other than the bare walking rectangle: convex ``parts`` in the
    body's frame (m; the robot's centre at the origin, heading along +x), such as the robot's
    footprint and the footprint of the object it carries."""

    parts: tuple[Footprint, ...]

    @property
    def radius(self) -> float:
        """How far (m) the body reaches from its centre."""
        reach = 0.0
        for fp in self.parts:
            if fp.vertices is None:
                reach = max(reach, math.hypot(*fp.centre) + float(fp.radius))
            else:
                reach = max(reach, float(np.hypot(fp.vertices[:, 0], fp.vertices[:, 1]).max()))
        return reach

    def turned(self, yaw: float) -> list[Footprint]:
        """The parts with the body turned by ``yaw`` (rad) about its centre."""
        turn = Pose2D(0.0, 0.0, yaw)
        out = []
        for fp in self.parts:
            centre = tuple(turn.transform_points(np.array([fp.centre]))[0])
            if fp.vertices is None:
                out.append(Footprint(centre, radius=fp.radius))
            else:
                out.append(Footprint(centre, turn.transform_points(fp.vertices)))
        return out

    @property
    def key(self) -> tuple:
        """The body's geometry as a hashable value (equal for equal parts)."""
        return tuple((tuple(map(float, fp.centre)), None if fp.vertices is None
                      else np.ascontiguousarray(fp.vertices, dtype=float).tobytes(),
                      None if fp.radius is None else float(fp.radius)) for fp in self.parts)

    def kernel(self, spec: GridSpec, h: int, inflate: float, union_over_bin: bool) -> np.ndarray:
        """The body at heading bin ``h`` (turned through the whole bin, or at its centre
        heading), inflated by ``inflate`` (m; rounded corners, as `_within`), rasterised around
        the origin cell: every sampled heading at once. Memoised by geometry (read-only
        arrays): the carries of one displacement search share their body."""
        return _body_kernel(self.key, spec.resolution, spec.headings, h, float(inflate), union_over_bin)

    def _kernel(self, spec: GridSpec, h: int, inflate: float, union_over_bin: bool) -> np.ndarray:
        n = math.ceil((self.radius + max(inflate, 0.0) + spec.resolution) / spec.resolution)
        coords = np.arange(-n, n + 1) * spec.resolution
        gx, gy = np.meshgrid(coords, coords, indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        step = spec.heading_step
        yaws = h * step + (np.linspace(-step / 2.0, step / 2.0, BIN_SAMPLES) if union_over_bin else np.zeros(1))
        c, s = np.cos(yaws), np.sin(yaws)
        rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (A, 2, 2)
        kernel = np.zeros(gx.size, dtype=bool)
        for fp in self.parts:
            centres = rot @ np.asarray(fp.centre, dtype=float)  # (A, 2)
            if fp.vertices is None:
                reach = float(fp.radius) + inflate
                d2 = ((pts[None, :, :] - centres[:, None, :]) ** 2).sum(-1)
                kernel |= (d2 <= reach * reach).any(axis=0)
                continue
            kernel |= _turned_polygon_hits(fp, rot, centres, pts, inflate, merged=len(self.parts) > 1)
        return kernel.reshape(gx.shape)


@functools.lru_cache(maxsize=1024)
def _body_kernel(key: tuple, resolution: float, headings: int, h: int, inflate: float,
                 union_over_bin: bool) -> np.ndarray:
    """`Body.kernel` of the body whose `Body.key` is ``key`` (memoised, read-only)."""
    parts = tuple(Footprint(centre, radius=radius) if vertices is None
                  else Footprint(centre, np.frombuffer(vertices, dtype=float).reshape(-1, 2))
                  for centre, vertices, radius in key)
    spec = GridSpec(resolution, headings, (0.0, 0.0), (1.0, 1.0))  # a kernel needs no floor
    kernel = Body(parts)._kernel(spec, h, inflate, union_over_bin)
    kernel.setflags(write=False)
    return kernel


def _turned_polygon_hits(fp: Footprint, rot: np.ndarray, centres: np.ndarray, pts: np.ndarray,
                         inflate: float, *, merged: bool = False) -> np.ndarray:
    """Which of the (P, 2) ``pts`` lie within ``inflate`` (m, rounded corners) of the convex
    polygon ``fp`` turned by any of the (A, 2, 2) rotations ``rot`` (``centres``: its centre
    turned by each). ``merged``: of one polygon holding every turned copy instead (below; a
    carried body's parts, the walking rectangle's kernels stay exact per yaw)."""
    v = fp.vertices @ np.swapaxes(rot, 1, 2)  # (A, K, 2): the vertices turned by each yaw
    if merged and len(rot) > 2:
        # one polygon for the turn through the sampled yaws: the convex hull of the first and
        # last turned copies, inflated by the sagitta of the widest arc their vertices sweep
        # (under 1 mm for a 0.7 m reach and a bin of 64 headings), holds every copy between
        cos_half = float(np.clip(np.einsum("ij,ij->", rot[0], rot[-1]) / 2.0, -1.0, 1.0))  # cos of the turn
        far = float(np.hypot(fp.vertices[:, 0], fp.vertices[:, 1]).max())
        inflate += far * (1.0 - math.sqrt((1.0 + cos_half) / 2.0))
        v = convex_hull(np.concatenate([v[0], v[-1]]))[None, :, :]
    edges = np.roll(v, -1, axis=1) - v
    normals = np.stack([edges[..., 1], -edges[..., 0]], -1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    # only the points of the part's bounding circle (over every yaw)
    reach = float(np.hypot(*(fp.vertices - np.asarray(fp.centre)).T).max()) + max(inflate, 0.0)
    near = np.flatnonzero(((pts - centres.mean(axis=0)) ** 2).sum(-1)
                          <= (reach + float(np.ptp(centres, axis=0).max()) + 1e-9) ** 2)
    px, py = pts[near, 0][None, :], pts[near, 1][None, :]
    outside = np.full((len(v), near.size), -np.inf)
    for k in range(v.shape[1]):  # signed distance to each edge's line, the largest kept: (A, P)
        side = (px - v[:, k, :1]) * normals[:, k, :1] + (py - v[:, k, 1:]) * normals[:, k, 1:]
        np.maximum(outside, side, out=outside)
    hits = outside <= inflate
    if inflate > 0.0:
        # within the mitred inflation but beyond the polygon: the exact distance decides (corners)
        a, p = np.nonzero(hits & (outside > 0.0))
        if a.size:
            q = np.stack([px[0, p], py[0, p]], axis=1)[:, None, :]  # (M, 1, 2)
            va, ea = v[a], edges[a]  # (M, K, 2)
            t = np.clip(((q - va) * ea).sum(-1) / (ea * ea).sum(-1), 0.0, 1.0)
            d = np.linalg.norm(q - (va + t[..., None] * ea), axis=-1).min(axis=1)
            hits[a, p] = d <= inflate
    out = np.zeros(len(pts), dtype=bool)
    out[near] = hits.any(axis=0)
    return out


def footprint_kernel(footprint: tuple[float, float], spec: GridSpec, h: int, inflate: float,
                     union_over_bin: bool) -> np.ndarray:
    """The (2n+1, 2n+1) boolean raster of the footprint at heading bin ``h`` around the
    origin cell (see `build_grid`; memoised, read-only)."""
    return rectangle_kernel(float(footprint[0]), float(footprint[1]), spec, h, inflate, union_over_bin)



class Convolution:
    """``scipy.signal.fftconvolve(image, kernel, mode="same")`` for many kernels of one
    shape: the image's transform is computed once (for the first kernel's shape)."""

    def __init__(self, image: np.ndarray) -> None:
        self.image = image
        self._shape: tuple[int, int] | None = None
        self._fft_shape: tuple[int, int] | None = None
        self._transform: np.ndarray | None = None

    def __call__(self, kernel: np.ndarray) -> np.ndarray:
        if kernel.shape != self._shape:
            full = tuple(a + b - 1 for a, b in zip(self.image.shape, kernel.shape))
            self._fft_shape = tuple(sp_fft.next_fast_len(n, True) for n in full)
            self._transform = sp_fft.rfft2(self.image, self._fft_shape)
            self._shape = kernel.shape
        product = self._transform * sp_fft.rfft2(kernel.astype(np.float32), self._fft_shape)
        out = sp_fft.irfft2(product, self._fft_shape)
        # "same": centred on the image, as fftconvolve crops it
        r0, c0 = (kernel.shape[0] - 1) // 2, (kernel.shape[1] - 1) // 2
        return out[r0:r0 + self.image.shape[0], c0:c0 + self.image.shape[1]]


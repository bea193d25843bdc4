"""A resolution-complete model of the robot's walking configuration space.

The robot's base configurations ``(x, y, theta)`` are discretised into a grid of
``resolution`` metres and ``headings`` heading bins. A grid cell is free when the
walking footprint, centred on the cell and turned anywhere within the cell's heading
bin, stays clear of the obstacles and inside the bounds. Free cells are connected to
their 8 neighbours in the same heading bin and to the same cell in the two adjacent
bins (the heading wraps around).

The grid is built in one of two ways:

* ``conservative`` (default): obstacles and the footprint are inflated by half a cell
  diagonal, so every grid path, followed cell centre to cell centre, is collision-free.
  A path found here *exists*.
* ``optimistic``: obstacles are deflated instead, so any walking path whose footprint
  keeps ``clearance`` from obstacles passes through free cells only. No grid path here
  *proves* that no such walking path exists: this is how "unsolvable" is proven.

Building a grid costs one FFT convolution per heading bin (about 7 ms for a 10 m x
8 m floor at 2 cm on this machine).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.signal import fftconvolve

from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Pose2D, wrap_angle

GRID_MODES = ("conservative", "optimistic")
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
        nx = int(math.ceil((self.upper[0] - self.lower[0]) / self.resolution))
        ny = int(math.ceil((self.upper[1] - self.lower[1]) / self.resolution))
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
        h = int(round(wrap_angle(pose.yaw) / self.heading_step)) % self.headings
        return h, ix, iy

    def pose_of(self, h: int, ix: int, iy: int) -> Pose2D:
        """The pose at the centre of cell ``(h, ix, iy)``."""
        return Pose2D(
            self.lower[0] + (ix + 0.5) * self.resolution,
            self.lower[1] + (iy + 0.5) * self.resolution,
            wrap_angle(h * self.heading_step),
        )


def rasterise(
    footprints: Iterable[Footprint], spec: GridSpec, inflate: float = 0.0
) -> np.ndarray:
    """A boolean (nx, ny) floor raster: cells whose centre lies within ``inflate`` (m,
    may be negative) of a footprint."""
    nx, ny = spec.shape
    xs, ys = spec.cell_centres()
    raster = np.zeros((nx, ny), dtype=bool)
    margin = max(inflate, 0.0) + spec.resolution
    for fp in footprints:
        xmin, ymin, xmax, ymax = fp.bounds()
        i0 = max(int((xmin - margin - spec.lower[0]) / spec.resolution), 0)
        i1 = min(int((xmax + margin - spec.lower[0]) / spec.resolution) + 1, nx)
        j0 = max(int((ymin - margin - spec.lower[1]) / spec.resolution), 0)
        j1 = min(int((ymax + margin - spec.lower[1]) / spec.resolution) + 1, ny)
        if i0 >= i1 or j0 >= j1:
            continue
        gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1], indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        inside = _within(fp, pts, inflate).reshape(gx.shape)
        raster[i0:i1, j0:j1] |= inside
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
        t = np.clip(np.einsum("nkd,kd->nk", p[:, None, :] - v[None], edges) / np.einsum("kd,kd->k", edges, edges), 0, 1)
        closest = v[None] + t[..., None] * seg
        d = np.linalg.norm(p[:, None, :] - closest, axis=2).min(axis=1)
        near[candidates] = d <= inflate
    return near


def _footprint_kernel(
    length: float, width: float, spec: GridSpec, h: int, inflate: float, union_over_bin: bool
) -> np.ndarray:
    """The footprint at heading bin ``h`` (turned through the whole bin, or at its
    centre heading only), inflated by ``inflate`` (m), rasterised around the origin."""
    reach = math.hypot(length, width) / 2.0 + max(inflate, 0.0) + spec.resolution
    n = int(math.ceil(reach / spec.resolution))
    coords = (np.arange(-n, n + 1)) * spec.resolution
    gx, gy = np.meshgrid(coords, coords, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    kernel = np.zeros(gx.size, dtype=bool)
    step = spec.heading_step
    offsets = np.linspace(-step / 2.0, step / 2.0, BIN_SAMPLES) if union_over_bin else (0.0,)
    for a in offsets:
        fp = Footprint.rectangle(Pose2D(0.0, 0.0, h * step + a), length, width)
        kernel |= _within(fp, pts, inflate)
    return kernel.reshape(gx.shape)


@dataclass(frozen=True, slots=True, eq=False)
class ConfigurationGrid:
    """Free cells ``free[h, ix, iy]`` of the walking configuration space."""

    spec: GridSpec
    free: np.ndarray
    mode: str
    clearance: float
    """Conservative: clearance (m) every grid path keeps. Optimistic: the clearance of
    walking paths for which the grid is complete (none missed)."""

    def is_free(self, pose: Pose2D) -> bool:
        return bool(self.free[self.spec.index_of(pose)])

    def components(self) -> np.ndarray:
        """Connected-component labels (0 = blocked), headings wrapping around."""
        return _label_wrapped(self.free)

    def connected(self, a: Pose2D, b: Pose2D | Sequence[Pose2D]) -> bool:
        """True if cell(a) and (any of) cell(b) are free and connected."""
        labels = self.components()
        la = labels[self.spec.index_of(a)]
        targets = [b] if isinstance(b, Pose2D) else list(b)
        return bool(la) and any(labels[self.spec.index_of(t)] == la for t in targets)


def build_grid(
    obstacles: Iterable[Footprint],
    spec: GridSpec,
    footprint: tuple[float, float],
    *,
    mode: str = "conservative",
    clearance: float = 0.0,
) -> ConfigurationGrid:
    """The configuration grid of a rectangular ``footprint`` (length, width in m)
    among ``obstacles``, inside ``spec``'s rectangle.

    In ``conservative`` mode the footprint is turned through each whole heading bin
    and inflated so that straight moves between neighbouring cell centres are
    collision-free with ``clearance`` (m) to spare. In ``optimistic`` mode it is tested
    at each bin's centre heading only, uninflated: the grid is then complete for
    walking paths whose clearance is at least `ConfigurationGrid.clearance`
    (half a cell diagonal plus the footprint's half diagonal times half a bin).
    """
    if mode not in GRID_MODES:
        raise ValueError(f"unknown grid mode {mode!r}; known: {', '.join(GRID_MODES)}")
    length, width = footprint
    half_diag = spec.resolution * math.sqrt(2.0) / 2.0
    foot_radius = math.hypot(length, width) / 2.0
    if mode == "conservative":
        # obstacles between cell centres (+half_diag), the sweep of a move to a
        # neighbour (+half_diag), the rotation between sampled headings of a bin
        sample_gap = spec.heading_step / (BIN_SAMPLES - 1)
        obstacle_inflate = half_diag
        foot_inflate = 2.0 * half_diag + foot_radius * sample_gap / 2.0 + clearance
        guaranteed = clearance
    else:
        obstacle_inflate = 0.0
        foot_inflate = 0.0
        guaranteed = half_diag + foot_radius * spec.heading_step / 2.0
    raster = rasterise(obstacles, spec, obstacle_inflate)
    nx, ny = spec.shape
    free = np.empty((spec.headings, nx, ny), dtype=bool)
    # beyond the floor rectangle is obstacle: pad with a ring of occupied cells
    pad = int(math.ceil((foot_radius + foot_inflate) / spec.resolution)) + 2
    padded = np.pad(raster, pad, constant_values=True).astype(np.float32)
    for h in range(spec.headings):
        kernel = _footprint_kernel(length, width, spec, h, foot_inflate, mode == "conservative")
        hits = fftconvolve(padded, kernel[::-1, ::-1].astype(np.float32), mode="same")
        free[h] = hits[pad:pad + nx, pad:pad + ny] < 0.5
    return ConfigurationGrid(spec, free, mode, guaranteed)


def _label_wrapped(free: np.ndarray) -> np.ndarray:
    structure = np.zeros((3, 3, 3), dtype=bool)
    structure[1] = True  # 8-connected within a heading bin
    structure[0, 1, 1] = structure[2, 1, 1] = True  # same cell, adjacent bins
    labels, n = ndimage.label(free, structure=structure)
    if n == 0 or free.shape[0] < 2:
        return labels
    # join labels across the wrap from the last heading bin to the first
    first, last = labels[0], labels[-1]
    both = (first > 0) & (last > 0)
    parent = np.arange(n + 1)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in set(zip(first[both].tolist(), last[both].tolist())):
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(i) for i in range(n + 1)])
    return roots[labels]

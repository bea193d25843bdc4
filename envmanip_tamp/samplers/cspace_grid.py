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

The floor beyond ``lower``-``upper`` is an obstacle in both modes. Building a grid costs one
FFT convolution per heading bin; a rectangle turned by pi covers the same floor, so with an even
number of bins only half of them are computed (a 10 m x 8 m floor at 2 cm and 64 bins: about
0.1 s optimistic, 0.2 s conservative once the footprint kernels are memoised, plus about 0.06 s
to label its components once, `envmanip_tamp.samplers.grid_labels`).

`ClearanceField` is the cheap companion used by the walking-path sampler: the exact distance
to the obstacles sampled on a raster, which bounds every floor point's distance from below
and above, so that most validity checks of the robot's footprint are decided without a
collision query (`FootprintFilter`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import fft as sp_fft

from envmanip_tamp.samplers.base import stop_if_past
from envmanip_tamp.samplers.grid_labels import label_wrapped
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
def _footprint_kernel(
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

    def kernel(self, spec: GridSpec, h: int, inflate: float, union_over_bin: bool) -> np.ndarray:
        """The body at heading bin ``h`` (turned through the whole bin, or at its centre
        heading), inflated by ``inflate`` (m; rounded corners, as `_within`), rasterised around
        the origin cell: every sampled heading at once."""
        n = int(math.ceil((self.radius + max(inflate, 0.0) + spec.resolution) / spec.resolution))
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
            kernel |= _turned_polygon_hits(fp, rot, centres, pts, inflate)
        return kernel.reshape(gx.shape)


def _turned_polygon_hits(fp: Footprint, rot: np.ndarray, centres: np.ndarray, pts: np.ndarray,
                         inflate: float) -> np.ndarray:
    """Which of the (P, 2) ``pts`` lie within ``inflate`` (m, rounded corners) of the convex
    polygon ``fp`` turned by any of the (A, 2, 2) rotations ``rot`` (``centres``: its centre
    turned by each)."""
    v = fp.vertices @ np.swapaxes(rot, 1, 2)  # (A, K, 2): the vertices turned by each yaw
    edges = np.roll(v, -1, axis=1) - v
    normals = np.stack([edges[..., 1], -edges[..., 0]], -1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    # only the points of the part's bounding circle (over every yaw)
    reach = float(np.hypot(*(fp.vertices - np.asarray(fp.centre)).T).max()) + max(inflate, 0.0)
    near = np.flatnonzero(((pts - centres.mean(axis=0)) ** 2).sum(-1)
                          <= (reach + float(np.ptp(centres, axis=0).max()) + 1e-9) ** 2)
    px, py = pts[near, 0][None, :], pts[near, 1][None, :]
    outside = np.full((len(rot), near.size), -np.inf)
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


@dataclass(frozen=True, slots=True, eq=False)
class ConfigurationGrid:
    """Free cells ``free[h, ix, iy]`` of the walking configuration space."""

    spec: GridSpec
    free: np.ndarray
    mode: str
    clearance: float
    """Conservative: clearance (m) every grid path keeps. Optimistic: the clearance of
    walking paths for which the grid is complete (none missed)."""
    open_sides: tuple[bool, bool, bool, bool] = (False, False, False, False)
    """For a grid of a window of the floor (`build_grid` with ``window``): which of its west,
    east, south and north edges lie inside the floor, where the grid's free space may go on
    beyond it. A whole-floor grid has none."""
    _memo: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def labelled(self) -> bool:
        """True once the components are labelled (`label`)."""
        return "labels" in self._memo

    @property
    def nbytes(self) -> int:
        """Bytes held by the grid's arrays (its free cells and, once labelled, its labels)."""
        held = self.free.nbytes
        if "labels" in self._memo:
            held += sum(a.nbytes for a in self._memo["labels"])
        return held

    def border_labels(self) -> set[int]:
        """Component labels of the free cells on the grid's open sides (`open_sides`): a
        component without any is a component of the whole floor's grid too."""
        if "border" not in self._memo:
            labels, roots = self._raw_labels()
            west, east, south, north = self.open_sides
            edges = [e for e, side in ((labels[:, 0, :], west), (labels[:, -1, :], east),
                                       (labels[:, :, 0], south), (labels[:, :, -1], north)) if side]
            found = np.unique(np.concatenate([e.ravel() for e in edges])) if edges else np.zeros(0, np.int64)
            self._memo["border"] = {int(v) for v in np.unique(roots[found]) if v}
        return self._memo["border"]

    def is_free(self, pose: Pose2D) -> bool:
        return bool(self.free[self.spec.index_of(pose)])

    def label(self, deadline: float | None = None) -> None:
        """Label the connected components now (they are computed once, on first use);
        ``deadline`` (a ``time.perf_counter()`` value) is checked between chunks of heading
        bins (`TimeLimitReached`)."""
        if "labels" not in self._memo:
            self._memo["labels"] = label_wrapped(self.free, deadline)

    def _raw_labels(self) -> tuple[np.ndarray, np.ndarray]:
        self.label()
        return self._memo["labels"]

    def components(self) -> np.ndarray:
        """Connected-component labels (0 = blocked), headings wrapping around."""
        labels, roots = self._raw_labels()
        return roots[labels]

    def labels_at(self, h: np.ndarray, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """The component labels of the cells ``(h, ix, iy)`` (index arrays; 0 = blocked)."""
        labels, roots = self._raw_labels()
        return roots[labels[h, ix, iy]]

    def label_of(self, pose: Pose2D) -> int:
        """The component label of the cell of ``pose`` (0 if blocked)."""
        labels, roots = self._raw_labels()
        return int(roots[labels[self.spec.index_of(pose)]])

    def connected(self, a: Pose2D, b: Pose2D | Sequence[Pose2D]) -> bool:
        """True if cell(a) and (any of) cell(b) are free and connected."""
        la = self.label_of(a)
        targets = [b] if isinstance(b, Pose2D) else list(b)
        return bool(la) and any(self.label_of(t) == la for t in targets)

    def cells_near(self, x: float, y: float, radius: float) -> np.ndarray:
        """A boolean (nx, ny) mask of the cells whose closure comes within ``radius`` (m) of
        the point ``(x, y)``: every pose whose position is that close lies in one of them."""
        xs, ys = self.spec.cell_centres()
        half = self.spec.resolution / 2.0
        dx = np.maximum(np.abs(xs - x) - half, 0.0)
        dy = np.maximum(np.abs(ys - y) - half, 0.0)
        return dx[:, None] ** 2 + dy[None, :] ** 2 <= radius ** 2

    def labels_in(self, cells: np.ndarray, offset: tuple[int, int] = (0, 0)) -> set[int]:
        """Component labels of the free cells in a cell mask: (nx, ny) for every heading, or
        (headings, nx, ny); with ``offset`` ``(i0, j0)``, a smaller mask whose first cell is
        cell ``(i0, j0)`` (its cost is then the mask's size, not the grid's)."""
        labels, roots = self._raw_labels()
        if offset != (0, 0) or cells.shape[-2:] != labels.shape[1:]:
            i0, j0 = offset
            labels = labels[:, i0:i0 + cells.shape[-2], j0:j0 + cells.shape[-1]]
        if cells.ndim == 2:
            found = np.unique(labels[:, cells])
        else:
            found = np.unique(labels[cells])
        return {int(v) for v in np.unique(roots[found]) if v}


def build_grid(
    obstacles: Iterable[Footprint],
    spec: GridSpec,
    footprint: tuple[float, float],
    *,
    mode: str = "conservative",
    clearance: float = 0.0,
    deadline: float | None = None,
    window: tuple[int, int, int, int] | None = None,
    body: Body | None = None,
) -> ConfigurationGrid:
    """The configuration grid of a rectangular ``footprint`` (length, width in m)
    among ``obstacles``, inside ``spec``'s rectangle; with ``body``, of that body instead (the
    robot and what it carries; ``footprint`` is then ignored).

    ``deadline`` (a ``time.perf_counter()`` value, s): checked before each heading bin is
    computed; past it, `envmanip_tamp.samplers.base.TimeLimitReached` is raised (a grid has
    no partial result).

    ``window`` ``(i0, i1, j0, j1)``: only the cells ``i0 <= ix < i1``, ``j0 <= iy < j1`` of
    ``spec`` (clamped to it); their free cells are exactly those of the whole grid (the
    obstacles around the window are rasterised too). The result's spec is the window's
    (cell ``(0, 0)`` is the window's first) and its `ConfigurationGrid.open_sides` say which
    edges are inside the floor. Cost and memory scale with the window's area.

    In ``conservative`` mode the footprint is turned through each whole heading bin
    and inflated so that straight moves between neighbouring cell centres are
    collision-free with ``clearance`` (m) to spare. In ``optimistic`` mode it is tested
    at each bin's centre heading only, uninflated: the grid is then complete for
    walking paths whose clearance is at least `ConfigurationGrid.clearance`
    (half a cell diagonal plus the footprint's half diagonal times half a bin).
    """
    length, width = footprint
    foot_radius = math.hypot(length, width) / 2.0 if body is None else body.radius
    obstacle_inflate, foot_inflate, guaranteed = grid_inflation(spec, footprint, mode, clearance,
                                                                radius=foot_radius)
    nx, ny = spec.shape
    i0, i1, j0, j1 = window if window is not None else (0, nx, 0, ny)
    i0, i1, j0, j1 = max(i0, 0), min(i1, nx), max(j0, 0), min(j1, ny)
    if i0 >= i1 or j0 >= j1:
        raise ValueError(f"the window {window} holds no cell of the {nx} x {ny} grid")
    wx, wy = i1 - i0, j1 - j0
    # beyond the floor rectangle is obstacle: the cells whose centres lie outside it (the
    # last row may straddle ``upper``), and the padding cells beyond the grid
    pad = int(math.ceil((foot_radius + foot_inflate) / spec.resolution)) + 2
    raster = rasterise(obstacles, spec, obstacle_inflate, bounds=(spec.lower, spec.upper),
                       cells=(i0 - pad, i1 + pad, j0 - pad, j1 + pad))
    raster[:max(pad - i0, 0)] = True
    raster[raster.shape[0] - max(i1 + pad - nx, 0):] = True
    raster[:, :max(pad - j0, 0)] = True
    raster[:, raster.shape[1] - max(j1 + pad - ny, 0):] = True
    padded = raster.astype(np.float32)
    free = np.empty((spec.headings, wx, wy), dtype=bool)
    # a rectangle turned by pi is itself: bins h and h + headings/2 are equal
    half = spec.headings // 2 if spec.headings % 2 == 0 and body is None else spec.headings
    convolve = _Convolution(padded)
    for h in range(half):
        stop_if_past(deadline, f"building the {mode} configuration grid")
        if body is None:
            kernel = _footprint_kernel(length, width, spec, h, foot_inflate, mode == "conservative")
        else:
            kernel = body.kernel(spec, h, foot_inflate, mode == "conservative")
        hits = convolve(kernel[::-1, ::-1])
        free[h] = hits[pad:pad + wx, pad:pad + wy] < 0.5
    if half < spec.headings:
        free[half:] = free[:half]
    if (i0, i1, j0, j1) == (0, nx, 0, ny):
        return ConfigurationGrid(spec, free, mode, guaranteed)
    lower = (spec.lower[0] + i0 * spec.resolution, spec.lower[1] + j0 * spec.resolution)
    # an upper corner half a cell short of the window's, so that its shape is (wx, wy) exactly
    upper = (lower[0] + (wx - 0.5) * spec.resolution, lower[1] + (wy - 0.5) * spec.resolution)
    sub = GridSpec(spec.resolution, spec.headings, lower, upper)
    return ConfigurationGrid(sub, free, mode, guaranteed, (i0 > 0, i1 < nx, j0 > 0, j1 < ny))


def grid_inflation(spec: GridSpec, footprint: tuple[float, float], mode: str,
                   clearance: float = 0.0, *, radius: float | None = None) -> tuple[float, float, float]:
    """How `build_grid` inflates in ``mode``: the obstacles' inflation (m), the footprint's
    inflation (m), and the clearance (m) the grid then guarantees (conservative: every grid
    path keeps it) or is complete for (optimistic). ``radius`` (m): how far the body reaches
    from its centre, if not the ``footprint`` rectangle's half diagonal."""
    if mode not in GRID_MODES:
        raise ValueError(f"unknown grid mode {mode!r}; known: {', '.join(GRID_MODES)}")
    half_diag = spec.resolution * math.sqrt(2.0) / 2.0
    foot_radius = math.hypot(*footprint) / 2.0 if radius is None else float(radius)
    if mode == "conservative":
        # obstacles between cell centres (+half_diag), the sweep of a move to a
        # neighbour (+half_diag), the rotation between sampled headings of a bin
        sample_gap = spec.heading_step / (BIN_SAMPLES - 1)
        return half_diag, 2.0 * half_diag + foot_radius * sample_gap / 2.0 + clearance, clearance
    return 0.0, 0.0, half_diag + foot_radius * spec.heading_step / 2.0


def footprint_kernel(footprint: tuple[float, float], spec: GridSpec, h: int, inflate: float,
                     union_over_bin: bool) -> np.ndarray:
    """The (2n+1, 2n+1) boolean raster of the footprint at heading bin ``h`` around the
    origin cell (see `build_grid`; memoised, read-only)."""
    return _footprint_kernel(float(footprint[0]), float(footprint[1]), spec, h, inflate, union_over_bin)


def floor_graph_edges(free2d: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The 8-connected graph of the free cells of a 2-D raster: ``(index, rows, cols, weights)``,
    ``index`` (nx, ny) each free cell's node number (-1 where blocked), and each undirected edge
    once, between neighbouring free cells, weighted by the distance of their centres (m)."""
    wx, wy = free2d.shape
    flat = -np.ones(wx * wy, dtype=np.int64)
    cells = np.flatnonzero(free2d.ravel())
    flat[cells] = np.arange(cells.size)
    index = flat.reshape(wx, wy)
    rows, cols, weights = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        j0, j1 = max(0, -dj), wy - max(0, dj)
        a = index[0:wx - di, j0:j1]
        b = index[di:wx, j0 + dj:j1 + dj]
        ok = (a >= 0) & (b >= 0)
        rows.append(a[ok])
        cols.append(b[ok])
        weights.append(np.full(int(ok.sum()), resolution * math.hypot(di, dj)))
    return index, np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)


def window_around(spec: GridSpec, x: float, y: float, half_size: float) -> tuple[int, int, int, int]:
    """The cell range ``(i0, i1, j0, j1)`` of ``spec`` (clamped to it) of the square window of
    half side ``half_size`` (m) centred on ``(x, y)``."""
    nx, ny = spec.shape
    i0 = max(math.floor((x - half_size - spec.lower[0]) / spec.resolution), 0)
    i1 = min(math.floor((x + half_size - spec.lower[0]) / spec.resolution) + 1, nx)
    j0 = max(math.floor((y - half_size - spec.lower[1]) / spec.resolution), 0)
    j1 = min(math.floor((y + half_size - spec.lower[1]) / spec.resolution) + 1, ny)
    return i0, i1, j0, j1


class _Convolution:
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
    i0 = max(int(math.floor((xmin - cap - lower[0]) / resolution)), 0)
    i1 = min(int(math.ceil((xmax + cap - lower[0]) / resolution)) + 1, nx)
    j0 = max(int(math.floor((ymin - cap - lower[1]) / resolution)), 0)
    j1 = min(int(math.ceil((ymax + cap - lower[1]) / resolution)) + 1, ny)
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
    nx = int(math.ceil((x1 - x0 + 2 * margin) / resolution))
    ny = int(math.ceil((y1 - y0 + 2 * margin) / resolution))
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

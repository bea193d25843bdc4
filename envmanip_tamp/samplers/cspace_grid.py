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

The discretisation and the rasteriser are `envmanip_tamp.samplers.floor_raster`; the
clearance field the walking-path sampler uses is `envmanip_tamp.samplers.clearance`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from envmanip_tamp.samplers.base import stop_if_past
from envmanip_tamp.samplers.floor_raster import (
    BIN_SAMPLES,
    Body,
    Convolution,
    GridSpec,
    rasterise,
    rectangle_kernel,
)
from envmanip_tamp.samplers.grid_labels import WrappedLabels, label_wrapped
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Pose2D

GRID_MODES = ("conservative", "optimistic")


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
            labels, roots = self._memo["labels"]
            held += labels.nbytes + roots.nbytes
        return held

    def border_labels(self) -> set[int]:
        """Component labels of the free cells on the grid's open sides (`open_sides`): a
        component without any is a component of the whole floor's grid too."""
        if "border" not in self._memo:
            labels, roots = self._raw_labels()
            west, east, south, north = self.open_sides
            _, wx, wy = labels.shape
            edges = [labels.window(*cells) for cells, side in (((0, 1, 0, wy), west), ((wx - 1, wx, 0, wy), east),
                                                              ((0, wx, 0, 1), south), ((0, wx, wy - 1, wy), north))
                     if side]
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

    def _raw_labels(self) -> tuple[WrappedLabels, np.ndarray]:
        self.label()
        return self._memo["labels"]

    def components(self) -> np.ndarray:
        """Connected-component labels (0 = blocked), headings wrapping around."""
        labels, roots = self._raw_labels()
        return roots[np.asarray(labels)]

    def labels_at(self, h: np.ndarray, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """The component labels of the cells ``(h, ix, iy)`` (index arrays; 0 = blocked)."""
        labels, roots = self._raw_labels()
        return roots[labels.at(h, ix, iy)]

    def label_of(self, pose: Pose2D) -> int:
        """The component label of the cell of ``pose`` (0 if blocked)."""
        labels, roots = self._raw_labels()
        return int(roots[labels.at(*self.spec.index_of(pose))])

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
        cell ``(i0, j0)``. The labels are read on the bounding box of the mask's cells only (its
        cost is that box's, not the grid's)."""
        labels, roots = self._raw_labels()
        plane = cells if cells.ndim == 2 else cells.any(axis=0)
        rows, cols = np.flatnonzero(plane.any(axis=1)), np.flatnonzero(plane.any(axis=0))
        if not rows.size:
            return set()
        a0, a1, b0, b1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
        i0, j0 = offset
        box = labels.window(i0 + a0, i0 + a1, j0 + b0, j0 + b1)
        if cells.ndim == 2:
            found = np.unique(box[:, cells[a0:a1, b0:b1]])
        else:
            found = np.unique(box[cells[:, a0:a1, b0:b1]])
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
    pad = math.ceil((foot_radius + foot_inflate) / spec.resolution) + 2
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
    convolve = Convolution(padded)
    for h in range(half):
        stop_if_past(deadline, f"building the {mode} configuration grid")
        if body is None:
            kernel = rectangle_kernel(length, width, spec, h, foot_inflate, mode == "conservative")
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



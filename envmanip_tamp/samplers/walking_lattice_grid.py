"""The conservative configuration grid of the walking space, kept up to date as objects move.

The walking lattice (`envmanip_tamp.samplers.walking_lattice`) plans on the *conservative*
configuration grid of `envmanip_tamp.samplers.cspace_grid` (cell ``resolution`` m, ``headings``
bins; a free cell's centre pose, anywhere in the cell and its heading bin, and every move to a
neighbouring cell are collision-free). Every walk of a plan sees other obstacles (objects
ignored, objects displaced), and building a grid per walk would cost one FFT convolution per
heading bin each time. Convolution is linear, so the grid is kept as *counts* instead:

    hits[h, ix, iy] = number of (inflated) obstacle raster cells under the footprint of cell
                      (h, ix, iy)                                                  (integers)

A cell is free exactly when its count is 0, which is `build_grid`'s verdict for the union of
the obstacles (an obstacle cell covered twice counts twice, so that removing one obstacle
subtracts exactly its own contribution). `IncrementalGrid` computes the counts of the fixed
geometry plus every movable object where the scene puts it once (one FFT per heading bin of
the whole floor), and the grid of any other arrangement as that base, less the contributions
of the objects that are absent or have moved, plus those of the objects at their new poses:
each a small correlation of the object's raster with the footprint kernels, memoised by the
object's geometry. The result is `build_grid`'s conservative grid of that arrangement, cell for
cell (a test holds them equal), for a window of the floor at the cost of the window.

Memory: the base counts are int16, (headings / 2) x nx x ny: 13 MB for a 10 m x 8 m floor at
2 cm and 64 bins, 96 MB for 30 m x 20 m, 384 MB for 60 m x 40 m. A grid of an arrangement is
made `GRID_CHUNK` heading bins at a time: besides the grid itself (one byte a cell and bin),
only one chunk of counts is held.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import fft as sp_fft

from envmanip_tamp.samplers.base import stop_if_past
from envmanip_tamp.samplers.cspace_grid import ConfigurationGrid, grid_inflation
from envmanip_tamp.samplers.floor_raster import Convolution, GridSpec, footprint_kernel, rasterise
from envmanip_tamp.world.footprint import Footprint

Window = tuple[int, int, int, int]
"""A cell range ``(i0, i1, j0, j1)``: cells ``i0 <= ix < i1``, ``j0 <= iy < j1``."""

GRID_CHUNK = 4
"""Heading bins of counts made at a time by `IncrementalGrid.grid`."""

MAX_PATCH_BYTES = 256_000_000
"""Bytes of object contributions memoised per grid (one is 0.1-0.8 MB at 2 cm and 32 bins), the
least recently used dropped first."""


def geometry_key(fp: Footprint) -> tuple:
    """A hashable identity of a footprint's geometry (to 1e-9 m)."""
    shape = np.round(fp.vertices, 9).tobytes() if fp.vertices is not None else round(float(fp.radius), 9)
    return (round(fp.centre[0], 9), round(fp.centre[1], 9), shape)


@dataclass(frozen=True, slots=True)
class _Patch:
    """One obstacle's counts on the cells ``i0 <= ix < i0 + n``, ``j0 <= iy < j0 + m``."""

    i0: int
    j0: int
    counts: np.ndarray  # (bins, n, m) int16


class IncrementalGrid:
    """Conservative grid counts of the fixed geometry and the movable objects (see the module
    docstring).

    Args:
        spec: the grid (cells and heading bins) over the floor.
        footprint: the robot's walking rectangle ``(length, width)`` (m).
        fixed: footprints that never move (walls, desks).
        movable: each movable object's footprint where the scene puts it, by name.
        deadline: a ``time.perf_counter()`` value checked between heading bins of the base
            (`envmanip_tamp.samplers.base.TimeLimitReached` past it).
    """

    def __init__(self, spec: GridSpec, footprint: tuple[float, float], fixed: Sequence[Footprint],
                 movable: Mapping[str, Footprint], *, deadline: float | None = None) -> None:
        self.spec = spec
        self.footprint = (float(footprint[0]), float(footprint[1]))
        self.obstacle_inflate, foot_inflate, self.clearance = grid_inflation(spec, self.footprint,
                                                                              "conservative")
        self.bins = spec.headings // 2 if spec.headings % 2 == 0 else spec.headings
        # correlation kernels: cell c is covered where obstacle cells lie under c + offset
        self._kernels = [footprint_kernel(self.footprint, spec, h, foot_inflate, True).astype(np.float32)
                         for h in range(self.bins)]
        self._reach = (self._kernels[0].shape[0] - 1) // 2
        self.base_movable = {name: geometry_key(fp) for name, fp in movable.items()}
        self._base_footprints = dict(movable)
        self._patches: OrderedDict[tuple, _Patch] = OrderedDict()
        self._patch_bytes = 0
        self.base = self._base_counts(list(fixed), list(movable.values()), deadline)

    # --- counts ---------------------------------------------------------------------------

    def _obstacle_raster(self, fp: Footprint) -> tuple[int, int, np.ndarray]:
        """The obstacle's inflated raster on the cells around it: first cell and values."""
        spec = self.spec
        xmin, ymin, xmax, ymax = fp.bounds()
        margin = self.obstacle_inflate + spec.resolution
        i0 = math.floor((xmin - margin - spec.lower[0]) / spec.resolution)
        i1 = math.floor((xmax + margin - spec.lower[0]) / spec.resolution) + 1
        j0 = math.floor((ymin - margin - spec.lower[1]) / spec.resolution)
        j1 = math.floor((ymax + margin - spec.lower[1]) / spec.resolution) + 1
        return i0, j0, rasterise([fp], spec, self.obstacle_inflate, cells=(i0, i1, j0, j1))

    def _base_counts(self, fixed: list[Footprint], movable: list[Footprint], deadline: float | None) -> np.ndarray:
        spec = self.spec
        nx, ny = spec.shape
        pad = self._reach + 2
        # the floor beyond the grid and beyond ``spec``'s rectangle is obstacle (as in build_grid)
        cells = (-pad, nx + pad, -pad, ny + pad)
        raster = rasterise(fixed, spec, self.obstacle_inflate, bounds=(spec.lower, spec.upper),
                           cells=cells).astype(np.float32)
        raster[:pad] = raster[-pad:] = 1.0
        raster[:, :pad] = raster[:, -pad:] = 1.0
        for fp in movable:
            i0, j0, r = self._obstacle_raster(fp)
            a0, b0 = i0 + pad, j0 + pad
            sa = slice(max(a0, 0), min(a0 + r.shape[0], raster.shape[0]))
            sb = slice(max(b0, 0), min(b0 + r.shape[1], raster.shape[1]))
            raster[sa, sb] += r[sa.start - a0:sa.stop - a0, sb.start - b0:sb.stop - b0]
        convolve = Convolution(raster)
        base = np.empty((self.bins, nx, ny), dtype=np.int16)
        for h, kernel in enumerate(self._kernels):
            stop_if_past(deadline, "building the walking lattice")
            hits = convolve(kernel[::-1, ::-1])[pad:pad + nx, pad:pad + ny]
            base[h] = np.minimum(np.rint(hits), np.iinfo(np.int16).max).astype(np.int16)
        return base

    def _patch(self, fp: Footprint) -> _Patch:
        """The counts one obstacle adds (memoised by its geometry)."""
        key = geometry_key(fp)
        found = self._patches.get(key)
        if found is not None:
            self._patches.move_to_end(key)
            return found
        i0, j0, r = self._obstacle_raster(fp)
        image = r.astype(np.float32)
        n = self._reach
        counts = np.empty((self.bins, r.shape[0] + 2 * n, r.shape[1] + 2 * n), dtype=np.int16)
        shape = (image.shape[0] + 2 * n, image.shape[1] + 2 * n)
        fft_shape = tuple(sp_fft.next_fast_len(k, True) for k in shape)
        transform = sp_fft.rfft2(image, fft_shape)
        for h, kernel in enumerate(self._kernels):
            # full convolution with the flipped kernel: entry k is cell i0 - n + k
            full = sp_fft.irfft2(transform * sp_fft.rfft2(kernel[::-1, ::-1], fft_shape), fft_shape)
            counts[h] = np.rint(full[:shape[0], :shape[1]]).astype(np.int16)
        patch = _Patch(i0 - n, j0 - n, counts)
        self._patches[key] = patch
        self._patch_bytes += counts.nbytes
        while self._patch_bytes > MAX_PATCH_BYTES and len(self._patches) > 1:
            _, old = self._patches.popitem(last=False)
            self._patch_bytes -= old.counts.nbytes
        return patch

    def _apply(self, counts: np.ndarray, window: Window, fp: Footprint, sign: int,
               bins: tuple[int, int] | None = None) -> None:
        patch = self._patch(fp)
        i0, i1, j0, j1 = window
        a0, b0 = max(patch.i0, i0), max(patch.j0, j0)
        a1 = min(patch.i0 + patch.counts.shape[1], i1)
        b1 = min(patch.j0 + patch.counts.shape[2], j1)
        if a0 >= a1 or b0 >= b1:
            return
        h0, h1 = bins if bins is not None else (0, self.bins)
        piece = patch.counts[h0:h1, a0 - patch.i0:a1 - patch.i0, b0 - patch.j0:b1 - patch.j0]
        view = counts[:, a0 - i0:a1 - i0, b0 - j0:b1 - j0]
        if sign > 0:
            view += piece
        else:
            view -= piece

    def counts(self, present: Mapping[str, Footprint], window: Window | None = None,
               bins: tuple[int, int] | None = None) -> np.ndarray:
        """The counts (bins, wx, wy) of ``window`` (default the whole floor) with the fixed
        geometry and exactly the movable objects ``present`` (name -> footprint where it stands);
        with ``bins`` ``(h0, h1)``, of the heading bins ``h0 <= h < h1`` only."""
        nx, ny = self.spec.shape
        i0, i1, j0, j1 = window if window is not None else (0, nx, 0, ny)
        i0, i1, j0, j1 = max(i0, 0), min(i1, nx), max(j0, 0), min(j1, ny)
        h0, h1 = bins if bins is not None else (0, self.bins)
        counts = self.base[h0:h1, i0:i1, j0:j1].copy()
        w = (i0, i1, j0, j1)
        for name, key in self.base_movable.items():
            fp = present.get(name)
            if fp is None or geometry_key(fp) != key:
                self._apply(counts, w, self._base_footprints[name], -1, (h0, h1))
        for name, fp in present.items():
            if self.base_movable.get(name) != geometry_key(fp):
                self._apply(counts, w, fp, +1, (h0, h1))
        return counts

    def grid(self, present: Mapping[str, Footprint], window: Window | None = None) -> ConfigurationGrid:
        """`build_grid`'s conservative grid (of ``window``, if given) with the fixed geometry and
        the movable objects ``present``."""
        spec = self.spec
        nx, ny = spec.shape
        i0, i1, j0, j1 = window if window is not None else (0, nx, 0, ny)
        i0, i1, j0, j1 = max(i0, 0), min(i1, nx), max(j0, 0), min(j1, ny)
        free = np.empty((spec.headings, i1 - i0, j1 - j0), dtype=bool)
        for h0 in range(0, self.bins, GRID_CHUNK):  # one chunk of counts at a time
            h1 = min(h0 + GRID_CHUNK, self.bins)
            np.less_equal(self.counts(present, (i0, i1, j0, j1), (h0, h1)), 0, out=free[h0:h1])
        if self.bins < spec.headings:
            free[self.bins:] = free[:self.bins]
        if (i0, i1, j0, j1) == (0, nx, 0, ny):
            return ConfigurationGrid(spec, free, "conservative", self.clearance)
        wx, wy = i1 - i0, j1 - j0
        lower = (spec.lower[0] + i0 * spec.resolution, spec.lower[1] + j0 * spec.resolution)
        upper = (lower[0] + (wx - 0.5) * spec.resolution, lower[1] + (wy - 0.5) * spec.resolution)
        sub = GridSpec(spec.resolution, spec.headings, lower, upper)
        return ConfigurationGrid(sub, free, "conservative", self.clearance, (i0 > 0, i1 < nx, j0 > 0, j1 < ny))

    @property
    def nbytes(self) -> int:
        """Bytes held by the base counts and the memoised object contributions."""
        return self.base.nbytes + self._patch_bytes

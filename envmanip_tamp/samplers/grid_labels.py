"""Connected components of a configuration grid's free cells, headings wrapping around.

Free cells are 8-connected within a heading bin and joined to the same cell in the adjacent
bins, the last bin next to the first. `label_wrapped` labels them with
`scipy.ndimage.label`, a chunk of heading bins at a time (so that a deadline can stop it
between chunks), and joins the labels that meet across chunks and across the wrap with a
union of the pairs (`scipy.sparse.csgraph.connected_components`). A grid whose second half
of bins repeats the first (a rectangle turned by pi covers the same floor) is labelled over
half of its bins plus one, and the two copies joined where they meet.

Memory: the raw labels are uint16 while they number fewer than 65 535 (int32 beyond). Those
of a repeating grid are stored for its first half of bins plus one only (`WrappedLabels`: the
other half is the same labels shifted by their count), 2 x (H/2 + 1) bytes a floor cell (66 B
at 64 bins) rather than 4 x H; a chunk of bins is labelled into int32 scratch, then copied.
A labelled 60 m x 40 m floor at 2 cm and 64 bins holds 0.4 GB of labels besides its 0.4 GB
of free cells.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from envmanip_tamp.samplers.base import stop_if_past

__all__ = ["LABEL_CHUNK", "WrappedLabels", "label_wrapped"]


def _label_structure() -> np.ndarray:
    structure = np.zeros((3, 3, 3), dtype=bool)
    structure[1] = True  # 8-connected within a heading bin
    structure[0, 1, 1] = structure[2, 1, 1] = True  # same cell, adjacent bins
    return structure


def _union_roots(n: int, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
    """The map from each of the labels ``0..n`` to the smallest label it is joined to by
    ``pairs`` (the connected components of the graph the pairs make)."""
    if not pairs:
        return np.arange(n + 1)
    ends = np.asarray(pairs, dtype=np.int64)
    graph = coo_matrix((np.ones(len(ends), dtype=np.int8), (ends[:, 0], ends[:, 1])), shape=(n + 1, n + 1))
    _, component = connected_components(graph, directed=False)
    smallest = np.full(component.max() + 1, n + 1, dtype=np.int64)
    np.minimum.at(smallest, component, np.arange(n + 1))
    return smallest[component]


def _label_pairs(a: np.ndarray, b: np.ndarray) -> list[tuple[int, int]]:
    """The distinct (a, b) label pairs of cells labelled in both ``a`` and ``b``."""
    both = (a > 0) & (b > 0)
    if not both.any():
        return []
    a, b = a[both].astype(np.int64), b[both].astype(np.int64)
    codes = np.unique(a * (int(b.max()) + 1) + b)
    base = int(b.max()) + 1
    return list(zip((codes // base).tolist(), (codes % base).tolist()))


LABEL_CHUNK = 12
"""Heading bins labelled at a time (the deadline is checked between chunks)."""


@dataclass(frozen=True, slots=True, eq=False)
class WrappedLabels:
    """The raw labels of every heading bin of a (headings, nx, ny) grid, some stored, the rest
    derived: bin ``h`` has ``stored[h]`` for ``h <= H/2`` (every bin, if all are stored), and
    ``stored[h - H/2] + shift`` (where nonzero) beyond, for a grid whose second half of bins
    repeats the first. Index it as the full array (``labels[h, ix, iy]``, ``np.asarray``), or
    ask only for what is needed (`at`, `window`) to keep the cost to that."""

    stored: np.ndarray
    headings: int
    shift: int = 0

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.headings, *self.stored.shape[1:])

    @property
    def nbytes(self) -> int:
        return self.stored.nbytes

    @property
    def _half(self) -> int:
        """Bins beyond this one are derived (the number of bins if none is)."""
        return self.headings // 2 if self.stored.shape[0] < self.headings else self.headings

    def at(self, h, ix, iy) -> np.ndarray:
        """The raw labels of the cells ``(h, ix, iy)`` (integers or index arrays)."""
        h = np.asarray(h)
        derived = h > self._half
        values = self.stored[np.where(derived, h - self._half, h), ix, iy]
        if not self.shift or not derived.any():
            return values
        return np.where(derived & (values > 0), values.astype(np.int64) + self.shift, values)

    def window(self, i0: int, i1: int, j0: int, j1: int) -> np.ndarray:
        """The raw labels of every bin of the cells ``i0 <= ix < i1``, ``j0 <= iy < j1``:
        a (headings, i1 - i0, j1 - j0) array (made, so its cost is the window's)."""
        part = self.stored[:, i0:i1, j0:j1]
        if self.stored.shape[0] == self.headings:
            return part
        half = self._half
        out = np.empty((self.headings, *part.shape[1:]), dtype=np.int64)
        out[:half + 1] = part[:half + 1]
        rest = out[half + 1:]
        rest[...] = part[1:self.headings - half]
        np.add(rest, self.shift, out=rest, where=rest > 0)
        return out

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        full = self.window(0, self.stored.shape[1], 0, self.stored.shape[2])
        return full if dtype is None else full.astype(dtype)

    def __getitem__(self, key) -> np.ndarray:
        if isinstance(key, tuple) and len(key) == 3 and not any(isinstance(k, slice) for k in key):
            return self.at(*key)
        return np.asarray(self)[key]


def _label_slab(free: np.ndarray, deadline: float | None) -> tuple[np.ndarray, int, list[tuple[int, int]]]:
    """Labels of ``free`` without the wrap: chunks of `LABEL_CHUNK` heading bins are labelled
    in turn, their labels numbered on, and the pairs of labels that meet across a chunk
    boundary returned for the union-find."""
    labels = np.empty(free.shape, dtype=np.uint16)
    scratch = np.empty((min(LABEL_CHUNK, free.shape[0]), *free.shape[1:]), dtype=np.int32)
    pairs: list[tuple[int, int]] = []
    n = 0
    structure = _label_structure()
    for start in range(0, free.shape[0], LABEL_CHUNK):
        stop_if_past(deadline, "labelling a configuration grid's components")
        chunk = free[start:start + LABEL_CHUNK]
        part = scratch[:chunk.shape[0]]
        k = ndimage.label(chunk, structure=structure, output=part)
        if n:
            np.add(part, n, out=part, where=part > 0)
        if n + k > np.iinfo(labels.dtype).max:
            labels = labels.astype(np.int32)  # more labels than uint16 holds (rare)
        labels[start:start + chunk.shape[0]] = part
        if start > 0:
            pairs += _label_pairs(labels[start - 1], labels[start])
        n += k
    return labels, n, pairs


def _label_symmetric(free: np.ndarray, deadline: float | None = None) -> tuple[WrappedLabels, np.ndarray]:
    """`label_wrapped` of a grid whose second half of heading bins repeats the first (a
    rectangle turned by pi covers the same floor): only bins ``0..H/2`` are labelled (bin
    ``H/2`` equals bin 0); the other half takes the same labels shifted by their count, and
    the two copies are joined where they meet (bin ``H/2``, and bin 0 across the wrap)."""
    headings = free.shape[0]
    half = headings // 2
    slab, n, inner = _label_slab(free[:half + 1], deadline)
    stop_if_past(deadline, "labelling a configuration grid's components")
    labels = WrappedLabels(slab, headings, n)
    if n == 0:
        return labels, np.arange(1)
    first, middle = slab[0].astype(np.int64), slab[half].astype(np.int64)  # the same free cells (bins 0, H/2)
    shifted_first = np.where(first > 0, first + n, 0)
    shifted_middle = np.where(middle > 0, middle + n, 0)
    pairs = inner + [(a + n, b + n) for a, b in inner]
    pairs += _label_pairs(middle, shifted_first) + _label_pairs(first, shifted_middle)
    return labels, _union_roots(2 * n, pairs)


def _repeats_half(free: np.ndarray) -> bool:
    """Whether the second half of the heading bins repeats the first (compared a bin at a time,
    without a copy of the grid)."""
    headings = free.shape[0]
    half = headings // 2
    return headings >= 4 and headings % 2 == 0 and all(np.array_equal(free[h], free[h + half])
                                                         for h in range(half))


def label_wrapped(free: np.ndarray, deadline: float | None = None) -> tuple[WrappedLabels, np.ndarray]:
    """Labels of the free cells (8-connected within a heading bin, bins adjacent, wrapping
    around) as raw labels (`WrappedLabels`) and the map ``roots`` from a raw label to its
    component's label. ``deadline`` (a ``time.perf_counter()`` value) is checked before each
    chunk of bins (`envmanip_tamp.samplers.base.TimeLimitReached`)."""
    headings = free.shape[0]
    if _repeats_half(free):
        return _label_symmetric(free, deadline)
    labels, n, pairs = _label_slab(free, deadline)
    if n == 0 or headings < 2:
        return WrappedLabels(labels, headings), np.arange(n + 1)
    # join labels across the wrap from the last heading bin to the first
    return WrappedLabels(labels, headings), _union_roots(n, pairs + _label_pairs(labels[0], labels[-1]))

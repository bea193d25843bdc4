"""Connected components of a configuration grid's free cells, headings wrapping around.

Free cells are 8-connected within a heading bin and joined to the same cell in the adjacent
bins, the last bin next to the first. `label_wrapped` labels them with
`scipy.ndimage.label`, a chunk of heading bins at a time (so that a deadline can stop it
between chunks), and joins the labels that meet across chunks and across the wrap with a
union of the pairs (`scipy.sparse.csgraph.connected_components`). A grid whose second half
of bins repeats the first (a rectangle turned by pi covers the same floor) is labelled over
half of its bins plus one, and the two copies joined where they meet.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from envmanip_tamp.samplers.base import stop_if_past

__all__ = ["LABEL_CHUNK", "label_wrapped"]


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


def _label_slab(free: np.ndarray, deadline: float | None) -> tuple[np.ndarray, int, list[tuple[int, int]]]:
    """Labels of ``free`` without the wrap: chunks of `LABEL_CHUNK` heading bins are labelled
    in turn, their labels numbered on, and the pairs of labels that meet across a chunk
    boundary returned for the union-find."""
    labels = np.empty(free.shape, dtype=np.int32)
    pairs: list[tuple[int, int]] = []
    n = 0
    structure = _label_structure()
    for start in range(0, free.shape[0], LABEL_CHUNK):
        stop_if_past(deadline, "labelling a configuration grid's components")
        part = labels[start:start + LABEL_CHUNK]
        k = ndimage.label(free[start:start + LABEL_CHUNK], structure=structure, output=part)
        if n:
            np.add(part, n, out=part, where=part > 0)
        if start > 0:
            pairs += _label_pairs(labels[start - 1], labels[start])
        n += k
    return labels, n, pairs


def _label_symmetric(free: np.ndarray, deadline: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """`label_wrapped` of a grid whose second half of heading bins repeats the first (a
    rectangle turned by pi covers the same floor): only bins ``0..H/2`` are labelled (bin
    ``H/2`` equals bin 0); the other half takes the same labels shifted by their count, and
    the two copies are joined where they meet (bin ``H/2``, and bin 0 across the wrap)."""
    headings = free.shape[0]
    half = headings // 2
    slab, n, inner = _label_slab(free[:half + 1], deadline)
    stop_if_past(deadline, "labelling a configuration grid's components")
    labels = np.empty(free.shape, dtype=slab.dtype)
    labels[:half + 1] = slab
    del slab
    second = labels[half + 1:]
    for start in range(0, half - 1, LABEL_CHUNK):  # the second half, the deadline checked between chunks
        stop_if_past(deadline, "labelling a configuration grid's components")
        part = second[start:start + LABEL_CHUNK]
        part[...] = labels[1 + start:1 + start + part.shape[0]]
        np.add(part, n, out=part, where=part > 0)
    slab = labels[:half + 1]
    if n == 0:
        return labels, np.arange(1)
    first, middle = slab[0], slab[half]          # the same free cells (bins 0 and H/2)
    shifted_first = np.where(first > 0, first + n, 0)
    shifted_middle = np.where(middle > 0, middle + n, 0)
    pairs = inner + [(a + n, b + n) for a, b in inner]
    pairs += _label_pairs(middle, shifted_first) + _label_pairs(first, shifted_middle)
    return labels, _union_roots(2 * n, pairs)


def label_wrapped(free: np.ndarray, deadline: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Labels of the free cells (8-connected within a heading bin, bins adjacent, wrapping
    around) as raw labels and the map ``roots`` from a raw label to its component's label.
    ``deadline`` (a ``time.perf_counter()`` value) is checked before each chunk of bins
    (`envmanip_tamp.samplers.base.TimeLimitReached`)."""
    headings = free.shape[0]
    if headings >= 4 and headings % 2 == 0 and np.array_equal(free[:headings // 2], free[headings // 2:]):
        return _label_symmetric(free, deadline)
    labels, n, pairs = _label_slab(free, deadline)
    if n == 0 or headings < 2:
        return labels, np.arange(n + 1)
    # join labels across the wrap from the last heading bin to the first
    return labels, _union_roots(n, pairs + _label_pairs(labels[0], labels[-1]))

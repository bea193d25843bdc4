"""The planning grids' compact storage (issue 13, item 1): a repeating grid's labels are kept for
half of its heading bins plus one, as uint16, and read as the full labelling; a grid of an
arrangement is made a chunk of heading bins at a time, cell for cell the grid of its counts."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from envmanip_tamp.samplers.cspace_grid import build_grid
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.grid_labels import _label_pairs, _label_structure, _union_roots, label_wrapped
from envmanip_tamp.samplers.walking_lattice_grid import IncrementalGrid
from tests.samplers.test_cspace_grid import FOOT, SPEC, clutter


@pytest.mark.parametrize("seed", [0, 1])
def test_a_repeating_grids_labels_are_stored_for_half_its_bins_as_uint16_and_read_as_the_full_labelling(seed):
    grid = build_grid(clutter(seed, 10), SPEC, FOOT, mode="optimistic")
    labels, roots = label_wrapped(grid.free)
    headings, nx, ny = grid.free.shape
    assert labels.stored.shape == (headings // 2 + 1, nx, ny) and labels.stored.dtype == np.uint16
    assert labels.nbytes == 2 * (headings // 2 + 1) * nx * ny
    full, n = ndimage.label(grid.free, structure=_label_structure())
    slow = _union_roots(n, _label_pairs(full[0], full[-1]))[full]
    fast = roots[np.asarray(labels)]
    assert np.array_equal(fast > 0, slow > 0)
    pairs = {(int(a), int(b)) for a, b in zip(fast[fast > 0], slow[slow > 0])}
    assert len(pairs) == len({a for a, _ in pairs}) == len({b for _, b in pairs})  # one-to-one
    rng = np.random.default_rng(seed)
    h, ix, iy = rng.integers(0, headings, 500), rng.integers(0, nx, 500), rng.integers(0, ny, 500)
    assert np.array_equal(roots[labels.at(h, ix, iy)], fast[h, ix, iy])
    assert np.array_equal(roots[labels.window(10, 40, 5, 30)], fast[:, 10:40, 5:30])


def test_labels_in_a_mask_read_only_its_bounding_box_and_agree_with_the_full_labels():
    grid = build_grid(clutter(2, 10), SPEC, FOOT, mode="conservative")
    components = grid.components()
    for x, y in ((0.5, 0.5), (2.0, 1.5), (3.6, 2.7)):
        cells = grid.cells_near(x, y, 0.3)
        assert grid.labels_in(cells) == {int(v) for v in np.unique(components[:, cells]) if v}
        some = (np.arange(SPEC.headings) % 3 == 0)[:, None, None] & cells[None]
        assert grid.labels_in(some) == {int(v) for v in np.unique(components[some]) if v}
    assert grid.labels_in(np.zeros(SPEC.shape, dtype=bool)) == set()


def test_a_grid_made_a_chunk_of_bins_at_a_time_is_the_grid_of_its_counts():
    obstacles = clutter(3, 10)
    movable = {f"o{i}": fp for i, fp in enumerate(obstacles[:6])}
    lattice = IncrementalGrid(GridSpec(0.02, 64, SPEC.lower, SPEC.upper), FOOT, obstacles[6:], movable)
    present = {name: fp for name, fp in movable.items() if name not in ("o1", "o4")}
    whole = lattice.counts(present) <= 0
    assert np.array_equal(lattice.grid(present).free, np.concatenate([whole, whole]))
    window = (20, 150, 10, 120)
    assert np.array_equal(lattice.grid(present, window).free,
                          np.concatenate([whole, whole])[:, 20:150, 10:120])

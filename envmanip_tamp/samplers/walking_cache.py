"""`WalkingCache`: the clearance fields, configuration grids and lattice counts of one planning
run, kept by obstacle geometry and bounded by count and bytes (least recently used first out)."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from envmanip_tamp.samplers.clearance import ClearanceField, build_clearance_field
from envmanip_tamp.samplers.cspace_grid import ConfigurationGrid, build_grid
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.walking_lattice_grid import IncrementalGrid
from envmanip_tamp.world.footprint import Footprint

if TYPE_CHECKING:
    from envmanip_tamp.samplers.walking_world import WalkingWorld

Bounds = tuple[tuple[float, float], tuple[float, float]]
"""A floor rectangle ``(lower, upper)`` (m)."""


def _geometry_key(footprints: Sequence[Footprint]) -> tuple:
    keys = []
    for fp in footprints:
        shape = np.round(fp.vertices, 9).tobytes() if fp.vertices is not None else round(float(fp.radius), 9)
        keys.append((round(fp.centre[0], 9), round(fp.centre[1], 9), shape))
    return tuple(sorted(keys))


def _nbytes(value: object) -> int:
    """Bytes a cached clearance field or configuration grid holds (its arrays, and a field's
    list of distances once made: about 32 bytes an entry)."""
    if isinstance(value, ConfigurationGrid):
        return value.nbytes
    if isinstance(value, ClearanceField):
        return value.distance.nbytes + (32 * value.distance.size if "list" in value._memo else 0)
    return 0


class WalkingCache:
    """Clearance fields and configuration grids by obstacle geometry, least recently used
    first out. One per planning run.

    Each store is bounded by a count and by the bytes its values hold (``max_field_bytes``,
    ``max_grid_bytes``): a whole-floor grid of a 30 m x 30 m floor at 2 cm and 64 bins
    holds 150 MB, and 450 MB more once labelled. The value just made is always kept, even
    alone over the bound."""

    def __init__(self, max_fields: int = 32, max_grids: int = 16, max_patches: int = 4096, *,
                 max_field_bytes: int = 400_000_000, max_grid_bytes: int = 800_000_000) -> None:
        self._fields: OrderedDict[tuple, ClearanceField] = OrderedDict()
        self._grids: OrderedDict[tuple, ConfigurationGrid] = OrderedDict()
        self._patches: dict = {}
        self.max_fields, self.max_grids, self.max_patches = max_fields, max_grids, max_patches
        self.max_field_bytes, self.max_grid_bytes = max_field_bytes, max_grid_bytes
        self._lattice: tuple[tuple, IncrementalGrid] | None = None

    @staticmethod
    def _get(store: OrderedDict, key: tuple, make: Callable[[], object], limit: int, max_bytes: int):
        if key in store:
            store.move_to_end(key)
            return store[key]
        # values grow after they are stored (labels, lists): the bound is applied before the
        # new value joins, counting what the others hold now, and again once it has
        WalkingCache._evict(store, limit - 1, max_bytes)
        value = make()
        store[key] = value
        WalkingCache._evict(store, limit, max_bytes)
        return value

    @staticmethod
    def _evict(store: OrderedDict, limit: int, max_bytes: int) -> None:
        """Drop the least recently used values until at most ``limit`` are left and they hold
        at most ``max_bytes`` (the most recent one stays, whatever it holds)."""
        total = sum(_nbytes(v) for v in store.values())
        while len(store) > limit or (total > max_bytes and len(store) > 1):
            _, old = store.popitem(last=False)
            total -= _nbytes(old)

    def nbytes(self) -> int:
        """Bytes held by the cached fields, grids and the lattice."""
        held = sum(_nbytes(v) for store in (self._fields, self._grids) for v in store.values())
        return held + (self._lattice[1].nbytes if self._lattice is not None else 0)

    def field(self, obstacles: Sequence[Footprint], bounds: Bounds) -> ClearanceField:
        key = (_geometry_key(obstacles), bounds)
        if len(self._patches) > self.max_patches:
            self._patches.clear()

        def make() -> ClearanceField:
            return build_clearance_field(obstacles, bounds, patches=self._patches)

        return self._get(self._fields, key, make, self.max_fields, self.max_field_bytes)

    def grid(self, obstacles: Sequence[Footprint], spec: GridSpec, footprint: tuple[float, float],
             mode: str, *, deadline: float | None = None,
             window: tuple[int, int, int, int] | None = None, clearance: float = 0.0) -> ConfigurationGrid:
        """The grid (of a ``window`` of ``spec``'s cells; ``clearance``: see `build_grid`), built
        if it is not cached (``deadline``: see `build_grid`)."""
        key = (_geometry_key(obstacles), spec, footprint, mode, window, clearance)
        return self._get(self._grids, key,
                         lambda: build_grid(obstacles, spec, footprint, mode=mode, deadline=deadline,
                                            window=window, clearance=clearance),
                         self.max_grids, self.max_grid_bytes)

    def lattice(self, world: WalkingWorld, spec: GridSpec, *, deadline: float | None = None) -> IncrementalGrid:
        """The conservative grid counts of ``world`` on ``spec`` (`IncrementalGrid`), built on
        first use from the fixed geometry and the movable objects where they stand then, and
        kept for the run (every arrangement of the objects is derived from it)."""
        fixed = world.fixed_footprints()
        key = (_geometry_key(fixed), spec, tuple(world.footprint))
        if self._lattice is None or self._lattice[0] != key:
            self._lattice = (key, IncrementalGrid(spec, world.footprint, fixed, world.movable_footprints(),
                                                  deadline=deadline))
        return self._lattice[1]

    def cached_grid(self, obstacles: Sequence[Footprint], spec: GridSpec, footprint: tuple[float, float],
                    mode: str, *, window: tuple[int, int, int, int] | None = None) -> ConfigurationGrid | None:
        """The grid if it is in the cache (never builds one)."""
        return self._grids.get((_geometry_key(obstacles), spec, footprint, mode, window, 0.0))

    def cached_grids(self, obstacles: Sequence[Footprint], spec: GridSpec, footprint: tuple[float, float],
                     mode: str) -> list[ConfigurationGrid]:
        """Every cached grid of these obstacles, of the whole floor or a window of it, most
        recently used first (never builds one)."""
        prefix = (_geometry_key(obstacles), spec, footprint, mode)
        return [g for k, g in reversed(self._grids.items()) if k[:4] == prefix]

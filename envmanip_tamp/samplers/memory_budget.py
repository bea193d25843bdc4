"""Planning memory, estimated from the floor and the grids before anything big is allocated,
and the bound on it (``envmanip solve --memory-limit GB``, docs/contract.md section 1).

Planning memory grows with the floor's area: every array the size of the floor is a grid of
cells of `LATTICE_RESOLUTION` m, with `LATTICE_HEADINGS` heading bins where it is a
configuration grid. `estimate_memory` adds them up per floor cell (`CELL_COSTS`, bytes a
cell) on top of what the process holds before any of them (`BASELINE_BYTES`: the interpreter,
the geometric backends, the robot model and its reachable area). The parts held at the peak:

- the walking lattice's grid counts (`envmanip_tamp.samplers.walking_lattice_grid`): int16,
  half of the heading bins;
- the task graph's conservative grid, its free cells (a byte a bin) and its labels
  (`envmanip_tamp.samplers.grid_labels`: uint16, half of the bins plus one);
- a walk's grid over a window of the floor, up to the whole floor for a walk across it, and
  labelled when its search asks whether its ends are connected at all (with the int32
  scratch of a chunk of `LABEL_CHUNK` bins);
- that walk's lattice search (its free cells as bytes, its heuristic as a list of floats);
- two clearance fields of the walking-path sampler (float64 and a list of floats): one kept,
  one being made.

What the walking cache keeps beyond that (more clearance fields, configuration grids of the
complete check and of earlier walks) is bounded by the room the estimate leaves under the
limit (`cache_bounds`, at most the cache's defaults), so that the estimate plus the caches
stay within ``--memory-limit``. The complete check's whole-floor optimistic grid replaces the
walk's grid when it runs (after the routes failed) and costs no more.

Calibration (peak RSS by ``/usr/bin/time`` of ``envmanip solve --strategy task-graph
--walking none``, two shared cores, the caches at their defaults): 0.23 GB for ``free_walk``
(6 x 5 m), 0.41 GB ``paper_lab`` (10 x 8 m), 0.66 GB ``walls_100`` (20 x 14 m), 1.0 GB
``walls_300`` (30 x 20 m), 1.8 GB ``clutter_300`` (31 x 31 m, 0.5 GB of it clearance fields
in the cache), 3.25 GB the 60 x 40 m office of 300 objects (3.7 GB with ``backtrack``): about
0.3 GB and 420-470 B a floor cell besides the cache. `BASELINE_BYTES` and `CELL_COSTS` lie
at or above that.

A GB here is 2^30 bytes (as ``free -g`` and NumPy's allocation errors count).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from envmanip_tamp.errors import InputError

LABEL_CHUNK = 12
"""`envmanip_tamp.samplers.grid_labels.LABEL_CHUNK` (a test holds them equal)."""

GB = 2**30
"""Bytes in a GB of ``--memory-limit`` (a GiB)."""

LATTICE_RESOLUTION = 0.02
"""Cell size (m) of the planning grids (`envmanip_tamp.samplers.walking_lattice.LATTICE_RESOLUTION`;
a test holds them equal, so that this module needs no NumPy)."""
LATTICE_HEADINGS = 64
"""Heading bins of the planning grids (`envmanip_tamp.samplers.walking_lattice.LATTICE_HEADINGS`)."""

BASELINE_BYTES = 350 * 2**20
"""What a planning process holds besides its floor-sized arrays: the interpreter, the backends,
the robot model and its reachable area, the IK and whole-body motions (measured: about 0.2 GB
for ``free_walk`` and 0.3 GB for ``paper_lab``, whose grids are small)."""

MAX_FIELD_BYTES = 400_000_000
"""Bytes of clearance fields the walking cache keeps (its ``max_field_bytes`` default)."""
MAX_GRID_BYTES = 800_000_000
"""Bytes of configuration grids the walking cache keeps by default (its ``max_grid_bytes``)."""
FIELD_BYTES_PER_CELL = 40
"""A clearance field: float64 distances (8 B a cell) and their list (about 32 B an entry)."""
FIELD_MARGIN = 0.5
"""The clearance field reaches this far (m) beyond the floor on every side."""

DEFAULT_SHARE = 0.5
"""The default ``--memory-limit``: this share of the memory available when the run starts."""


def _cell_costs(headings: int) -> dict[str, float]:
    half = headings // 2
    labelled_grid = headings + 2 * (half + 1)  # free cells, a byte a bin; uint16 labels of half + 1 bins
    return {
        "walking lattice counts": 2 * half,
        "task graph grid": labelled_grid,
        "walk grid": labelled_grid + 4 * min(LABEL_CHUNK, half + 1),  # and its labelling's scratch
        "lattice search": 2 * half + 40,  # free cells twice (a copy and its bytes), the heuristic's floats
    }


CELL_COSTS = _cell_costs(LATTICE_HEADINGS)
"""Bytes per floor cell of each floor-sized part at the peak (64 bins: 64 + 130 + 178 + 104 =
476 B)."""


@dataclass(frozen=True, slots=True)
class MemoryEstimate:
    """The planning memory a floor needs.

    Attributes:
        size: the floor's extent (m, x then y).
        resolution: cell size (m) of the grids.
        headings: heading bins of the configuration grids.
        cells: floor cells at ``resolution``.
        parts: ``(what, bytes)`` of each part held at the peak, the baseline first.
    """

    size: tuple[float, float]
    resolution: float
    headings: int
    cells: int
    parts: tuple[tuple[str, int], ...]

    @property
    def bytes(self) -> int:
        """The estimated peak (bytes)."""
        return sum(b for _, b in self.parts)

    @property
    def gb(self) -> float:
        return self.bytes / GB

    def describe(self) -> str:
        """``planning this 60 x 40 m floor needs about 3.8 GB at the 0.02 m grid``."""
        return (f"planning this {self.size[0]:g} x {self.size[1]:g} m floor needs about {_gb(self.bytes)} "
                f"at the {self.resolution:g} m grid")


def _gb(n: float) -> str:
    """Bytes as GB, two significant digits below 10 (``3.8 GB``, ``0.45 GB``, ``37 GB``)."""
    value = n / GB
    return f"{value:.2g} GB" if value < 10 else f"{value:,.0f} GB"


def estimate_memory(bounds: tuple[tuple[float, float], tuple[float, float]], *,
                    resolution: float = LATTICE_RESOLUTION, headings: int = LATTICE_HEADINGS) -> MemoryEstimate:
    """The planning memory of the floor rectangle ``bounds`` ``(lower, upper)`` (m) with grids of
    ``resolution`` (m) and ``headings`` bins: arithmetic only, nothing allocated."""
    (x0, y0), (x1, y1) = bounds
    width, depth = float(x1) - float(x0), float(y1) - float(y0)
    cells = math.ceil(width / resolution) * math.ceil(depth / resolution)
    parts = [("baseline", BASELINE_BYTES)]
    parts += [(what, int(cost * cells)) for what, cost in _cell_costs(headings).items()]
    field_cells = math.ceil((width + 2 * FIELD_MARGIN) / resolution) * math.ceil((depth + 2 * FIELD_MARGIN) / resolution)
    parts.append(("clearance fields", 2 * FIELD_BYTES_PER_CELL * field_cells))  # one kept, one being made
    return MemoryEstimate((width, depth), resolution, headings, cells, tuple(parts))


def machine_memory() -> tuple[int, int]:
    """The machine's ``(total, available)`` memory (bytes): ``/proc/meminfo``'s ``MemTotal``
    and ``MemAvailable`` where there is one, else the physical pages (both the total)."""
    meminfo = Path("/proc/meminfo")
    try:
        fields = dict(line.split(":", 1) for line in meminfo.read_text().splitlines() if ":" in line)
        total = int(fields["MemTotal"].split()[0]) * 1024
        return total, int(fields.get("MemAvailable", fields["MemTotal"]).split()[0]) * 1024
    except (OSError, KeyError, ValueError):
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        return total, total


def default_memory_limit_gb() -> float:
    """The default ``--memory-limit`` (GB): `DEFAULT_SHARE` of the memory available now."""
    _, available = machine_memory()
    return DEFAULT_SHARE * available / GB


class MemoryLimitError(InputError):
    """A floor too large to plan within ``--memory-limit``: exit 2, with what it would need."""


def check_memory(scene, limit_gb: float) -> MemoryEstimate:
    """The estimate of ``scene``'s floor (`estimate_memory`), if it fits in ``limit_gb`` (GB).

    Raises:
        MemoryLimitError: it does not; the one problem says how much it needs and what to change.
    """
    estimate = estimate_memory(scene.bounds)
    if estimate.bytes > limit_gb * GB:
        raise MemoryLimitError.at(scene.source, estimate.describe(), field="bounds",
                                  expected=f"at most --memory-limit {limit_gb:.3g} GB; raise --memory-limit "
                                           "or split the floor")
    return estimate


def cache_bounds(limit_gb: float, estimate: MemoryEstimate) -> tuple[int, int]:
    """The byte bounds ``(fields, grids)`` of the walking cache under ``limit_gb`` (GB): half of
    the room the estimate leaves each, at most the cache's defaults (`MAX_FIELD_BYTES`,
    `MAX_GRID_BYTES`; the cache keeps the value just made whatever its size: the estimate
    counts one of each)."""
    half_room = max(limit_gb * GB - estimate.bytes, 0) / 2.0
    return int(min(MAX_FIELD_BYTES, half_room)), int(min(MAX_GRID_BYTES, half_room))

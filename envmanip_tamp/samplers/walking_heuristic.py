"""The heuristic of the lattice search (`envmanip_tamp.samplers.walking_lattice`): 8-connected
geodesic distances on a floor raster from a set of goal cells (`geodesic`), and their cheap
lower bound on blocks of cells (`coarse_geodesic`). Units: m."""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from envmanip_tamp.samplers.cspace_grid import floor_graph_edges


def geodesic(free2d: np.ndarray, sources: dict[tuple[int, int], float], resolution: float) -> np.ndarray:
    """(wx, wy) 8-connected geodesic distances (m) on the cells of ``free2d`` from ``sources``
    (cell -> starting cost); inf where unreachable."""
    wx, wy = free2d.shape
    grid_index, r0, c0, w0 = floor_graph_edges(free2d, resolution)
    cells = np.flatnonzero(grid_index.ravel() >= 0)
    rows, cols, weights = [r0], [c0], [w0]
    n = cells.size + 1  # one extra node: the super-source joined to every source by its cost
    src_rows = [n - 1] * len(sources)
    src_cols = [int(grid_index[c]) for c in sources]
    src_w = [max(v, 1e-12) for v in sources.values()]
    rows.append(np.array(src_rows, dtype=np.int64))
    cols.append(np.array(src_cols, dtype=np.int64))
    weights.append(np.array(src_w, dtype=float))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    w = np.concatenate(weights)
    adjacency = coo_matrix((w, (r, c)), shape=(n, n)).tocsr()
    dist = dijkstra(adjacency, directed=False, indices=n - 1)
    out = np.full(wx * wy, np.inf)
    out[cells] = dist[:-1]
    return out.reshape(wx, wy)


HEURISTIC_BLOCK = 3
"""The heuristic's 2-D geodesic is computed on blocks of this many cells a side."""


def coarse_geodesic(free2d: np.ndarray, sources: dict[tuple[int, int], float], resolution: float,
                     block: int = HEURISTIC_BLOCK) -> np.ndarray:
    """A lower bound (m) on the 8-connected geodesic distance from each cell of ``free2d`` to the
    ``sources``: the geodesic on blocks of ``block`` x ``block`` cells (a block is free if one of
    its cells is), less a block diagonal for where the ends lie in their blocks; inf where no
    block path leads (then no cell path does either)."""
    if block <= 1:
        return geodesic(free2d, sources, resolution)
    wx, wy = free2d.shape
    bx, by = -(-wx // block), -(-wy // block)
    padded = np.zeros((bx * block, by * block), dtype=bool)
    padded[:wx, :wy] = free2d
    coarse = padded.reshape(bx, block, by, block).any(axis=(1, 3))
    coarse_sources: dict[tuple[int, int], float] = {}
    for (ix, iy), cost in sources.items():
        key = (ix // block, iy // block)
        coarse_sources[key] = min(cost, coarse_sources.get(key, math.inf))
    dist = geodesic(coarse, coarse_sources, resolution * block)
    dist = np.maximum(dist - resolution * block * math.sqrt(2.0), 0.0)
    return np.repeat(np.repeat(dist, block, axis=0), block, axis=1)[:wx, :wy]

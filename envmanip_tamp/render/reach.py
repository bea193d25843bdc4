"""A hand's reachable area seen from above (paper Fig. 6), drawn on a matplotlib ``Axes``."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.collections import PolyCollection

from envmanip_tamp.samplers.reach_map import HAND_COLOURS, ReachableArea
from envmanip_tamp.world.shapes import Pose2D


def draw_reachable_area(ax: Any, area: ReachableArea, hand: str, *,
                        z_band: tuple[float, float] | None = None,
                        stance: Pose2D | None = None, color: str | None = None,
                        alpha: float = 0.45, label: str | None = None) -> Any:
    """Draw ``hand``'s reachable area seen from above on a matplotlib ``Axes`` (paper Fig. 6).

    A grid column is drawn when a reachable cell lies in ``z_band`` = (low, high) (m; the
    whole height when ``None``). stance: the floor pose to draw it at (world frame; default
    the stance frame itself). color: default green for the right hand, yellow for the left.
    Returns the matplotlib ``PolyCollection``.
    """
    grid = area.grid
    cells = area.maps[hand]
    zs = grid.z[0] + grid.step * np.arange(grid.shape[2])
    if z_band is not None:
        cells = cells[:, :, (zs >= z_band[0] - 1e-9) & (zs <= z_band[1] + 1e-9)]
    columns = np.argwhere(cells.any(axis=2)) if cells.shape[2] else np.zeros((0, 2), int)
    half = grid.step / 2.0
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    centres = grid.lower[:2] + grid.step * columns.astype(float)
    squares = centres[:, None, :] + corners[None, :, :]
    if stance is not None:
        squares = stance.transform_points(squares.reshape(-1, 2)).reshape(-1, 4, 2)
    collection = PolyCollection(list(squares), facecolors=color or HAND_COLOURS.get(hand, "grey"),
                                edgecolors="none", alpha=alpha,
                                label=label if label is not None else f"{hand} hand")
    ax.add_collection(collection)
    ax.autoscale_view()
    return collection

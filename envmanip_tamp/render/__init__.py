"""Figures of a scene and of a plan in it: a top-down map (matplotlib) and a 3-D view.

`render_top_down` draws the floor, fixed geometry, the movable objects coloured by
type and labelled with name, type and mass, the robot's start and goal, and with a
plan its walking paths, each displacement (numbered in order) and where each object
ends up. `draw_scene` draws the same onto any matplotlib axes, for other figures
(benchmark reports, reachable-area plots). `render_3d` renders the scene in PyBullet.

No pyplot: each figure is a `matplotlib.figure.Figure` on its own Agg canvas, so
nothing global (backend, current figure) is touched. Files are written atomically.

The package: `top_view` (the top-down figure), `still` (the 3-D view), `drawing` (the pieces
of the top-down view), `labels` (label placement) and `reach` (a hand's reachable area).
"""

from envmanip_tamp.render.reach import draw_reachable_area
from envmanip_tamp.render.still import render_3d
from envmanip_tamp.render.top_view import draw_scene, render_top_down, top_down_figure

__all__ = ["draw_reachable_area", "draw_scene", "render_3d", "render_top_down", "top_down_figure"]

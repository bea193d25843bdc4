"""Figures of a scene and of a plan in it: a top-down map (matplotlib), a 3-D still
(PyBullet), and the 3-D replay of a plan as an offline HTML page (meshcat) or a GIF.

`render_top_down` draws the floor, fixed geometry, the movable objects coloured by
type and labelled with name, type and mass, the robot's start and goal, and with a
plan its walking paths, each displacement (numbered in order) and where each object
ends up. `draw_scene` draws the same onto any matplotlib axes, for other figures
(benchmark reports, reachable-area plots). `render_3d` renders the scene in PyBullet.
`render_html` writes the replay (scene, robot from its URDF, the plan played with a
timeline) as one self-contained page; `render_gif` as an animated GIF. `render_file`
picks the format from the output's suffix (`RENDER_FORMATS`).

No pyplot: each figure is a `matplotlib.figure.Figure` on its own Agg canvas, so
nothing global (backend, current figure) is touched. Files are written atomically.

The package: `top_view` (the top-down figure), `still` (the 3-D view), `drawing` (the pieces
of the top-down view), `labels` (label placement), `reach` (a hand's reachable area),
`formats` (output formats by suffix), `envmanip_tamp.backends.visual_geometry` (the URDF's visuals posed by
pinocchio), `replay_timeline` (a plan as keyframes), `replay_scene` (what the replay
draws), `html_replay` (meshcat page) and `gif_replay` (PyBullet frames). Names are
imported when first used, so ``import envmanip_tamp.render.formats`` stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "draw_reachable_area": "envmanip_tamp.render.reach",
    "render_3d": "envmanip_tamp.render.still",
    "draw_scene": "envmanip_tamp.render.top_view",
    "render_top_down": "envmanip_tamp.render.top_view",
    "top_down_figure": "envmanip_tamp.render.top_view",
    "render_html": "envmanip_tamp.render.html_replay",
    "render_gif": "envmanip_tamp.render.gif_replay",
    "render_file": "envmanip_tamp.render.formats",
    "output_format": "envmanip_tamp.render.formats",
    "RENDER_FORMATS": "envmanip_tamp.render.formats",
}

__all__ = [
    "RENDER_FORMATS", "draw_reachable_area", "draw_scene", "output_format", "render_3d", "render_file",
    "render_gif", "render_html", "render_top_down", "top_down_figure",
]


def __getattr__(name: str) -> Any:
    """Import an exported name's module on first use (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value

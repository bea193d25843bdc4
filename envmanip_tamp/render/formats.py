"""The picture formats a scene or plan can be written as, chosen by the output's suffix.

`RENDER_FORMATS` maps each suffix to what it holds: ``.png`` a still (the top-down map, or
PyBullet's 3-D view with ``--view 3d``), ``.html`` the 3-D replay in one offline file
(`envmanip_tamp.render.html_replay`), ``.gif`` the replay as an animation
(`envmanip_tamp.render.gif_replay`). `output_format` checks a path against it before any
work is done, so that a wrong suffix writes nothing; `render_file` writes a path in its
format. This module imports no drawing library until it draws.
"""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING

from envmanip_tamp.errors import InputError

if TYPE_CHECKING:
    from envmanip_tamp.plan.model import Plan
    from envmanip_tamp.world.scene import Scene

RENDER_FORMATS = MappingProxyType({
    ".png": "a still picture (top-down map, or the 3-D view with --view 3d)",
    ".html": "the 3-D replay, one self-contained offline page",
    ".gif": "the 3-D replay as an animated GIF",
})
"""Output suffixes (lower case) and what each writes."""


def expected_formats() -> str:
    """``.png, .html or .gif``: the known suffixes, for messages."""
    names = list(RENDER_FORMATS)
    return ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else names[0]


def output_format(path: Path | str) -> str:
    """The format (``.png``, ``.html`` or ``.gif``) of an output path, from its suffix.

    Raises:
        InputError: the suffix is none of `RENDER_FORMATS`; the message lists them.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in RENDER_FORMATS:
        what = f"unknown output format '{suffix}'" if suffix else "no suffix to tell the output format"
        raise InputError.at(path, what, expected=expected_formats())
    return suffix


def render_file(scene: Scene, out: Path | str, *, plan: Plan | None = None, view: str = "top",
                reachable_area: object | None = None) -> None:
    """Write ``scene`` (and ``plan``) to ``out`` in the format its suffix names, atomically.

    Args:
        scene: the scene.
        out: a ``.png``, ``.html`` or ``.gif`` path.
        plan: a plan to draw or replay; None for the scene alone.
        view: for ``.png``: ``top`` (the top-down map) or ``3d`` (PyBullet's still).
        reachable_area: for the top-down ``.png``: a hand's reachable area to draw.

    Raises:
        InputError: an unknown suffix, an option the format does not draw, or a plan that
            does not fit the scene.
    """
    suffix = output_format(out)
    if suffix != ".png" and view != "top":
        raise InputError.at(out, f"--view {view} draws a PNG still", field="--view",
                            expected="an OUT.png, or --view top with .html or .gif")
    if reachable_area is not None and (suffix != ".png" or view != "top"):
        raise InputError.at(out, "--reachable-area is drawn on the top view only",
                            field="--reachable-area", expected="--view top and an OUT.png")
    if suffix == ".html":
        from envmanip_tamp.render.html_replay import render_html

        render_html(scene, out, plan=plan)
    elif suffix == ".gif":
        from envmanip_tamp.render.gif_replay import render_gif

        render_gif(scene, out, plan=plan)
    elif view == "3d":
        from envmanip_tamp.render.still import render_3d

        render_3d(scene, out, plan=plan)
    else:
        from envmanip_tamp.render.top_view import render_top_down

        render_top_down(scene, out, plan=plan, reachable_area=reachable_area)  # type: ignore[arg-type]

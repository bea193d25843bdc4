"""The top-down view of a scene and of a plan in it: `draw_scene` onto any axes, the figure
with its legend and title (`top_down_figure`) and the file (`render_top_down`)."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon
from matplotlib.ticker import MultipleLocator

from envmanip_tamp.atomic import atomic_output
from envmanip_tamp.errors import InputError
from envmanip_tamp.plan.model import Plan
from envmanip_tamp.render.drawing import (
    FIXED_COLOUR,
    FLOOR_COLOUR,
    FOOT_COLOURS,
    GOAL_COLOUR,
    LABEL_FONT_PT,
    LEGEND_ROW_IN,
    MARGIN,
    PATH_COLOUR,
    START_COLOUR,
    check_plan,
    draw_object,
    draw_plan,
    draw_start_goal,
    mass_text,
    patch,
)
from envmanip_tamp.render.labels import Label, LabelLayout, place_labels
from envmanip_tamp.render.reach import draw_reachable_area
from envmanip_tamp.samplers.reach_map import ReachableArea
from envmanip_tamp.world.footprint import Footprint

if TYPE_CHECKING:
    from envmanip_tamp.world.scene import Scene


def draw_scene(
    ax: Axes,
    scene: Scene,
    *,
    plan: Plan | None = None,
    labels: bool = True,
    grasps: bool = False,
    footprints: bool = True,
    scale_bar: bool = True,
) -> list:
    """Draw the scene (and optionally a plan in it) top-down onto ``ax``, in metres.

    Sets the axes' limits (the floor plus `MARGIN` m), equal aspect and ticks. Labels are
    placed last, to avoid what is drawn; give the axes their final size first.

    Args:
        ax: matplotlib axes.
        scene: the scene.
        plan: a plan to overlay: walking paths, displacements numbered in order, each
            displaced object's footprint at its new pose (dashed).
        labels: label each movable object with name, type and mass (start and goal
            are always labelled).
        grasps: mark the grasp points of each object.
        footprints: draw the robot's footprint every `FOOTPRINT_SPACING` m along walks.
        scale_bar: draw a 1 m scale bar below the floor.

    Returns:
        Legend handles for what was drawn (pass them to ``legend(handles=...)``).

    Raises:
        InputError: the plan names another scene or an object the scene does not have.
    """
    if plan is not None:
        check_plan(scene, plan)
    (x0, y0), (x1, y1) = scene.bounds
    view = (x0 - MARGIN, y0 - MARGIN, x1 + MARGIN, y1 + MARGIN)
    ax.set_xlim(view[0], view[2])
    ax.set_ylim(view[1], view[3])
    ax.set_aspect("equal", adjustable="box")
    span = max(x1 - x0, y1 - y0)
    tick = 1.0 if span <= 15 else (2.0 if span <= 30 else 5.0)
    ax.xaxis.set_major_locator(MultipleLocator(tick))
    ax.yaxis.set_major_locator(MultipleLocator(tick))
    ax.grid(True, color="#d8d8d8", lw=0.5, ls=":")
    ax.set_axisbelow(True)
    ax.set_xlabel("x [m]", fontsize=8)
    ax.set_ylabel("y [m]", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.add_patch(
        Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], fc=FLOOR_COLOUR, ec="#404040", lw=1.6, zorder=1)
    )

    layout = LabelLayout()
    for f in scene.fixed:
        fp = Footprint.of_shape(f.shape, f.pose)
        ax.add_patch(patch(fp, fc=FIXED_COLOUR, ec="#555555", lw=0.7, zorder=3))
        layout.objects.append(fp.bounds())
    for obj in scene.movable:
        fp = draw_object(ax, obj, obj.pose, dashed=False, grasps=grasps)
        layout.objects.append(fp.bounds())
        if labels:
            text = f"{obj.name}\n{obj.type.name} {mass_text(obj.mass)} kg"
            layout.labels.append(Label(text, fp.bounds(), obj.type.colour))
    if plan is not None and plan.solved:
        draw_plan(ax, scene, plan, layout, footprints=footprints)
    draw_start_goal(ax, scene, layout)
    if scale_bar:
        bx, by = x0, y0 - 0.62 * MARGIN
        ax.plot(
            [bx, bx + 1.0], [by, by], color="#202020", lw=2.0, solid_capstyle="butt", zorder=8, clip_on=False
        )
        for x in (bx, bx + 1.0):
            ax.plot([x, x], [by - 0.06, by + 0.06], color="#202020", lw=1.0, zorder=8, clip_on=False)
        ax.text(bx + 1.08, by, "1 m", fontsize=7, va="center", ha="left", zorder=8)
    place_labels(ax, layout, view, fontsize=LABEL_FONT_PT)
    return _legend_handles(scene, plan)


def _legend_handles(scene: Scene, plan: Plan | None) -> list:
    handles: list = []
    colours = {obj.type.name: obj.type.colour for obj in scene.movable}
    for name, colour in sorted(colours.items()):
        handles.append(Patch(fc=(*to_rgb(colour), 0.3), ec=colour, lw=1.2, label=name.replace("_", " ")))
    if scene.fixed:
        handles.append(Patch(fc=FIXED_COLOUR, ec="#555555", lw=0.7, label="fixed geometry"))
    handles.append(
        Patch(fc=(*to_rgb(START_COLOUR), 0.25), ec=START_COLOUR, lw=1.3, label="start (robot footprint)")
    )
    handles.append(Patch(fc=(*to_rgb(GOAL_COLOUR), 0.25), ec=GOAL_COLOUR, lw=1.3, label="goal"))
    if plan is not None and plan.solved:
        handles.append(Line2D([], [], color=PATH_COLOUR, lw=1.5, label="walk"))
        if plan.walking is not None:
            for side, colour in FOOT_COLOURS.items():
                handles.append(Patch(fc=(*to_rgb(colour), 0.25), ec=colour, lw=0.6, label=f"{side} footsteps"))
        if plan.displace_steps():
            handles.append(
                Line2D([], [], color=PATH_COLOUR, lw=1.3, ls=(0, (4, 2)), label="walk while displacing")
            )
            handles.append(
                Line2D(
                    [],
                    [],
                    color="#555555",
                    lw=1.8,
                    marker=">",
                    markevery=[1],
                    ms=5,
                    label="object displacement",
                )
            )
            handles.append(Patch(fill=False, ec="#555555", ls=(0, (3, 2)), label="object at its new pose"))
    return handles


def _subtitle(scene: Scene, plan: Plan | None) -> str:
    if plan is None:
        kinds = len(scene.movable)
        text = f"{len(scene.fixed)} fixed, {kinds} movable objects; robot {scene.robot.name}"
        return text + (f" -- {scene.description}" if scene.description else "")
    head = f"strategy {plan.strategy}, criterion {plan.cost}, seed {plan.seed} \u2014 {plan.status}"
    if not plan.solved:
        return f"{head}: {plan.reason}"
    m = plan.metrics
    parts = []
    if m.cost is not None:
        parts.append(f"cost {m.cost:.2f}")
    if m.walk_distance is not None:
        parts.append(f"walk {m.walk_distance:.2f} m")
    if m.workload is not None:
        parts.append(f"workload {m.workload:.1f} kg")
    n = len(plan.displaced)
    parts.append(f"{n} displacement{'s' if n != 1 else ''}")
    return f"{head}: " + ", ".join(parts)


def _output_format(out: Path) -> str:
    fmt = out.suffix.lstrip(".").lower() or "png"
    supported = FigureCanvasAgg(Figure()).get_supported_filetypes()
    if fmt not in supported:
        raise InputError.at(
            out, f"unsupported image format '.{fmt}'", expected=f"one of {', '.join(sorted(supported))}"
        )
    return fmt


def top_down_figure(
    scene: Scene,
    *,
    plan: Plan | None = None,
    title: str | None = None,
    dpi: int = 150,
    grasps: bool = False,
    footprints: bool = True,
) -> Figure:
    """The top-down figure of `render_top_down`, on its own Agg canvas, for callers that
    embed it elsewhere (``figure.savefig(buffer)``). Arguments as for `render_top_down`."""
    (x0, y0), (x1, y1) = scene.bounds
    w_m, h_m = x1 - x0 + 2 * MARGIN, y1 - y0 + 2 * MARGIN
    scale = min(9.0 / w_m, 7.5 / h_m, 1.6)  # inches per metre
    left, bottom, right, top = 0.65, 0.5, 2.1, 0.75  # inches around the axes
    ax_w, ax_h = w_m * scale, h_m * scale
    legend_h = 0.2 + LEGEND_ROW_IN * len(_legend_handles(scene, plan))
    fig_w, fig_h = left + ax_w + right, bottom + max(ax_h, legend_h) + top
    fig = Figure(figsize=(fig_w, fig_h), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((left / fig_w, (fig_h - top - ax_h) / fig_h, ax_w / fig_w, ax_h / fig_h))
    handles = draw_scene(ax, scene, plan=plan, grasps=grasps, footprints=footprints)
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        fontsize=7,
        frameon=True,
        framealpha=1.0,
        edgecolor="#cccccc",
        borderaxespad=0.0,
        handlelength=1.8,
    )
    fig.text(
        left / fig_w,
        1 - 0.22 / fig_h,
        title or f"Scene '{scene.name}'",
        fontsize=11,
        fontweight="bold",
        ha="left",
        va="top",
    )
    sub = textwrap.fill(_subtitle(scene, plan), width=max(40, int((fig_w - left) * 14)))
    fig.text(left / fig_w, 1 - 0.46 / fig_h, sub, fontsize=7.5, ha="left", va="top", color="#444444")
    return fig


def render_top_down(
    scene: Scene,
    out: Path | str,
    *,
    plan: Plan | None = None,
    title: str | None = None,
    dpi: int = 150,
    grasps: bool = False,
    footprints: bool = True,
    reachable_area: ReachableArea | None = None,
    reach_height: float = 0.8,
) -> None:
    """Write a top-down figure of the scene (and plan) to ``out``, atomically.

    The format follows the suffix (``.png``; ``.pdf`` and ``.svg`` work too). The figure
    is sized from the floor: at most about 9 x 7.5 inches for the floor, plus a legend.

    Args:
        scene: the scene.
        out: the image file to write.
        plan: a plan to overlay (its status and metrics go in the title).
        title: the title (default: the scene's name).
        dpi: resolution of raster output, dots per inch.
        grasps: mark the objects' grasp points.
        footprints: draw robot footprints along the walking paths.
        reachable_area: draw each hand's reachable area (paper Fig. 6: green right, yellow
            left) around the robot at its start, in a 0.1 m band at ``reach_height`` (m).

    Raises:
        InputError: unsupported output format, or a plan that does not fit the scene.
    """
    out = Path(out)
    fmt = _output_format(out)
    fig = top_down_figure(scene, plan=plan, title=title, dpi=dpi, grasps=grasps, footprints=footprints)
    if reachable_area is not None:
        ax = fig.axes[0]
        band = (reach_height - 0.05, reach_height + 0.05)
        for hand in sorted(reachable_area.maps, reverse=True):
            draw_reachable_area(ax, reachable_area, hand, z_band=band, stance=scene.start, alpha=0.35,
                                label=f"{hand} hand reach at {reach_height:.2f} m")
        ax.legend(loc="lower right", fontsize=7)
    with atomic_output(out) as tmp:
        fig.savefig(tmp, format=fmt, dpi=dpi)

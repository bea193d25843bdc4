"""Figures of a scene and of a plan in it: a top-down map (matplotlib) and a 3-D view.

`render_top_down` draws the floor, fixed geometry, the movable objects coloured by
type and labelled with name, type and mass, the robot's start and goal, and with a
plan its walking paths, each displacement (numbered in order) and where each object
ends up. `draw_scene` draws the same onto any matplotlib axes, for other figures
(benchmark reports, reachable-area plots). `render_3d` renders the scene in PyBullet.

No pyplot: each figure is a `matplotlib.figure.Figure` on its own Agg canvas, so
nothing global (backend, current figure) is touched. Files are written atomically.
"""

from __future__ import annotations

import itertools
import math
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.image import imsave
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon
from matplotlib.ticker import MultipleLocator

from envmanip_tamp.atomic import atomic_output
from envmanip_tamp.errors import InputError
from envmanip_tamp.plan.labels import Box2, Label, LabelLayout, place_labels
from envmanip_tamp.plan.model import DisplaceStep, GraspStep, Plan, WalkStep
from envmanip_tamp.samplers.reachable_area import ReachableArea, draw_reachable_area
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Pose2D, wrap_angle

if TYPE_CHECKING:
    from envmanip_tamp.world.scene import MovableObject, Scene

FIXED_COLOUR = "#8f8f8f"
FLOOR_COLOUR = "#fbfbf8"
START_COLOUR = "#6a3d9a"
GOAL_COLOUR = "#e08000"
PATH_COLOUR = "#303030"
LABEL_FONT_PT = 6.5
BADGE_FONT_PT = 6.5
BADGE_RADIUS_PT = 5.5
"""About the radius (points) of a displacement's number badge; its arrow stops there."""
FOOTPRINT_SPACING = 0.5
"""Distance (m) between the robot footprints drawn along walking paths."""
LEGEND_ROW_IN = 0.16
"""Height (inches) of a legend row, to leave room for the legend beside a flat floor."""
MARGIN = 0.45
"""Space (m) around the floor in the top-down view; the scale bar sits in it."""


def _darker(colour: str, factor: float = 0.7) -> tuple[float, float, float]:
    r, g, b = to_rgb(colour)
    return (r * factor, g * factor, b * factor)


# --- geometry helpers -----------------------------------------------------------


def _patch(fp: Footprint, **style) -> Polygon | Circle:
    if fp.vertices is None:
        return Circle(fp.centre, float(fp.radius), **style)
    return Polygon(fp.vertices, closed=True, **style)


def _part_pose(obj_pose: Pose2D, position: tuple[float, float, float], yaw: float) -> Pose2D:
    x, y = obj_pose.transform_points(np.array([[position[0], position[1]]]))[0]
    return Pose2D(float(x), float(y), obj_pose.yaw + yaw)


def _interpolate(path: Sequence[tuple[float, float, float]], spacing: float) -> list[Pose2D]:
    """Poses every ``spacing`` m along a base path (heading turned the short way), ends included."""
    poses = [Pose2D(*path[0])]
    carry = 0.0
    for a, b in itertools.pairwise(path):
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        turn = wrap_angle(b[2] - a[2])
        s = spacing - carry
        while s < length:
            t = s / length
            poses.append(Pose2D(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * turn))
            s += spacing
        carry = (carry + length) % spacing if length > 0 else carry
    last = Pose2D(*path[-1])
    if len(path) > 1 and poses[-1].distance_to(last) > 0.25 * spacing:
        poses.append(last)
    return poses


def _polyline_boxes(
    points: Sequence[tuple[float, float]], half: float = 0.04, step: float = 0.1
) -> list[Box2]:
    """Small boxes covering a polyline, as label obstacles."""
    boxes = []
    for a, b in itertools.pairwise(points):
        n = max(1, int(math.hypot(b[0] - a[0], b[1] - a[1]) / step))
        for k in range(n + 1):
            x = a[0] + (b[0] - a[0]) * k / n
            y = a[1] + (b[1] - a[1]) * k / n
            boxes.append((x - half, y - half, x + half, y + half))
    return boxes


# --- drawing ---------------------------------------------------------------------


def _mass_text(mass: float) -> str:
    return f"{round(mass, 2):g}"


def _draw_object(ax: Axes, obj: MovableObject, pose: Pose2D, *, dashed: bool, grasps: bool) -> Footprint:
    colour = obj.type.colour
    fp = obj.footprint(pose)
    if dashed:
        ax.add_patch(
            _patch(fp, fc=colour, ec=colour, alpha=0.9, lw=1.0, ls=(0, (3, 2)), fill=False, zorder=4)
        )
        ax.add_patch(_patch(fp, fc=colour, ec="none", alpha=0.10, zorder=3))
        return fp
    ax.add_patch(_patch(fp, fc=colour, ec="none", alpha=0.30, zorder=3))
    ax.add_patch(_patch(fp, fill=False, ec=colour, lw=1.2, zorder=4))
    if len(obj.type.parts) > 1:
        for part in obj.type.parts:
            part_fp = Footprint.of_shape(part.shape, _part_pose(pose, part.position, part.yaw))
            ax.add_patch(_patch(part_fp, fill=False, ec=_darker(colour), lw=0.4, alpha=0.8, zorder=4))
    if grasps:
        points = np.array([h.position[:2] for g in obj.type.grasps for h in g.hands])
        if len(points):
            world = pose.transform_points(points)
            ax.plot(world[:, 0], world[:, 1], ".", ms=2.5, color=_darker(colour, 0.5), zorder=5)
    return fp


def _draw_robot(ax: Axes, scene: Scene, pose: Pose2D, colour: str, *, alpha: float = 0.25) -> Box2:
    """The robot's footprint and heading arrow; returns the box they cover."""
    fp = scene.robot_footprint(pose)
    ax.add_patch(_patch(fp, fc=colour, ec="none", alpha=alpha, zorder=6))
    ax.add_patch(_patch(fp, fill=False, ec=colour, lw=1.3, zorder=6))
    length = 0.8 * max(scene.robot.footprint)
    ax.annotate(
        "",
        xy=(pose.x + length * math.cos(pose.yaw), pose.y + length * math.sin(pose.yaw)),
        xytext=(pose.x, pose.y),
        zorder=7,
        arrowprops=dict(
            arrowstyle="-|>,head_length=0.5,head_width=0.25", color=colour, lw=1.4, shrinkA=0, shrinkB=0
        ),
    )
    tip_x, tip_y = pose.x + length * math.cos(pose.yaw), pose.y + length * math.sin(pose.yaw)
    xmin, ymin, xmax, ymax = fp.bounds()
    return (
        min(xmin, tip_x - 0.05),
        min(ymin, tip_y - 0.05),
        max(xmax, tip_x + 0.05),
        max(ymax, tip_y + 0.05),
    )


def _draw_start_goal(ax: Axes, scene: Scene, layout: LabelLayout) -> None:
    box = _draw_robot(ax, scene, scene.start, START_COLOUR)
    layout.objects.append(box)
    layout.labels.append(Label("start", box, START_COLOUR, START_COLOUR))
    goal = scene.goal
    if goal.yaw is not None:
        box = _draw_robot(ax, scene, goal.pose(), GOAL_COLOUR)
    else:
        radius = max(scene.robot.footprint) / 2
        ax.add_patch(Circle((goal.x, goal.y), radius, fc=GOAL_COLOUR, ec="none", alpha=0.25, zorder=6))
        ax.add_patch(Circle((goal.x, goal.y), radius, fill=False, ec=GOAL_COLOUR, lw=1.3, zorder=6))
        ax.plot([goal.x], [goal.y], "+", color=GOAL_COLOUR, ms=6, mew=1.3, zorder=7)
        box = (goal.x - radius, goal.y - radius, goal.x + radius, goal.y + radius)
    layout.objects.append(box)
    layout.labels.append(Label("goal", box, GOAL_COLOUR, _darker(GOAL_COLOUR, 0.8)))  # type: ignore[arg-type]


def _draw_path(
    ax: Axes,
    scene: Scene,
    path: Sequence[tuple[float, float, float]],
    layout: LabelLayout,
    *,
    carrying: bool,
    footprints: bool,
) -> None:
    xy = [(p[0], p[1]) for p in path]
    ax.plot(
        [p[0] for p in xy],
        [p[1] for p in xy],
        color=PATH_COLOUR,
        lw=1.3 if carrying else 1.5,
        ls=(0, (4, 2)) if carrying else "-",
        solid_capstyle="round",
        zorder=5,
    )
    layout.paths.extend(_polyline_boxes(xy))
    for a, b in itertools.pairwise(xy):
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if length > 0.6:  # a direction mark mid-segment
            mx, my = (a[0] + b[0]) / 2, (a[1] + b[1]) / 2
            ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
            ax.annotate(
                "",
                xy=(mx + 0.06 * ux, my + 0.06 * uy),
                xytext=(mx - 0.06 * ux, my - 0.06 * uy),
                zorder=5,
                arrowprops=dict(
                    arrowstyle="-|>,head_length=0.45,head_width=0.22",
                    color=PATH_COLOUR,
                    lw=0.8,
                    shrinkA=0,
                    shrinkB=0,
                ),
            )
    if footprints and len(path) > 1:
        for pose in _interpolate(path, FOOTPRINT_SPACING):
            ax.add_patch(
                _patch(scene.robot_footprint(pose), fill=False, ec=PATH_COLOUR, lw=0.4, alpha=0.28, zorder=2)
            )


def _badge(ax: Axes, x: float, y: float, number: int, colour: tuple[float, float, float]) -> None:
    """The number of a displacement, in a circle at the object's new pose."""
    ax.text(
        x,
        y,
        str(number),
        fontsize=BADGE_FONT_PT,
        fontweight="bold",
        ha="center",
        va="center",
        color=colour,
        zorder=10,
        bbox=dict(boxstyle="circle,pad=0.2", fc="white", ec=colour, lw=0.9),
    )


def _draw_plan(ax: Axes, scene: Scene, plan: Plan, layout: LabelLayout, *, footprints: bool) -> None:
    number = 0
    for step in plan.steps:
        if isinstance(step, WalkStep):
            _draw_path(ax, scene, step.path, layout, carrying=False, footprints=footprints)
        elif isinstance(step, GraspStep):
            obj = scene.movable_named(step.object)
            fp = scene.robot_footprint(Pose2D(*step.stance))
            ax.add_patch(_patch(fp, fill=False, ec=obj.type.colour, lw=0.7, alpha=0.8, zorder=5))
        elif isinstance(step, DisplaceStep):
            number += 1
            obj = scene.movable_named(step.object)
            colour = obj.type.colour
            _draw_path(ax, scene, step.path, layout, carrying=True, footprints=False)
            new_fp = _draw_object(ax, obj, Pose2D(*step.to_pose), dashed=True, grasps=False)
            layout.objects.append(new_fp.bounds())
            xy = [(p[0], p[1]) for p in step.object_path]
            if len(xy) < 2 or xy[0] == xy[-1]:
                xy = [tuple(step.from_pose[:2]), tuple(step.to_pose[:2])]
            ax.plot([p[0] for p in xy[:-1]], [p[1] for p in xy[:-1]], color=_darker(colour), lw=1.8, zorder=7)
            ax.annotate(
                "",
                xy=xy[-1],
                xytext=xy[-2],
                zorder=7,
                arrowprops=dict(
                    arrowstyle="-|>,head_length=0.6,head_width=0.3",
                    color=_darker(colour),
                    lw=1.8,
                    shrinkA=0,
                    shrinkB=BADGE_RADIUS_PT,
                ),
            )
            layout.paths.extend(_polyline_boxes(xy, half=0.06))
            _badge(ax, step.to_pose[0], step.to_pose[1], number, _darker(colour))


def _check_plan(scene: Scene, plan: Plan) -> None:
    if plan.scene != scene.name:
        raise InputError.at(
            scene.source,
            f"the plan is for scene '{plan.scene}', not '{scene.name}'",
            field="name",
            expected="the scene the plan was made for",
        )
    names = {obj.name for obj in scene.movable}
    for i, step in enumerate(plan.steps):
        obj = getattr(step, "object", None)
        if obj is not None and obj not in names:
            raise InputError.at(
                scene.source,
                f"plan step {i} ({step.action}) moves '{obj}', which the scene does not have",
                expected=f"one of the scene's movable objects {sorted(names)}",
            )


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
        _check_plan(scene, plan)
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
        ax.add_patch(_patch(fp, fc=FIXED_COLOUR, ec="#555555", lw=0.7, zorder=3))
        layout.objects.append(fp.bounds())
    for obj in scene.movable:
        fp = _draw_object(ax, obj, obj.pose, dashed=False, grasps=grasps)
        layout.objects.append(fp.bounds())
        if labels:
            text = f"{obj.name}\n{obj.type.name} {_mass_text(obj.mass)} kg"
            layout.labels.append(Label(text, fp.bounds(), obj.type.colour))
    if plan is not None and plan.solved:
        _draw_plan(ax, scene, plan, layout, footprints=footprints)
    _draw_start_goal(ax, scene, layout)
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


def render_3d(
    scene: Scene, out: Path | str, *, plan: Plan | None = None, width: int = 1280, height: int = 960
) -> None:
    """Write a 3-D view of the scene rendered by PyBullet to ``out`` (PNG), atomically.

    Without a plan the robot stands at the start; with a solved plan every displaced
    object stands at its final pose and the robot at the plan's last pose.

    Args:
        scene: the scene.
        out: the PNG file to write.
        plan: a plan whose end state to show.
        width, height: image size in pixels.

    Raises:
        InputError: a plan that does not fit the scene.
    """
    from envmanip_tamp.backends.pybullet_world import PyBulletWorld

    out = Path(out)
    if plan is not None:
        _check_plan(scene, plan)
    with PyBulletWorld(scene) as world:
        if plan is not None and plan.solved:
            for name, pose in plan.final_object_poses().items():
                world.set_object_pose(name, Pose2D(*pose))
            final = plan.final_robot_pose()
            if final is not None:
                world.set_robot_base(Pose2D(*final))
        image = world.camera_image(width, height)
    with atomic_output(out) as tmp:
        imsave(tmp, np.ascontiguousarray(image, dtype=np.uint8), format="png")

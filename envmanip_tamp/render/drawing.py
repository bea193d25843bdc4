"""The drawing pieces of the top-down view: colours and sizes, the footprint patch, movable
objects, the robot, start and goal, walking paths and a plan's displacements (numbered), and
the check that a plan fits the scene drawn. Drawn on a matplotlib ``Axes``; units: m."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import to_rgb
from matplotlib.patches import Circle, Polygon

from envmanip_tamp.errors import InputError
from envmanip_tamp.plan.model import MOVING_STEPS, GraspStep, Plan, WalkStep
from envmanip_tamp.render.labels import Box2, Label, LabelLayout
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
FOOT_COLOURS = {"left": "#1f77b4", "right": "#d62728"}
"""Footsteps of the left and right foot (`draw_footsteps`)."""
"""Distance (m) between the robot footprints drawn along walking paths."""
LEGEND_ROW_IN = 0.16
"""Height (inches) of a legend row, to leave room for the legend beside a flat floor."""
MARGIN = 0.45
"""Space (m) around the floor in the top-down view; the scale bar sits in it."""

def darker(colour: str, factor: float = 0.7) -> tuple[float, float, float]:
    r, g, b = to_rgb(colour)
    return (r * factor, g * factor, b * factor)


# --- geometry helpers -----------------------------------------------------------


def patch(fp: Footprint, **style) -> Polygon | Circle:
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


def mass_text(mass: float) -> str:
    return f"{round(mass, 2):g}"


def draw_object(ax: Axes, obj: MovableObject, pose: Pose2D, *, dashed: bool, grasps: bool) -> Footprint:
    colour = obj.type.colour
    fp = obj.footprint(pose)
    if dashed:
        ax.add_patch(
            patch(fp, fc=colour, ec=colour, alpha=0.9, lw=1.0, ls=(0, (3, 2)), fill=False, zorder=4)
        )
        ax.add_patch(patch(fp, fc=colour, ec="none", alpha=0.10, zorder=3))
        return fp
    ax.add_patch(patch(fp, fc=colour, ec="none", alpha=0.30, zorder=3))
    ax.add_patch(patch(fp, fill=False, ec=colour, lw=1.2, zorder=4))
    if len(obj.type.parts) > 1:
        for part in obj.type.parts:
            part_fp = Footprint.of_shape(part.shape, _part_pose(pose, part.position, part.yaw))
            ax.add_patch(patch(part_fp, fill=False, ec=darker(colour), lw=0.4, alpha=0.8, zorder=4))
    if grasps:
        points = np.array([h.position[:2] for g in obj.type.grasps for h in g.hands])
        if len(points):
            world = pose.transform_points(points)
            ax.plot(world[:, 0], world[:, 1], ".", ms=2.5, color=darker(colour, 0.5), zorder=5)
    return fp


def _draw_robot(ax: Axes, scene: Scene, pose: Pose2D, colour: str, *, alpha: float = 0.25) -> Box2:
    """The robot's footprint and heading arrow; returns the box they cover."""
    fp = scene.robot_footprint(pose)
    ax.add_patch(patch(fp, fc=colour, ec="none", alpha=alpha, zorder=6))
    ax.add_patch(patch(fp, fill=False, ec=colour, lw=1.3, zorder=6))
    length = 0.8 * max(scene.robot.footprint)
    ax.annotate(
        "",
        xy=(pose.x + length * math.cos(pose.yaw), pose.y + length * math.sin(pose.yaw)),
        xytext=(pose.x, pose.y),
        zorder=7,
        arrowprops={
            "arrowstyle": "-|>,head_length=0.5,head_width=0.25", "color": colour, "lw": 1.4, "shrinkA": 0, "shrinkB": 0
        },
    )
    tip_x, tip_y = pose.x + length * math.cos(pose.yaw), pose.y + length * math.sin(pose.yaw)
    xmin, ymin, xmax, ymax = fp.bounds()
    return (
        min(xmin, tip_x - 0.05),
        min(ymin, tip_y - 0.05),
        max(xmax, tip_x + 0.05),
        max(ymax, tip_y + 0.05),
    )


def draw_start_goal(ax: Axes, scene: Scene, layout: LabelLayout) -> None:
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
    layout.labels.append(Label("goal", box, GOAL_COLOUR, darker(GOAL_COLOUR, 0.8)))  # type: ignore[arg-type]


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
                arrowprops={
                    "arrowstyle": "-|>,head_length=0.45,head_width=0.22",
                    "color": PATH_COLOUR,
                    "lw": 0.8,
                    "shrinkA": 0,
                    "shrinkB": 0,
                },
            )
    if footprints and len(path) > 1:
        for pose in _interpolate(path, FOOTPRINT_SPACING):
            ax.add_patch(
                patch(scene.robot_footprint(pose), fill=False, ec=PATH_COLOUR, lw=0.4, alpha=0.28, zorder=2)
            )


def draw_footsteps(ax: Axes, scene: Scene, step: object) -> None:
    """The sole plates of a walk or displace step's footsteps (`docs/contract.md` section 3b),
    the left and right foot in `FOOT_COLOURS`; nothing for a step without them."""
    walking = getattr(step, "walking", None)
    params = scene.robot.walking
    if walking is None or params is None:
        return
    length, width = params.foot_size
    for footstep in walking.footsteps:
        sole = Footprint.rectangle(Pose2D(*footstep.pose), length, width)
        ax.add_patch(patch(sole, fill=True, fc=(*to_rgb(FOOT_COLOURS[footstep.side]), 0.25),
                           ec=FOOT_COLOURS[footstep.side], lw=0.4, zorder=4))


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
        bbox={"boxstyle": "circle,pad=0.2", "fc": "white", "ec": colour, "lw": 0.9},
    )


def draw_plan(ax: Axes, scene: Scene, plan: Plan, layout: LabelLayout, *, footprints: bool) -> None:
    number = 0
    for step in plan.steps:
        draw_footsteps(ax, scene, step)
        if isinstance(step, WalkStep):
            _draw_path(ax, scene, step.path, layout, carrying=False, footprints=footprints)
        elif isinstance(step, GraspStep):
            obj = scene.movable_named(step.object)
            fp = scene.robot_footprint(Pose2D(*step.stance))
            ax.add_patch(patch(fp, fill=False, ec=obj.type.colour, lw=0.7, alpha=0.8, zorder=5))
        elif isinstance(step, MOVING_STEPS):
            number += 1
            obj = scene.movable_named(step.object)
            colour = obj.type.colour
            _draw_path(ax, scene, step.path, layout, carrying=True, footprints=False)
            new_fp = draw_object(ax, obj, Pose2D(*step.to_pose), dashed=True, grasps=False)
            layout.objects.append(new_fp.bounds())
            xy = [(p[0], p[1]) for p in step.object_path]
            if len(xy) < 2 or xy[0] == xy[-1]:
                xy = [tuple(step.from_pose[:2]), tuple(step.to_pose[:2])]
            ax.plot([p[0] for p in xy[:-1]], [p[1] for p in xy[:-1]], color=darker(colour), lw=1.8, zorder=7)
            ax.annotate(
                "",
                xy=xy[-1],
                xytext=xy[-2],
                zorder=7,
                arrowprops={
                    "arrowstyle": "-|>,head_length=0.6,head_width=0.3",
                    "color": darker(colour),
                    "lw": 1.8,
                    "shrinkA": 0,
                    "shrinkB": BADGE_RADIUS_PT,
                },
            )
            layout.paths.extend(_polyline_boxes(xy, half=0.06))
            _badge(ax, step.to_pose[0], step.to_pose[1], number, darker(colour))


def check_plan(scene: Scene, plan: Plan) -> None:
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

"""What the 3-D replay shows, independent of the viewer that shows it: the scene's solid
geometry with the colours of the top-down view, the robot's visuals from its URDF, and the
plan's timeline (`envmanip_tamp.render.replay_timeline`).

`replay_of` builds it once; the HTML replay (meshcat) and the GIF (PyBullet's camera) both
draw from it. Units: m, rad, s; colours are ``#rrggbb`` strings.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

from envmanip_tamp.backends.visual_geometry import RobotGeometry
from envmanip_tamp.errors import InputError
from envmanip_tamp.plan.model import Plan
from envmanip_tamp.render.drawing import FIXED_COLOUR, FLOOR_COLOUR, GOAL_COLOUR, check_plan
from envmanip_tamp.render.replay_timeline import ObjectPose, Timeline, build_timeline
from envmanip_tamp.world.shapes import Box, Primitive

if TYPE_CHECKING:
    from envmanip_tamp.world.scene import Scene

log = logging.getLogger(__name__)

FLOOR_EDGE = 0.25
"""How far (m) the drawn floor reaches beyond the scene's bounds."""
FOOTSTEP_COLOURS = {"right": "#2b8c3e", "left": "#3c6fc9"}
"""Footstep colours by side."""


@dataclass(frozen=True, slots=True)
class Solid:
    """A rigid body of the scene: its ``parts`` in its own frame, one colour (``#rrggbb``).

    ``pose`` is where it stands (`ObjectPose`: x, y, height of its frame, yaw); a movable
    object's pose changes along the timeline.
    """

    name: str
    parts: tuple[Primitive, ...]
    colour: str
    pose: ObjectPose


@dataclass(frozen=True, slots=True)
class Replay:
    """Everything the 3-D replay draws.

    Attributes:
        title: the scene's name (and the plan's strategy and cost, with a plan).
        bounds: the floor rectangle ((xmin, ymin), (xmax, ymax)), m.
        floor: the floor slab (its top at z = 0).
        fixed: the fixed geometry.
        movable: the movable objects, where the scene puts them.
        goal: the goal (x, y), m.
        goal_colour: the goal's colour (the top-down map's).
        robot: the robot's visuals and kinematics.
        timeline: the plan's keys (the robot standing at its start without a plan).
        sole: the sole rectangle (length, width; m) footsteps are drawn with.
        colours: the colour of each movable type, for the legend.
    """

    title: str
    bounds: tuple[tuple[float, float], tuple[float, float]]
    floor: Solid
    fixed: tuple[Solid, ...]
    movable: tuple[Solid, ...]
    goal: tuple[float, float]
    goal_colour: str
    robot: RobotGeometry
    timeline: Timeline
    sole: tuple[float, float]
    colours: tuple[tuple[str, str], ...]


def replay_of(scene: Scene, plan: Plan | None = None) -> Replay:
    """The replay of ``plan`` in ``scene`` (only the scene without a plan or with an
    unsolved one).

    Raises:
        InputError: a plan that does not fit the scene (its name, its objects, or joints the
            robot does not have).
    """
    started = time.perf_counter()
    if plan is not None:
        check_plan(scene, plan)
    (xmin, ymin), (xmax, ymax) = scene.bounds
    slab = Box((xmax - xmin + 2 * FLOOR_EDGE, ymax - ymin + 2 * FLOOR_EDGE, 0.02))
    floor = Solid("floor", (Primitive(slab, (0.0, 0.0, -0.01)),), FLOOR_COLOUR,
                  ((xmin + xmax) / 2, (ymin + ymax) / 2, 0.0, 0.0))
    fixed = tuple(Solid(f.name, (Primitive(f.shape, (0.0, 0.0, f.shape.height / 2.0)),), FIXED_COLOUR,
                        (f.pose.x, f.pose.y, 0.0, f.pose.yaw)) for f in scene.fixed)
    movable = tuple(Solid(o.name, tuple(o.type.parts), o.type.colour, (o.pose.x, o.pose.y, 0.0, o.pose.yaw))
                    for o in scene.movable)
    robot = RobotGeometry(scene.robot)
    unknown = sorted(set(plan.joint_names) - set(robot.joint_names)) if plan is not None else []
    if unknown:
        raise InputError.at(scene.source, f"the plan's joint_names include {', '.join(unknown)}, which robot "
                            f"'{scene.robot.name}' does not have", expected=f"joints of {scene.robot.name}")
    lifted = {o.name for o in scene.movable if o.type.manipulation == "lift"}
    timeline = build_timeline(robot, plan, (scene.start.x, scene.start.y, scene.start.yaw),
                              scene.robot.base_height, {s.name: s.pose for s in movable}, lifted)
    title = scene.name
    if plan is not None and plan.solved:
        title += f": {plan.strategy}, cost {plan.cost}, {len(plan.steps)} steps"
    sole = plan.walking.sole if plan is not None and plan.walking is not None else (0.22, 0.14)
    colours = tuple(sorted({(o.type.name, o.type.colour) for o in scene.movable}))
    log.info("replay of %s: %d robot keys, %.1f s, built in %.2f s", scene.name, len(timeline.robot),
             timeline.duration, time.perf_counter() - started)
    return Replay(title, scene.bounds, floor, fixed, movable, (scene.goal.x, scene.goal.y), GOAL_COLOUR,
                  robot, timeline, tuple(sole), colours)  # type: ignore[arg-type]

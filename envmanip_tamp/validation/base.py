"""What a validation reports and with what slack: `Violation`, the `CHECKS` it names, the
tolerances, and the small pose helpers the checks share."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.se2 import CHECK_STEP, Pose2D, relative, wrap_angle
from envmanip_tamp.world.shapes import Box

__all__ = [
    "CHECKS", "CHECK_STEP", "FOOT_TILT", "FOOT_TOLERANCE", "GRASP_TOLERANCE", "HELD_REACH", "HELD_TOLERANCE",
    "HELD_YAW_TOLERANCE", "LIMIT_TOLERANCE", "MIN_MARGIN", "START_TOLERANCE",
    "START_YAW_TOLERANCE", "ValidationTimeout", "Violation", "as_pose", "fmt", "near", "object_radius", "relative_to",
]

START_TOLERANCE = 0.01
"""How far (m) a path may begin from where the robot stands (plan files round to 1e-6)."""
START_YAW_TOLERANCE = 0.02
"""How far (rad) a path's first heading may be from the robot's."""
HELD_TOLERANCE = 0.02
"""How much (m) the object's position relative to the base may change along a displacement."""
HELD_YAW_TOLERANCE = 0.05
"""How much (rad) the object's heading relative to the base may change along a displacement."""
LIMIT_TOLERANCE = 1e-6
"""How far (rad; m) a joint may pass its limit (plan files round to 1e-6)."""
MIN_MARGIN = 0.02 - 1e-3
"""Least distance (m) of the CoM inside the support polygon (the planners keep 2 cm)."""
FOOT_TOLERANCE = 2e-3
"""How far (m) the left sole may be from its stance pose once the right one is on it."""
FOOT_TILT = 2e-3
"""How much (rad) the left sole may be turned from its stance pose."""
HELD_REACH = 0.6
"""How far (m) from the base a holding posture's links are taken to reach when a displace
step's base path is densified for the 3-D check of the robot in that posture (the planner's
`envmanip_tamp.strategies.motion_steps.held_posture_clear` densifies alike)."""
GRASP_TOLERANCE = 0.01
"""How far (m) each hand may be from its grasp point at the end of a grasp."""

WALKING_CHECKS = ("walking_fields", "footsteps", "zmp", "sole_tracking", "com_tracking")
"""The checks of walking fields (`envmanip_tamp.validation.walking`): a planner whose walking
patterns fail one of them falls back to its base paths."""

CHECKS = (
    "status", "joint_names", "start", "continuity", "holding", "base_collision", "from_pose",
    "object_path", "object_collision", "held_rigid", "range", "trajectory", "joint_limit",
    "feet", "balance", "collision", "self_collision", "grasp_point", "goal", "displaced",
    "push_contact", "push_direction", "joint_continuity", "joint_jump_between_steps",
    "carried_object_collision", *WALKING_CHECKS,
)
"""The names a `Violation.check` takes (see `envmanip_tamp.validation`)."""


class ValidationTimeout(Exception):
    """A validation given a deadline (`envmanip_tamp.validation.validate_plan`) did not finish by
    it: the plan is neither valid nor invalid (a planner must not report it solved)."""


@dataclass(frozen=True, slots=True)
class Violation:
    """Why a plan is invalid: the step (0-based index into ``plan.steps``, or None for the
    plan as a whole), the check that failed (one of `CHECKS`) and what exactly is wrong."""

    step: int | None
    check: str
    message: str

    def __post_init__(self) -> None:
        if self.check not in CHECKS:
            raise ValueError(f"unknown check {self.check!r}; known: {', '.join(CHECKS)}")

    def __str__(self) -> str:
        where = "plan" if self.step is None else f"step {self.step}"
        return f"{where}: {self.check}: {self.message}"


def as_pose(values: Sequence[float]) -> Pose2D:
    """A plan file's ``[x, y, yaw]`` as a floor pose."""
    return Pose2D(float(values[0]), float(values[1]), float(values[2]))


def fmt(values: Sequence[float]) -> str:
    """A pose for a message, to the millimetre."""
    return "[" + ", ".join(f"{v:.3f}" for v in values) + "]"


def near(a: Sequence[float], b: Sequence[float], tol: float = START_TOLERANCE,
         yaw_tol: float = START_YAW_TOLERANCE) -> bool:
    """Whether two floor poses agree within ``tol`` (m) and ``yaw_tol`` (rad)."""
    return math.hypot(a[0] - b[0], a[1] - b[1]) <= tol and abs(wrap_angle(a[2] - b[2])) <= yaw_tol


def relative_to(base: Sequence[float], obj: Sequence[float]) -> tuple[float, float, float]:
    """The pose of ``obj`` in the frame of ``base`` (both floor poses)."""
    return relative(as_pose(base), as_pose(obj)).as_tuple()


def object_radius(scene: Scene, name: str) -> float:
    """The radius (m) of the disc around a movable's centre that holds its footprint."""
    shape = scene.movable_named(name).type.shape
    if isinstance(shape, Box):
        return math.hypot(shape.size[0], shape.size[1]) / 2.0
    return float(shape.radius)

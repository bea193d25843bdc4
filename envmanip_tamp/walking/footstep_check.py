"""The footstep checks of plan validation: alternation, timing, limits, collision, stance.

:func:`check_footsteps` is independent of the planner that produced the footsteps: it
replays them from the start feet and returns the first violation as text (``None`` when the
sequence is valid), so a validator can report it and a test can make each check fire.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from envmanip_tamp.walking.steps import (
    LIMIT_TOLERANCE,
    Collides,
    Feet,
    Footstep,
    other,
    same_pose,
    sole_footprint,
    step_violation,
    swing_footprint,
)
from envmanip_tamp.world.footprint import Footprint, separation
from envmanip_tamp.world.se2 import compose
from envmanip_tamp.world.shapes import Pose2D, Shape
from envmanip_tamp.world.walking_params import WalkingParameters

STANCE_TOLERANCE = 1e-6
"""How far (m, rad) the last feet may be from the stance's."""


def check_footsteps(footsteps: Sequence[Footstep], start: Feet, stance: Feet,
                    params: WalkingParameters, collides: Collides) -> str | None:
    """The first violation of ``footsteps`` walked from ``start`` to ``stance``, or ``None``.

    Checked in order, footstep by footstep: the feet alternate; each lands at least one step
    duration (``single_support + double_support``, s) after the previous one (the first one
    at least that long after the start); each is within the step limits of the support foot
    and its sole plate does not overlap it; each sole plate is collision-free
    (``collides``). Finally both feet must stand on ``stance`` (within
    :data:`STANCE_TOLERANCE`).
    """
    feet = start
    previous_side: str | None = None
    previous_t = 0.0
    period = params.step_duration
    for k, step in enumerate(footsteps):
        where = f"footstep {k} ({step.side})"
        if step.side == previous_side:
            return f"{where}: the same foot steps twice in a row"
        if step.t < previous_t + period - LIMIT_TOLERANCE:
            return (f"{where}: lands at {step.t:.3f} s, less than one step duration "
                    f"({period:g} s) after {previous_t:.3f} s")
        violation = step_violation(feet.of(other(step.side)), step.pose, step.side, params)
        if violation is not None:
            return f"{where}: {violation}"
        if collides(sole_footprint(step.pose, params)):
            return (f"{where}: the sole at ({step.pose.x:.3f}, {step.pose.y:.3f}, "
                    f"{step.pose.yaw:.3f}) collides")
        if collides(swing_footprint(feet.of(step.side), step.pose, params)):
            return (f"{where}: the sole's swing to ({step.pose.x:.3f}, {step.pose.y:.3f}) sweeps through "
                    "an obstacle")
        feet = feet.moved(step.side, step.pose)
        previous_side, previous_t = step.side, step.t
    for side in ("left", "right"):
        final, wanted = feet.of(side), stance.of(side)
        if not same_pose(final, wanted, STANCE_TOLERANCE):
            return (f"the {side} foot ends at ({final.x:.3f}, {final.y:.3f}, {final.yaw:.3f}), "
                    f"not on the stance ({wanted.x:.3f}, {wanted.y:.3f}, {wanted.yaw:.3f})")
    return None


def implied_base(sole: Pose2D, side: str, params: WalkingParameters) -> Pose2D:
    """The base pose (m, m, rad) whose stance puts the ``side`` sole at ``sole``: the inverse
    of :func:`~envmanip_tamp.walking.steps.sole_pose`."""
    dy = params.foot_separation / 2.0 if side == "left" else -params.foot_separation / 2.0
    c, s = math.cos(sole.yaw), math.sin(sole.yaw)
    return Pose2D(sole.x - c * params.sole_forward + s * dy, sole.y - s * params.sole_forward - c * dy, sole.yaw)


def carried_clear(footsteps: Sequence[Footstep], params: WalkingParameters, shape: Shape,
                  grip: Pose2D) -> str | None:
    """The first footstep whose sole plate overlaps the carried object, or ``None``.

    The object of ``shape`` is held at ``grip``, its pose in the robot's base frame, and moves
    rigidly with the base; at each footstep it is placed for the base that footstep's stance
    implies (:func:`implied_base`), and must clear that sole.
    """
    for k, step in enumerate(footsteps):
        sole = sole_footprint(step.pose, params)
        held = Footprint.of_shape(shape, compose(implied_base(step.pose, step.side, params), grip))
        if separation(sole, held) < 0.0:
            return (f"footstep {k} ({step.side}): the sole at ({step.pose.x:.3f}, {step.pose.y:.3f}) "
                    "touches the carried object")
    return None

"""Footstep planning along a base path: a path-following generator with repair.

Given a walk's base path (``(x, y, yaw)`` waypoints, m/m/rad, from one stance to the next),
the robot's :class:`~envmanip_tamp.world.walking_params.WalkingParameters` and a collision
test for a sole footprint, :func:`plan_footsteps` places the feet alternately:

1. The path is resampled densely (:data:`PATH_RESOLUTION`), so that progress along it is an
   index. Each foot remembers the index of the path pose it was placed around.
2. The swing foot advances by the largest step the limits allow: marching forward from the
   support foot's index, its nominal placement (the stance offset of that side around the
   path pose, :func:`~envmanip_tamp.walking.steps.sole_pose`) is kept while it is within the
   step limits of the support foot and does not overlap it.
3. Repair, when that placement's sole collides: at the same path pose, shift the foot
   inward (then outward) in :data:`LATERAL_SHIFTS`, then rotate it less
   (:data:`TURN_BLENDS` of the turn from the support foot's yaw), then shorten the step one
   path sample at a time, down to one sample past the swing foot's last place.
4. Once the swing foot reaches the path's end at its stance pose, the other foot joins it:
   the walk ends with both feet exactly on the final stance.

The first foot to swing is the one on the side the path first moves or turns to (the right
foot for a straight walk); if that fails the other foot is tried. The planner is
deterministic. A walk whose footsteps cannot be found returns a :class:`FootstepFailure`
(an expected outcome, which the caller counts as a sampler failure), never raises.

This is the path-following generator with repair of issue 11; the step-set search of
Chestnutt et al. (ICRA 2005) and the ROS footstep_planner would explore alternatives
where the path itself leads the feet into a dead end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.walking.steps import (
    Collides,
    Feet,
    Footstep,
    other,
    same_pose,
    sole_footprint,
    sole_pose,
    stance_feet,
    step_violation,
    swing_clear,
    swing_footprint,
    wrap,
)
from envmanip_tamp.world.shapes import Pose2D
from envmanip_tamp.world.walking_params import WalkingParameters

PATH_RESOLUTION = (0.01, 0.02)
"""Largest distance (m) and turn (rad) between consecutive samples of the resampled path."""

LATERAL_SHIFTS = (0.0, -0.005, -0.01, -0.015, -0.02, 0.005, 0.01, 0.02, 0.04)
"""Repair offsets (m) of the swing foot across its heading: negative is inward."""

TURN_BLENDS = (1.0, 0.5, 0.0)
"""Repair: the fraction of the path's turn (from the support foot's yaw) the foot takes."""

START_HOLD = 1.6
"""Time (s) the robot stands still at the start of a walk before shifting its weight onto
the first support foot. The preview controller moves the CoM ahead of the ZMP reference:
starting from rest, a reference that moves within the preview horizon (1.6 s) makes the ZMP
jump at once (by 0.17 m with a 0.7 s hold for HRP-2: outside the feet); after 1.0 s of
standing the jump stays 5 cm inside the double-support polygon."""


@dataclass(frozen=True, slots=True)
class FootstepPlan:
    """The footsteps of one walk, from the ``start`` feet to the ``stance`` feet.

    footsteps: in landing order, alternating feet, ``t`` = start hold + (k + 1) x step
    duration (s).
    duration: when the last foot lands (s from the walk's start), 0 without footsteps.
    """

    footsteps: tuple[Footstep, ...]
    start: Feet
    stance: Feet

    @property
    def duration(self) -> float:
        return self.footsteps[-1].t if self.footsteps else 0.0


@dataclass(frozen=True, slots=True)
class FootstepFailure:
    """No footstep sequence was found: ``reason`` says why, ``at`` is the path pose (x, y,
    yaw) where the feet got stuck."""

    reason: str
    at: Pose2D


def plan_footsteps(path: np.ndarray, params: WalkingParameters, collides: Collides,
                   start: Feet | None = None, *,
                   start_hold: float = START_HOLD) -> FootstepPlan | FootstepFailure:
    """Footsteps along ``path`` ((N, 3) array of x, y, yaw; m, m, rad), ending on its last pose.

    collides: True if a sole plate's :class:`~envmanip_tamp.world.footprint.Footprint`
    collides (fixed geometry and objects where they stand; a carried object is the caller's).
    start: the feet before the first step; default, the stance at the path's first pose.
    Footstep ``k`` lands at ``start_hold + (k + 1) * params.step_duration`` (s).
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) == 0 or not np.all(np.isfinite(path)):
        raise ValueError(f"path: expected a finite (N, 3) array of x, y, yaw, got shape {path.shape}")
    dense = densify(path)
    end = Pose2D(*(float(v) for v in dense[-1]))
    stance = stance_feet(end, params)
    if start is None:
        start = stance_feet(Pose2D(*(float(v) for v in dense[0])), params)
    for side in ("left", "right"):
        if collides(sole_footprint(stance.of(side), params)):
            return FootstepFailure(f"the {side} sole of the final stance collides", end)
    first = _first_side(dense)
    result = _follow(dense, params, collides, start, stance, first)
    if isinstance(result, FootstepFailure):
        retry = _follow(dense, params, collides, start, stance, other(first))
        if not isinstance(retry, FootstepFailure):
            result = retry
    if isinstance(result, FootstepFailure):
        return result
    period = params.step_duration
    steps = tuple(Footstep(side, pose, round(start_hold + (k + 1) * period, 9))
                  for k, (side, pose) in enumerate(result))
    return FootstepPlan(steps, start, stance)


def densify(path: np.ndarray, resolution: tuple[float, float] = PATH_RESOLUTION) -> np.ndarray:
    """The path resampled so that consecutive poses are at most ``resolution`` (m, rad) apart.

    Positions are interpolated linearly and yaw along the shorter turn; the result's yaw is
    unwrapped (continuous). Keeps the first and last poses.
    """
    yaw = np.concatenate([[path[0, 2]], path[0, 2] + np.cumsum(
        [wrap(float(b - a)) for a, b in zip(path[:-1, 2], path[1:, 2])])])
    pieces = [path[:1, :2]]
    yaws = [yaw[:1]]
    for k in range(len(path) - 1):
        dist = math.hypot(*(path[k + 1, :2] - path[k, :2]))
        turn = abs(yaw[k + 1] - yaw[k])
        n = max(1, math.ceil(dist / resolution[0] - 1e-9), math.ceil(turn / resolution[1] - 1e-9))
        f = np.arange(1, n + 1) / n
        pieces.append(path[k, :2] + f[:, None] * (path[k + 1, :2] - path[k, :2]))
        yaws.append(yaw[k] + f * (yaw[k + 1] - yaw[k]))
    return np.column_stack([np.vstack(pieces), np.concatenate(yaws)])


def _first_side(dense: np.ndarray) -> str:
    """The foot on the side the path first moves or turns to (right when straight)."""
    x0, y0, yaw0 = dense[0]
    for x, y, yaw in dense[1:]:
        lateral = -math.sin(yaw0) * (x - x0) + math.cos(yaw0) * (y - y0)
        turn = yaw - yaw0
        if abs(lateral) > 0.02 or abs(turn) > 0.05 or math.hypot(x - x0, y - y0) > 0.3:
            if abs(lateral) > 1e-6:
                return "left" if lateral > 0 else "right"
            return "left" if turn > 1e-6 else "right"
    return "right"


def _follow(dense: np.ndarray, params: WalkingParameters, collides: Collides, start: Feet,
            stance: Feet, first: str) -> list[tuple[str, Pose2D]] | FootstepFailure:
    """The footsteps (side, pose) when ``first`` swings first, or why there are none."""
    last = len(dense) - 1
    feet = start
    index = {"left": 0, "right": 0}
    swing = first
    steps: list[tuple[str, Pose2D]] = []
    for _ in range(2 * len(dense) + 8):
        if same_pose(feet.left, stance.left) and same_pose(feet.right, stance.right):
            return steps
        support = feet.of(other(swing))
        if index[other(swing)] == last and same_pose(support, stance.of(other(swing))) \
                and step_violation(support, stance.of(swing), swing, params) is None \
                and swing_clear(feet.of(swing), stance.of(swing), support, params):
            steps.append((swing, stance.of(swing)))  # join the other foot on the stance
            return steps
        placed = _next_step(dense, params, collides, feet, index, swing)
        if isinstance(placed, FootstepFailure):
            return placed
        j, pose = placed
        steps.append((swing, pose))
        feet = feet.moved(swing, pose)
        index[swing] = j
        swing = other(swing)
    return FootstepFailure("the feet make no progress along the path",
                           Pose2D(*(float(v) for v in dense[min(index.values())])))


def _next_step(dense: np.ndarray, params: WalkingParameters, collides: Collides, feet: Feet,
               index: dict[str, int], swing: str) -> tuple[int, Pose2D] | FootstepFailure:
    """The path index and pose where the ``swing`` foot lands next, or a failure."""
    last = len(dense) - 1
    support = feet.of(other(swing))
    lowest = min(index[swing] + 1, last)
    j = max(lowest, index[other(swing)])
    reach = None
    while j <= last:
        if step_violation(support, _nominal(dense, j, swing, params), swing, params) is not None:
            break
        reach = j
        j += 1
    top = reach if reach is not None else max(lowest, index[other(swing)])
    for j in range(top, lowest - 1, -1):
        for pose in _repairs(dense, j, swing, support, params):
            if step_violation(support, pose, swing, params) is None \
                    and swing_clear(feet.of(swing), pose, support, params) \
                    and not collides(sole_footprint(pose, params)) \
                    and not collides(swing_footprint(feet.of(swing), pose, params)):
                return j, pose
    at = Pose2D(*(float(v) for v in dense[top]))
    return FootstepFailure(f"no place for the {swing} foot near ({at.x:.2f}, {at.y:.2f}): every "
                           "placement collides or breaks a step limit", at)


def _nominal(dense: np.ndarray, j: int, side: str, params: WalkingParameters) -> Pose2D:
    x, y, yaw = dense[j]
    return sole_pose(Pose2D(float(x), float(y), float(yaw)), side, params)


def _repairs(dense: np.ndarray, j: int, swing: str, support: Pose2D,
             params: WalkingParameters):
    """Candidate swing poses around path pose ``j``: nominal first, then the repairs."""
    x, y, yaw = (float(v) for v in dense[j])
    turn = wrap(yaw - support.yaw)
    for blend in TURN_BLENDS:
        if blend != 1.0 and abs(turn) < 1e-9:
            return
        heading = support.yaw + blend * turn
        for shift in LATERAL_SHIFTS:
            yield sole_pose(Pose2D(x, y, heading), swing, params, lateral=shift)

"""Footsteps, the feet of a stance, and the step-limit test both the planner and the checker use.

A footstep is a sole centre's floor pose ``(x, y, yaw)`` (m, m, rad) and the time (s from
the walk's start) at which that foot lands. The limits of
:class:`~envmanip_tamp.world.walking_params.StepLimits` are expressed in the support foot's
sole frame; for the right foot as swing foot the lateral axis and the yaw are mirrored, so
"outward" is always away from the body.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from envmanip_tamp.world.footprint import Footprint, convex_hull, separation
from envmanip_tamp.world.shapes import Pose2D
from envmanip_tamp.world.walking_params import WalkingParameters

SIDES = ("left", "right")
"""The feet; a footstep's ``side``."""

Collides = Callable[[Footprint], bool]
"""A collision test of a sole footprint against the scene: True if it collides."""

LIMIT_TOLERANCE = 1e-9
"""Slack (m, rad) when comparing a step with its limits."""


@dataclass(frozen=True, slots=True)
class Footstep:
    """One foot landing: ``side`` (``left``/``right``), the sole centre's floor ``pose``, and
    ``t``, the time (s from the walk's start) at which it lands."""

    side: str
    pose: Pose2D
    t: float

    def __post_init__(self) -> None:
        if self.side not in SIDES:
            raise ValueError(f"footstep side {self.side!r}; expected one of {', '.join(SIDES)}")


@dataclass(frozen=True, slots=True)
class Feet:
    """Where both soles stand: the floor poses of the left and right sole centres."""

    left: Pose2D
    right: Pose2D

    def of(self, side: str) -> Pose2D:
        """The pose of the foot on ``side``."""
        return self.left if side == "left" else self.right

    def moved(self, side: str, pose: Pose2D) -> Feet:
        """These feet with the foot on ``side`` moved to ``pose``."""
        return Feet(pose, self.right) if side == "left" else Feet(self.left, pose)

    def midpoint(self) -> tuple[float, float]:
        """Midpoint of the two sole centres (m)."""
        return ((self.left.x + self.right.x) / 2.0, (self.left.y + self.right.y) / 2.0)


def other(side: str) -> str:
    """The other foot."""
    return "right" if side == "left" else "left"


def wrap(angle: float) -> float:
    """``angle`` (rad) wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def sole_pose(base: Pose2D, side: str, params: WalkingParameters, lateral: float = 0.0) -> Pose2D:
    """The stance pose of the ``side`` sole around base pose ``base``.

    The sole centre is at (``sole_forward``, +-``foot_separation``/2) in the base frame;
    ``lateral`` (m) moves it further out (positive) or in (negative).
    """
    offset = params.foot_separation / 2.0 + lateral
    dy = offset if side == "left" else -offset
    c, s = math.cos(base.yaw), math.sin(base.yaw)
    return Pose2D(base.x + c * params.sole_forward - s * dy,
                  base.y + s * params.sole_forward + c * dy, base.yaw)


CARRY_STRIDE = 0.5
"""Carrying (a displace step), footsteps go at most this share of the robot's forward and
backward step limits."""
CARRY_SWING = 0.4
"""Carrying, the swing foot rises to this share of the robot's swing height."""
CARRY_SLOWDOWN = 1.5
"""Carrying, each single support lasts this many times the robot's."""


def carrying(params: WalkingParameters) -> WalkingParameters:
    """The walking parameters of a carrying walk: shorter, lower and slower steps
    (`CARRY_STRIDE`, `CARRY_SWING`, `CARRY_SLOWDOWN`). The robot walks on in the posture it
    grasped with (arms and waist as they held the object, which may lean far forward), which
    leaves its legs less room; every footstep these allow is within the robot's own limits.
    The planner and the validator both walk displace steps with them."""
    limits = replace(params.limits, forward=params.limits.forward * CARRY_STRIDE,
                     backward=params.limits.backward * CARRY_STRIDE)
    return replace(params, limits=limits, swing_height=params.swing_height * CARRY_SWING,
                   single_support=params.single_support * CARRY_SLOWDOWN)


def stance_feet(base: Pose2D, params: WalkingParameters) -> Feet:
    """Both feet of the stance at base pose ``base`` (m, m, rad)."""
    return Feet(sole_pose(base, "left", params), sole_pose(base, "right", params))


def sole_footprint(pose: Pose2D, params: WalkingParameters) -> Footprint:
    """The floor footprint of a sole plate (``params.foot_size``) at ``pose``."""
    return Footprint.rectangle(pose, params.foot_size[0], params.foot_size[1])


def obstacle_test(obstacles: Sequence[Footprint], bounds: tuple[tuple[float, float], tuple[float, float]]
                  ) -> Collides:
    """The collision test of a sole plate (or a swing's sweep) among ``obstacles`` (floor
    footprints) on the floor ``bounds`` ((xmin, ymin), (xmax, ymax); m): True outside the
    bounds or overlapping an obstacle (a bounding-box screen first, then the exact gap)."""
    boxes = [(fp, fp.bounds()) for fp in obstacles]
    lower, upper = (tuple(bounds[0]), tuple(bounds[1]))

    def collides(sole: Footprint) -> bool:
        if not sole.inside_rectangle(lower, upper):
            return True
        x0, y0, x1, y1 = sole.bounds()
        return any(a1 >= x0 and a0 <= x1 and b1 >= y0 and b0 <= y1 and separation(sole, fp) < 0.0
                   for fp, (a0, b0, a1, b1) in boxes)

    return collides


def swing_footprint(lift: Pose2D, land: Pose2D, params: WalkingParameters) -> Footprint:
    """The floor region a swinging sole plate sweeps from ``lift`` to ``land``: the convex hull
    of the two plates (the swing moves the sole along the straight line between them, turning
    on the way). The knee and shin lead the foot as the leg swings, but a region grown 0.1 m
    ahead of the toe for them leaves no footsteps out of a stance next to an object just
    released (``doorway_chair``, ``paper_lab``): the legs are checked in 3-D by the whole-body
    walking motion instead."""
    plates = [sole_footprint(pose, params).vertices for pose in (lift, land)]
    hull = convex_hull(np.vstack(plates))
    return Footprint(tuple(hull.mean(axis=0)), hull)


SWING_CLEARANCE = 0.002
"""Least gap (m) between a swinging sole plate, anywhere on its way, and the support foot's:
the whole-body motion's 1 mm collision tolerance and its IK's 1 mm sole tolerance."""

SWING_SAMPLES = 8
"""Poses of a swing tested against the support foot (`swing_clear`), ends excluded."""


def swing_clear(lift: Pose2D, land: Pose2D, support: Pose2D, params: WalkingParameters) -> bool:
    """Whether the sole plate swinging from ``lift`` to ``land`` (the straight line in x, y and
    heading that the whole-body motion follows) keeps `SWING_CLEARANCE` from the support foot's
    plate at ``support``. Landing clear of it is not enough: a step turned 0.5 rad out from
    behind the support foot swings the plate's inner corner through the other one's, a
    centimetre off the floor (``paper_lab``, the ankles in collision)."""
    # plates whose centres stay a diagonal (plus the clearance) apart cannot come closer
    a = np.array([lift.x - support.x, lift.y - support.y])
    d = np.array([land.x - lift.x, land.y - lift.y])
    u = float(np.clip(-(a @ d) / (d @ d), 0.0, 1.0)) if d @ d > 1e-18 else 0.0
    if float(np.hypot(*(a + u * d))) >= math.hypot(*params.foot_size) + SWING_CLEARANCE:
        return True
    turn = wrap(land.yaw - lift.yaw)
    plate = sole_footprint(support, params)
    for k in range(1, SWING_SAMPLES + 1):
        u = k / (SWING_SAMPLES + 1)
        pose = Pose2D(lift.x + u * (land.x - lift.x), lift.y + u * (land.y - lift.y), lift.yaw + u * turn)
        if separation(plate, sole_footprint(pose, params)) < SWING_CLEARANCE:
            return False
    return True


def relative_step(support: Pose2D, swing: Pose2D, swing_side: str) -> tuple[float, float, float]:
    """The swing pose in the support sole's frame, mirrored for a right swing foot.

    Returns (forward, lateral, turn): forward along the support heading (m), lateral away
    from the body (m, the full distance between the sole centres), turn away from the body
    (rad).
    """
    c, s = math.cos(support.yaw), math.sin(support.yaw)
    dx, dy = swing.x - support.x, swing.y - support.y
    forward = c * dx + s * dy
    lateral = -s * dx + c * dy
    turn = wrap(swing.yaw - support.yaw)
    if swing_side == "right":
        lateral, turn = -lateral, -turn
    return forward, lateral, turn


def step_violation(support: Pose2D, swing: Pose2D, swing_side: str,
                   params: WalkingParameters) -> str | None:
    """Why the ``swing_side`` foot may not land at ``swing`` from ``support``, or ``None``.

    Checks the step limits (forward, backward, outward, inward, turn out, turn in) and that
    the two sole plates do not overlap (touching is allowed).
    """
    limits = params.limits
    forward, lateral, turn = relative_step(support, swing, swing_side)
    out = lateral - params.foot_separation
    tol = LIMIT_TOLERANCE
    if forward > limits.forward + tol:
        return f"{forward:.3f} m forward (limit {limits.forward:g})"
    if -forward > limits.backward + tol:
        return f"{-forward:.3f} m backward (limit {limits.backward:g})"
    if out > limits.outward + tol:
        return f"{out:.3f} m outward (limit {limits.outward:g})"
    if -out > limits.inward + tol:
        return f"{-out:.3f} m inward (limit {limits.inward:g})"
    if turn > limits.turn_out + tol:
        return f"turned {turn:.3f} rad out (limit {limits.turn_out:g})"
    if -turn > limits.turn_in + tol:
        return f"turned {-turn:.3f} rad in (limit {limits.turn_in:g})"
    if _plates_may_overlap(forward, lateral, turn, params) and separation(
            sole_footprint(support, params), sole_footprint(swing, params)) < -1e-6:
        return "the soles overlap"
    return None


def _plates_may_overlap(forward: float, lateral: float, turn: float,
                        params: WalkingParameters) -> bool:
    """False when two sole plates this far apart cannot overlap (a cheap pre-test)."""
    length, width = params.foot_size
    if abs(turn) < 1e-12:  # parallel plates: overlap only if both extents overlap
        return abs(lateral) < width and abs(forward) < length
    return math.hypot(forward, lateral) < math.hypot(length, width)


def same_pose(a: Pose2D, b: Pose2D, tol: float = 1e-6) -> bool:
    """Whether two floor poses agree within ``tol`` (m and rad)."""
    return abs(a.x - b.x) <= tol and abs(a.y - b.y) <= tol and abs(wrap(a.yaw - b.yaw)) <= tol


def support_states(footsteps: Sequence[Footstep], start: Feet, params: WalkingParameters,
                   times: np.ndarray) -> list[tuple[str, Pose2D, bool, Feet]]:
    """Per sample time (s; rows of a plan's walking step): the side of the foot the robot
    stands on (``right`` in double support), that foot's floor pose, whether the other foot
    swings, and the feet on the floor (the swing foot where it lifted off). A foot swings
    over the single support (``params.single_support``) before its footstep lands."""
    feet, k, out = start, 0, []
    for t in times:
        while k < len(footsteps) and footsteps[k].t <= t + 1e-6:
            feet = feet.moved(footsteps[k].side, footsteps[k].pose)
            k += 1
        swinging = k < len(footsteps) and t > footsteps[k].t - params.single_support + 1e-6
        side = other(footsteps[k].side) if swinging else "right"
        out.append((side, feet.of(side), swinging, feet))
    return out

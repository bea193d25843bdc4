"""Where walks go and what they are: goal regions and walking paths (straight moves between
``(x, y, yaw)`` waypoints), their dense sampling and checking.

Shared by the walking-path sampler (`envmanip_tamp.samplers.walking_path`) and the complete
check (`envmanip_tamp.samplers.walking_proof`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.world.se2 import CHECK_STEP, Pose2D, wrap_angle
from envmanip_tamp.world.se2 import densify as se2_densify


@dataclass(frozen=True, slots=True)
class GoalRegion:
    """Where a walk may end: within ``position_tolerance`` (m) of ``(x, y)`` and, unless
    ``yaw`` is None (any heading), within ``heading_tolerance`` (rad) of ``yaw``."""

    x: float
    y: float
    position_tolerance: float = 0.05
    yaw: float | None = None
    heading_tolerance: float = 0.10

    @classmethod
    def around(cls, pose: Pose2D, position_tolerance: float = 0.05,
               heading_tolerance: float | None = 0.10) -> GoalRegion:
        """Around a pose; ``heading_tolerance=None`` leaves the heading free."""
        if heading_tolerance is None:
            return cls(pose.x, pose.y, position_tolerance, None)
        return cls(pose.x, pose.y, position_tolerance, pose.yaw, heading_tolerance)

    @classmethod
    def of_goal(cls, goal) -> GoalRegion:
        """The region of a scene's `envmanip_tamp.world.scene.Goal`."""
        return cls(goal.x, goal.y, goal.position_tolerance, goal.yaw, goal.heading_tolerance)

    def contains(self, pose: Pose2D, slack: float = 1e-9) -> bool:
        if math.hypot(pose.x - self.x, pose.y - self.y) > self.position_tolerance + slack:
            return False
        return self.yaw is None or abs(wrap_angle(pose.yaw - self.yaw)) <= self.heading_tolerance + slack

    def candidates(self, rng: np.random.Generator, count: int, prefer_yaw: float = 0.0) -> list[Pose2D]:
        """``count`` poses in the region: its centre first (at ``yaw``, or at ``prefer_yaw``
        and turned by quarter turns when the heading is free), then uniform samples."""
        if self.yaw is not None:
            poses = [Pose2D(self.x, self.y, wrap_angle(self.yaw))]
        else:
            poses = [Pose2D(self.x, self.y, wrap_angle(prefer_yaw + k * math.pi / 2)) for k in range(4)]
        while len(poses) < count:
            r = self.position_tolerance * math.sqrt(rng.random())
            a = 2.0 * math.pi * rng.random()
            if self.yaw is None:
                yaw = 2.0 * math.pi * rng.random()
            else:
                yaw = self.yaw + self.heading_tolerance * (2.0 * rng.random() - 1.0)
            poses.append(Pose2D(self.x + r * math.cos(a), self.y + r * math.sin(a), wrap_angle(yaw)))
        return poses[:count]


Goal = Pose2D | GoalRegion


@dataclass(frozen=True, slots=True)
class WalkingPath:
    """A walking path: ``waypoints`` ``(x, y, yaw)`` (m, m, rad) joined by straight moves
    (the heading turning the short way), ``length_m`` its arc length on the floor (m) and
    ``turning_rad`` the total turning (rad)."""

    waypoints: tuple[tuple[float, float, float], ...]
    length_m: float
    turning_rad: float = 0.0

    @classmethod
    def from_array(cls, array: np.ndarray) -> WalkingPath:
        a = np.asarray(array, dtype=float).reshape(-1, 3)
        steps = np.diff(a, axis=0)
        length = float(np.hypot(steps[:, 0], steps[:, 1]).sum()) if len(a) > 1 else 0.0
        turning = float(np.abs(wrap_angle(steps[:, 2])).sum()) if len(a) > 1 else 0.0
        waypoints = tuple((float(x), float(y), wrap_angle(float(t))) for x, y, t in a)
        return cls(waypoints, length, turning)

    def as_array(self) -> np.ndarray:
        return np.array(self.waypoints, dtype=float).reshape(-1, 3)

    @property
    def start(self) -> Pose2D:
        return Pose2D(*self.waypoints[0])

    @property
    def end(self) -> Pose2D:
        return Pose2D(*self.waypoints[-1])

    def weighted_length(self, heading_weight_m: float) -> float:
        """Length (m) counting each radian of turning as ``heading_weight_m`` metres."""
        return self.length_m + heading_weight_m * self.turning_rad


def densify(path: WalkingPath | np.ndarray, step_m: float = CHECK_STEP, radius_m: float = 0.36) -> np.ndarray:
    """`envmanip_tamp.world.se2.densify` of a walking path or (N, 3) waypoints: poses so close
    that no point within ``radius_m`` (m) of the robot's centre moves more than ``step_m`` (m)
    from one to the next."""
    a = path.as_array() if isinstance(path, WalkingPath) else path
    return se2_densify(a, step_m, radius_m)


def check_path(path: WalkingPath | np.ndarray, is_valid: Callable[[float, float, float], bool],
               step_m: float = CHECK_STEP, radius_m: float = 0.36) -> int | None:
    """Dense validation: the index into ``densify(path, step_m, radius_m)`` of the first pose
    where ``is_valid(x, y, yaw)`` is False, or None if every pose is valid."""
    for i, (x, y, yaw) in enumerate(densify(path, step_m, radius_m)):
        if not is_valid(float(x), float(y), float(yaw)):
            return i
    return None



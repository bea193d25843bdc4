"""The SE(2) kernel: floor poses, their algebra and their straight motions, in one place.

A floor pose ``(x, y, yaw)`` places a footprint centre on the floor (z = 0) turned by ``yaw``
(rad) about the vertical axis; lengths are in metres. A *straight motion* between two poses
moves the position along the segment and turns the heading the short way, both linearly in
one parameter; it is what every planner, sampler and the validator mean by a move between
two waypoints. Its SE(2) length is ``|dxy| + w |dyaw|`` for a heading weight ``w`` (m/rad):
with ``w`` the radius of a body (how far its farthest point is from the centre), no point of
the body moves farther than that length, which is how motions are densified for checking.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

CHECK_STEP = 0.02
"""Spacing (m) of the poses a motion is checked at: no point of the robot (or of what it
carries) moves more than this between two of them (`densify`). The validator, the samplers'
final certification and the displacement search use it alike."""


def wrap_angle(angle):
    """Map an angle (rad; a float or a numpy array) into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A pose on the floor: position (m) and heading ``yaw`` (rad) about +z."""

    x: float
    y: float
    yaw: float = 0.0

    @classmethod
    def of(cls, values: tuple[float, ...] | list[float]) -> Pose2D:
        """From ``[x, y]`` or ``[x, y, yaw]``."""
        return cls(float(values[0]), float(values[1]), float(values[2]) if len(values) > 2 else 0.0)

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.yaw)

    def rotation(self) -> np.ndarray:
        """The 2x2 rotation matrix of ``yaw``."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s], [s, c]])

    def transform_points(self, points: np.ndarray) -> np.ndarray:
        """Map (N, 2) points from this pose's frame into the world frame."""
        return np.asarray(points, dtype=float) @ self.rotation().T + np.array([self.x, self.y])

    def distance_to(self, other: Pose2D) -> float:
        """Euclidean distance of the positions (m)."""
        return math.hypot(self.x - other.x, self.y - other.y)


def relative(frame: Pose2D, pose: Pose2D) -> Pose2D:
    """``pose`` expressed in ``frame`` (both floor poses)."""
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    dx, dy = pose.x - frame.x, pose.y - frame.y
    return Pose2D(c * dx + s * dy, -s * dx + c * dy, wrap_angle(pose.yaw - frame.yaw))


def compose(frame: Pose2D, local: Pose2D) -> Pose2D:
    """``local`` (given in ``frame``) in the world."""
    c, s = math.cos(frame.yaw), math.sin(frame.yaw)
    return Pose2D(frame.x + c * local.x - s * local.y, frame.y + s * local.x + c * local.y,
                  wrap_angle(frame.yaw + local.yaw))


def interpolate_se2(a: Sequence[float], b: Sequence[float], resolution: float,
                    heading_weight: float) -> np.ndarray:
    """The (n, 3) poses of the straight motion from ``a`` to ``b``, ``a`` excluded and ``b``
    included, ``n = ceil(length / resolution)`` (at least 1) for the SE(2) length
    ``|dxy| + heading_weight |dyaw|`` (m). Yaw is in [-pi, pi)."""
    dx, dy = float(b[0]) - float(a[0]), float(b[1]) - float(a[1])
    dyaw = wrap_angle(float(b[2]) - float(a[2]))
    n = max(1, math.ceil((math.hypot(dx, dy) + heading_weight * abs(dyaw)) / resolution - 1e-9))
    t = np.arange(1, n + 1, dtype=float) / n
    out = np.empty((n, 3))
    out[:, 0] = float(a[0]) + t * dx
    out[:, 1] = float(a[1]) + t * dy
    out[:, 2] = wrap_angle(float(a[2]) + t * dyaw)
    return out


def densify(path: np.ndarray, step_m: float = CHECK_STEP, radius_m: float = 0.36) -> np.ndarray:
    """The (N, 3) poses of the waypoints ``path`` so close that no point within ``radius_m``
    (m) of the centre moves more than ``step_m`` (m) from one to the next: each straight motion
    split by `interpolate_se2` with ``heading_weight = radius_m``. The waypoints are among the
    poses; yaw is wrapped into [-pi, pi)."""
    a = np.asarray(path, dtype=float).reshape(-1, 3)
    if len(a) < 2:
        return a.copy()
    pieces = [a[:1].copy()]
    pieces += [interpolate_se2(p, q, step_m, radius_m) for p, q in itertools.pairwise(a)]
    out = np.concatenate(pieces)
    out[:, 2] = wrap_angle(out[:, 2])
    return out


def body_radius(footprint: Sequence[float]) -> float:
    """How far (m) the corners of a ``(length, width)`` rectangle centred on the base are from
    its centre: the heading weight that densifies the robot's motions (`densify`)."""
    return math.hypot(float(footprint[0]), float(footprint[1])) / 2.0

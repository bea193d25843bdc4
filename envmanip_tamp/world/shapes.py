"""Geometric values of the scene: floor poses and primitive shapes.

All lengths in metres, angles in radians. A floor pose ``(x, y, yaw)`` places a
footprint centre on the floor (z = 0) turned by ``yaw`` about the vertical axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap_angle(angle: float) -> float:
    """Map an angle (rad) into [-pi, pi)."""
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


@dataclass(frozen=True, slots=True)
class Box:
    """A box of full extent ``size = (sx, sy, sz)`` (m), centred on its frame's origin."""

    size: tuple[float, float, float]

    @property
    def height(self) -> float:
        return self.size[2]

    def footprint_corners(self) -> np.ndarray:
        """The (4, 2) corners of the footprint in the shape's frame, counter-clockwise."""
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        return np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])

    def footprint_radius(self) -> float:
        """Radius of the smallest disk around the origin containing the footprint."""
        return math.hypot(self.size[0], self.size[1]) / 2.0


@dataclass(frozen=True, slots=True)
class Cylinder:
    """A vertical cylinder of ``radius`` and ``height`` (m), centred on its frame's origin."""

    radius: float
    height: float

    def footprint_radius(self) -> float:
        return self.radius


Shape = Box | Cylinder


@dataclass(frozen=True, slots=True)
class Primitive:
    """A shape placed in a parent frame: centre at ``position`` (m), turned by ``yaw`` (rad)."""

    shape: Shape
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0


@dataclass(frozen=True, slots=True)
class FixedObject:
    """Static geometry standing on the floor (its base at z = 0)."""

    name: str
    shape: Shape
    pose: Pose2D
    line: int | None = None

    @property
    def height(self) -> float:
        return self.shape.height

    def primitive(self) -> Primitive:
        """The shape in world coordinates (centre at half its height)."""
        return Primitive(self.shape, (self.pose.x, self.pose.y, self.shape.height / 2.0), self.pose.yaw)

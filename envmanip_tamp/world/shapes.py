"""Geometric values of the scene: primitive shapes and fixed objects.

All lengths in metres, angles in radians. Floor poses and their algebra live in
`envmanip_tamp.world.se2` (``Pose2D`` and ``wrap_angle`` are imported here for the many
modules that take them with the shapes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envmanip_tamp.world.se2 import Pose2D, wrap_angle

__all__ = ["Box", "Cylinder", "FixedObject", "Pose2D", "Primitive", "Shape", "wrap_angle"]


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

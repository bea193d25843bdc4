"""Footprint helpers shared by the walking tests: HRP-2's walking footprint and box obstacles."""

from __future__ import annotations

from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Box, Pose2D

FOOT = (0.36, 0.62)
"""HRP-2's walking footprint (length along the heading, width), m."""


def box(x: float, y: float, sx: float, sy: float, yaw: float = 0.0) -> Footprint:
    """The footprint of an ``sx`` x ``sy`` box (m) centred at ``(x, y)``, turned by ``yaw``."""
    return Footprint.of_shape(Box((sx, sy, 1.0)), Pose2D(x, y, yaw))

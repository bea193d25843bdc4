"""Floors for the walking tests: sole collision tests over axis-aligned boxes."""

from __future__ import annotations

from envmanip_tamp.walking.steps import Collides
from envmanip_tamp.world.footprint import Footprint, separation
from envmanip_tamp.world.shapes import Pose2D


def free(_footprint: Footprint) -> bool:
    """An empty floor."""
    return False


def boxes(*rectangles: tuple[float, float, float, float]) -> Collides:
    """A floor with axis-aligned boxes (xmin, ymin, xmax, ymax), m: a sole collides when it
    overlaps one of them (touching is allowed)."""
    shapes = [Footprint.rectangle(Pose2D((x0 + x1) / 2, (y0 + y1) / 2), x1 - x0, y1 - y0)
              for x0, y0, x1, y1 in rectangles]

    def collides(footprint: Footprint) -> bool:
        return any(separation(footprint, shape) < 0.0 for shape in shapes)

    return collides

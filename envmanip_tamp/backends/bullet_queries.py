"""Queries of a PyBullet client that `envmanip_tamp.backends.pybullet_world.PyBulletWorld`
delegates to: which link pairs of a robot body are checked for self collision, and a camera
image of a floor area. Units: m, rad."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from envmanip_tamp.backends.bullet_client import BulletClient, pybullet


def self_collision_pairs(client: BulletClient, robot: int, collision_links: Sequence[int],
                         parents: Mapping[int, int], tolerance: float) -> list[tuple[int, int]]:
    """Link pairs of body ``robot`` checked for self-collision: not adjacent, not touching
    (within ``tolerance``, m) in its current posture.

    Links without collision geometry (not in ``collision_links``) are skipped over, so two
    links joined through them (a hip's three joints) are adjacent. ``parents``: each link's
    parent link.
    """
    with_geometry = set(collision_links)

    def solid_parent(link: int) -> int | None:
        parent = parents.get(link)
        while parent is not None and parent not in with_geometry:
            parent = parents.get(parent)
        return parent

    adjacent = {frozenset((link, solid_parent(link))) for link in collision_links
                if solid_parent(link) is not None}
    pairs = []
    links = sorted(with_geometry)
    for i, a in enumerate(links):
        for b in links[i + 1:]:
            if frozenset((a, b)) in adjacent:
                continue
            points = client.getClosestPoints(robot, robot, tolerance, linkIndexA=a, linkIndexB=b)
            if not points:
                pairs.append((a, b))
    return pairs


def camera_image(client: BulletClient, bounds: tuple[tuple[float, float], tuple[float, float]],
                 width: int = 640, height: int = 480, *, target: Sequence[float] | None = None,
                 distance: float | None = None, yaw: float = -0.5, pitch: float = -0.9,
                 fov: float = 0.8) -> np.ndarray:
    """The client's world rendered with the CPU renderer looking at the floor rectangle
    ``bounds``; an (height, width, 3) uint8 RGB image. Arguments: see
    `envmanip_tamp.backends.pybullet_world.PyBulletWorld.camera_image`."""
    c = client
    (xmin, ymin), (xmax, ymax) = bounds
    if target is None:
        target = ((xmin + xmax) / 2.0, (ymin + ymax) / 2.0, 0.3)
    if distance is None:
        half = 0.5 * math.hypot(xmax - xmin, ymax - ymin)
        distance = 1.1 * half / math.tan(fov / 2.0) + 0.5
    view = c.computeViewMatrixFromYawPitchRoll(list(target), distance, math.degrees(yaw),
                                               math.degrees(pitch), 0.0, 2)
    projection = c.computeProjectionMatrixFOV(math.degrees(fov), width / height, 0.05,
                                              distance * 4.0 + 10.0)
    _, _, rgba, _, _ = c.getCameraImage(width, height, view, projection,
                                        renderer=pybullet.ER_TINY_RENDERER)
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

"""The floor-geometry checks of a replay: base paths clear of the scene, object paths clear
of it, the object held rigidly, its range, and the two checks of a push.

Each takes the step's index ``i`` (for the `Violation`) and returns the first violation or
None. Units: m, rad.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence

import numpy as np

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.plan.model import DisplaceStep, PushStep
from envmanip_tamp.validation.base import (
    HELD_TOLERANCE,
    HELD_YAW_TOLERANCE,
    Violation,
    as_pose,
    fmt,
    object_radius,
    relative_to,
)
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.se2 import CHECK_STEP, body_radius, densify, wrap_angle


def base_path(fcl: FclCollisionWorld, scene: Scene, i: int, path: Sequence[Sequence[float]],
              ignore: Collection[str]) -> Violation | None:
    """[``base_collision``] the walking footprint along the densified path, off the scene
    (the objects in ``ignore`` left out)."""
    for pose in densify(np.asarray(path, dtype=float), CHECK_STEP, body_radius(scene.robot.footprint)):
        hits = fcl.footprint_collisions(as_pose(pose), ignore=ignore)
        if hits:
            return Violation(i, "base_collision", f"the robot's footprint at {fmt(pose)} "
                             f"overlaps {', '.join(hits)}")
    return None


def object_path(fcl: FclCollisionWorld, scene: Scene, i: int, step: DisplaceStep | PushStep
                ) -> Violation | None:
    """[``object_collision``] the object's footprint along its densified path, off the rest."""
    radius = object_radius(scene, step.object)
    for pose in densify(np.asarray(step.object_path, dtype=float), CHECK_STEP, radius):
        hits = fcl.object_footprint_collisions(step.object, as_pose(pose))
        if hits:
            return Violation(i, "object_collision", f"{step.object} at {fmt(pose)} overlaps "
                             f"{', '.join(hits)}")
    return None


def rigid(i: int, step: DisplaceStep | PushStep) -> Violation | None:
    """[``held_rigid``] the object keeps its pose relative to the base along the paths."""
    if len(step.path) != len(step.object_path):
        return Violation(i, "held_rigid", f"{len(step.path)} base waypoints for "
                         f"{len(step.object_path)} object waypoints")
    first = relative_to(step.path[0], step.object_path[0])
    for k, (base, obj) in enumerate(zip(step.path, step.object_path)):
        rel = relative_to(base, obj)
        shift = math.hypot(rel[0] - first[0], rel[1] - first[1])
        turn = abs(wrap_angle(rel[2] - first[2]))
        if shift > HELD_TOLERANCE or turn > HELD_YAW_TOLERANCE:
            return Violation(i, "held_rigid", f"at waypoint {k} the object is {shift:.3f} m and "
                             f"{turn:.3f} rad off its pose relative to the base at the grasp")
    return None


def within_range(scene: Scene, i: int, step: DisplaceStep | PushStep) -> Violation | None:
    """[``range``] the object ends within its range of its scene pose."""
    obj = scene.movable_named(step.object)
    far = math.hypot(step.to_pose[0] - obj.pose.x, step.to_pose[1] - obj.pose.y)
    if far > obj.range + 1e-9:
        return Violation(i, "range", f"{obj.name} ends {far:.3f} m from where it stood, its "
                         f"range is {obj.range:.3f} m")
    return None


def push_contact(fcl: FclCollisionWorld, scene: Scene, i: int, step: PushStep) -> Violation | None:
    """[``push_contact``] the robot starts clear of the object, which stands ahead of it."""
    hits = fcl.footprint_collisions(as_pose(step.path[0]))
    if hits:
        return Violation(i, "push_contact", f"the robot starts the push inside {', '.join(hits)}")
    ahead, aside, _ = relative_to(step.path[0], step.from_pose)
    half_width = scene.robot.footprint[1] / 2.0
    if ahead <= 0.0 or abs(aside) > half_width:
        return Violation(i, "push_contact", f"{step.object} is not ahead of the robot ({ahead:.3f} m "
                         f"ahead, {aside:.3f} m aside; the footprint is {2 * half_width:.2f} m wide)")
    return None


def push_direction(i: int, step: PushStep) -> Violation | None:
    """[``push_direction``] the robot walks straight ahead, keeping its heading."""
    heading = step.path[0][2]
    for k in range(1, len(step.path)):
        a, b = step.path[k - 1], step.path[k]
        if abs(wrap_angle(b[2] - heading)) > HELD_YAW_TOLERANCE:
            return Violation(i, "push_direction", f"at waypoint {k} the robot heads {b[2]:.3f} rad, "
                             f"not {heading:.3f} rad: a push goes straight ahead")
        ahead, aside, _ = relative_to((a[0], a[1], heading), (b[0], b[1], 0.0))
        if ahead < -1e-9 or abs(aside) > HELD_TOLERANCE:
            return Violation(i, "push_direction", f"segment {k} moves {ahead:.3f} m ahead and "
                             f"{aside:.3f} m aside: a push goes straight ahead")
    return None

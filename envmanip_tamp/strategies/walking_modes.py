"""The walking modes (``--walking``), without importing the walking library.

``pattern``: every walk of a plan gets footsteps, a walking pattern (ZMP, CoM) and a
whole-body walking motion (`envmanip_tamp.strategies.walking_patterns`); ``none``: base paths
only. The command line builds its choices from here, so that ``envmanip --help`` stays fast.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from envmanip_tamp.world.scene import Scene

__all__ = ["NONE", "PATTERN", "WALKING_MODES", "planning_scene"]

PATTERN = "pattern"
NONE = "none"
WALKING_MODES: tuple[str, ...] = (PATTERN, NONE)
"""Every walking mode. ``none`` is the default (``pattern`` for ``--cost time``): the
whole-body walking motions are not yet found for every holding posture (README, Walking)."""


def planning_scene(scene: Scene, walking: str) -> Scene:
    """The scene the planner plans in for walking mode ``walking``: with ``pattern``, the
    robot's footprint grown to its walking section's ``stepping_footprint`` (the legs' reach
    while stepping: a bent knee of a swinging leg reaches ahead of the feet), so that every
    stance and every walk leaves the robot room to step; else ``scene`` itself. The start and
    goal must leave that room too: where they do not, ``scene`` itself (the walking motions
    are checked in 3-D all the same)."""
    params = scene.robot.walking
    if walking != PATTERN or params is None or params.stepping_footprint is None:
        return scene
    length, width = scene.robot.footprint
    grown = (max(length, params.stepping_footprint[0]), max(width, params.stepping_footprint[1]))
    if grown == (length, width):
        return scene
    stepping = replace(scene, robot=replace(scene.robot, footprint=grown))
    from envmanip_tamp.world.footprint import Footprint, overlaps
    from envmanip_tamp.world.scene import OVERLAP_TOLERANCE

    def room(pose) -> bool:
        fp = stepping.robot_footprint(pose)
        return fp.inside_rectangle(*scene.bounds) and not any(
            overlaps(fp, other, OVERLAP_TOLERANCE) for other in obstacles)

    obstacles = [Footprint.of_shape(f.shape, f.pose) for f in scene.fixed] + [m.footprint() for m in scene.movable]

    if not room(scene.start) or not any(room(scene.goal.pose(yaw)) for yaw in scene.goal.headings()):
        return scene
    return stepping

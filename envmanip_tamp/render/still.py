"""The 3-D still of a scene (and of a plan's end state), rendered by PyBullet."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.image import imsave

from envmanip_tamp.atomic import atomic_output
from envmanip_tamp.plan.model import Plan
from envmanip_tamp.render.drawing import check_plan
from envmanip_tamp.world.shapes import Pose2D

if TYPE_CHECKING:
    from envmanip_tamp.world.scene import Scene


def render_3d(
    scene: Scene, out: Path | str, *, plan: Plan | None = None, width: int = 1280, height: int = 960
) -> None:
    """Write a 3-D view of the scene rendered by PyBullet to ``out`` (PNG), atomically.

    Without a plan the robot stands at the start; with a solved plan every displaced
    object stands at its final pose and the robot at the plan's last pose.

    Args:
        scene: the scene.
        out: the PNG file to write.
        plan: a plan whose end state to show.
        width, height: image size in pixels.

    Raises:
        InputError: a plan that does not fit the scene.
    """
    from envmanip_tamp.backends.pybullet_world import PyBulletWorld

    out = Path(out)
    if plan is not None:
        check_plan(scene, plan)
    with PyBulletWorld(scene) as world:
        if plan is not None and plan.solved:
            for name, pose in plan.final_object_poses().items():
                world.set_object_pose(name, Pose2D(*pose))
            final = plan.final_robot_pose()
            if final is not None:
                world.set_robot_base(Pose2D(*final))
        image = world.camera_image(width, height)
    with atomic_output(out) as tmp:
        imsave(tmp, np.ascontiguousarray(image, dtype=np.uint8), format="png")

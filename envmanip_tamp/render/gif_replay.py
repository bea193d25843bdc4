"""The 3-D replay as an animated GIF, rendered by PyBullet's CPU camera (headless).

The same timeline as the HTML replay (`envmanip_tamp.render.replay_scene.replay_of`) is
sampled at `MAX_FRAMES` evenly spaced times at most (one frame every `MIN_FRAME_S` of plan
time at least); each frame poses the robot (base and joints) and the moved objects in a
`envmanip_tamp.backends.pybullet_world.PyBulletWorld`, takes the camera image and writes the
current step's PDDL action over it. Pillow writes the GIF with one palette for all frames,
so the file stays small (a few MB for ``paper_lab``).

Units: s, m, rad; image sizes in pixels.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from envmanip_tamp.atomic import atomic_output
from envmanip_tamp.render.replay_scene import Replay, replay_of

if TYPE_CHECKING:
    from envmanip_tamp.plan.model import Plan
    from envmanip_tamp.world.scene import Scene

log = logging.getLogger(__name__)

MAX_FRAMES = 200
"""Most frames a GIF has."""
MIN_FRAME_S = 0.2
"""Least plan time (s) between two frames."""
FRAME_MS = 100
"""How long (ms) each frame shows: the plan plays faster than real time."""
WIDTH, HEIGHT = 640, 480
"""Default image size (pixels)."""
COLOURS = 128
"""Palette size shared by all frames."""


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def frame_times(duration: float) -> np.ndarray:
    """The plan times (s) the frames show, first and last included."""
    if duration <= 0:
        return np.zeros(1)
    count = int(min(MAX_FRAMES, max(2, math.ceil(duration / MIN_FRAME_S) + 1)))
    return np.linspace(0.0, duration, count)


def _caption(image: Image.Image, text: str, font: ImageFont.ImageFont) -> None:
    draw = ImageDraw.Draw(image)
    left, top, right, bottom = draw.textbbox((6, 5), text, font=font)
    draw.rectangle((left - 4, top - 3, right + 4, bottom + 3), fill=(255, 255, 255))
    draw.text((6, 5), text, fill=(20, 20, 20), font=font)


def replay_frames(replay: Replay, scene: Scene, *, width: int = WIDTH, height: int = HEIGHT) -> list[Image.Image]:
    """The frames of ``replay`` as RGB images, each captioned with its step."""
    from envmanip_tamp.backends.pybullet_world import PyBulletWorld

    timeline = replay.timeline
    names = replay.robot.joint_names
    rest = {s.name: s.pose for s in replay.movable}
    font = ImageFont.load_default()
    frames = []
    with PyBulletWorld(scene) as world:
        for t in frame_times(timeline.duration):
            base, joints = timeline.robot_at(float(t))
            world.set_robot_base_transform(base[:3], _yaw_quaternion(float(base[3])))
            world.set_robot_joints(dict(zip(names, (float(v) for v in joints))))
            for name in timeline.objects:
                x, y, z, yaw = timeline.object_at(name, float(t), rest[name])
                world.set_object_transform(name, (x, y, z), _yaw_quaternion(yaw))
            image = Image.fromarray(world.camera_image(width, height))
            span = timeline.span_at(float(t))
            text = replay.title if span is None else f"{span.index + 1}/{len(timeline.spans)} {span.pddl}"
            _caption(image, f"{text}  [{t:.1f} s]" if timeline.spans else text, font)
            frames.append(image)
    return frames


def render_gif(scene: Scene, out: Path | str, *, plan: Plan | None = None,
               width: int = WIDTH, height: int = HEIGHT) -> None:
    """Write the replay of ``plan`` in ``scene`` (a still of the scene without a plan) to
    ``out`` as an animated GIF, atomically.

    Raises:
        InputError: a plan that does not fit the scene.
    """
    started = time.perf_counter()
    frames = replay_frames(replay_of(scene, plan), scene, width=width, height=height)
    palette = frames[len(frames) // 2].quantize(COLOURS, method=Image.Quantize.MEDIANCUT)
    indexed = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    with atomic_output(out) as tmp:
        indexed[0].save(tmp, format="GIF", save_all=True, append_images=indexed[1:], duration=FRAME_MS,
                        loop=0, optimize=False, disposal=1)
    log.info("wrote the GIF replay %s (%d frames, %.1f MB) in %.1f s", out, len(frames),
             Path(out).stat().st_size / 1e6, time.perf_counter() - started)

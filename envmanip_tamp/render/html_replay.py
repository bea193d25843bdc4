"""The 3-D replay as one self-contained, offline HTML file, built on meshcat.

meshcat-python ships its three.js viewer (``meshcat/viewer/dist/main.min.js``) in its
wheel; this module inlines that script, then the scene as meshcat commands (``set_object``,
``set_transform``, ``set_property``, ``set_animation``: msgpack, base64) decoded
synchronously on load, exactly the commands meshcat's own ``static_html()`` embeds, but
produced here without starting meshcat's ZMQ server. The plan plays as one meshcat
``Animation`` (three.js keyframe tracks: the robot's base, each of its visuals relative to
the base, each moved object), which meshcat's viewer already plays, pauses and seeks. A
small overlay adds a timeline (play / pause, a scrub slider, the time) and shows the
current step's PDDL action; the camera is meshcat's orbit camera. No network access: the
page loads nothing but itself.

For tests and scripts the page exposes ``window.envmanipReplay`` with ``duration`` (s),
``spans`` (the steps), ``seek(t)``, ``play()``, ``pause()`` and ``time()``.

Units: m, rad, s.
"""

from __future__ import annotations

import base64
import html
import json
import logging
import math
import time
import uuid
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import umsgpack

with warnings.catch_warnings():  # meshcat's package imports its ZMQ server, which this module never starts
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation, AnimationClip
    from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
    from meshcat.path import Path as MeshcatPath

from envmanip_tamp.atomic import atomic_output
from envmanip_tamp.backends.visual_geometry import Visual
from envmanip_tamp.render.replay_scene import FOOTSTEP_COLOURS, Replay, Solid, replay_of
from envmanip_tamp.world.shapes import Box, Cylinder, Primitive

if TYPE_CHECKING:
    from envmanip_tamp.plan.model import Plan
    from envmanip_tamp.world.scene import Scene

log = logging.getLogger(__name__)

VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
"""meshcat's viewer bundle (three.js and its controls), inlined into every page."""
TIME_DECIMALS = 3
"""Key times are rounded to ms."""
VALUE_DECIMALS = 4
"""Positions (m) and quaternion components are rounded to 0.1 mm / 1e-4."""
GOAL_DISC = Cylinder(0.25, 0.004)
"""The goal's mark on the floor (m)."""
_NAMESPACE = uuid.UUID("6f1d1c3e-5b7a-4c1e-9a59-3c1f2b8e9d10")


def _colour(hex_colour: str) -> int:
    return int(hex_colour.lstrip("#")[:6], 16)


def _rgba(colour: Sequence[float]) -> tuple[int, float]:
    r, g, b, a = (float(c) for c in colour)
    return (round(255 * r) << 16) | (round(255 * g) << 8) | round(255 * b), a


def _yaw_matrix(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    m = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    m[:2, :2] = ((c, -s), (s, c))
    m[:3, 3] = (x, y, z)
    return m


_Z_TO_Y = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
"""Turns three.js's cylinder (axis y) onto a URDF or scene cylinder's axis z."""


def _quaternion(m: np.ndarray) -> list[float]:
    """The rotation of a 4x4 pose as a three.js quaternion [x, y, z, w]."""
    r = m[:3, :3]
    w = math.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2.0
    x = math.copysign(math.sqrt(max(0.0, 1.0 + r[0, 0] - r[1, 1] - r[2, 2])) / 2.0, r[2, 1] - r[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - r[0, 0] + r[1, 1] - r[2, 2])) / 2.0, r[0, 2] - r[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - r[0, 0] - r[1, 1] + r[2, 2])) / 2.0, r[1, 0] - r[0, 1])
    return [x, y, z, w]


class _Commands:
    """The meshcat commands of one page, packed as meshcat's server packs them."""

    def __init__(self) -> None:
        self.packed: list[bytes] = []

    @staticmethod
    def path(name: str) -> MeshcatPath:
        return MeshcatPath(tuple(p for p in name.split("/") if p))

    def add(self, command: object) -> None:
        self.packed.append(umsgpack.packb(command.lower()))  # type: ignore[attr-defined]

    def solid(self, name: str, geometry: mg.Geometry, colour: int, opacity: float = 1.0,
              local: np.ndarray | None = None) -> None:
        """``geometry`` at node ``name`` (its own node, so that ``local`` can place it)."""
        material = mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1.0)
        geometry.uuid = str(uuid.uuid5(_NAMESPACE, name + "/geometry"))
        material.uuid = str(uuid.uuid5(_NAMESPACE, name + "/material"))
        mesh = mg.Mesh(geometry, material)
        mesh.uuid = str(uuid.uuid5(_NAMESPACE, name))
        self.add(SetObject(mesh, path=self.path(name)))
        if local is not None:
            self.add(SetTransform(local, self.path(name)))

    def transform(self, name: str, matrix: np.ndarray) -> None:
        self.add(SetTransform(matrix, self.path(name)))

    def prop(self, name: str, key: str, value: object) -> None:
        self.add(SetProperty(key, value, self.path(name)))


def _primitive(commands: _Commands, name: str, part: Primitive, colour: int, opacity: float = 1.0) -> None:
    place = _yaw_matrix(*part.position, part.yaw)
    if isinstance(part.shape, Box):
        commands.solid(name, mg.Box(list(part.shape.size)), colour, opacity, place)
    else:
        commands.solid(name, mg.Cylinder(part.shape.height, part.shape.radius), colour, opacity, place @ _Z_TO_Y)


def _solid(commands: _Commands, node: str, solid: Solid, opacity: float = 1.0) -> None:
    for k, part in enumerate(solid.parts):
        _primitive(commands, f"{node}/part{k}", part, _colour(solid.colour), opacity)
    commands.transform(node, _yaw_matrix(*solid.pose))


def _visual(commands: _Commands, node: str, visual: Visual) -> None:
    colour, opacity = _rgba(visual.colour)
    if visual.kind == "box":
        commands.solid(node, mg.Box(list(visual.size)), colour, opacity)
    elif visual.kind == "cylinder":
        commands.solid(node, mg.Cylinder(visual.size[1], visual.size[0]), colour, opacity, _Z_TO_Y)
    elif visual.kind == "sphere":
        commands.solid(node, mg.Sphere(visual.size[0]), colour, opacity)
    else:
        assert visual.mesh is not None  # a mesh visual always has its file
        commands.solid(node, _mesh_geometry(visual.mesh), colour, opacity, np.diag([*visual.size, 1.0]))


_STL_TRIANGLE = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
"""A triangle of a binary STL file: 50 bytes."""


def _mesh_geometry(path: Path) -> mg.Geometry:
    """A mesh file as meshcat geometry. A binary STL becomes an indexed triangle mesh (its
    shared corners once: about a third of the file's size in the page); ASCII STL, DAE and OBJ
    files are embedded as they are, for the viewer's loaders."""
    suffix = path.suffix.lower()
    if suffix == ".stl":
        data = path.read_bytes()
        count = int.from_bytes(data[80:84], "little") if len(data) >= 84 else -1
        if count > 0 and len(data) == 84 + count * _STL_TRIANGLE.itemsize:
            corners = np.frombuffer(data, dtype=_STL_TRIANGLE, count=count, offset=84)["corners"].reshape(-1, 3)
            vertices, index = np.unique(corners, axis=0, return_inverse=True)
            return mg.TriangularMeshGeometry(vertices, index.reshape(-1, 3))
        return mg.StlMeshGeometry.from_file(str(path))
    return (mg.DaeMeshGeometry if suffix == ".dae" else mg.ObjMeshGeometry).from_file(str(path))


def _thin(times: list[float], values: list[list[float]]) -> Iterator[tuple[float, list[float]]]:
    """The keys of a track less those equal to both neighbours (interpolation is unchanged)."""
    n = len(times)
    for i in range(n):
        if 0 < i < n - 1 and values[i] == values[i - 1] and values[i] == values[i + 1]:
            continue
        yield times[i], values[i]


def _track(animation: Animation, node: str, times: list[float], poses: Sequence[np.ndarray]) -> None:
    """Keyframes of node ``node`` at ``times`` (s) from its 4x4 ``poses``."""
    positions = [[round(float(v), VALUE_DECIMALS) for v in m[:3, 3]] for m in poses]
    quaternions = [[round(v, VALUE_DECIMALS) for v in _quaternion(m)] for m in poses]
    if all(p == positions[0] for p in positions) and all(q == quaternions[0] for q in quaternions):
        return
    clip = AnimationClip(fps=1)
    for t, value in _thin(times, positions):
        clip.set_property(round(t, TIME_DECIMALS), "position", "vector3", value)
    for t, value in _thin(times, quaternions):
        clip.set_property(round(t, TIME_DECIMALS), "quaternion", "quaternion", value)
    animation.clips[_Commands.path(node)] = clip


def _scene_commands(replay: Replay) -> tuple[_Commands, Animation | None]:
    commands = _Commands()
    commands.prop("Grid", "visible", False)
    _solid(commands, "scene/floor", replay.floor)
    for f in replay.fixed:
        _solid(commands, f"scene/fixed/{f.name}", f)
    for obj in replay.movable:
        _solid(commands, f"objects/{obj.name}", obj)
    _primitive(commands, "scene/goal/disc", Primitive(GOAL_DISC, (0.0, 0.0, GOAL_DISC.height / 2)),
               _colour(replay.goal_colour), 0.6)
    commands.transform("scene/goal", _yaw_matrix(*replay.goal, 0.0, 0.0))
    timeline = replay.timeline
    for k, step in enumerate(timeline.footsteps):
        length, width = replay.sole
        part = Primitive(Box((length, width, 0.004)), (0.0, 0.0, 0.002))
        _primitive(commands, f"scene/footsteps/{k}", part, _colour(FOOTSTEP_COLOURS.get(step.side, "#555555")), 0.7)
        commands.transform(f"scene/footsteps/{k}", _yaw_matrix(step.pose[0], step.pose[1], 0.0, step.pose[2]))
    visuals = replay.robot.visuals
    for k, visual in enumerate(visuals):
        _visual(commands, f"robot/v{k}/shape", visual)
    times = [key.t for key in timeline.robot]
    bases = [_yaw_matrix(*key.base) for key in timeline.robot]
    placements = [replay.robot.placements(np.array(key.joints)) for key in timeline.robot]
    commands.transform("robot", bases[0])
    for k in range(len(visuals)):
        commands.transform(f"robot/v{k}", placements[0][k])
    if not timeline.spans:
        return commands, None
    animation = Animation(default_framerate=1)
    _track(animation, "robot", times, bases)
    for k in range(len(visuals)):
        _track(animation, f"robot/v{k}", times, [p[k] for p in placements])
    for name, keys in timeline.objects.items():
        _track(animation, f"objects/{name}", [key.t for key in keys], [_yaw_matrix(*key.pose) for key in keys])
    return commands, animation


def _camera(replay: Replay) -> tuple[list[float], list[float]]:
    """The orbit camera's position and target, aimed at the floor's centre from the south,
    above. In three.js's frame (y up), which is the camera's parent frame as long as meshcat's
    ``Cameras/default`` node is left where it is: (x, y, z) on the floor is (x, z, -y)."""
    (xmin, ymin), (xmax, ymax) = replay.bounds
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    extent = max(xmax - xmin, ymax - ymin)
    x, y, z = cx, cy - 0.5 * extent, 0.95 * extent
    return [x, z, -y], [cx, 0.0, -cy]


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{title}</title>
<style>
body {{ margin: 0; font: 14px system-ui, sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#envmanip-step {{ position: absolute; top: 10px; left: 10px; max-width: 60vw; padding: 6px 10px;
  background: rgba(255,255,255,0.88); border-radius: 6px; box-shadow: 0 1px 4px rgba(0,0,0,0.25); }}
#envmanip-step .title {{ font-weight: 600; }}
#envmanip-step code {{ font: 13px ui-monospace, monospace; }}
#envmanip-timeline {{ position: absolute; left: 10px; right: 10px; bottom: 10px; display: flex;
  gap: 10px; align-items: center; padding: 6px 10px; background: rgba(255,255,255,0.88);
  border-radius: 6px; box-shadow: 0 1px 4px rgba(0,0,0,0.25); }}
#envmanip-timeline[hidden] {{ display: none; }}
#envmanip-timeline input {{ flex: 1; }}
#envmanip-timeline button {{ width: 5.5em; }}
#envmanip-time {{ font: 13px ui-monospace, monospace; min-width: 11em; text-align: right; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="envmanip-step"><div class="title">{title}</div><div id="envmanip-action"></div></div>
<div id="envmanip-timeline"{timeline_hidden}>
  <button id="envmanip-play" type="button">&#9654; play</button>
  <input id="envmanip-scrub" type="range" min="0" max="{duration}" step="0.01" value="0"
         aria-label="time (s)">
  <span id="envmanip-time"></span>
</div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  const commands = {commands};
  for (const packed of commands) {{
    const text = atob(packed);
    const bytes = new Uint8Array(text.length);
    for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }}
  viewer.gui.close();
  viewer.controls.target.set({target});
  viewer.controls.update();
  const duration = {duration};
  const spans = {spans};
  const animator = viewer.animator;
  const play = document.getElementById("envmanip-play");
  const scrub = document.getElementById("envmanip-scrub");
  const clock = document.getElementById("envmanip-time");
  const action = document.getElementById("envmanip-action");
  function escape(text) {{
    return text.replace(/[&<>]/g, c => ({{"&": "&amp;", "<": "&lt;", ">": "&gt;"}})[c]);
  }}
  function spanAt(t) {{
    let current = null;
    for (const span of spans) if (span.start <= t + 1e-6) current = span;
    return current;
  }}
  let shown = undefined;
  function show(t) {{
    const span = spanAt(t);
    if (span !== shown) {{
      shown = span;
      action.innerHTML = span === null ? (spans.length ? "start" : "the scene")
        : `step ${{span.index + 1}}/${{spans.length}} &middot; ${{span.action}}<br><code>${{escape(span.pddl)}}</code>`;
    }}
    clock.textContent = `${{t.toFixed(1)}} / ${{duration.toFixed(1)}} s`;
  }}
  function seek(t) {{
    t = Math.max(0, Math.min(duration, t));
    animator.seek(t);
    animator.display_progress(t);
    scrub.value = t;
    show(t);
    viewer.set_dirty();
  }}
  function start() {{
    if (animator.time >= duration - 1e-3) seek(0);
    animator.play();
  }}
  play.addEventListener("click", () => animator.playing ? animator.pause() : start());
  scrub.addEventListener("input", () => {{ animator.pause(); seek(parseFloat(scrub.value)); }});
  function tick() {{
    if (animator.playing) {{ scrub.value = animator.time; show(animator.time); }}
    play.innerHTML = animator.playing ? "&#10074;&#10074; pause" : "&#9654; play";
    requestAnimationFrame(tick);
  }}
  if (animator.actions.length) {{  // schedule the actions, so that seeking before playing poses
    animator.play();
    animator.pause();
  }}
  seek(0);
  tick();
  window.envmanipReplay = {{
    duration: duration, spans: spans, seek: seek, time: () => animator.time,
    play: start, pause: () => animator.pause(),
  }};
}})();
</script>
</body>
</html>
"""


def replay_html(replay: Replay) -> str:
    """The page of ``replay`` (see the module docstring)."""
    commands, animation = _scene_commands(replay)
    position, target = _camera(replay)
    commands.prop("Cameras/default/rotated/<object>", "position", position)
    if animation is not None:
        commands.add(SetAnimation(animation, play=False, repetitions=1))
    timeline = replay.timeline
    spans = [{"index": s.index, "action": s.action, "pddl": s.pddl, "start": round(s.start, TIME_DECIMALS),
              "end": round(s.end, TIME_DECIMALS)} for s in timeline.spans]
    encoded = [base64.b64encode(p).decode("ascii") for p in commands.packed]
    return _PAGE.format(
        title=html.escape(replay.title),
        timeline_hidden="" if spans else " hidden",
        duration=f"{timeline.duration:.3f}",
        viewer_js=VIEWER_JS.read_text(encoding="utf-8").replace("</script", "<\\/script"),
        commands=json.dumps(encoded, separators=(",", ":")),
        target=", ".join(f"{v:.3f}" for v in target),
        spans=json.dumps(spans, separators=(",", ":")).replace("</", "<\\/"),
    )


def render_html(scene: Scene, out: Path | str, *, plan: Plan | None = None) -> None:
    """Write the 3-D replay of ``plan`` in ``scene`` (the scene alone without a plan) to
    ``out`` as one offline HTML page, atomically.

    Raises:
        InputError: a plan that does not fit the scene.
    """
    started = time.perf_counter()
    page = replay_html(replay_of(scene, plan))
    with atomic_output(out) as tmp:
        Path(tmp).write_text(page, encoding="utf-8")
    log.info("wrote the 3-D replay %s (%.1f MB) in %.2f s", out, len(page.encode()) / 1e6,
             time.perf_counter() - started)

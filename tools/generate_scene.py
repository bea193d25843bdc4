"""Generate a scene of rooms joined by doors, doors blocked by movable objects and clutter;
check that it is solvable by displacing the door blockers; write it.

Usage::

    python tools/generate_scene.py --objects 30 --seed 0 -o scenes/scaling/clutter_30.yaml
    python tools/generate_scene.py --objects 100 --rooms 12 --seed 3 -o my_scene.yaml

The scene is drawn by `envmanip_tamp.world.generate.draw_scene` (see there for the building,
the doors, the blockers and the clutter), read back as ``envmanip check`` reads a file, and
checked in the walking configuration space with the planner's own machinery:

1. each door blocker shuts its door: around the doorway, the complete check
   (`envmanip_tamp.samplers.walking_path.path_exists_proof`) proves that no walk passes it,
   and a conservative grid walk (`envmanip_tamp.samplers.cspace_grid`) passes the doorway
   without it;
2. with every movable object removed, the complete check does not rule out a walk from the
   start to the goal (the task-graph strategy's first test);
3. with every object in place, start and goal are proven disconnected exactly when the door
   graph leaves no open route (else a conservative grid walk joins them);
4. with only the door blockers removed, a conservative grid walk (collision-free from cell
   centre to cell centre) joins start and goal: clutter never seals a route;
5. unless ``--no-grasp-check``: each blocker has a standing location on the side the robot
   comes from, with a balanced, collision-free whole-body grasp posture
   (`envmanip_tamp.samplers.standing_location.search_standing_location`).

A scene failing a check is drawn again (at most 5 times), then the command fails (exit 1).
The file starts with comments saying how it was made (the command, canonical) and what was
checked; the same arguments give the same file, byte for byte. It is written atomically.
Exit status: 0 written, 1 no scene passed the checks, 2 bad arguments.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import re
import shlex
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from envmanip_tamp.atomic import write_atomic
from envmanip_tamp.errors import InputError
from envmanip_tamp.resources import shipped_root
from envmanip_tamp.samplers.base import Budget
from envmanip_tamp.samplers.cspace_grid import GridSpec, build_grid
from envmanip_tamp.samplers.walking_path import FootprintWalkingWorld, GoalRegion, path_exists_proof
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.generate import (
    MASS_RANGES,
    Door,
    GeneratedScene,
    GenerationError,
    GeneratorParams,
    Models,
    ParameterError,
    draw_scene,
    load_models,
    plural,
)
from envmanip_tamp.world.inputs import load_inputs
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.shapes import Pose2D
from envmanip_tamp.world.yamlio import NAME_PATTERN

log = logging.getLogger("generate_scene")

TOOL = "tools/generate_scene.py"
RESOLUTION, HEADINGS = 0.02, 64
"""The walking C-space grids of the checks: cell (m) and heading bins, as the planner's."""
DOOR_WINDOW = 1.2
"""Half depth (m), along the door's normal, of the floor window a blocker is checked in."""
DOOR_BESIDE = 0.7
"""Half width (m) of that window beyond the doorway's edges (less than the generator's
``corner_margin``, so that the window holds no other opening)."""
DOOR_SIDE = 0.75
"""Distance (m) from the door's centre line of the poses on either side joined through it."""
GRASP_BUDGET = Budget(attempts=10, time_s=60.0)
"""Stances confirmed with IK per blocker (the time is a safety net: the count decides)."""
DEFAULTS = GeneratorParams(objects=1)
PLAIN_TEXT = re.compile(r"[A-Za-z][A-Za-z0-9_./-]*")
"""Text written unquoted in the YAML file (names, the format, the robot model)."""


@dataclass(frozen=True, slots=True)
class Check:
    """One check of a generated scene: what it establishes, whether it holds, and how."""

    name: str
    passed: bool
    detail: str

    def __str__(self) -> str:
        return f"{'ok' if self.passed else 'FAILED'}: {self.name}: {self.detail}"


@dataclass(frozen=True, slots=True)
class CheckedScene:
    """A generated scene that passed ``checks``, drawn ``attempts`` times; ``seconds`` the
    wall-clock time generation and checks took (s)."""

    generated: GeneratedScene
    checks: tuple[Check, ...]
    attempts: int
    seconds: float


# --- the file -----------------------------------------------------------------------------


def _number(value: float) -> str:
    return repr(float(value))


def _flow(value: object) -> str:
    """A value in YAML flow style: names plain, text as JSON strings, numbers shortest."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, bool) or value is None:
        raise TypeError(f"no YAML for {value!r}")
    if isinstance(value, (int, float)):
        return _number(value)
    text = str(value)
    return text if PLAIN_TEXT.fullmatch(text) and yaml.safe_load(text) == text else json.dumps(text)


def scene_yaml(document: Mapping, header: Sequence[str] = ()) -> str:
    """The scene document as YAML text, one fixed or movable object a line (as the
    shipped scenes are written), after ``header`` comment lines."""
    lines = [f"# {h}".rstrip() for h in header]
    for key, value in document.items():
        if key in ("fixed", "movable"):
            lines.append(f"{key}:")
            lines.extend(f"  - {_flow(item)}" for item in value)
        elif key == "robot":
            lines.append("robot:")
            lines.extend(f"  {k}: {_flow(v)}" for k, v in value.items())
        else:
            lines.append(f"{key}: {_flow(value)}")
    return "\n".join(lines) + "\n"


# --- checks -------------------------------------------------------------------------------


def load_document(document: Mapping, domain: Path) -> Scene:
    """The document read back as ``envmanip check DOMAIN FILE`` reads a file (from a
    temporary copy). Raises `InputError` if it is not a valid scene."""
    with tempfile.TemporaryDirectory(prefix="envmanip-generate-") as folder:
        path = Path(folder) / f"{document['name']}.yaml"
        path.write_text(scene_yaml(document), encoding="utf-8")
        return load_inputs(Path(domain), path).scene


def _goal_poses(scene: Scene) -> list[Pose2D]:
    goal = scene.goal
    headings = [goal.yaw] if goal.yaw is not None else [2 * math.pi * k / HEADINGS for k in range(HEADINGS)]
    return [Pose2D(goal.x, goal.y, h) for h in headings]


def _grid_walk(obstacles: list[Footprint], bounds, footprint, start: Pose2D, goals: list[Pose2D]) -> bool:
    """Whether a conservative grid (every grid path a real collision-free walk) joins them."""
    grid = build_grid(obstacles, GridSpec(RESOLUTION, HEADINGS, *bounds), footprint, mode="conservative")
    return grid.connected(start, goals)


def _grid_words() -> str:
    return f"{RESOLUTION:g} m x {HEADINGS}-heading grid"


def _meets(fp: Footprint, lower, upper) -> bool:
    x0, y0, x1, y1 = fp.bounds()
    return x0 <= upper[0] and x1 >= lower[0] and y0 <= upper[1] and y1 >= lower[1]


def door_check(scene: Scene, name: str, door: Door) -> Check:
    """The blocker ``name`` shuts ``door``, which is passable without it: in a window
    around the doorway (the walls beside it and the blocker only)."""
    cx, cy = door.centre
    ux, uy = math.cos(door.normal), math.sin(door.normal)
    across = door.width / 2.0 + DOOR_BESIDE
    half = (DOOR_WINDOW, across) if door.normal == 0.0 else (across, DOOR_WINDOW)
    lower, upper = (cx - half[0], cy - half[1]), (cx + half[0], cy + half[1])
    walls = {f.name: Footprint.of_shape(f.shape, f.pose) for f in scene.fixed}
    walls = {n: fp for n, fp in walls.items() if _meets(fp, lower, upper)}
    near = Pose2D(cx - DOOR_SIDE * ux, cy - DOOR_SIDE * uy, door.normal)
    far = Pose2D(cx + DOOR_SIDE * ux, cy + DOOR_SIDE * uy, door.normal)
    world = FootprintWalkingWorld((lower, upper), scene.robot.footprint,
                                  {**walls, name: scene.movable_named(name).footprint()})
    proof = path_exists_proof(world, near, GoalRegion(far.x, far.y, 0.05, None))
    passable = _grid_walk(list(walls.values()), (lower, upper), scene.robot.footprint, near,
                          [Pose2D(far.x, far.y, door.normal + k * math.pi / 8) for k in range(16)])
    ok = proof.no_path and passable
    window = f"{half[0] * 2:g} x {half[1] * 2:g} m around the doorway, its walls and {name} only"
    if ok:
        detail = (f"{window}: proven, no walk through it keeps {proof.clearance_m:.3f} m clearance "
                  f"({_grid_words()}); without {name} a conservative grid walk passes")
    else:
        detail = f"{window}: {proof.detail}; without {name} {'a' if passable else 'no'} conservative grid walk passes"
    return Check(f"{name} shuts {door.name}", ok, detail)


def connectivity_checks(scene: Scene, generated: GeneratedScene) -> list[Check]:
    """Checks 2-4 of the module docstring on the whole floor."""
    world = FootprintWalkingWorld.from_scene(scene)
    region = GoalRegion.of_goal(scene.goal)
    everything = [obj.name for obj in scene.movable]
    blockers = sorted(generated.blockers)
    out = []
    freed = path_exists_proof(world, scene.start, region, ignore=everything)
    out.append(Check("a walk is possible with every movable object removed", not freed.no_path,
                     f"the complete check does not rule one out ({_grid_words()})" if not freed.no_path
                     else freed.detail))
    if generated.expected_blocked:
        shut = path_exists_proof(world, scene.start, region)
        out.append(Check("blocked as it stands", shut.no_path,
                         f"proven, no walk from start to goal keeps {shut.clearance_m:.3f} m clearance "
                         f"({_grid_words()})" if shut.no_path else shut.detail))
    else:
        walk = _grid_walk(world.obstacle_footprints(), scene.bounds, scene.robot.footprint, scene.start,
                          _goal_poses(scene))
        out.append(Check("open as it stands (no route is blocked)", walk,
                         f"a conservative grid walk {'joins' if walk else 'does not join'} start and goal"))
    walk = _grid_walk(world.obstacle_footprints(ignore=blockers), scene.bounds, scene.robot.footprint,
                      scene.start, _goal_poses(scene))
    out.append(Check(f"solvable by displacing the {plural(len(blockers), 'door blocker')}", walk,
                     f"with only the door blockers removed, a conservative grid walk (collision-free cell to "
                     f"cell, {_grid_words()}) {'joins' if walk else 'does not join'} start and goal"))
    return out


def grasp_checks(scene: Scene, generated: GeneratedScene) -> list[Check]:
    """Check 5: a standing location for each blocker on its approach side."""
    from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
    from envmanip_tamp.backends.pybullet_world import PyBulletWorld
    from envmanip_tamp.samplers.reachable_area import load_or_build
    from envmanip_tamp.samplers.standing_location import search_standing_location

    robot = PinocchioRobot(scene.robot)
    area = load_or_build(robot)
    collision = FclCollisionWorld(scene, robot)
    out = []
    with PyBulletWorld(scene) as bullet:
        def self_collides(q: np.ndarray) -> list[str]:
            bullet.set_robot_base_transform(q[:3], q[3:7])
            bullet.set_robot_joints(q[7:])
            return [f"{c.link_a}/{c.link_b}" for c in bullet.self_collisions()]

        for name, door in sorted(generated.blockers.items()):
            obj = scene.movable_named(name)
            room = generated.approach[name]
            far = door.rooms[1] if room == door.rooms[0] else door.rooms[0]
            into = door.into(far)
            cx, cy = door.centre

            def free(p: Pose2D, into=into, cx=cx, cy=cy) -> bool:
                before = (p.x - cx) * math.cos(into) + (p.y - cy) * math.sin(into) < 0.0
                return before and not collision.footprint_collides(p)

            def collides(q: np.ndarray, name=name) -> list[str]:
                return collision.robot_collisions(q, ignore=(name,)) or self_collides(q)

            found = search_standing_location(robot, area, obj.type.grasps, obj.pose, footprint_free=free,
                                             collides=collides, rng=np.random.default_rng(0), budget=GRASP_BUDGET,
                                             preferred_heading=into)
            detail = (f"from room {room}: a stance with a balanced, collision-free grasp posture (IK)"
                      if found.ok else f"from room {room}: {found}")
            out.append(Check(f"{name} can be grasped", found.ok, detail))
    return out


def check_scene(generated: GeneratedScene, models: Models, *, grasps: bool = True) -> list[Check]:
    """Every check of the module docstring, on the document as a scene file reads back."""
    try:
        scene = load_document(generated.document, models.domain)
    except InputError as exc:
        return [Check("loads as a scene", False, str(exc.problems[0]))]
    kinds = ", ".join(f"{n} {t}" for t, n in generated.counts().items())
    out = [Check("loads as a scene", True, f"{len(scene.fixed)} fixed, {len(scene.movable)} movable ({kinds}): "
                                           "inside the bounds, no overlaps, start and goal free")]
    out += [door_check(scene, name, door) for name, door in sorted(generated.blockers.items())]
    out += connectivity_checks(scene, generated)
    if grasps:
        out += grasp_checks(scene, generated)
    return out


def generate_checked(params: GeneratorParams, models: Models, rng: np.random.Generator, *,
                     grasps: bool = True) -> CheckedScene:
    """Draw scenes until one passes every check (``params.attempts`` at most).

    Raises:
        ParameterError: the parameters cannot be built.
        GenerationError: no scene passed, naming the last failure.
    """
    started = time.perf_counter()
    last = ""
    for attempt in range(1, params.attempts + 1):
        try:
            generated = draw_scene(params, models, rng)
        except ParameterError:
            raise
        except GenerationError as exc:
            last = str(exc)
            log.info("attempt %d: %s", attempt, last)
            continue
        checks = check_scene(generated, models, grasps=grasps)
        failed = [c for c in checks if not c.passed]
        if not failed:
            return CheckedScene(generated, tuple(checks), attempt, time.perf_counter() - started)
        last = str(failed[0])
        log.info("attempt %d failed a check (%s); drawing again", attempt, last)
    raise GenerationError(f"no scene passed the checks in {params.attempts} attempts; last: {last}")


# --- the header and the command line --------------------------------------------------------


def header(checked: CheckedScene, command: str) -> list[str]:
    """The comment lines at the top of the file: how it was made and what was checked."""
    g = checked.generated
    b, doors, movable = g.building, g.doors, g.document["movable"]
    sx, sy = g.document["bounds"][1]
    counts = ", ".join(f"{n} {t}" for t, n in g.counts().items())
    masses = ", ".join(f"{t} {lo:g}-{hi:g} kg" for t, (lo, hi) in MASS_RANGES.items())
    blocked = {d.index: n for n, d in g.blockers.items()}
    lines = [
        f"Generated by {TOOL}; the same command writes this file again, byte for byte:",
        f"  {command}",
        "",
        f"{b.rows} x {b.cols} rooms of {b.side:g} x {b.side:g} m inside {b.wall:g} m walls (floor {sx:g} x {sy:g} m);",
        f"room {b.cols}*r+c lies in row r (south to north), column c (west to east).",
        f"Start at the centre of room 0, goal at the centre of room {b.rooms - 1}.",
        (f"{plural(len(movable), 'movable object')} ({counts}): {plural(len(blocked), 'door blocker')}, "
         f"{len(movable) - len(blocked)} clutter;"),
        f"masses drawn from {masses}.",
        f"{plural(len(doors), 'door')} of {doors[0].width:g} m (rooms joined, where, and the blocker standing in it",
        "with the room the robot comes from):",
    ]
    for d in doors:
        what = (f"blocked by {blocked[d.index]} (from room {g.approach[blocked[d.index]]})" if d.index in blocked
                else "open")
        lines.append(f"  {d.name}: rooms {d.rooms[0]}-{d.rooms[1]} at ({d.centre[0]:g}, {d.centre[1]:g}), {what}")
    lines.append(f"Checked ({plural(checked.attempts, 'scene')} drawn; see {TOOL}):")
    lines += [f"  {c}" for c in checked.checks]
    return lines + [""]


def canonical_command(args: argparse.Namespace) -> str:
    """The command that makes the same file, with the options in a fixed order."""
    parts = ["python", TOOL, "--objects", str(args.objects), "--seed", str(args.seed)]
    if args.rooms is not None:
        parts += ["--rooms", str(args.rooms)]
    if args.door_width != DEFAULTS.door_width:
        parts += ["--door-width", repr(args.door_width)]
    if args.name is not None:
        parts += ["--name", args.name]
    if args.domain is not None:
        parts += ["--domain", args.domain]
    if args.no_grasp_check:
        parts.append("--no-grasp-check")
    parts += ["-o", args.output]
    return shlex.join(parts)


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage error on one line: ``error: ...``, exit 2."""

    def error(self, message: str):
        self.exit(2, f"error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=f"python {TOOL}", description=__doc__.split("\n\n")[0])
    parser.add_argument("--objects", type=int, required=True, metavar="N",
                        help="movable objects in all, door blockers included")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--rooms", type=int, default=None, metavar="R",
                        help=f"rooms (>= 2; default one per {DEFAULTS.objects_per_room:g} objects)")
    parser.add_argument("--door-width", type=float, default=DEFAULTS.door_width, metavar="M",
                        help=f"doorway width, m (default {DEFAULTS.door_width:g})")
    parser.add_argument("--name", default=None, help="scene name (default: the output file's stem)")
    parser.add_argument("--domain", default=None, metavar="DOMAIN",
                        help="domain whose geometry files give the types (default: the shipped one)")
    parser.add_argument("--no-grasp-check", action="store_true",
                        help="skip the blockers' grasp check (it loads the robot and its reachable area)")
    parser.add_argument("-o", "--output", required=True, metavar="SCENE.yaml", help="the scene file to write")
    verbosity = parser.add_mutually_exclusive_group()
    verbosity.add_argument("-q", "--quiet", action="store_true", help="only errors")
    verbosity.add_argument("-v", "--verbose", action="store_true", help="log each attempt")
    return parser


def _bad(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    level = logging.ERROR if args.quiet else logging.INFO if args.verbose else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s: %(name)s: %(message)s", stream=sys.stderr)
    out = Path(args.output)
    if out.suffix not in (".yaml", ".yml"):
        return _bad(f"{args.output}: -o: the output must be a .yaml file")
    if not out.parent.is_dir():
        return _bad(f"{args.output}: -o: the output folder does not exist")
    name = args.name if args.name is not None else out.stem
    if not NAME_PATTERN.match(name):
        return _bad(f"scene name '{name}' must match [A-Za-z][A-Za-z0-9_-]* (give --name)")
    domain = Path(args.domain) if args.domain is not None else shipped_root() / "domains" / "envmanip.pddl"
    try:
        params = GeneratorParams(objects=args.objects, rooms=args.rooms, name=name, door_width=args.door_width)
        models = load_models(domain, {t for t, _ in params.clutter_weights} | set(params.blocker_types),
                             params.robot)
        checked = generate_checked(params, models, np.random.default_rng(args.seed),
                                   grasps=not args.no_grasp_check)
    except ParameterError as exc:
        return _bad(str(exc))
    except InputError as exc:
        return _bad(str(exc.problems[0]))
    except GenerationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    write_atomic(out, scene_yaml(checked.generated.document, header(checked, canonical_command(args))))
    g = checked.generated
    counts = ", ".join(f"{n} {t}" for t, n in g.counts().items())
    print(f"wrote {out}: {g.building.rows} x {g.building.cols} rooms of {g.building.side:g} m, "
          f"{plural(len(g.document['movable']), 'movable object')} ({counts}), {len(g.blockers)} of "
          f"{plural(len(g.doors), 'door')} blocked; {len(checked.checks)} checks passed "
          f"({plural(checked.attempts, 'scene')} drawn) in {checked.seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The checks a generated scene passes before it is written, in the walking configuration
space, with the planner's own machinery, on the document read back as ``envmanip check``
reads a file:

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
5. unless the grasp checks are off: each blocker has a standing location on the side the
   robot comes from, with a balanced, collision-free whole-body grasp posture
   (`envmanip_tamp.samplers.standing_location.search_standing_location`);
6. for a family whose blockers stand beside the doorway rather than in it
   (``GeneratedScene.push_checks``, the ``walls`` family's door tables), also with the grasp
   checks: from that stance the robot, holding the blocker rigidly, carries it within its
   range to where it leaves a passage through the doorway free
   (`envmanip_tamp.samplers.displacement_location.search_displacement_location`, every 2 cm
   and 2 degrees of the carry checked for robot and object), and a straight walk through
   the doorway is then collision-free.

`generate_checked` draws scenes of a family until one passes. This is the one module of
`envmanip_tamp.world` that uses the samplers (and, for the grasp checks, the backends): the
generator certifies its scenes with what the planner will use on them.
"""

from __future__ import annotations

import logging
import math
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from envmanip_tamp.errors import InputError
from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.samplers.base import Budget
from envmanip_tamp.samplers.cspace_grid import build_grid
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.walking_path import FootprintWalkingWorld, GoalRegion, path_exists_proof
from envmanip_tamp.world.footprint import Footprint, overlaps
from envmanip_tamp.world.generate_parts import (
    Door,
    GeneratedScene,
    GenerationError,
    Models,
    ParameterError,
    plural,
    scene_yaml,
)
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.shapes import Pose2D

log = logging.getLogger(__name__)

RESOLUTION, HEADINGS = 0.02, 64
"""The walking C-space grids of the checks: cell (m) and heading bins, as the planner's."""
DOOR_WINDOW = 1.2
"""Half depth (m), along the door's normal, of the floor window a blocker is checked in
(deeper by as much as `DOOR_SIDE` grows for a deep blocker)."""
DOOR_BESIDE = 0.7
"""Half width (m) of that window beyond the doorway's edges (less than the families' least
distance from a door to a corner or to the next door, so that the window holds no other
opening)."""
DOOR_SIDE = 0.75
"""Least distance (m) from the door's centre line of the poses on either side joined
through it; farther for a blocker reaching farther from the wall (`SIDE_MARGIN`)."""
SIDE_MARGIN = 0.1
"""Gap (m) between a blocker and the robot's footprint at the pose on its side."""
GRASP_BUDGET = Budget(attempts=10, time_s=60.0)
"""Stances confirmed with IK per blocker (the time is a safety net: the count decides)."""
PUSH_BUDGET = Budget(attempts=200, time_s=60.0)
"""Carrying motions checked per blocker pushed clear of its door (the count decides)."""
PASSAGE_MARGIN = 0.05
"""Room (m) on each side of the robot's footprint in the passage a pushed blocker must leave."""
WALK_STEP = 0.02
"""Spacing (m) of the poses checked along the straight walk through a door."""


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


def _reach(fp: Footprint, door: Door) -> float:
    """How far (m) the footprint reaches from the door's centre line, along its normal."""
    ux, uy = math.cos(door.normal), math.sin(door.normal)
    cx, cy = door.centre
    if fp.vertices is None:
        return abs((fp.centre[0] - cx) * ux + (fp.centre[1] - cy) * uy) + float(fp.radius)
    return float(np.max(np.abs((fp.vertices[:, 0] - cx) * ux + (fp.vertices[:, 1] - cy) * uy)))


def door_side(scene: Scene, name: str, door: Door) -> float:
    """The distance (m) from the door's centre line of the poses joined through it: `DOOR_SIDE`,
    or farther where the blocker ``name`` reaches farther from the wall."""
    reach = _reach(scene.movable_named(name).footprint(), door)
    return max(DOOR_SIDE, round(reach + scene.robot.footprint[0] / 2.0 + SIDE_MARGIN, 2))


def door_check(scene: Scene, name: str, door: Door) -> Check:
    """The blocker ``name`` shuts ``door``, which is passable without it: in a window
    around the doorway (the walls beside it and the blocker only)."""
    cx, cy = door.centre
    ux, uy = math.cos(door.normal), math.sin(door.normal)
    side = door_side(scene, name, door)
    depth = DOOR_WINDOW + max(0.0, side - DOOR_SIDE)
    across = door.width / 2.0 + DOOR_BESIDE
    half = (depth, across) if abs(uy) < 0.5 else (across, depth)
    lower, upper = (cx - half[0], cy - half[1]), (cx + half[0], cy + half[1])
    walls = {f.name: Footprint.of_shape(f.shape, f.pose) for f in scene.fixed}
    walls = {n: fp for n, fp in walls.items() if _meets(fp, lower, upper)}
    near = Pose2D(cx - side * ux, cy - side * uy, door.normal)
    far = Pose2D(cx + side * ux, cy + side * uy, door.normal)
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


@dataclass(frozen=True, slots=True)
class _Passage:
    """The floor a walk through a doorway needs (a corridor for the displacement search)."""

    footprint: Footprint

    def overlaps(self, footprint: Footprint) -> bool:
        return overlaps(self.footprint, footprint)


def _push_check(scene: Scene, collision, name: str, door: Door, stance: Pose2D) -> Check:
    """Check 6: from ``stance``, ``name`` is carried off the passage through ``door``, and a
    straight walk through it is then free (``collision``: the scene's FCL world)."""
    from envmanip_tamp.samplers.displacement_location import search_displacement_location

    obj = scene.movable_named(name)
    side = door_side(scene, name, door)
    length, width = scene.robot.footprint
    cx, cy = door.centre
    ux, uy = math.cos(door.normal), math.sin(door.normal)
    passage = _Passage(Footprint.rectangle(Pose2D(cx, cy, door.normal), 2.0 * side + length + 2.0 * PASSAGE_MARGIN,
                                           width + 2.0 * PASSAGE_MARGIN))
    found = search_displacement_location(
        obj.type.shape, obj.pose, stance, obj.range,
        object_free=lambda p: not collision.object_footprint_collides(name, p),
        robot_free=lambda p: not collision.footprint_collides(p, ignore=(name,)),
        corridors=[passage], budget=PUSH_BUDGET)
    title = f"{name} can be pushed clear of {door.name}"
    if not found.ok:
        return Check(title, False, f"no carry within its {obj.range:g} m range frees the doorway: {found.detail}")
    to = found.value.to_pose
    steps = max(1, math.ceil(2.0 * side / WALK_STEP))
    walk = [Pose2D(cx + (-side + 2.0 * side * k / steps) * ux, cy + (-side + 2.0 * side * k / steps) * uy,
                   door.normal) for k in range(steps + 1)]
    collision.set_object_pose(name, to)
    try:
        free = not any(collision.footprint_collides(p) for p in walk)
    finally:
        collision.set_object_pose(name, obj.pose)
    detail = (f"carried rigidly {found.value.distance:.2f} m (of its {obj.range:g} m range) to "
              f"({to.x:.2f}, {to.y:.2f}, {to.yaw:.2f}), robot and object clear every 2 cm and 2 degrees; "
              f"then a straight walk through the doorway ({2.0 * side:g} m) is "
              f"{'collision-free' if free else 'blocked'}")
    return Check(title, free, detail)


def grasp_checks(scene: Scene, generated: GeneratedScene) -> list[Check]:
    """Check 5 (and 6 where the family asks for it): a standing location for each blocker
    on its approach side (and a carry from it that frees the doorway)."""
    from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
    from envmanip_tamp.samplers.reachable_area import load_or_build
    from envmanip_tamp.samplers.standing_location import search_standing_location

    robot = PinocchioRobot(scene.robot)
    area = load_or_build(robot)
    collision = FclCollisionWorld(scene, robot)
    out = []
    for name, door in sorted(generated.blockers.items()):
        obj = scene.movable_named(name)
        room = generated.approach[name]
        into = door.into(door.other(room))
        cx, cy = door.centre

        def free(p: Pose2D, into=into, cx=cx, cy=cy) -> bool:
            before = (p.x - cx) * math.cos(into) + (p.y - cy) * math.sin(into) < 0.0
            return before and not collision.footprint_collides(p)

        def collides(q: np.ndarray, name=name) -> list[str]:  # the planner's posture test
            return collision.posture_collisions(q, ignore=(name,))

        found = search_standing_location(robot, area, obj.type.grasps, obj.pose, footprint_free=free,
                                         collides=collides, rng=np.random.default_rng(0), budget=GRASP_BUDGET,
                                         preferred_heading=into)
        detail = (f"from room {room}: a stance with a balanced, collision-free grasp posture (IK)"
                  if found.ok else f"from room {room}: {found}")
        out.append(Check(f"{name} can be grasped", found.ok, detail))
        if generated.push_checks:
            out.append(_push_check(scene, collision, name, door, found.value.pose) if found.ok else
                       Check(f"{name} can be pushed clear of {door.name}", False, "no stance to push it from"))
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


def generate_checked(draw: Callable[[Any, Models, np.random.Generator], GeneratedScene], params: Any,
                     models: Models, rng: np.random.Generator, *, grasps: bool = True) -> CheckedScene:
    """Draw scenes with ``draw(params, models, rng)`` (a family's) until one passes every
    check, ``params.attempts`` at most.

    Raises:
        ParameterError: the parameters cannot be built.
        GenerationError: no scene passed, naming the last failure.
    """
    started = time.perf_counter()
    last = ""
    for attempt in range(1, params.attempts + 1):
        try:
            generated = draw(params, models, rng)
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

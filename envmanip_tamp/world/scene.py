"""The scene model (`docs/contract.md` section 2) and its loading and validation.

A scene is the environmental model of paper section IV: the walkable floor, fixed
geometry, the movable objects (each an instance of an object type file) and the
robot's start and goal. Loading checks everything the contract lists and reports
every problem as ``FILE:LINE: field: what (expected ...)``.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path

from envmanip_tamp.errors import InputError, InputProblem
from envmanip_tamp.world.footprint import Footprint, overlaps
from envmanip_tamp.world.object_types import (
    ObjectType,
    available_object_types,
    find_object_type_file,
    load_object_type,
)
from envmanip_tamp.world.robot import RobotDescription, builtin_robot_path, load_robot_description
from envmanip_tamp.world.robot_packages import MissingRobotPackage
from envmanip_tamp.world.shapes import Box, Cylinder, FixedObject, Pose2D, Shape
from envmanip_tamp.world.yamlio import (
    NAME_PATTERN,
    FieldReader,
    describe,
    is_finite_number,
    load_yaml,
    resolve_inside,
)

SCENE_FORMAT = "envmanip-scene/1"
DEFAULT_GOAL_TOLERANCE = (0.05, 0.10)
GOAL_HEADINGS = 16
"""Headings tried when a goal leaves the heading free, to check it can be stood on."""
OVERLAP_TOLERANCE = 1e-3
"""Footprints may touch or overlap by up to this much (m) without being an error."""


@dataclass(frozen=True, slots=True)
class MovableObject:
    """A movable object standing in the scene.

    Attributes:
        name: unique name in the scene.
        type: its object type (scaled if the scene overrides its size or radius).
        pose: footprint centre and yaw on the floor.
        mass: kg (the type's unless the scene overrides it).
        range: the farthest it may be displaced from ``pose`` (m).
    """

    name: str
    type: ObjectType
    pose: Pose2D
    mass: float
    range: float
    line: int | None = None

    @property
    def workload(self) -> float:
        """Workload of displacing it once (kg): mass x the type's workload factor."""
        return self.mass * self.type.workload_factor

    def footprint(self, pose: Pose2D | None = None) -> Footprint:
        """Its footprint standing at ``pose`` (default: where it stands now)."""
        return Footprint.of_shape(self.type.shape, pose or self.pose)


@dataclass(frozen=True, slots=True)
class Goal:
    """Where the robot must end: a position (m), a heading (rad) or None for any,
    and the tolerances on position (m) and heading (rad)."""

    x: float
    y: float
    yaw: float | None
    position_tolerance: float = DEFAULT_GOAL_TOLERANCE[0]
    heading_tolerance: float = DEFAULT_GOAL_TOLERANCE[1]

    def pose(self, default_yaw: float = 0.0) -> Pose2D:
        return Pose2D(self.x, self.y, self.yaw if self.yaw is not None else default_yaw)

    def headings(self) -> list[float]:
        """The headings (rad) to try the robot standing at the goal with: its yaw, or
        `GOAL_HEADINGS` evenly spaced when the heading is free."""
        if self.yaw is not None:
            return [self.yaw]
        return [2 * math.pi * k / GOAL_HEADINGS for k in range(GOAL_HEADINGS)]


@dataclass(frozen=True, slots=True)
class Scene:
    """A validated scene. ``bounds`` is ``((xmin, ymin), (xmax, ymax))`` in m."""

    name: str
    description: str
    bounds: tuple[tuple[float, float], tuple[float, float]]
    robot: RobotDescription
    start: Pose2D
    goal: Goal
    fixed: tuple[FixedObject, ...]
    movable: tuple[MovableObject, ...]
    source: Path

    def movable_named(self, name: str) -> MovableObject:
        for obj in self.movable:
            if obj.name == name:
                return obj
        raise KeyError(name)

    def robot_footprint(self, pose: Pose2D) -> Footprint:
        """The robot's walking footprint standing at ``pose``."""
        length, width = self.robot.footprint
        return Footprint.rectangle(pose, length, width)

    def summary(self) -> str:
        types: dict[str, int] = {}
        for obj in self.movable:
            types[obj.type.name] = types.get(obj.type.name, 0) + 1
        kinds = ", ".join(f"{n} {t}" for t, n in sorted(types.items())) or "none"
        return (
            f"scene '{self.name}': {len(self.fixed)} fixed, {len(self.movable)} movable ({kinds}), "
            f"robot {self.robot.name}"
        )


def _read_fixed(reader: FieldReader, index: int, item: object) -> FixedObject | None:
    r = reader.child("fixed", item, index)
    name = r.string("name", pattern=NAME_PATTERN) if isinstance(item, dict) else None
    if name:
        r.prefix = f"fixed[{index}] ({name})"
    r.check_keys(["name", "shape", "pose"], ["size", "radius", "height"])
    kind = r.string("shape", choices=("box", "cylinder"))
    shape: Shape | None = None
    if kind == "box":
        if r.has("radius") or r.has("height"):
            r.add(None, "a box takes 'size', not 'radius'/'height'", "size: [sx, sy, sz]")
        size = r.vector("size", (3,), positive=True, what="[sx, sy, sz], full extent in m")
        shape = Box(size) if size else None  # type: ignore[arg-type]
    elif kind == "cylinder":
        if r.has("size"):
            r.add("size", "a cylinder takes 'radius' and 'height', not 'size'", "radius and height")
        radius = r.number("radius", positive=True)
        height = r.number("height", positive=True)
        shape = Cylinder(radius, height) if radius and height else None
    pose = r.vector("pose", (3,), what="[x, y, yaw]")
    if name is None or shape is None or pose is None:
        return None
    return FixedObject(name, shape, Pose2D.of(pose), r.line)


def _read_movable(
    reader: FieldReader,
    index: int,
    item: object,
    movable_types: Collection[str],
    geometry_roots: Sequence[Path],
    type_cache: dict[str, ObjectType | None],
) -> MovableObject | None:
    r = reader.child("movable", item, index)
    name = r.string("name", pattern=NAME_PATTERN) if isinstance(item, dict) else None
    if name:
        r.prefix = f"movable[{index}] ({name})"
    r.check_keys(["name", "type", "pose"], ["mass", "size", "radius", "range"])
    type_name = r.string("type")
    pose = r.vector("pose", (3,), what="[x, y, yaw]")
    otype: ObjectType | None = None
    if type_name is not None:
        known = sorted(set(movable_types) & set(available_object_types(geometry_roots)))
        if type_name not in movable_types:
            r.add("type", f"unknown type '{type_name}'", f"one of the domain's movable types [{', '.join(known)}]")
        elif type_name not in type_cache:
            path = find_object_type_file(type_name, geometry_roots)
            if path is None:
                type_cache[type_name] = None
                roots = ", ".join(str(g / "objects") for g in geometry_roots)
                r.add("type", f"type '{type_name}' has no geometry file {type_name}.yaml in {roots}",
                      f"one of [{', '.join(known)}]")
            else:
                try:
                    type_cache[type_name] = load_object_type(path)
                except InputError as exc:
                    type_cache[type_name] = None
                    r.problems.extend(exc.problems)
        otype = type_cache.get(type_name)
    mass = r.number("mass", required=False, positive=True)
    reach = r.number("range", required=False, minimum=0.0)
    if otype is not None:
        if isinstance(otype.shape, Box):
            if r.has("radius"):
                r.add("radius", f"type '{otype.name}' is a box", "size: [sx, sy, sz]")
            size = r.vector("size", (3,), required=False, positive=True, what="[sx, sy, sz], full extent in m")
            if size is not None:
                otype = otype.scaled(Box(size))  # type: ignore[arg-type]
        else:
            if r.has("size"):
                r.add("size", f"type '{otype.name}' is a cylinder", "radius: R")
            radius = r.number("radius", required=False, positive=True)
            if radius is not None:
                otype = otype.scaled(Cylinder(radius, otype.shape.height))
    if name is None or otype is None or pose is None:
        return None
    return MovableObject(
        name,
        otype,
        Pose2D.of(pose),
        mass if mass is not None else otype.mass,
        reach if reach is not None else otype.range,
        r.line,
    )


def _read_robot(
    reader: FieldReader, scene_dir: Path, geometry_roots: Sequence[Path], allowed_roots: Sequence[Path]
) -> tuple[RobotDescription | None, tuple[float, ...] | None]:
    data = reader.mapping("robot")
    if data is None:
        return None, None
    r = reader.child("robot", data)
    r.check_keys(["model", "start"])
    start = r.vector("start", (3,), what="[x, y, theta]")
    model = r.string("model")
    if model is None:
        return None, start
    builtin = sorted(p.stem for g in geometry_roots for p in (g / "robots").glob("*.yaml"))
    if NAME_PATTERN.match(model) and not model.endswith((".yaml", ".yml")):
        path = builtin_robot_path(model, geometry_roots)
        if path is None:
            r.add("model", f"unknown robot '{model}'",
                  f"a built-in robot [{', '.join(builtin)}] or a description file path relative to the scene")
            return None, start
    else:
        path = resolve_inside(scene_dir, model, allowed_roots)
        if path is None:
            r.add("model", f"robot path '{model}' leaves the allowed folders",
                  "a path inside the scene's folder, geometry/ or domains/")
            return None, start
        if not path.is_file():
            r.add("model", f"robot description '{model}' not found", "an existing robot description file")
            return None, start
    try:
        return load_robot_description(path, allowed_roots=allowed_roots), start
    except MissingRobotPackage as exc:  # a built-in robot from an optional extra
        r.problems.append(InputProblem(str(r.file), f"'{model}' {exc.problems[0].what}",
                                       field=r.field_name("model")))
        return None, start
    except InputError as exc:
        r.problems.extend(exc.problems)
        return None, start


def _read_goal(reader: FieldReader) -> Goal | None:
    goal = reader.vector("goal", (2, 3), what="[x, y, theta] or [x, y]")
    tol = reader.vector("goal_tolerance", (2,), required=False, positive=True,
                        what="[position m, heading rad], both > 0")
    if goal is None:
        return None
    tol = tol or DEFAULT_GOAL_TOLERANCE
    return Goal(goal[0], goal[1], goal[2] if len(goal) == 3 else None, tol[0], tol[1])


def _check_geometry(reader: FieldReader, scene: Scene) -> None:
    """Start/goal inside bounds and clear; objects inside bounds and not overlapping."""
    fixed_fps = [(f, Footprint.of_shape(f.shape, f.pose)) for f in scene.fixed]
    _check_start(reader, scene, fixed_fps)
    _check_goal(reader, scene, fixed_fps)
    _check_objects(reader, scene, fixed_fps)


def _in_bounds(scene: Scene, x: float, y: float) -> bool:
    lower, upper = scene.bounds
    return lower[0] <= x <= upper[0] and lower[1] <= y <= upper[1]


def _check_start(reader: FieldReader, scene: Scene, fixed_fps: list[tuple[FixedObject, Footprint]]) -> None:
    """The robot's footprint at the start inside the bounds and clear of every object."""
    lower, upper = scene.bounds
    start_fp = scene.robot_footprint(scene.start)
    if not _in_bounds(scene, scene.start.x, scene.start.y) or not start_fp.inside_rectangle(lower, upper):
        reader.add("robot.start", "the robot's footprint at the start leaves the bounds",
                   f"a pose whose footprint lies inside {list(map(list, scene.bounds))}")
        return
    for f, fp in fixed_fps:
        if overlaps(start_fp, fp, OVERLAP_TOLERANCE):
            reader.add("robot.start", f"the robot at the start collides with fixed '{f.name}'",
                       "a collision-free start")
    for obj in scene.movable:
        if overlaps(start_fp, obj.footprint(), OVERLAP_TOLERANCE):
            reader.add("robot.start", f"the robot at the start collides with movable '{obj.name}'",
                       "a collision-free start")


def _check_goal(reader: FieldReader, scene: Scene, fixed_fps: list[tuple[FixedObject, Footprint]]) -> None:
    """The goal inside the bounds, and the robot able to stand there at some allowed heading,
    inside the bounds and clear of fixed geometry."""
    lower, upper = scene.bounds
    g = scene.goal
    headings = g.headings()
    if not _in_bounds(scene, g.x, g.y):
        reader.add("goal", "the goal lies outside the bounds", f"a position inside {list(map(list, scene.bounds))}")
        return
    blockers: set[str] = set()
    for yaw in headings:
        fp = scene.robot_footprint(Pose2D(g.x, g.y, yaw))
        hit = [f.name for f, ffp in fixed_fps if overlaps(fp, ffp, OVERLAP_TOLERANCE)]
        if fp.inside_rectangle(lower, upper) and not hit:
            return
        blockers.update(hit)
    what = (f"the robot at the goal collides with fixed {', '.join(sorted(blockers))}"
            if blockers else "the robot's footprint at the goal leaves the bounds")
    reader.add("goal", what, "a goal the robot can stand on")


def _check_objects(reader: FieldReader, scene: Scene, fixed_fps: list[tuple[FixedObject, Footprint]]) -> None:
    """Every movable inside the bounds, clear of fixed geometry and of the other movables."""
    lower, upper = scene.bounds
    fps = [(obj, obj.footprint()) for obj in scene.movable]
    # footprints that overlap have overlapping bounds: the exact test only for those
    fixed_boxes = [fp.bounds() for _, fp in fixed_fps]
    boxes = [fp.bounds() for _, fp in fps]
    for i, (obj, fp) in enumerate(fps):
        field = f"movable[{i}] ({obj.name}).pose"
        if not fp.inside_rectangle(lower, upper, OVERLAP_TOLERANCE):
            reader.problems.append(_at(reader, obj.line, field, "the object's footprint leaves the bounds",
                                       "an object standing inside bounds"))
        for (f, ffp), box in zip(fixed_fps, fixed_boxes):
            if _boxes_meet(boxes[i], box) and overlaps(fp, ffp, OVERLAP_TOLERANCE):
                reader.problems.append(_at(reader, obj.line, field, f"overlaps fixed '{f.name}'",
                                           "objects standing clear of fixed geometry"))
        for (other, ofp), box in zip(fps[:i], boxes[:i]):
            if _boxes_meet(boxes[i], box) and overlaps(fp, ofp, OVERLAP_TOLERANCE):
                reader.problems.append(_at(reader, obj.line, field, f"overlaps movable '{other.name}'",
                                           "objects standing clear of each other"))


def _boxes_meet(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    """Whether two ``(xmin, ymin, xmax, ymax)`` boxes (m) intersect (footprints whose bounds
    do not cannot overlap)."""
    return min(a[2], b[2]) > max(a[0], b[0]) and min(a[3], b[3]) > max(a[1], b[1])


def _at(reader: FieldReader, line: int | None, field: str, what: str, expected: str) -> InputProblem:
    return InputProblem(str(reader.file), what, line, field, expected)


def _read_bounds(reader: FieldReader) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The ``bounds`` rectangle ``((xmin, ymin), (xmax, ymax))`` (m), or None if invalid."""
    raw_bounds = reader.data.get("bounds")
    if "bounds" not in reader.data:
        return None
    ok = (
        isinstance(raw_bounds, list) and len(raw_bounds) == 2
        and all(isinstance(c, list) and len(c) == 2 for c in raw_bounds)
        and all(is_finite_number(v) for c in raw_bounds for v in c)
    )
    if not ok:
        reader.add("bounds", f"invalid bounds {describe(raw_bounds)}", "[[xmin, ymin], [xmax, ymax]] of finite numbers")
    elif not (raw_bounds[0][0] < raw_bounds[1][0] and raw_bounds[0][1] < raw_bounds[1][1]):
        reader.add("bounds", "empty rectangle", "xmin < xmax and ymin < ymax")
    else:
        return ((float(raw_bounds[0][0]), float(raw_bounds[0][1])),
                (float(raw_bounds[1][0]), float(raw_bounds[1][1])))
    return None


def _read_objects(reader: FieldReader, movable_types: Collection[str], geometry_roots: Sequence[Path]
                  ) -> tuple[list[FixedObject], list[MovableObject]]:
    """The ``fixed`` and ``movable`` objects that read well; names unique across both."""
    fixed = []
    for i, item in enumerate(reader.sequence("fixed", required=False) or []):
        obj = _read_fixed(reader, i, item)
        if obj is not None:
            fixed.append(obj)
    movable = []
    cache: dict[str, ObjectType | None] = {}
    for i, item in enumerate(reader.sequence("movable", required=False) or []):
        obj = _read_movable(reader, i, item, movable_types, geometry_roots, cache)
        if obj is not None:
            movable.append(obj)

    seen: dict[str, str] = {}
    for kind, objs in (("fixed", fixed), ("movable", movable)):
        for i, obj in enumerate(objs):
            if obj.name in seen:
                reader.problems.append(_at(reader, obj.line, f"{kind}[{i}].name",
                                           f"duplicate name '{obj.name}' (also a {seen[obj.name]} object)",
                                           "names unique within the scene"))
            seen[obj.name] = kind
    return fixed, movable


def load_scene(
    path: Path,
    *,
    movable_types: Collection[str],
    geometry_roots: Sequence[Path],
    extra_roots: Sequence[Path] = (),
) -> Scene:
    """Read and validate a scene file.

    Args:
        path: the scene YAML file.
        movable_types: names of the domain's subtypes of ``movable``.
        geometry_roots: folders with ``robots/`` and ``objects/``, searched in order.
        extra_roots: further folders files may be read from (the domain's folder).

    Raises:
        InputError: listing every problem found.
    """
    path = Path(path)
    data = load_yaml(path)
    reader = FieldReader(path, data)
    reader.check_keys(["format", "name", "bounds", "robot", "goal"],
                      ["description", "goal_tolerance", "fixed", "movable"])
    fmt = reader.string("format")
    if fmt is not None and fmt != SCENE_FORMAT:
        reader.add("format", f"unknown format '{fmt}'", SCENE_FORMAT)
    name = reader.string("name", pattern=NAME_PATTERN)
    description = reader.string("description", required=False, default="")

    bounds = _read_bounds(reader)

    scene_dir = path.resolve().parent
    allowed = (scene_dir, *geometry_roots, *extra_roots)
    robot, start = _read_robot(reader, scene_dir, geometry_roots, allowed)
    goal = _read_goal(reader)

    fixed, movable = _read_objects(reader, movable_types, geometry_roots)

    if reader.problems or None in (name, bounds, robot, start, goal):
        reader.raise_if_problems()
        raise InputError.at(path, "incomplete scene")  # unreachable: a missing part is a problem
    scene = Scene(
        name=name,  # type: ignore[arg-type]
        description=description or "",
        bounds=bounds,  # type: ignore[arg-type]
        robot=robot,  # type: ignore[arg-type]
        start=Pose2D.of(start),  # type: ignore[arg-type]
        goal=goal,  # type: ignore[arg-type]
        fixed=tuple(fixed),
        movable=tuple(movable),
        source=path,
    )
    _check_geometry(reader, scene)
    reader.raise_if_problems()
    return scene

"""The ``walls`` family of generated scenes: a floor split into three rooms by two straight
walls, every door shut by a table standing against the wall, clutter of the built-in types;
solvable by construction, and checked so (`envmanip_tamp.world.generate_checks`).

The floor, 14 x 10 m to 30 x 20 m (sized from the number of objects, or given), is cut by
two parallel walls across its long side (x) into rooms 0, 1 and 2 from west to east, each
wall at a random distance from the thirds. Each wall has ``doors_per_wall`` doors 0.9-1.0 m
wide at random heights (at least ``door_spacing`` apart, ``end_margin`` from the corners).
The robot starts at a random point of room 0, heading east; its goal is a random point of
room 2.

**Every door is shut by a table** standing against the wall, 1-2 cm from it (so that the
scene loads: objects may not overlap the walls), covering the opening with at least
``table_overlap`` to spare at each end: no room can be left without displacing a table.
Tables are the default 1.2 x 0.6 m or 0.5 x 1.1 m (a ``size`` override). Where a table
stands was decided with the planner's samplers, on a 0.95 m door between two empty rooms
(``envmanip solve``, both strategies, and the standing location search the generator's
grasp check runs):

- on the side the robot comes from, long side along the wall: a 1.2 x 0.6 m table is
  grasped by its free long edge, the robot facing the wall, and carried (turned and
  pulled) off the doorway; a 0.5 x 1.1 m one, whose grasp edges are its short ends, is
  grasped by the robot standing beside it and pushed along the wall. Both solved;
- on the far side, the robot standing in the doorway: a 1.2 x 0.6 m table is pushed away
  into the next room (solved), but a 0.5 x 1.1 m one must turn its long side to the door
  to cover it, so that its grasp edges face along the wall, out of reach from the doorway:
  no stance (the planner finds none, and rightly so).

So tables stand on the near side, which is also the realistic case (a table pushed against
a door to keep it shut, met by the robot coming to the door), and a robot can move both
sizes. Every door table is checked to shut its door, to be grasped from the near side and
to be pushed clear of its doorway (`GeneratedScene.push_checks`).

Clutter stands at random poses, yaws and masses (`MASS_RANGES`), tables of either size,
clear of the *lanes* (straight walks from each room's hub, the start, a random point of
room 1 and the goal, to its doors), of the *aprons* in front of every door on both sides
(``door width + 2 apron_margin`` wide; ``apron_depth`` deep on the table's side, where the
robot stands to grasp it and where it goes, ``far_apron_depth`` beyond) and of the start
and the goal. It may stand
in the way of other walks but never seals a route: with the door tables removed, the
lanes join start and goal.

Every random choice comes from the caller's ``numpy.random.Generator``: the same parameters
and seed give the same document. Lengths are metres, angles radians, masses kilograms.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.generate_parts import (
    MASS_RANGES,
    Door,
    GeneratedScene,
    GenerationError,
    Models,
    ParameterError,
    apron,
    clear_of,
    clutter_choice,
    draw_mass,
    lane,
    outer_walls,
    plural,
    rounded,
    wall_entry,
    wall_pieces,
)
from envmanip_tamp.world.scene import SCENE_FORMAT
from envmanip_tamp.world.shapes import Box, Pose2D
from envmanip_tamp.world.yamlio import NAME_PATTERN

FAMILY = "walls"
ROOMS = 3
"""Rooms of the floor (two walls)."""


@dataclass(frozen=True, slots=True)
class WallsParams:
    """What to generate. Lengths in m; pairs ``(lo, hi)`` are ranges drawn from uniformly.

    Attributes:
        objects: movable objects in all, the door tables included (at least one per door).
        floor: the floor ``(W, H)`` with ``W >= H`` (the walls cross W), outer walls
            included; None: sized from ``objects`` (`floor_size`).
        name: the scene's name. robot: the robot model it names.
        wall_thickness, wall_height: of every wall.
        doors_per_wall: doors in each of the two walls.
        door_width: range of each door's width.
        table_sizes: the tables' footprints ``(sx, sy)`` (type frame: the default grasp is on
            the ``sy`` sides), drawn alike; one other than the type's is a ``size`` override.
        table_gap: range of a door table's gap to its wall.
        table_overlap: least length of wall a door table covers beyond each edge of its door.
        smallest_floor, largest_floor, sizing_objects: without ``floor``, the floor grows in
            area from ``smallest_floor`` for ``sizing_objects[0]`` objects (or fewer) to
            ``largest_floor`` for ``sizing_objects[1]`` (or more).
        wall_jitter: how far each wall may stand from the thirds of the floor, as a share of
            a room's width.
        min_room_width: least width of a room.
        door_spacing: least distance between the centres of the doors of a wall.
        end_margin: least distance from a door's centre to the floor's corner.
        hub_margin: least distance from a room's hub (start, goal, room 1's) to its walls.
        clutter_weights: clutter types and their relative frequencies.
        lane_width: of the lanes kept clear from each room's hub to its doors (and the radius
            kept clear at room 1's hub).
        apron_depth, far_apron_depth, apron_margin: the floor kept clear on both sides of each
            door, ``width + 2 apron_margin`` wide: ``apron_depth`` deep from the wall on the
            table's side (where the robot grasps it and puts it), ``far_apron_depth`` beyond.
        end_clearance: radius kept clear around the start and the goal.
        object_gap: least gap between clutter and anything else.
        attempts: scenes drawn before giving up when checks fail
            (`envmanip_tamp.world.generate_checks.generate_checked`).
        placement_tries: poses tried per clutter object.
    """

    objects: int
    floor: tuple[float, float] | None = None
    name: str = "walls"
    robot: str = "hrp2"
    wall_thickness: float = 0.1
    wall_height: float = 2.0
    doors_per_wall: int = 3
    door_width: tuple[float, float] = (0.9, 1.0)
    table_sizes: tuple[tuple[float, float], ...] = ((1.2, 0.6), (0.5, 1.1))
    table_gap: tuple[float, float] = (0.01, 0.02)
    table_overlap: float = 0.05
    smallest_floor: tuple[float, float] = (14.0, 10.0)
    largest_floor: tuple[float, float] = (30.0, 20.0)
    sizing_objects: tuple[int, int] = (36, 236)
    wall_jitter: float = 0.1
    min_room_width: float = 4.0
    door_spacing: float = 2.8
    end_margin: float = 1.3
    hub_margin: float = 1.5
    clutter_weights: tuple[tuple[str, float], ...] = (
        ("chair", 0.35), ("trash_box", 0.25), ("box", 0.25), ("table", 0.15))
    lane_width: float = 1.2
    apron_depth: float = 1.8
    far_apron_depth: float = 1.0
    apron_margin: float = 1.1
    end_clearance: float = 0.9
    object_gap: float = 0.05
    attempts: int = 5
    placement_tries: int = 400

    def __post_init__(self) -> None:
        problems = _count_problems(self) + _length_problems(self)
        if self.floor is not None:
            problems += _floor_problems(self)
        if not isinstance(self.name, str) or not NAME_PATTERN.fullmatch(self.name):
            problems.append(f"name must match [A-Za-z][A-Za-z0-9_-]*, not {self.name!r}")
        if any(w < 0 for _, w in self.clutter_weights) or sum(w for _, w in self.clutter_weights) <= 0:
            problems.append("clutter_weights must be non-negative with a positive sum")
        if problems:
            raise ParameterError("; ".join(problems))


def _count_problems(params: WallsParams) -> list[str]:
    """What is wrong with the parameters that count (doors, objects, attempts, tries)."""
    doors = (ROOMS - 1) * params.doors_per_wall if isinstance(params.doors_per_wall, int) else 0
    problems = [f"{n} must be a whole number >= {least}, not {getattr(params, n)!r}"
                for n, least in (("doors_per_wall", 1), ("objects", max(1, doors)), ("attempts", 1),
                                 ("placement_tries", 1))
                if not isinstance(getattr(params, n), int) or getattr(params, n) < least]
    if problems and problems[0].startswith("objects") and doors:
        problems[0] += f" (one table for each of the {doors} doors)"
    return problems


def _length_problems(params: WallsParams) -> list[str]:
    """What is wrong with the lengths (positive; a door range; tables long enough)."""
    problems = [f"{n} must be > 0, not {getattr(params, n)!r}" for n in (
        "wall_thickness", "wall_height", "min_room_width", "door_spacing", "end_margin", "hub_margin",
        "lane_width", "apron_depth", "far_apron_depth", "end_clearance") if not getattr(params, n) > 0]
    lo, hi = params.door_width
    if not 0 < lo <= hi:
        problems.append(f"door_width must be a range 0 < lo <= hi, not {params.door_width!r}")
    shortest = min((max(s) for s in params.table_sizes), default=0.0)
    if shortest + 1e-9 < hi + 2.0 * params.table_overlap:
        problems.append(f"every table must be at least {hi + 2 * params.table_overlap:g} m long to shut a "
                        f"{hi:g} m door, not {shortest:g} m")
    return problems


def _floor_problems(params: WallsParams) -> list[str]:
    floor = params.floor
    if (not isinstance(floor, (tuple, list)) or len(floor) != 2
            or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in floor)):
        return [f"floor must be two lengths W H > 0, not {floor!r}"]
    width, height = floor
    out = []
    if width < height:
        out.append(f"floor {width:g} x {height:g} m: give the long side first (the walls cross it)")
    least_width = ROOMS * params.min_room_width + (ROOMS + 1) * params.wall_thickness
    if width < least_width:
        out.append(f"floor {width:g} x {height:g} m: too short for {ROOMS} rooms of {params.min_room_width:g} m "
                   f"(at least {least_width:g} m long)")
    least_height = (2.0 * (params.end_margin + params.wall_thickness)
                    + (params.doors_per_wall - 1) * params.door_spacing)
    if height < least_height:
        out.append(f"floor {width:g} x {height:g} m: too narrow for {params.doors_per_wall} doors "
                   f"{params.door_spacing:g} m apart (at least {least_height:g} m wide)")
    return out


def floor_size(params: WallsParams) -> tuple[float, float]:
    """The floor ``(W, H)`` (m, 0.1 m steps): ``params.floor``, or grown in area linearly with
    the number of objects from ``smallest_floor`` to ``largest_floor``, its aspect ratio
    moving between theirs."""
    if params.floor is not None:
        return (float(params.floor[0]), float(params.floor[1]))
    (w0, h0), (w1, h1) = params.smallest_floor, params.largest_floor
    n0, n1 = params.sizing_objects
    t = min(1.0, max(0.0, (params.objects - n0) / max(1, n1 - n0)))
    area = w0 * h0 + t * (w1 * h1 - w0 * h0)
    aspect = w0 / h0 + t * (w1 / h1 - w0 / h0)
    height = round(math.sqrt(area / aspect), 1)
    return (round(area / height, 1), height)


# --- the layout ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class WallsLayout:
    """The floor ``size`` (m) inside walls ``wall`` (m) thick, the dividing walls' centres
    ``walls_x`` (m), each room's hub (the start, a point of room 1, the goal), the tables'
    footprints drawn from and the table type's own (m)."""

    size: tuple[float, float]
    wall: float
    walls_x: tuple[float, ...]
    hubs: tuple[tuple[float, float], ...] = ()
    table_sizes: tuple[tuple[float, float], ...] = ()
    default_table: tuple[float, float] = (0.0, 0.0)

    @property
    def rooms(self) -> int:
        return len(self.walls_x) + 1

    def interior(self, room: int) -> tuple[tuple[float, float], tuple[float, float]]:
        """The south-west and north-east corners (m) of a room's interior."""
        t, (sx, sy) = self.wall, self.size
        x0 = t if room == 0 else self.walls_x[room - 1] + t / 2.0
        x1 = sx - t if room == self.rooms - 1 else self.walls_x[room] - t / 2.0
        return (rounded(x0), t), (rounded(x1), rounded(sy - t))

    def room_at(self, x: float) -> int:
        """The room whose x range holds ``x``."""
        return sum(x > w for w in self.walls_x)


def place_walls(size: tuple[float, float], params: WallsParams, rng: np.random.Generator) -> tuple[float, ...]:
    """The dividing walls' centres (cm): the thirds of the floor, each moved by up to
    ``wall_jitter`` of a room's width (less where rooms would get narrower than
    ``min_room_width``)."""
    t = params.wall_thickness
    base = (size[0] - (ROOMS + 1) * t) / ROOMS
    if base < params.min_room_width:
        raise ParameterError(f"a {size[0]:g} m floor is too short for {ROOMS} rooms of {params.min_room_width:g} m")
    jitter = min(params.wall_jitter, (1.0 - params.min_room_width / base) / 2.0)
    return tuple(round(t + k * (base + t) - t / 2.0 + rng.uniform(-jitter, jitter) * base, 2)
                 for k in range(1, ROOMS))


def place_hubs(layout_rooms: Sequence[tuple[tuple[float, float], tuple[float, float]]], params: WallsParams,
               rng: np.random.Generator) -> tuple[tuple[float, float], ...]:
    """A random point (mm) of each room, ``hub_margin`` from its walls."""
    m = params.hub_margin
    return tuple((round(float(rng.uniform(x0 + m, x1 - m)), 3), round(float(rng.uniform(y0 + m, y1 - m)), 3))
                 for (x0, y0), (x1, y1) in layout_rooms)


def place_doors(layout: WallsLayout, params: WallsParams, rng: np.random.Generator) -> tuple[Door, ...]:
    """``doors_per_wall`` doors in each wall, west wall first, south to north: widths (cm)
    from ``door_width``, centres (mm) at random heights ``door_spacing`` apart at least and
    ``end_margin`` from the corners."""
    n, t, height = params.doors_per_wall, layout.wall, layout.size[1]
    low = t + params.end_margin
    slack = height - 2.0 * low - (n - 1) * params.door_spacing
    doors = []
    for wall, x in enumerate(layout.walls_x):
        widths = [round(float(rng.uniform(*params.door_width)), 2) for _ in range(n)]
        offsets = sorted(float(v) for v in rng.uniform(0.0, slack, n))
        for k, (w, u) in enumerate(zip(widths, offsets)):
            y = round(low + u + k * params.door_spacing, 3)
            doors.append(Door(len(doors) + 1, (wall, wall + 1), (x, y), 0.0, w))
    return tuple(doors)


def wall_entries(layout: WallsLayout, doors: Sequence[Door], height: float) -> list[dict]:
    """The fixed walls: four outer walls inside the bounds, then the dividing walls cut by the
    doorways (``wall_{w}_{k}``: wall w from the west, piece k from the south)."""
    t, (_, sy) = layout.wall, layout.size
    walls = outer_walls(layout.size, t, height)
    for wall, x in enumerate(layout.walls_x, start=1):
        gaps = [(d.centre[1] - d.width / 2, d.centre[1] + d.width / 2) for d in doors if d.rooms[1] == wall]
        for k, (lo, hi) in enumerate(wall_pieces(t, sy - t, gaps), start=1):
            walls.append(wall_entry(f"wall_{wall}_{k}", False, lo, hi, x, t, height))
    return walls


# --- the objects --------------------------------------------------------------------------


def _table_size(params: WallsParams, models: Models, rng: np.random.Generator) -> tuple[float, float, float]:
    sx, sy = params.table_sizes[int(rng.integers(len(params.table_sizes)))]
    return (sx, sy, models.types["table"].shape.size[2])


def _table_entry(name: str, size: tuple[float, float, float], pose: Sequence[float], mass: float,
                 models: Models) -> dict:
    entry: dict = {"name": name, "type": "table"}
    if tuple(size) != tuple(models.types["table"].shape.size):
        entry["size"] = list(size)
    entry.update(pose=list(pose), mass=mass)
    return entry


def door_tables(doors: Sequence[Door], params: WallsParams, models: Models,
                rng: np.random.Generator) -> list[tuple[dict, Door]]:
    """A table, with its door, shutting each door (named ``table_door_{k}``): on the west
    side of the wall (where the robot comes from), its long side along the wall, a gap from
    ``table_gap`` (mm) between them, moved along the wall by a random offset (mm) that leaves
    ``table_overlap`` of wall covered beyond each edge of the door."""
    out = []
    for door in doors:
        size = _table_size(params, models, rng)
        length, depth = max(size[:2]), min(size[:2])
        yaw = math.pi / 2.0 if size[0] >= size[1] else 0.0  # the long side along y, the wall
        gap = round(float(rng.uniform(*params.table_gap)), 3)
        slack = max(0.0, (length - door.width) / 2.0 - params.table_overlap)
        offset = round(float(rng.uniform(-slack, slack)), 3)
        x = door.centre[0] - params.wall_thickness / 2.0 - gap - depth / 2.0
        pose = [rounded(x), rounded(door.centre[1] + offset), rounded(yaw)]
        out.append((_table_entry(f"table_{door.name}", size, pose, draw_mass("table", rng), models), door))
    return out


def keep_clear(layout: WallsLayout, doors: Sequence[Door], params: WallsParams) -> dict[int, list[Footprint]]:
    """Per room, the floor clutter must keep off: a disk at its hub, an apron on each side of
    each door and a lane from the hub to each door."""
    out: dict[int, list[Footprint]] = {}
    for room, hub in enumerate(layout.hubs):
        radius = params.end_clearance if room in (0, layout.rooms - 1) else params.lane_width
        out[room] = [Footprint.disk(*hub, radius)]
    for door in doors:
        for room in door.rooms:
            depth = params.apron_depth if room == door.rooms[0] else params.far_apron_depth
            out[room].append(apron(door, room, layout.wall, depth, door.width + 2.0 * params.apron_margin))
            out[room].append(lane(layout.hubs[room], door.centre, params.lane_width))
    return out


def place_clutter(count: int, layout: WallsLayout, keep: Mapping[int, Sequence[Footprint]],
                  params: WallsParams, models: Models, rng: np.random.Generator) -> list[dict]:
    """``count`` clutter entries named ``{type}_{k}``: type by ``params.clutter_weights`` (a
    table's size from ``table_sizes``), then a random position (mm) of the floor and yaw until
    the footprint lies inside its room's interior and at least ``object_gap`` (m) from the
    room's keep-clear floor and the clutter placed before it.

    Raises:
        GenerationError: ``placement_tries`` poses in a row failed (the floor is too full).
    """
    names, weights = clutter_choice(params.clutter_weights)
    placed: dict[int, list[Footprint]] = {room: [] for room in range(layout.rooms)}
    counters = dict.fromkeys(names, 0)
    gap, t, (sx, sy) = params.object_gap, layout.wall, layout.size
    out = []
    for k in range(count):
        type_name = names[int(rng.choice(len(names), p=weights))]
        size = _table_size(params, models, rng) if type_name == "table" else None
        shape = Box(size) if size is not None else models.types[type_name].shape
        for _ in range(params.placement_tries):
            pose = Pose2D(round(float(rng.uniform(t, sx - t)), 3), round(float(rng.uniform(t, sy - t)), 3),
                          rounded(rng.uniform(-math.pi, math.pi)))
            room = layout.room_at(pose.x)
            fp = Footprint.of_shape(shape, pose)
            if clear_of(fp, layout.interior(room), gap, (*keep[room], *placed[room])):
                break
        else:
            raise GenerationError(f"could not place clutter object {k + 1} of {count} ({type_name}) on the "
                                  f"{sx:g} x {sy:g} m floor after {params.placement_tries} tries: the floor is "
                                  "too full (ask for a larger --floor or fewer objects)")
        placed[room].append(fp)
        counters[type_name] += 1
        name, mass = f"{type_name}_{counters[type_name]}", draw_mass(type_name, rng)
        pose_list = [pose.x, pose.y, pose.yaw]
        out.append(_table_entry(name, size, pose_list, mass, models) if size is not None
                   else {"name": name, "type": type_name, "pose": pose_list, "mass": mass})
    return out


# --- the scene ----------------------------------------------------------------------------


def draw_walls(params: WallsParams, models: Models, rng: np.random.Generator) -> GeneratedScene:
    """One random scene, unchecked: floor, walls, doors, door tables, clutter."""
    size = floor_size(params)
    walls_x = place_walls(size, params, rng)
    rooms = WallsLayout(size, params.wall_thickness, walls_x)
    layout = WallsLayout(size, params.wall_thickness, walls_x,
                         place_hubs([rooms.interior(r) for r in range(rooms.rooms)], params, rng),
                         params.table_sizes, tuple(models.types["table"].shape.size[:2]))
    doors = place_doors(layout, params, rng)
    placed = door_tables(doors, params, models, rng)
    blockers = {entry["name"]: door for entry, door in placed}
    movable = [entry for entry, _ in placed]
    movable += place_clutter(params.objects - len(movable), layout, keep_clear(layout, doors, params),
                             params, models, rng)
    (start, *_, goal) = layout.hubs
    widths = sorted({d.width for d in doors})
    description = (f"generated: {size[0]:g} x {size[1]:g} m floor split by {plural(len(walls_x), 'wall')} into "
                   f"{layout.rooms} rooms, {plural(len(doors), 'door')} of {widths[0]:g}-{widths[-1]:g} m, each "
                   f"shut by a table, {plural(params.objects, 'movable object')}")
    document = {
        "format": SCENE_FORMAT,
        "name": params.name,
        "description": description,
        "bounds": [[0.0, 0.0], [size[0], size[1]]],
        "robot": {"model": params.robot, "start": [start[0], start[1], 0.0]},
        "goal": [goal[0], goal[1], 0.0],
        "fixed": wall_entries(layout, doors, params.wall_height),
        "movable": movable,
    }
    return GeneratedScene(FAMILY, document, layout, doors, MappingProxyType(blockers),
                          MappingProxyType({n: d.rooms[0] for n, d in blockers.items()}), True, push_checks=True)


def _size_words(size: Sequence[float]) -> str:
    return f"{size[0]:g} x {size[1]:g} m"


def describe_walls(generated: GeneratedScene) -> list[str]:
    """The file header's lines on the floor, the objects and the doors."""
    g, layout = generated, generated.layout
    movable = g.document["movable"]
    entries = {m["name"]: m for m in movable}
    (w, h), t = layout.size, layout.wall
    widths = [layout.interior(r)[1][0] - layout.interior(r)[0][0] for r in range(layout.rooms)]
    walls = ", ".join(f"{x:g}" for x in layout.walls_x)
    counts = ", ".join(f"{n} {kind}" for kind, n in g.counts().items())
    masses = ", ".join(f"{kind} {lo:g}-{hi:g} kg" for kind, (lo, hi) in MASS_RANGES.items())
    (sx, sy), (gx, gy) = layout.hubs[0], layout.hubs[-1]
    by_door = {d.index: n for n, d in g.blockers.items()}
    lines = [
        (f"Floor {w:g} x {h:g} m inside {t:g} m walls, split by {plural(len(layout.walls_x), 'wall')} across "
         f"its long side (at x = {walls} m)"),
        f"into rooms 0-{layout.rooms - 1} from west to east, {' / '.join(f'{v:g}' for v in widths)} m wide.",
        f"Start in room 0 at ({sx:g}, {sy:g}), goal in room {layout.rooms - 1} at ({gx:g}, {gy:g}).",
        (f"{plural(len(movable), 'movable object')} ({counts}): {plural(len(by_door), 'door table')}, "
         f"{len(movable) - len(by_door)} clutter;"),
        f"masses drawn from {masses}; tables {' or '.join(_size_words(s) for s in layout.table_sizes)}.",
        (f"{plural(len(g.doors), 'door')}, each shut by a table standing against the wall on the side the robot "
         "comes from,"),
        "its long side along the wall (rooms joined, where, width, the table and its size):",
    ]
    for d in g.doors:
        name = by_door[d.index]
        lines.append(f"  {d.name}: rooms {d.rooms[0]}-{d.rooms[1]} at ({d.centre[0]:g}, {d.centre[1]:g}), "
                     f"{d.width:g} m, shut by {name} "
                     f"({_size_words(entries[name].get('size', layout.default_table))}, from room {g.approach[name]})")
    return lines


def report_walls(generated: GeneratedScene) -> str:
    """What was written, in a few words: ``"14 x 10 m floor, 3 rooms, 30 movable objects (...), ..."``."""
    g, (w, h) = generated, generated.layout.size
    counts = ", ".join(f"{n} {t}" for t, n in g.counts().items())
    return (f"{w:g} x {h:g} m floor, {g.layout.rooms} rooms, "
            f"{plural(len(g.document['movable']), 'movable object')} ({counts}), "
            f"{plural(len(g.doors), 'door')} each shut by a table")

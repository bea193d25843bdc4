"""The ``rooms`` family of generated scenes: a building of rooms joined by doors, doors
blocked by movable objects standing in them, clutter of the built-in types; solvable by
construction, and checked so (`envmanip_tamp.world.generate_checks`).

The building is a ``rows`` x ``cols`` grid of square rooms (interior ``side`` m) inside walls
``wall_thickness`` m thick. Doors, ``door_width`` m openings in the dividing walls, join the
rooms along a random spanning tree of the room grid, plus a random share of the other
neighbouring pairs (loops: alternative routes). The robot starts at the centre of the first
room (south-west) and its goal is the centre of the last one (north-east).

Some doors are *blocked*: a chair, trash box or box stands in the doorway (as in
``scenes/doorway_chair.yaml``), leaving less than the robot's smaller footprint extent on each
side. Each door is blocked with ``block_probability``, then further doors of a remaining open
route until no route joins the first room to the last: the robot must displace blockers.
Clutter stands at random poses with random masses, clear of the *lanes* (straight walks from
each room's centre to its doors), of the *aprons* in front of every door (where the robot
stands to grasp a blocker and puts it aside) and of the start and the goal. Clutter therefore
never seals a route by itself: with the door blockers removed, the lanes join start and goal.

`draw_rooms` draws one such scene as a document and says what it promises: as it stands the
scene is blocked exactly when the door graph says so (``expected_blocked``).

Every random choice comes from the caller's ``numpy.random.Generator``: the same parameters
and seed give the same document. Lengths are metres, angles radians, masses kilograms.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Collection, Mapping, Sequence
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
from envmanip_tamp.world.object_types import ObjectType
from envmanip_tamp.world.scene import SCENE_FORMAT
from envmanip_tamp.world.shapes import Box, Pose2D, wrap_angle
from envmanip_tamp.world.yamlio import NAME_PATTERN

FAMILY = "rooms"
BLOCK_MARGIN = 0.04
"""A blocker must leave gaps this much (m) narrower than the robot's smaller footprint
extent, more than the complete check's clearance (about 0.032 m), so that it proves them shut."""


@dataclass(frozen=True, slots=True)
class RoomsParams:
    """What to generate. Lengths in m, areas in m^2, probabilities in [0, 1].

    Attributes:
        objects: movable objects in all, door blockers included.
        rooms: rooms in all (>= 2), laid out as the squarest grid; None: one room per
            ``objects_per_room`` objects, at least 2.
        name: the scene's name. robot: the robot model it names.
        door_width, wall_thickness, wall_height: of every doorway and wall.
        floor_per_object, reserved_floor, min_room_side: a room's interior area is
            ``floor_per_object`` per object it holds on average plus ``reserved_floor`` (lanes,
            aprons); its side is a multiple of 0.1 m and at least ``min_room_side``.
        extra_door_probability: chance of a door between neighbours the spanning tree leaves apart.
        block_probability: chance that a door gets a blocker (more are blocked until no route is open).
        clutter_weights: clutter types and their relative frequencies.
        blocker_types: types that may stand in a doorway (those that do not shut it are skipped).
        lane_width: of the lanes kept clear from each room's centre to its doors (and the radius
            kept clear at the centre).
        apron_depth, apron_margin: the floor kept clear on both sides of each door,
            ``apron_depth`` deep from the wall and ``door_width + 2 apron_margin`` wide.
        end_clearance: radius kept clear around the start and the goal.
        corner_margin: least distance from a door's edge to its room's corners.
        object_gap: least gap between clutter and anything else.
        attempts: scenes drawn before giving up when checks fail
            (`envmanip_tamp.world.generate_checks.generate_checked`).
        placement_tries: poses tried per clutter object.
    """

    objects: int
    rooms: int | None = None
    name: str = "clutter"
    robot: str = "hrp2"
    door_width: float = 0.9
    wall_thickness: float = 0.1
    wall_height: float = 2.0
    objects_per_room: float = 12.0
    floor_per_object: float = 2.0
    reserved_floor: float = 12.0
    min_room_side: float = 4.0
    extra_door_probability: float = 0.25
    block_probability: float = 0.3
    clutter_weights: tuple[tuple[str, float], ...] = (
        ("chair", 0.35), ("trash_box", 0.25), ("box", 0.25), ("table", 0.15))
    blocker_types: tuple[str, ...] = ("chair", "trash_box", "box")
    lane_width: float = 1.2
    apron_depth: float = 1.5
    apron_margin: float = 0.9
    end_clearance: float = 0.9
    corner_margin: float = 0.9
    object_gap: float = 0.05
    attempts: int = 5
    placement_tries: int = 400

    def __post_init__(self) -> None:
        problems = [f"{n} must be a whole number >= {least}, not {getattr(self, n)!r}"
                    for n, least in (("objects", 1), ("rooms", 2), ("attempts", 1), ("placement_tries", 1))
                    if not (n == "rooms" and self.rooms is None)
                    and (not isinstance(getattr(self, n), int) or getattr(self, n) < least)]
        problems += [f"{n} must be > 0, not {getattr(self, n)!r}" for n in (
            "door_width", "wall_thickness", "wall_height", "objects_per_room", "floor_per_object",
            "min_room_side", "lane_width", "apron_depth", "end_clearance") if not getattr(self, n) > 0]
        problems += [f"{n} must lie in [0, 1], not {getattr(self, n)!r}"
                     for n in ("extra_door_probability", "block_probability") if not 0 <= getattr(self, n) <= 1]
        if self.min_room_side < self.door_width + 2 * self.corner_margin:
            problems.append(f"min_room_side must be >= {self.door_width + 2 * self.corner_margin:g} m "
                            f"for {self.door_width:g} m doors")
        if not isinstance(self.name, str) or not NAME_PATTERN.fullmatch(self.name):
            problems.append(f"name must match [A-Za-z][A-Za-z0-9_-]*, not {self.name!r}")
        if any(w < 0 for _, w in self.clutter_weights) or sum(w for _, w in self.clutter_weights) <= 0:
            problems.append("clutter_weights must be non-negative with a positive sum")
        if problems:
            raise ParameterError("; ".join(problems))

    def room_count(self) -> int:
        return self.rooms if self.rooms is not None else max(2, math.ceil(self.objects / self.objects_per_room))


# --- the building -------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Building:
    """A ``rows`` x ``cols`` grid of square rooms of interior ``side`` (m) inside walls
    ``wall`` (m) thick. Room ``r * cols + c`` is in row ``r`` (south to north), column ``c``
    (west to east); the floor spans ``(0, 0)``-``size``."""

    rows: int
    cols: int
    side: float
    wall: float

    @property
    def rooms(self) -> int:
        return self.rows * self.cols

    @property
    def size(self) -> tuple[float, float]:
        return (rounded(self.cols * self.side + (self.cols + 1) * self.wall),
                rounded(self.rows * self.side + (self.rows + 1) * self.wall))

    def origin(self, room: int) -> tuple[float, float]:
        """The south-west corner (m) of a room's interior."""
        r, c = divmod(room, self.cols)
        return (rounded(self.wall + c * (self.side + self.wall)), rounded(self.wall + r * (self.side + self.wall)))

    def interior(self, room: int) -> tuple[tuple[float, float], tuple[float, float]]:
        x0, y0 = self.origin(room)
        return (x0, y0), (rounded(x0 + self.side), rounded(y0 + self.side))

    def centre(self, room: int) -> tuple[float, float]:
        x0, y0 = self.origin(room)
        return (rounded(x0 + self.side / 2.0), rounded(y0 + self.side / 2.0))

    def neighbours(self) -> list[tuple[int, int]]:
        """Pairs ``(a, b)``, ``a < b``, of rooms sharing a wall: east-west pairs, then north-south."""
        pairs = [(r * self.cols + c, r * self.cols + c + 1) for r in range(self.rows) for c in range(self.cols - 1)]
        pairs += [(r * self.cols + c, (r + 1) * self.cols + c) for r in range(self.rows - 1) for c in range(self.cols)]
        return pairs


def grid_shape(rooms: int) -> tuple[int, int]:
    """The squarest ``(rows, cols)`` with ``rows * cols == rooms`` and ``rows <= cols``."""
    rows = max(d for d in range(1, math.isqrt(rooms) + 1) if rooms % d == 0)
    return rows, rooms // rows


def room_side(params: RoomsParams, rooms: int) -> float:
    """Interior side (m, a multiple of 0.1) of rooms holding ``params.objects`` among ``rooms``."""
    per_room = math.ceil(params.objects / rooms)
    area = per_room * params.floor_per_object + params.reserved_floor
    return max(params.min_room_side, math.ceil(math.sqrt(area) * 10.0 - 1e-9) / 10.0)


def door_pairs(building: Building, extra_probability: float, rng: np.random.Generator) -> list[tuple[int, int]]:
    """The neighbouring room pairs that get a door: a random spanning tree of the room grid
    (Kruskal's algorithm over a random order), then each other pair with ``extra_probability``."""
    pairs = building.neighbours()
    parent = list(range(building.rooms))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    tree = set()
    for k in rng.permutation(len(pairs)).tolist():
        a, b = (find(p) for p in pairs[k])
        if a != b:
            parent[max(a, b)] = min(a, b)
            tree.add(k)
    extra = [k for k in range(len(pairs)) if k not in tree and rng.random() < extra_probability]
    return [pairs[k] for k in sorted(tree | set(extra))]


def route(rooms: int, pairs: Sequence[tuple[int, int]], open_doors: Collection[int], start: int,
          goal: int) -> list[int] | None:
    """The doors (indices into ``pairs``) of a shortest route from room ``start`` to room
    ``goal`` through ``open_doors``, or None if there is none."""
    links: dict[int, list[tuple[int, int]]] = {r: [] for r in range(rooms)}
    for i in sorted(open_doors):
        a, b = pairs[i]
        links[a].append((b, i))
        links[b].append((a, i))
    came: dict[int, tuple[int, int] | None] = {start: None}
    queue = deque([start])
    while queue:
        here = queue.popleft()
        if here == goal:
            doors = []
            while came[here] is not None:
                here, door = came[here]
                doors.append(door)
            return doors[::-1]
        for there, door in links[here]:
            if there not in came:
                came[there] = (here, door)
                queue.append(there)
    return None


def depths(rooms: int, pairs: Sequence[tuple[int, int]], start: int) -> list[int]:
    """Doors passed, at least, from room ``start`` to each room, every door open (``rooms``
    for a room out of reach)."""
    found = [route(rooms, pairs, range(len(pairs)), start, room) for room in range(rooms)]
    return [len(doors) if doors is not None else rooms for doors in found]


def choose_blocked(rooms: int, pairs: Sequence[tuple[int, int]], probability: float, limit: int,
                   rng: np.random.Generator) -> frozenset[int]:
    """Doors (indices into ``pairs``) to block: each with ``probability``, then a random door
    of a remaining open route from the first room to the last until none is left; at most
    ``limit`` (blocks not needed to cut every route are dropped first).

    Raises:
        GenerationError: cutting every route takes more than ``limit`` blockers.
    """
    start, goal, every = 0, rooms - 1, set(range(len(pairs)))
    blocked = {i for i in range(len(pairs)) if rng.random() < probability}
    while (open_route := route(rooms, pairs, every - blocked, start, goal)) is not None:
        blocked.add(open_route[int(rng.integers(len(open_route)))])
    for i in rng.permutation(sorted(blocked)).tolist():
        if len(blocked) <= limit:
            break
        if route(rooms, pairs, every - (blocked - {i}), start, goal) is None:
            blocked.discard(i)
    if len(blocked) > limit:
        raise GenerationError(f"cutting every route of this door graph takes {len(blocked)} door blockers, "
                              f"but only {limit} objects were asked for (ask for more objects)")
    return frozenset(blocked)


def place_doors(building: Building, pairs: Sequence[tuple[int, int]], params: RoomsParams,
                rng: np.random.Generator) -> tuple[Door, ...]:
    """A door for each pair, centred at a random point of the shared wall at least
    ``corner_margin`` from the room's corners (mm precision)."""
    half = params.door_width / 2.0 + params.corner_margin
    doors = []
    for k, (a, b) in enumerate(pairs, start=1):
        (x0, y0), _ = building.interior(b)
        offset = rng.uniform(half, building.side - half)
        if b == a + 1:  # west-east neighbours: the wall runs north-south
            centre, normal = (rounded(x0 - building.wall / 2.0), rounded(y0 + offset, 3)), 0.0
        else:
            centre, normal = (rounded(x0 + offset, 3), rounded(y0 - building.wall / 2.0)), math.pi / 2.0
        doors.append(Door(k, (a, b), centre, normal, params.door_width))
    return tuple(doors)


def wall_entries(building: Building, doors: Sequence[Door], height: float) -> list[dict]:
    """The fixed walls: four outer walls inside the bounds, then the dividing walls cut by
    the doorways (``wall_v{col}_{row}_{k}`` between columns, ``wall_h{row}_{k}`` between rows)."""
    t, (sx, _) = building.wall, building.size
    walls = outer_walls(building.size, t, height)
    for r in range(building.rows):
        for c in range(1, building.cols):
            room = r * building.cols + c
            (x0, y0), (_, y1) = building.interior(room)
            gaps = [(d.centre[1] - d.width / 2, d.centre[1] + d.width / 2) for d in doors if d.rooms == (room - 1, room)]
            for k, (lo, hi) in enumerate(wall_pieces(y0, y1, gaps), start=1):
                walls.append(wall_entry(f"wall_v{c}_{r}_{k}", False, lo, hi, x0 - t / 2.0, t, height))
    for r in range(1, building.rows):
        (_, y0), _ = building.interior(r * building.cols)
        gaps = [(d.centre[0] - d.width / 2, d.centre[0] + d.width / 2) for d in doors
                if d.normal != 0.0 and d.rooms[1] // building.cols == r]
        for k, (lo, hi) in enumerate(wall_pieces(t, sx - t, gaps), start=1):
            walls.append(wall_entry(f"wall_h{r}_{k}", True, lo, hi, y0 - t / 2.0, t, height))
    return walls


# --- the objects --------------------------------------------------------------------------


def blocking_yaw(otype: ObjectType, into: float) -> tuple[float, float]:
    """How a blocker of ``otype`` stands in a doorway the robot walks through heading
    ``into`` (rad): its yaw (rad) and the width (m) it takes across the doorway.

    A pushed type (a chair) faces ``into``, its grasp (the backrest, on its -x side) towards
    the approaching robot; a lifted box turns its longer side across the doorway; a cylinder
    is round."""
    shape = otype.shape
    if not isinstance(shape, Box):
        return rounded(wrap_angle(into)), 2.0 * shape.radius
    if otype.manipulation == "push":
        return rounded(wrap_angle(into)), shape.size[1]
    if shape.size[0] >= shape.size[1]:
        return rounded(wrap_angle(into + math.pi / 2.0)), shape.size[0]
    return rounded(wrap_angle(into)), shape.size[1]


def blocker_types(params: RoomsParams, models: Models) -> list[str]:
    """The blocker types that shut a doorway (each side's gap narrower than the robot's
    smaller footprint extent by `BLOCK_MARGIN`) and fit in it.

    Raises:
        ParameterError: none does.
    """
    gap_limit = min(models.robot_footprint) - BLOCK_MARGIN
    out = []
    for name in params.blocker_types:
        _, across = blocking_yaw(models.types[name], 0.0)
        gap = (params.door_width - across) / 2.0
        if params.object_gap / 2.0 <= gap < gap_limit:
            out.append(name)
    if not out:
        raise ParameterError(f"no blocker type among [{', '.join(params.blocker_types)}] shuts a "
                             f"{params.door_width:g} m doorway for a {min(models.robot_footprint):g} m robot")
    return out


def keep_clear(building: Building, doors: Sequence[Door], params: RoomsParams) -> dict[int, list[Footprint]]:
    """Per room, the floor clutter must keep off: a disk at the centre (the start and the
    goal in the first and last rooms), a lane from the centre to each door, and an apron on
    each side of each door."""
    last = building.rooms - 1
    out: dict[int, list[Footprint]] = {}
    for room in range(building.rooms):
        radius = params.end_clearance if room in (0, last) else params.lane_width
        out[room] = [Footprint.disk(*building.centre(room), radius)]
    for door in doors:
        for room in door.rooms:
            out[room].append(apron(door, room, building.wall, params.apron_depth,
                                   params.door_width + 2.0 * params.apron_margin))
            out[room].append(lane(building.centre(room), door.centre, params.lane_width))
    return out


def blocker_entries(doors: Sequence[Door], blocked: Collection[int], approach: Mapping[int, int],
                    eligible: Sequence[str], models: Models, rng: np.random.Generator) -> list[tuple[dict, Door]]:
    """A movable entry, with its door, per blocked door (by ``Door.index``): a random type of
    ``eligible`` named ``{type}_door_{k}``, centred in the doorway and turned by `blocking_yaw`
    for a robot coming from the door's ``approach`` room."""
    out = []
    for door in (d for d in doors if d.index in blocked):
        type_name = eligible[int(rng.integers(len(eligible)))]
        yaw, _ = blocking_yaw(models.types[type_name], door.into(door.other(approach[door.index])))
        entry = {"name": f"{type_name}_{door.name}", "type": type_name,
                 "pose": [door.centre[0], door.centre[1], yaw], "mass": draw_mass(type_name, rng)}
        out.append((entry, door))
    return out


def place_clutter(count: int, building: Building, keep: Mapping[int, Sequence[Footprint]],
                  params: RoomsParams, models: Models, rng: np.random.Generator) -> list[dict]:
    """``count`` clutter entries named ``{type}_{k}``: type by ``params.clutter_weights``,
    then a random room, position (mm) and yaw until the footprint lies inside the room's
    interior and at least ``object_gap`` (m) from the room's keep-clear floor and the
    clutter placed before it.

    Raises:
        GenerationError: ``placement_tries`` poses in a row failed (the rooms are too full).
    """
    names, weights = clutter_choice(params.clutter_weights)
    placed: dict[int, list[Footprint]] = {room: [] for room in range(building.rooms)}
    counters = dict.fromkeys(names, 0)
    gap = params.object_gap
    out = []
    for k in range(count):
        type_name = names[int(rng.choice(len(names), p=weights))]
        shape = models.types[type_name].shape
        for _ in range(params.placement_tries):
            room = int(rng.integers(building.rooms))
            (x0, y0), (x1, y1) = interior = building.interior(room)
            pose = Pose2D(rounded(rng.uniform(x0, x1), 3), rounded(rng.uniform(y0, y1), 3), rounded(rng.uniform(-math.pi, math.pi)))
            fp = Footprint.of_shape(shape, pose)
            if clear_of(fp, interior, gap, (*keep[room], *placed[room])):
                break
        else:
            raise GenerationError(f"could not place clutter object {k + 1} of {count} ({type_name}) in "
                                  f"{building.rooms} rooms of {building.side:g} m after "
                                  f"{params.placement_tries} tries: the rooms are too full (ask for more rooms)")
        placed[room].append(fp)
        counters[type_name] += 1
        out.append({"name": f"{type_name}_{counters[type_name]}", "type": type_name,
                    "pose": [pose.x, pose.y, pose.yaw], "mass": draw_mass(type_name, rng)})
    return out


# --- the scene ----------------------------------------------------------------------------


def draw_rooms(params: RoomsParams, models: Models, rng: np.random.Generator) -> GeneratedScene:
    """One random scene, unchecked: rooms, doors, blocked doors, walls, blockers, clutter."""
    rooms = params.room_count()
    rows, cols = grid_shape(rooms)
    building = Building(rows, cols, room_side(params, rooms), params.wall_thickness)
    eligible = blocker_types(params, models)
    pairs = door_pairs(building, params.extra_door_probability, rng)
    blocked_pairs = choose_blocked(rooms, pairs, params.block_probability, params.objects, rng)
    doors = place_doors(building, pairs, params, rng)
    depth = depths(rooms, pairs, 0)
    approach = {d.index: (d.rooms[0] if depth[d.rooms[0]] <= depth[d.rooms[1]] else d.rooms[1]) for d in doors}
    blocked = {doors[i].index for i in blocked_pairs}
    placed = blocker_entries(doors, blocked, approach, eligible, models, rng)
    blockers = {entry["name"]: door for entry, door in placed}
    movable = [entry for entry, _ in placed]
    movable += place_clutter(params.objects - len(movable), building, keep_clear(building, doors, params),
                             params, models, rng)
    start, goal = building.centre(0), building.centre(rooms - 1)
    sx, sy = building.size
    description = (f"generated: {rows} x {cols} rooms of {building.side:g} x {building.side:g} m, "
                   f"{plural(len(doors), 'door')} of {params.door_width:g} m ({len(blocked)} blocked), "
                   f"{plural(params.objects, 'movable object')}")
    document = {
        "format": SCENE_FORMAT,
        "name": params.name,
        "description": description,
        "bounds": [[0.0, 0.0], [sx, sy]],
        "robot": {"model": params.robot, "start": [start[0], start[1], 0.0]},
        "goal": [goal[0], goal[1], 0.0],
        "fixed": wall_entries(building, doors, params.wall_height),
        "movable": movable,
    }
    expected = route(rooms, pairs, set(range(len(pairs))) - set(blocked_pairs), 0, rooms - 1) is None
    return GeneratedScene(FAMILY, document, building, doors, MappingProxyType(blockers),
                          MappingProxyType({n: approach[d.index] for n, d in blockers.items()}), expected)


def describe_rooms(generated: GeneratedScene) -> list[str]:
    """The file header's lines on the building, the objects and the doors."""
    g = generated
    b, doors, movable = g.layout, g.doors, g.document["movable"]
    sx, sy = g.document["bounds"][1]
    counts = ", ".join(f"{n} {t}" for t, n in g.counts().items())
    masses = ", ".join(f"{t} {lo:g}-{hi:g} kg" for t, (lo, hi) in MASS_RANGES.items())
    blocked = {d.index: n for n, d in g.blockers.items()}
    lines = [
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
    return lines


def report_rooms(generated: GeneratedScene) -> str:
    """What was written, in a few words: ``"1 x 2 rooms of 4.7 m, 10 movable objects (...), ..."``."""
    g, b = generated, generated.layout
    counts = ", ".join(f"{n} {t}" for t, n in g.counts().items())
    return (f"{b.rows} x {b.cols} rooms of {b.side:g} m, {plural(len(g.document['movable']), 'movable object')} "
            f"({counts}), {len(g.blockers)} of {plural(len(g.doors), 'door')} blocked")

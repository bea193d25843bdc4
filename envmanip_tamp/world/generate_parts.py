"""What the scene generator's families share: the models read from the geometry files, the
doors, the drawn scene and its counts, masses, walls cut by doorways, the floor kept clear
(lanes and aprons), and the YAML text a scene file is written as.

The families (`envmanip_tamp.world.generate_rooms`, `envmanip_tamp.world.generate_walls`)
draw a scene as a *document* (a dict in the scene file format, `docs/contract.md` section 2) with
what they promise of it (`GeneratedScene`); `envmanip_tamp.world.generate_checks` checks the
promises; `envmanip_tamp.world.generate` is the registry of the families. Lengths are
metres, angles radians, masses kilograms.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import yaml

from envmanip_tamp.errors import EnvmanipError, InputError
from envmanip_tamp.resources import geometry_roots
from envmanip_tamp.world.footprint import Footprint, separation
from envmanip_tamp.world.object_types import ObjectType, find_object_type_file, load_object_type
from envmanip_tamp.world.robot import builtin_robot_path, load_robot_description
from envmanip_tamp.world.shapes import Pose2D, wrap_angle

MASS_RANGES: Mapping[str, tuple[float, float]] = MappingProxyType({
    "chair": (3.0, 8.0), "trash_box": (1.0, 3.0), "box": (2.0, 8.0), "table": (10.0, 25.0)})
"""Masses (kg) clutter and blockers are drawn from, uniformly, per built-in type (the type
files give one default mass each: 5, 2, 4 and 15 kg)."""
PLAIN_TEXT = re.compile(r"[A-Za-z][A-Za-z0-9_./-]*")
"""Text written unquoted in the YAML file (names, the format, the robot model)."""


class GenerationError(EnvmanipError):
    """No scene passed the checks, or the parameters cannot be built."""


class ParameterError(GenerationError):
    """The generator's parameters are invalid (the command line exits 2)."""


def plural(count: int, noun: str) -> str:
    """``"1 door"``, ``"2 doors"``."""
    return f"{count} {noun}{'' if count == 1 else 's'}"


def rounded(value: float, digits: int = 4) -> float:
    """A coordinate rounded for the file (``-0.0`` written as ``0.0``)."""
    out = round(float(value), digits)
    return 0.0 if out == 0 else out


def draw_mass(type_name: str, rng: np.random.Generator) -> float:
    """A mass (kg, 0.1 kg steps) drawn uniformly from the type's `MASS_RANGES`."""
    lo, hi = MASS_RANGES[type_name]
    return round(float(rng.uniform(lo, hi)), 1)


# --- models -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Models:
    """What the generator reads from the geometry files: the domain file scenes are
    checked against, the object types by name, the robot's walking footprint (length along
    its heading, width; m)."""

    domain: Path
    types: Mapping[str, ObjectType]
    robot_footprint: tuple[float, float]


def load_models(domain: Path, type_names: Collection[str], robot: str = "hrp2") -> Models:
    """The object types ``type_names`` and the robot ``robot`` from the geometry folders of
    ``domain`` (`envmanip_tamp.resources.geometry_roots`).

    Raises:
        InputError: a type or the robot has no (valid) file.
    """
    domain = Path(domain)
    roots = geometry_roots(domain)
    types = {}
    for name in sorted(set(type_names)):
        path = find_object_type_file(name, roots)
        if path is None:
            raise InputError.at(domain, f"object type '{name}' has no geometry file",
                                expected=f"{name}.yaml in {', '.join(str(r / 'objects') for r in roots)}")
        types[name] = load_object_type(path)
    path = builtin_robot_path(robot, roots)
    if path is None:
        raise InputError.at(domain, f"unknown robot '{robot}'", expected="a built-in robot")
    description = load_robot_description(path, allowed_roots=roots)
    return Models(domain, MappingProxyType(types), tuple(description.footprint))


# --- doors and the drawn scene ------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Door:
    """A doorway ``width`` (m) wide between rooms ``rooms = (a, b)``: its centre on the wall's
    centre line (m) and ``normal``, the heading (rad) from ``a`` into ``b`` (0: east, pi/2: north)."""

    index: int
    rooms: tuple[int, int]
    centre: tuple[float, float]
    normal: float
    width: float

    @property
    def name(self) -> str:
        return f"door_{self.index}"

    def into(self, room: int) -> float:
        """The heading (rad) of walking through the door into ``room``."""
        return self.normal if room == self.rooms[1] else wrap_angle(self.normal + math.pi)

    def other(self, room: int) -> int:
        """The room on the other side of the door from ``room``."""
        return self.rooms[1] if room == self.rooms[0] else self.rooms[0]


@dataclass(frozen=True, slots=True)
class GeneratedScene:
    """A generated scene document (`docs/contract.md` section 2) and what the generator knows of it.

    Attributes:
        family: the name of the family that drew it (`envmanip_tamp.world.generate.FAMILIES`).
        document: the scene as plain dicts, lists, strings and floats.
        layout: the family's description of the floor (its rooms and walls).
        doors: every door.
        blockers: door blocker name -> its door.
        approach: door blocker name -> the room the robot comes from (nearer the start).
        expected_blocked: whether the door graph leaves no open route (start and goal are
            then disconnected with every object in place).
        push_checks: whether the checks also push each blocker clear of its door (a blocker
            standing beside the doorway rather than in it has to go a long way).
    """

    family: str
    document: dict
    layout: Any
    doors: tuple[Door, ...]
    blockers: Mapping[str, Door]
    approach: Mapping[str, int]
    expected_blocked: bool
    push_checks: bool = False

    def counts(self) -> dict[str, int]:
        """Movable objects per type, by type name."""
        out: dict[str, int] = {}
        for entry in self.document["movable"]:
            out[entry["type"]] = out.get(entry["type"], 0) + 1
        return dict(sorted(out.items()))


# --- walls and the floor kept clear -------------------------------------------------------


def wall_pieces(lo: float, hi: float, openings: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """The stretches of ``[lo, hi]`` outside the sorted ``openings``."""
    out, at = [], lo
    for a, b in sorted(openings):
        if a - at > 1e-9:
            out.append((at, a))
        at = max(at, b)
    if hi - at > 1e-9:
        out.append((at, hi))
    return out


def wall_entry(name: str, along_x: bool, lo: float, hi: float, at: float, thickness: float,
               height: float) -> dict:
    """A fixed box wall from ``lo`` to ``hi`` along x (``along_x``) or y, centred at ``at``
    across."""
    length, middle = rounded(hi - lo), rounded((lo + hi) / 2.0)
    size = [length, thickness, height] if along_x else [thickness, length, height]
    pose = [middle, rounded(at), 0.0] if along_x else [rounded(at), middle, 0.0]
    return {"name": name, "shape": "box", "size": size, "pose": pose}


def outer_walls(size: tuple[float, float], thickness: float, height: float) -> list[dict]:
    """The four outer walls of a ``size`` floor, inside its bounds."""
    t, (sx, sy) = thickness, size
    return [
        wall_entry("wall_south", True, 0.0, sx, t / 2.0, t, height),
        wall_entry("wall_north", True, 0.0, sx, sy - t / 2.0, t, height),
        wall_entry("wall_west", False, t, sy - t, t / 2.0, t, height),
        wall_entry("wall_east", False, t, sy - t, sx - t / 2.0, t, height),
    ]


def apron(door: Door, room: int, wall: float, depth: float, width: float) -> Footprint:
    """The floor ``depth`` deep from the wall (``wall`` thick) and ``width`` wide in front of
    ``door`` on the side of ``room``."""
    cx, cy = door.centre
    heading = door.into(room)
    ux, uy = math.cos(heading), math.sin(heading)
    reach = wall / 2.0 + depth / 2.0
    return Footprint.rectangle(Pose2D(cx + reach * ux, cy + reach * uy, heading), depth, width)


def lane(hub: tuple[float, float], to: tuple[float, float], width: float) -> Footprint:
    """The floor ``width`` wide from ``hub`` to ``to``, reaching ``width / 2`` past both."""
    (hx, hy), (cx, cy) = hub, to
    length = math.hypot(cx - hx, cy - hy)
    pose = Pose2D((cx + hx) / 2.0, (cy + hy) / 2.0, math.atan2(cy - hy, cx - hx))
    return Footprint.rectangle(pose, length + width, width)


# --- the file -----------------------------------------------------------------------------


def clutter_choice(weights: Sequence[tuple[str, float]]) -> tuple[list[str], np.ndarray]:
    """The clutter type names and their probabilities (the weights normalised)."""
    names = [n for n, _ in weights]
    p = np.array([w for _, w in weights], dtype=float)
    return names, p / p.sum()


def clear_of(fp: Footprint, interior: tuple[tuple[float, float], tuple[float, float]], gap: float,
             others: Sequence[Footprint]) -> bool:
    """Whether a clutter footprint lies inside a room's ``interior`` and at least ``gap`` (m)
    from its walls and from each of ``others`` (the keep-clear floor, the clutter placed)."""
    (x0, y0), (x1, y1) = interior
    if not fp.inside_rectangle((x0 + gap, y0 + gap), (x1 - gap, y1 - gap), 0.0):
        return False
    return all(separation(fp, other) >= gap for other in others)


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

"""Movable object types, read from ``geometry/objects/<type>.yaml``.

A type file describes what the planner needs to know of a kind of object (paper
section IV, Fig. 3): its footprint envelope (`shape`, `size` or `radius`/`height`),
its 3-D collision parts, its default `mass`, its grasps (hand targets in the
object's frame), how it is manipulated (`lift` or `push`), how far it may be
displaced (`range`) and the factor that turns mass into workload. The format is
documented in ``geometry/objects/README.md``.
"""

from __future__ import annotations

import math
import re
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from envmanip_tamp.world.shapes import Box, Cylinder, Primitive, Shape
from envmanip_tamp.world.yamlio import NAME_PATTERN, FieldReader, load_yaml

OBJECT_FORMAT = "envmanip-object/1"
MANIPULATION_MODES: MappingProxyType[str, float] = MappingProxyType({"lift": 1.0, "push": 0.6})
"""Manipulation modes and their default workload factors (workload = mass x factor)."""

HANDS = ("right", "left")
COLOUR_PATTERN = re.compile(r"^#[0-9a-fA-F]{6}$")
FALLBACK_COLOURS = ("#9467bd", "#17becf", "#e377c2", "#bcbd22", "#ff7f0e", "#7f7f7f")
"""Colours of types whose file gives none, chosen by a stable hash of the type name."""


def fallback_colour(type_name: str) -> str:
    """A stable colour (``#rrggbb``) for a type whose file names none."""
    return FALLBACK_COLOURS[zlib.crc32(type_name.encode()) % len(FALLBACK_COLOURS)]


@dataclass(frozen=True, slots=True)
class HandTarget:
    """Where one hand goes on an object, in the object's frame.

    Attributes:
        hand: ``right`` or ``left``.
        position: the grasp point (m) in the object frame (z up from the floor).
        approach: unit vector (object frame) along which the palm closes on the object.
    """

    hand: str
    position: tuple[float, float, float]
    approach: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class GraspSpec:
    """A named grasp: one target per hand that takes part (one or two hands)."""

    name: str
    hands: tuple[HandTarget, ...]

    def rotated(self, angle: float, suffix: str) -> GraspSpec:
        """The same grasp turned by ``angle`` (rad) about the object's vertical axis."""
        c, s = math.cos(angle), math.sin(angle)

        def turn(v: tuple[float, float, float]) -> tuple[float, float, float]:
            return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])

        return GraspSpec(
            f"{self.name}{suffix}",
            tuple(HandTarget(h.hand, turn(h.position), turn(h.approach)) for h in self.hands),
        )


@dataclass(frozen=True, slots=True)
class ObjectType:
    """A kind of movable object (chair, trash_box, ...), as read from its geometry file.

    Attributes:
        name: the type name, as in the domain's ``(:types ...)``.
        shape: the footprint envelope: a `Box` (full extent) or a `Cylinder`.
        parts: 3-D collision primitives in the object frame (origin at the footprint
            centre on the floor); the envelope itself if the file gives none.
        mass: default mass (kg).
        manipulation: ``lift`` or ``push``.
        range: default farthest displacement from where the object stands (m).
        workload_factor: workload per kg of mass (dimensionless multiplier).
        grasps: the grasps, with rotational copies already expanded.
        colour: ``#rrggbb`` used by every view (top-down map and 3-D).
        source: the file it was read from.
    """

    name: str
    shape: Shape
    parts: tuple[Primitive, ...]
    mass: float
    manipulation: str
    range: float
    workload_factor: float
    grasps: tuple[GraspSpec, ...]
    description: str = ""
    colour: str = FALLBACK_COLOURS[0]
    source: Path | None = None

    @property
    def height(self) -> float:
        return self.shape.height

    def scaled(self, shape: Shape) -> ObjectType:
        """This type with another envelope; parts and grasps scale with it.

        Used when a scene overrides ``size`` (boxes) or ``radius`` (cylinders).
        """
        if isinstance(shape, Box) and isinstance(self.shape, Box):
            factors = np.array(shape.size) / np.array(self.shape.size)
        elif isinstance(shape, Cylinder) and isinstance(self.shape, Cylinder):
            r = shape.radius / self.shape.radius
            factors = np.array([r, r, shape.height / self.shape.height])
        else:
            raise ValueError("an override must keep the type's shape kind")  # noqa: TRY004 (an input error)
        fx, fy, fz = (float(f) for f in factors)

        def scale_point(p: tuple[float, float, float]) -> tuple[float, float, float]:
            return (p[0] * fx, p[1] * fy, p[2] * fz)

        def scale_shape(s: Shape) -> Shape:
            if isinstance(s, Box):
                return Box((s.size[0] * fx, s.size[1] * fy, s.size[2] * fz))
            return Cylinder(s.radius * math.sqrt(fx * fy), s.height * fz)

        parts = tuple(replace(p, shape=scale_shape(p.shape), position=scale_point(p.position)) for p in self.parts)
        grasps = tuple(
            GraspSpec(g.name, tuple(replace(h, position=scale_point(h.position)) for h in g.hands))
            for g in self.grasps
        )
        return replace(self, shape=shape, parts=parts, grasps=grasps)


def _read_shape(reader: FieldReader, *, prefix_keys: bool = True) -> Shape | None:
    kind = reader.string("shape", choices=("box", "cylinder"))
    if kind == "box":
        size = reader.vector("size", (3,), positive=True, what="[sx, sy, sz], full extent in m")
        return Box(size) if size else None  # type: ignore[arg-type]
    if kind == "cylinder":
        radius = reader.number("radius", positive=True)
        height = reader.number("height", positive=True)
        return Cylinder(radius, height) if radius and height else None
    return None


def _read_parts(reader: FieldReader, envelope: Shape) -> tuple[Primitive, ...]:
    items = reader.sequence("parts", required=False)
    if not items:
        return (Primitive(envelope, (0.0, 0.0, envelope.height / 2.0)),)
    parts = []
    for i, item in enumerate(items):
        part = reader.child("parts", item, i)
        part.check_keys(["shape", "position"], ["size", "radius", "height", "yaw", "name"])
        shape = _read_shape(part)
        position = part.vector("position", (3,), what="[x, y, z] of the part's centre in m")
        yaw = part.number("yaw", default=0.0)
        if shape is not None and position is not None and yaw is not None:
            parts.append(Primitive(shape, position, yaw))  # type: ignore[arg-type]
    return tuple(parts)


def _read_grasps(reader: FieldReader) -> tuple[GraspSpec, ...]:
    items = reader.sequence("grasps")
    if items is None:
        return ()
    if not items:
        reader.add("grasps", "no grasp given", "at least one grasp")
    grasps: list[GraspSpec] = []
    for i, item in enumerate(items):
        grasps.extend(_read_grasp(reader.child("grasps", item, i)))
    names = [g.name for g in grasps]
    if len(set(names)) != len(names):
        reader.add("grasps", "duplicate grasp names", "unique names")
    return tuple(grasps)


def _read_grasp(g: FieldReader) -> list[GraspSpec]:
    """One grasp entry, and its copies turned about the object's vertical axis (``symmetry``)."""
    g.check_keys(["name", "hands"], ["symmetry"])
    name = g.string("name", pattern=NAME_PATTERN)
    symmetry = g.number("symmetry", default=1.0, minimum=1.0)
    hands_data = g.mapping("hands")
    targets: list[HandTarget] = []
    for hand, spec in (hands_data or {}).items():
        target = _read_hand_target(g, hand, spec)
        if target is not None:
            targets.append(target)
    if hands_data is not None and not hands_data:
        g.add("hands", "no hand given", "a mapping right/left -> target")
    if name is None or not targets or symmetry is None:
        return []
    if symmetry != int(symmetry):
        g.add("symmetry", f"not an integer: {symmetry:g}", "an integer >= 1")
        return []
    base = GraspSpec(name, tuple(targets))
    n = int(symmetry)
    return [base if k == 0 else base.rotated(2 * math.pi * k / n, f"@{k}") for k in range(n)]


def _read_hand_target(g: FieldReader, hand: str, spec: object) -> HandTarget | None:
    """One hand of a grasp: its grasp point and unit approach direction (None if invalid)."""
    if hand not in HANDS:
        g.add("hands", f"unknown hand '{hand}'", "right or left")
        return None
    h = g.child(f"hands.{hand}", spec)
    h.check_keys(["position", "approach"])
    position = h.vector("position", (3,), what="[x, y, z] in the object frame, m")
    approach = h.vector("approach", (3,), what="a direction [ax, ay, az]")
    if position is None or approach is None:
        return None
    norm = math.sqrt(sum(a * a for a in approach))
    if norm < 1e-9:
        h.add("approach", "zero vector", "a non-zero direction")
        return None
    return HandTarget(hand, position, tuple(a / norm for a in approach))  # type: ignore[arg-type]


def load_object_type(path: Path) -> ObjectType:
    """Read and validate one object type file.

    Raises:
        InputError: listing every problem of the file.
    """
    data = load_yaml(path)
    reader = FieldReader(path, data)
    reader.check_keys(
        ["format", "type", "shape", "mass", "manipulation", "range", "grasps"],
        ["description", "size", "radius", "height", "parts", "workload_factor", "colour"],
    )
    fmt = reader.string("format")
    if fmt is not None and fmt != OBJECT_FORMAT:
        reader.add("format", f"unknown format '{fmt}'", OBJECT_FORMAT)
    name = reader.string("type", pattern=NAME_PATTERN)
    if name is not None and name.lower() != path.stem.lower():
        reader.add("type", f"type '{name}' does not match the file name '{path.name}'", f"type: {path.stem}")
    shape = _read_shape(reader)
    mass = reader.number("mass", positive=True)
    mode = reader.string("manipulation", choices=tuple(MANIPULATION_MODES))
    reach = reader.number("range", minimum=0.0)
    factor = reader.number(
        "workload_factor", default=MANIPULATION_MODES.get(mode or "", 1.0), minimum=0.0
    )
    description = reader.string("description", required=False, default="")
    colour = reader.string("colour", required=False, pattern=COLOUR_PATTERN)
    parts = _read_parts(reader, shape) if shape is not None else ()
    grasps = _read_grasps(reader)
    reader.raise_if_problems()
    return ObjectType(
        name=name.lower(),  # type: ignore[union-attr]
        shape=shape,  # type: ignore[arg-type]
        parts=parts,
        mass=mass,  # type: ignore[arg-type]
        manipulation=mode,  # type: ignore[arg-type]
        range=reach,  # type: ignore[arg-type]
        workload_factor=factor,  # type: ignore[arg-type]
        grasps=grasps,
        description=description or "",
        colour=(colour or fallback_colour(name or path.stem)).lower(),
        source=path,
    )


def find_object_type_file(type_name: str, geometry_roots: Sequence[Path]) -> Path | None:
    """The first ``<root>/objects/<type>.yaml`` that exists, in root order."""
    for root in geometry_roots:
        candidate = root / "objects" / f"{type_name}.yaml"
        if candidate.is_file():
            return candidate
    return None


def available_object_types(geometry_roots: Sequence[Path]) -> list[str]:
    """Names of the type files found under the roots (sorted, without duplicates)."""
    names = {p.stem for root in geometry_roots for p in (root / "objects").glob("*.yaml")}
    return sorted(names)

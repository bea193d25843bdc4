"""Robot description files (``envmanip-robot/1``): the model and its validating loader.

A robot description is a small YAML file next to a URDF. It names the URDF, the root link
(the free-flyer body), the feet (link, sole centre, sole size), the hands (link, grasp centre,
gripper joint), the walking footprint, a nominal standing posture and the height of the root
above the floor in that posture::

    format: envmanip-robot/1
    name: hrp2
    urdf: hrp2.urdf                      # relative to this file, or package://NAME/PATH
    root_link: WAIST
    base_height: 0.648702                # m, root origin above the floor, nominal posture
    footprint: [0.36, 0.62]              # m, along the heading x across it
    feet:
      right: {link: RLEG_LINK5, sole: [0.015, -0.02, -0.105], size: [0.24, 0.14]}
      left: {link: LLEG_LINK5, sole: [0.015, 0.02, -0.105], size: [0.24, 0.14]}
    hands:
      right: {link: RARM_LINK5, tool: [0.01, 0.0, -0.085], gripper_joint: RHAND_JOINT0,
              approach: [1.0, 0.0, 0.0]}       # optional: tool axis the palm closes along
      left: {link: LARM_LINK5, tool: [0.01, 0.0, -0.085], gripper_joint: LHAND_JOINT0}
    nominal_posture: {RLEG_JOINT2: -0.4538, ...}   # rad (m for prismatic joints)
    walking: {sole: [0.22, 0.14], ...}   # optional, see envmanip_tamp.world.walking_params

A ``package://NAME/PATH`` URDF is a file of an installed robot-data package (talos:
``example-robot-data``); the robot is planned with its planning copy (collision meshes as
boxes, see `envmanip_tamp.world.robot_packages`), and a package that is not installed is a
:class:`~envmanip_tamp.world.robot_packages.MissingRobotPackage` error.

Units are SI: metres, radians, kilograms, seconds. ``sole`` and ``tool`` are offsets in the
named link's frame; a foot's sole frame is the link frame moved there, so a flat foot has its
sole frame's z axis vertical. Joints left out of ``nominal_posture`` stand at 0.

Every problem is reported as an :class:`~envmanip_tamp.errors.InputError` naming the file,
the line where the YAML has one, the field and what was expected.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from envmanip_tamp.errors import InputError
from envmanip_tamp.world.robot_packages import SCHEME, planning_urdf, split_reference
from envmanip_tamp.world.urdf_summary import JointInfo, read_urdf
from envmanip_tamp.world.walking_params import WalkingParameters, parse_walking

FORMAT = "envmanip-robot/1"
"""The ``format`` value of robot description files this module reads."""

SIDES = ("right", "left")
"""The sides of the body, as keys of ``feet`` and ``hands``."""

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")
_LIMIT_TOLERANCE = 1e-9  # rad or m: slack when checking the nominal posture against limits


@dataclass(frozen=True, slots=True)
class FootSpec:
    """A foot: its ``link``, the sole centre ``sole`` (m, link frame) and sole ``size``.

    size: (length along the link's x, width along its y), m.
    """

    link: str
    sole: tuple[float, float, float]
    size: tuple[float, float]


@dataclass(frozen=True, slots=True)
class HandSpec:
    """A hand: its ``link``, the grasp centre ``tool`` (m, link frame), its gripper joint.

    gripper_joint is ``None`` for a hand without one. approach: the unit axis of the tool
    frame (= the link frame's axes) along which the palm closes on a grasped object; a
    grasp's ``approach`` direction is matched to it. Optional in the file, default +x.
    """

    link: str
    tool: tuple[float, float, float]
    gripper_joint: str | None
    approach: tuple[float, float, float] = (1.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class RobotDescription:
    """A validated robot description (see the module docstring for the file format).

    urdf_path: absolute, resolved path of the URDF. source: the description file itself.
    feet, hands: read-only mappings ``side -> spec`` for ``right`` and ``left``.
    footprint: walking footprint (length along the heading, width across), m.
    nominal_posture: read-only ``joint -> position`` (rad or m) for every actuated joint, in
    URDF order. base_height: root link origin above the floor in that posture, soles on the
    floor, m. joints: the URDF's actuated joints in file order. links: all URDF link names.
    walking: the ``walking:`` section, or ``None`` for a robot without a walking pattern.
    """

    name: str
    urdf_path: Path
    root_link: str
    feet: Mapping[str, FootSpec]
    hands: Mapping[str, HandSpec]
    footprint: tuple[float, float]
    nominal_posture: Mapping[str, float]
    base_height: float
    joints: tuple[JointInfo, ...]
    links: tuple[str, ...]
    source: Path
    description: str = ""
    walking: WalkingParameters | None = None

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints, in URDF file order."""
        return tuple(joint.name for joint in self.joints)

    def joint(self, name: str) -> JointInfo:
        """The actuated joint called ``name``; ``KeyError`` if there is none."""
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(f"robot {self.name!r} has no actuated joint {name!r}")


def builtin_robot_path(name: str, geometry_roots: Sequence[Path]) -> Path | None:
    """The description file ``<root>/robots/<name>.yaml`` of the first root that has one.

    Returns ``None`` when no root has it, or when ``name`` is not a plain name
    (``[A-Za-z][A-Za-z0-9_-]*``), so that it can never reach outside ``robots/``.
    """
    if not _NAME.fullmatch(name):
        return None
    for root in geometry_roots:
        candidate = Path(root) / "robots" / f"{name}.yaml"
        if candidate.is_file():
            return candidate
    return None


def builtin_robot_names(geometry_roots: Sequence[Path]) -> tuple[str, ...]:
    """Sorted names of the robots described under ``<root>/robots/`` of any of the roots."""
    names = {
        path.stem
        for root in geometry_roots
        for path in (Path(root) / "robots").glob("*.yaml")
        if _NAME.fullmatch(path.stem)
    }
    return tuple(sorted(names))


def load_robot_description(path: Path, *, allowed_roots: Sequence[Path]) -> RobotDescription:
    """Read and validate the robot description file at ``path``.

    The URDF it names (relative to the file, or absolute) must exist and resolve inside one
    of ``allowed_roots``. Raises :class:`InputError` on any problem with either file.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError.at(path, f"cannot read the robot description: {exc}") from exc
    data, lines = _parse_yaml(path, text)
    check = _Checker(path, lines)

    top = check.mapping(
        data,
        "",
        required=("format", "name", "urdf", "root_link", "feet", "hands", "footprint",
                  "nominal_posture", "base_height"),
        optional=("description", "walking"),
    )
    fmt = top["format"]
    if fmt != FORMAT:
        raise check.error("format", f"unknown format {fmt!r}", expected=repr(FORMAT))
    name = check.string(top["name"], "name")
    if not _NAME.fullmatch(name):
        raise check.error("name", f"bad robot name {name!r}", expected="[A-Za-z][A-Za-z0-9_-]*")
    description = check.string(top.get("description", ""), "description", empty_ok=True)
    urdf_path = _resolve_urdf(check, path, check.string(top["urdf"], "urdf"), allowed_roots)
    urdf = read_urdf(urdf_path)
    joints_by_name = {joint.name: joint for joint in urdf.joints}

    root_link = check.string(top["root_link"], "root_link")
    if root_link != urdf.root_link:
        raise check.error(
            "root_link",
            f"{root_link!r} is not the root link of {urdf_path.name}",
            expected=repr(urdf.root_link),
        )

    def link_name(value: Any, field: str) -> str:
        link = check.string(value, field)
        if link not in urdf.links:
            raise check.error(field, f"link {link!r} is not in {urdf_path.name}",
                              expected="a link of the URDF")
        return link

    feet_data = check.mapping(top["feet"], "feet", required=SIDES)
    feet: dict[str, FootSpec] = {}
    for side in SIDES:
        where = f"feet.{side}"
        foot = check.mapping(feet_data[side], where, required=("link", "sole", "size"))
        feet[side] = FootSpec(
            link=link_name(foot["link"], f"{where}.link"),
            sole=check.vector(foot["sole"], f"{where}.sole", 3),
            size=check.vector(foot["size"], f"{where}.size", 2, positive=True),
        )

    hands_data = check.mapping(top["hands"], "hands", required=SIDES)
    hands: dict[str, HandSpec] = {}
    for side in SIDES:
        where = f"hands.{side}"
        hand = check.mapping(hands_data[side], where, required=("link", "tool"),
                             optional=("gripper_joint", "approach"))
        gripper = hand.get("gripper_joint")
        if gripper is not None:
            gripper = check.string(gripper, f"{where}.gripper_joint")
            if gripper not in joints_by_name:
                raise check.error(f"{where}.gripper_joint",
                                  f"{gripper!r} is not an actuated joint of {urdf_path.name}",
                                  expected="a revolute or prismatic joint of the URDF")
        approach = (1.0, 0.0, 0.0)
        if "approach" in hand:
            axis = check.vector(hand["approach"], f"{where}.approach", 3)
            norm = math.sqrt(sum(a * a for a in axis))
            if norm < 1e-9:
                raise check.error(f"{where}.approach", "zero vector",
                                  expected="a non-zero direction [ax, ay, az]")
            approach = (axis[0] / norm, axis[1] / norm, axis[2] / norm)
        hands[side] = HandSpec(
            link=link_name(hand["link"], f"{where}.link"),
            tool=check.vector(hand["tool"], f"{where}.tool", 3),
            gripper_joint=gripper,
            approach=approach,
        )

    footprint = check.vector(top["footprint"], "footprint", 2, positive=True)
    base_height = check.number(top["base_height"], "base_height", positive=True)
    nominal = _nominal_posture(check, top["nominal_posture"], urdf.joints, urdf_path.name)
    walking = (parse_walking(check, top["walking"], [foot.size for foot in feet.values()])
               if "walking" in top else None)

    return RobotDescription(
        name=name,
        urdf_path=urdf_path,
        root_link=root_link,
        feet=MappingProxyType(feet),
        hands=MappingProxyType(hands),
        footprint=(footprint[0], footprint[1]),
        nominal_posture=nominal,
        base_height=base_height,
        joints=urdf.joints,
        links=urdf.links,
        source=path,
        description=description,
        walking=walking,
    )


# --- YAML with line numbers ------------------------------------------------------------------

def _parse_yaml(path: Path, text: str) -> tuple[Any, dict[tuple[str, ...], int]]:
    """The YAML document and a map from key paths to 1-based line numbers of their values."""
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        data = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        what = getattr(exc, "problem", None) or str(exc)
        raise InputError.at(path, f"invalid YAML: {what}",
                            line=None if mark is None else mark.line + 1) from exc
    finally:
        loader.dispose()
    lines: dict[tuple[str, ...], int] = {}
    if node is not None:
        _index_lines(path, node, (), lines)
    return data, lines


def _index_lines(path: Path, node: yaml.Node, prefix: tuple[str, ...],
                 lines: dict[tuple[str, ...], int]) -> None:
    lines[prefix] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        seen: set[str] = set()
        for key, value in node.value:
            name = str(key.value)
            if name in seen:
                raise InputError.at(path, f"duplicate key {name!r}", line=key.start_mark.line + 1,
                                    field=".".join(prefix) or None)
            seen.add(name)
            _index_lines(path, value, (*prefix, name), lines)
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            _index_lines(path, item, (*prefix, str(index)), lines)


class _Checker:
    """Type checks of YAML values that raise InputErrors naming file, line and field."""

    def __init__(self, path: Path, lines: Mapping[tuple[str, ...], int]):
        self._path = path
        self._lines = lines

    def error(self, field: str, what: str, *, expected: str | None = None) -> InputError:
        key = tuple(field.split(".")) if field else ()
        while key and key not in self._lines:
            key = key[:-1]
        return InputError.at(self._path, what, line=self._lines.get(key),
                             field=field or None, expected=expected)

    def mapping(self, value: Any, field: str, *, required: Sequence[str],
                optional: Sequence[str] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.error(field, f"expected a mapping, found {_kind(value)}",
                             expected="a mapping with keys " + ", ".join(required))
        prefix = f"{field}." if field else ""
        for key in value:
            if key not in required and key not in optional:
                known = ", ".join([*required, *optional])
                raise self.error(f"{prefix}{key}", f"unknown key {key!r}",
                                 expected=f"one of {known}")
        for key in required:
            if key not in value:
                raise self.error(f"{prefix}{key}", "missing field",
                                 expected=f"a value for {key!r}")
        return value

    def string(self, value: Any, field: str, *, empty_ok: bool = False) -> str:
        if not isinstance(value, str) or not (value or empty_ok):
            raise self.error(field, f"expected a string, found {_kind(value)}",
                             expected="a non-empty string")
        return value

    def number(self, value: Any, field: str, *, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(field, f"expected a number, found {_kind(value)}",
                             expected="a finite number")
        number = float(value)
        if not math.isfinite(number):
            raise self.error(field, f"non-finite number {number}", expected="a finite number")
        if positive and number <= 0.0:
            raise self.error(field, f"{number} is not positive", expected="a number > 0")
        return number

    def vector(self, value: Any, field: str, length: int, *,
               positive: bool = False) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != length:
            found = (f"{len(value)} item{'s' if len(value) != 1 else ''}"
                     if isinstance(value, list) else _kind(value))
            raise self.error(field, f"expected a list of {length} numbers, found {found}",
                             expected=f"[{', '.join(['number'] * length)}]")
        return tuple(self.number(item, f"{field}.{i}", positive=positive)
                     for i, item in enumerate(value))


def _kind(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, bool):
        return f"boolean {value}"
    if isinstance(value, (dict, list)):
        return "a mapping" if isinstance(value, dict) else "a list"
    return f"{type(value).__name__} {value!r}"


def _resolve_urdf(check: _Checker, source: Path, text: str,
                  allowed_roots: Sequence[Path]) -> Path:
    if text.startswith(SCHEME):  # an installed package's URDF: its planning copy
        try:
            split_reference(text)
        except ValueError as exc:
            raise check.error("urdf", str(exc), expected="package://NAME/PATH") from exc
        return planning_urdf(text, source)
    target = (source.parent / text).resolve()
    roots = [Path(root).resolve() for root in allowed_roots]
    if not any(target.is_relative_to(root) for root in roots):
        allowed = ", ".join(str(root) for root in roots) or "(none)"
        raise check.error("urdf", f"{text!r} resolves to {target}, outside the allowed folders",
                          expected=f"a file under {allowed}")
    if not target.is_file():
        raise check.error("urdf", f"URDF file {target} does not exist",
                          expected="the path of a URDF file, relative to the description")
    return target


def _nominal_posture(check: _Checker, value: Any, joints: tuple[JointInfo, ...],
                     urdf_name: str) -> Mapping[str, float]:
    if not isinstance(value, dict):
        raise check.error("nominal_posture", f"expected a mapping, found {_kind(value)}",
                          expected="a mapping joint name -> position (rad)")
    known = {joint.name for joint in joints}
    for name in value:
        if name not in known:
            raise check.error(f"nominal_posture.{name}",
                              f"joint {name!r} is not an actuated joint of {urdf_name}",
                              expected="a revolute or prismatic joint of the URDF")
    posture: dict[str, float] = {}
    for joint in joints:
        field = f"nominal_posture.{joint.name}"
        position = check.number(value[joint.name], field) if joint.name in value else 0.0
        if not joint.contains(position, _LIMIT_TOLERANCE):
            what = f"{position:g} is outside the joint's limits"
            if joint.name not in value:
                field = "nominal_posture"
                what = f"{joint.name} is left out, and 0 is outside its limits"
            raise check.error(field, what, expected=f"[{joint.lower:g}, {joint.upper:g}]")
        posture[joint.name] = position
    return MappingProxyType(posture)

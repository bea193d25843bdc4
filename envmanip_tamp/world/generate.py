"""The scene generator: its families by name (`FAMILIES`), generation of a checked scene,
and the text of the file it is written as.

A *family* draws random scenes of one kind, solvable by construction, from its parameters
and a ``numpy.random.Generator``:

- ``rooms`` (`envmanip_tamp.world.generate_rooms`): a grid of square rooms joined by doors,
  some doors blocked by a chair, trash box or box standing in them;
- ``walls`` (`envmanip_tamp.world.generate_walls`): a floor split into three rooms by two
  walls, every door shut by a table standing against the wall.

`generate` draws scenes until one passes the checks of `envmanip_tamp.world.generate_checks`;
`scene_text` is the file, a header naming the command that made it and what was checked,
then the scene (`envmanip_tamp.world.generate_parts.scene_yaml`). ``tools/generate_scene.py``
is the command line, ``tools/make_corpus.py`` writes many scenes at once.
"""

from __future__ import annotations

import shlex
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from envmanip_tamp.world.generate_checks import CheckedScene, generate_checked
from envmanip_tamp.world.generate_parts import (
    GeneratedScene,
    Models,
    ParameterError,
    load_models,
    plural,
    scene_yaml,
)
from envmanip_tamp.world.generate_rooms import RoomsParams, describe_rooms, draw_rooms, report_rooms
from envmanip_tamp.world.generate_walls import WallsParams, describe_walls, draw_walls, report_walls

TOOL = "tools/generate_scene.py"
"""The command line named in the files' headers."""
DEFAULT_FAMILY = "rooms"
"""The family of the command line without ``--family``."""


@dataclass(frozen=True, slots=True)
class Family:
    """A family of generated scenes.

    Attributes:
        name: as given to ``--family``.
        summary: what its scenes are, in a line.
        params: its parameters' class, built as ``params(objects=N, name=..., ...)``.
        draw: ``draw(params, models, rng)``, one unchecked `GeneratedScene`.
        describe: the file header's lines on a drawn scene's layout, objects and doors.
        report: a drawn scene in a few words (what the command line prints).
        type_names: the object types a scene of given parameters may hold.
    """

    name: str
    summary: str
    params: type
    draw: Callable[[Any, Models, np.random.Generator], GeneratedScene]
    describe: Callable[[GeneratedScene], list[str]]
    report: Callable[[GeneratedScene], str]
    type_names: Callable[[Any], frozenset[str]]


def _clutter_types(params: Any) -> frozenset[str]:
    return frozenset(t for t, _ in params.clutter_weights)


FAMILIES: Mapping[str, Family] = MappingProxyType({
    "rooms": Family("rooms", "a grid of rooms joined by doors, some blocked by a chair, trash box or box",
                    RoomsParams, draw_rooms, describe_rooms, report_rooms,
                    lambda p: _clutter_types(p) | frozenset(p.blocker_types)),
    "walls": Family("walls", "three rooms split by two walls, every door shut by a table against the wall",
                    WallsParams, draw_walls, describe_walls, report_walls,
                    lambda p: _clutter_types(p) | {"table"}),
})
"""The families by name; ``rooms`` is the default of the command line."""


def family(name: str) -> Family:
    """The family named ``name``.

    Raises:
        ParameterError: no family has that name (the message lists the known ones).
    """
    try:
        return FAMILIES[name]
    except KeyError:
        raise ParameterError(f"unknown scene family '{name}' (expected one of {', '.join(FAMILIES)})") from None


def family_models(chosen: Family, params: Any, domain: Path) -> Models:
    """The models a scene of ``chosen`` with ``params`` needs, from the geometry of ``domain``
    (raises `envmanip_tamp.errors.InputError` if one has no valid file)."""
    return load_models(domain, chosen.type_names(params), params.robot)


def generate(chosen: Family, params: Any, models: Models, rng: np.random.Generator, *,
             grasps: bool = True) -> CheckedScene:
    """A scene of ``chosen`` that passed every check (see `generate_checked`)."""
    return generate_checked(chosen.draw, params, models, rng, grasps=grasps)


def command_line(family_name: str, objects: int, seed: int, output: str, *,
                 options: Mapping[str, Any] | None = None, name: str | None = None, domain: str | None = None,
                 grasps: bool = True) -> str:
    """The ``tools/generate_scene.py`` command that writes the scene, its options in a fixed
    order (the default family's without ``--family``, as before there were families).

    Args:
        options: the family's own parameters by name (``rooms``, ``door_width``; ``floor``),
            left out when None or the family's default.
    """
    defaults = {f.name: f.default for f in fields(family(family_name).params)}
    options = options or {}
    parts = ["python", TOOL]
    if family_name != DEFAULT_FAMILY:
        parts += ["--family", family_name]
    parts += ["--objects", str(objects), "--seed", str(seed)]
    for option in sorted(options, key=list(defaults).index):
        value = options[option]
        if value is None or value == defaults[option]:
            continue
        values = value if isinstance(value, (tuple, list)) else (value,)
        parts += [f"--{option.replace('_', '-')}", *(str(v) if isinstance(v, int) else repr(float(v))
                                                      for v in values)]
    if name is not None:
        parts += ["--name", name]
    if domain is not None:
        parts += ["--domain", domain]
    if not grasps:
        parts.append("--no-grasp-check")
    parts += ["-o", output]
    return shlex.join(parts)


def header(checked: CheckedScene, command: str) -> list[str]:
    """The comment lines at the top of the file: how it was made and what was checked."""
    lines = [
        f"Generated by {TOOL}; the same command writes this file again, byte for byte:",
        f"  {command}",
        "",
        *family(checked.generated.family).describe(checked.generated),
        f"Checked ({plural(checked.attempts, 'scene')} drawn; see {TOOL}):",
    ]
    lines += [f"  {c}" for c in checked.checks]
    return lines + [""]


def scene_text(checked: CheckedScene, command: str) -> str:
    """The scene file of a checked scene made by ``command``."""
    return scene_yaml(checked.generated.document, header(checked, command))

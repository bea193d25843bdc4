"""Generate a scene of a family (a building of rooms with blocked doors, or three rooms whose
every door a table shuts), check that it is solvable by displacing the door blockers; write it.

Usage::

    python tools/generate_scene.py --objects 30 --seed 0 -o scenes/scaling/clutter_30.yaml
    python tools/generate_scene.py --objects 100 --rooms 12 --seed 3 -o my_scene.yaml
    python tools/generate_scene.py --family walls --objects 100 --seed 0 -o scenes/scaling/walls_100.yaml
    python tools/generate_scene.py --family walls --objects 60 --floor 30 20 --seed 1 -o big.yaml

Families (`envmanip_tamp.world.generate.FAMILIES`):

- ``rooms`` (the default; `envmanip_tamp.world.generate_rooms`): a grid of square rooms
  (``--rooms R``, default one per 12 objects) joined by doors (``--door-width``), some blocked
  by a chair, trash box or box standing in them;
- ``walls`` (`envmanip_tamp.world.generate_walls`): a 14 x 10 m to 30 x 20 m floor (sized from
  the objects, or ``--floor W H``) split into three rooms by two walls with three doors
  each, every door shut by a table standing against the wall.

``--objects`` counts every movable object, door blockers included, the rest clutter. The
scene is read back as ``envmanip check`` reads a file and checked in the walking
configuration space with the planner's own machinery (`envmanip_tamp.world.generate_checks`):

1. each door blocker shuts its door (the complete check, around the doorway), and the
   doorway is passable without it;
2. with every movable object removed, the complete check does not rule out a walk from the
   start to the goal;
3. with every object in place, start and goal are proven disconnected exactly when the door
   graph leaves no open route (else a conservative grid walk joins them);
4. with only the door blockers removed, a conservative grid walk joins start and goal;
5. unless ``--no-grasp-check``: each blocker has a standing location on the side the robot
   comes from, with a balanced, collision-free whole-body grasp posture; a ``walls`` door
   table is also carried, from there, off the doorway within its range.

A scene failing a check is drawn again (at most 5 times), then the command fails (exit 1).
The file starts with comments saying how it was made (the command, canonical) and what was
checked; the same arguments give the same file, byte for byte. It is written atomically.
Exit status: 0 written, 1 no scene passed the checks, 2 bad arguments.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from envmanip_tamp.atomic import write_atomic
from envmanip_tamp.errors import InputError
from envmanip_tamp.resources import shipped_root
from envmanip_tamp.world.generate import (
    DEFAULT_FAMILY,
    FAMILIES,
    TOOL,
    command_line,
    family,
    family_models,
    generate,
    scene_text,
)
from envmanip_tamp.world.generate_parts import GenerationError, ParameterError, plural
from envmanip_tamp.world.generate_rooms import RoomsParams
from envmanip_tamp.world.yamlio import NAME_PATTERN

DEFAULTS = RoomsParams(objects=1)
FAMILY_OPTIONS = {"rooms": ("rooms", "door_width"), "walls": ("floor",)}
"""The options that only one family takes (argparse destinations)."""


def canonical_command(args: argparse.Namespace) -> str:
    """The command that makes the same file, with the options in a fixed order."""
    options = {option: getattr(args, option) for option in FAMILY_OPTIONS[args.family]}
    return command_line(args.family, args.objects, args.seed, args.output, options=options, name=args.name,
                        domain=args.domain, grasps=not args.no_grasp_check)


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage error on one line: ``error: ...``, exit 2."""

    def error(self, message: str):
        self.exit(2, f"error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=f"python {TOOL}", description=__doc__.split("\n\n")[0])
    parser.add_argument("--family", choices=list(FAMILIES), default=DEFAULT_FAMILY,
                        help="; ".join(f"{f.name}: {f.summary}" for f in FAMILIES.values())
                        + f" (default {DEFAULT_FAMILY})")
    parser.add_argument("--objects", type=int, required=True, metavar="N",
                        help="movable objects in all, door blockers included")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--rooms", type=int, default=None, metavar="R",
                        help=f"rooms family: rooms in all (>= 2; default one per "
                             f"{DEFAULTS.objects_per_room:g} objects)")
    parser.add_argument("--door-width", type=float, default=None, metavar="M",
                        help=f"rooms family: doorway width, m (default {DEFAULTS.door_width:g})")
    parser.add_argument("--floor", type=float, nargs=2, default=None, metavar=("W", "H"),
                        help="walls family: the floor, m, long side first (default: sized from --objects, "
                             "14 x 10 to 30 x 20)")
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


def _family_options(args: argparse.Namespace) -> dict:
    """The given family's own options as parameters (raises `ParameterError` for another
    family's option)."""
    for name, options in FAMILY_OPTIONS.items():
        for option in options:
            if name != args.family and getattr(args, option) is not None:
                raise ParameterError(f"--{option.replace('_', '-')} applies to --family {name} only")
    values = {option: getattr(args, option) for option in FAMILY_OPTIONS[args.family]}
    if args.family == "walls" and values["floor"] is not None:
        values["floor"] = tuple(values["floor"])
    return {k: v for k, v in values.items() if v is not None}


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
        chosen = family(args.family)
        params = chosen.params(objects=args.objects, name=name, **_family_options(args))
        models = family_models(chosen, params, domain)
        checked = generate(chosen, params, models, np.random.default_rng(args.seed),
                           grasps=not args.no_grasp_check)
    except ParameterError as exc:
        return _bad(str(exc))
    except InputError as exc:
        return _bad(str(exc.problems[0]))
    except GenerationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    write_atomic(out, scene_text(checked, canonical_command(args)))
    print(f"wrote {out}: {chosen.report(checked.generated)}; {len(checked.checks)} checks passed "
          f"({plural(checked.attempts, 'scene')} drawn) in {checked.seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

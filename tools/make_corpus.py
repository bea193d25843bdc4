"""Write a corpus of generated scenes into a folder: ``DIR/*.yaml`` and ``DIR/corpus.json``.

Usage::

    python tools/make_corpus.py --count 50 --families rooms,walls --objects 30-100 --seed 0 -o corpus
    envmanip bench domains/envmanip.pddl corpus/*.yaml --strategies task-graph,backtrack -o corpus-bench

Scene ``i`` (from 1) is of the ``i``-th family in turn (``--families``), named
``{family}_{i:03d}``; its seed and its number of movable objects (uniform in ``--objects
LO-HI``) are derived from the master ``--seed`` (`envmanip_tamp.world.generate_corpus`).
Each is generated and checked as ``tools/generate_scene.py`` does (its header names the
command that writes it again); ``corpus.json`` lists each scene's file, family, seed,
objects and floor size. The same arguments write the same folder, byte for byte, whatever
``--jobs``. The folder is made if missing; one holding scene files of another corpus is
refused.

Exit status: 0 written, 1 a scene passed no check (those before it are written), 2 bad
arguments.
"""

from __future__ import annotations

import argparse
import logging
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from envmanip_tamp.errors import InputError
from envmanip_tamp.world.generate import FAMILIES
from envmanip_tamp.world.generate_corpus import INDEX, corpus_plan, write_corpus
from envmanip_tamp.world.generate_parts import GenerationError, ParameterError

TOOL = "tools/make_corpus.py"


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage error on one line: ``error: ...``, exit 2."""

    def error(self, message: str):
        self.exit(2, f"error: {message}\n")


def object_range(text: str) -> tuple[int, int]:
    """``"30-100"`` -> ``(30, 100)``; ``"50"`` -> ``(50, 50)``."""
    lo, sep, hi = text.partition("-")
    try:
        return (int(lo), int(hi) if sep else int(lo))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N or LO-HI (whole numbers), not {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=f"python {TOOL}", description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, required=True, metavar="N", help="scenes in the corpus")
    parser.add_argument("--families", default=",".join(FAMILIES), metavar="LIST",
                        help=f"comma-separated families, taken in turn (default {','.join(FAMILIES)})")
    parser.add_argument("--objects", type=object_range, required=True, metavar="LO-HI",
                        help="movable objects per scene, drawn uniformly from LO-HI (or one number)")
    parser.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    parser.add_argument("--domain", default=None, metavar="DOMAIN",
                        help="domain whose geometry files give the types (default: the shipped one)")
    parser.add_argument("--no-grasp-check", action="store_true", help="skip the blockers' grasp checks")
    parser.add_argument("--jobs", type=int, default=1, metavar="J", help="scenes generated at once (default 1)")
    parser.add_argument("-o", "--output", required=True, metavar="DIR", help="the corpus folder")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors")
    return parser


def canonical_command(args: argparse.Namespace, families: Sequence[str]) -> str:
    """The command that writes the same corpus (``--jobs`` changes nothing written)."""
    lo, hi = args.objects
    parts = ["python", TOOL, "--count", str(args.count), "--families", ",".join(families),
             "--objects", f"{lo}-{hi}", "--seed", str(args.seed)]
    if args.domain is not None:
        parts += ["--domain", args.domain]
    if args.no_grasp_check:
        parts.append("--no-grasp-check")
    return shlex.join([*parts, "-o", args.output])


def _bad(message: str) -> int:
    print(f"error: {message}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.ERROR if args.quiet else logging.WARNING,
                        format="%(levelname)s: %(name)s: %(message)s", stream=sys.stderr)
    families = [f.strip() for f in args.families.split(",")]
    if args.jobs < 1:
        return _bad(f"--jobs must be >= 1, not {args.jobs}")
    try:
        plan = corpus_plan(args.count, families, args.objects, args.seed)
    except ParameterError as exc:
        return _bad(str(exc))
    folder = Path(args.output)
    if folder.exists() and not folder.is_dir():
        return _bad(f"{args.output}: -o: not a folder")
    ours = {entry.file for entry in plan}
    others = sorted(p.name for p in folder.glob("*.yaml") if p.name not in ours) if folder.is_dir() else []
    if others:
        return _bad(f"{args.output}: -o: the folder holds other scenes ({', '.join(others[:3])}"
                    f"{', ...' if len(others) > 3 else ''}); give an empty or new folder")
    folder.mkdir(parents=True, exist_ok=True)

    def written(row: dict, seconds: float) -> None:
        if not args.quiet:
            w, h = row["floor"]
            print(f"wrote {folder / row['file']}: {row['family']}, {row['objects']} movable objects, seed "
                  f"{row['seed']}, floor {w:g} x {h:g} m; {row['checks']} checks passed in {seconds:.1f} s",
                  flush=True)

    try:
        index = write_corpus(folder, plan, command=canonical_command(args, families), seed=args.seed,
                             domain=args.domain, grasps=not args.no_grasp_check, jobs=args.jobs, on_scene=written)
    except InputError as exc:
        return _bad(str(exc.problems[0]))
    except GenerationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        kinds = ", ".join(f"{sum(r['family'] == f for r in index['scenes'])} {f}" for f in dict.fromkeys(families))
        print(f"wrote {folder / INDEX}: {len(index['scenes'])} scenes ({kinds})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

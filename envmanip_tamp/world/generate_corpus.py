"""A corpus of generated scenes: many checked scenes of several families in one folder, with
an index, for sweeps (``envmanip bench DOMAIN DIR/*.yaml``) that test the planner on scenes
it was not tuned on.

`corpus_plan` derives every scene from one master seed: scene ``i`` (from 1) is of the
``i``-th family in turn, and its seed and object count (uniform in the given range) are
drawn, in that order for all scenes at once, from ``numpy.random.default_rng(seed)``. Each
is named ``{family}_{i:03d}`` and generated as ``tools/generate_scene.py`` would (its file's
header names that command, which writes the same file again); `write_corpus` writes them
with ``corpus.json``, the index: the corpus's command and master seed, and per scene its
file, family, seed, objects, floor size, doors and door blockers, the scenes drawn and the
checks passed. Nothing in it depends on the machine or the time: the same arguments write
the same folder, byte for byte.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from envmanip_tamp.atomic import write_atomic
from envmanip_tamp.resources import shipped_root
from envmanip_tamp.world.generate import command_line, family, family_models, generate, scene_text
from envmanip_tamp.world.generate_parts import GenerationError, ParameterError

CORPUS_FORMAT = "envmanip-corpus/1"
INDEX = "corpus.json"
"""The index file of a corpus folder."""
SEED_LIMIT = 2**31 - 1
"""Scene seeds are drawn from ``[0, SEED_LIMIT)``."""


@dataclass(frozen=True, slots=True)
class CorpusEntry:
    """One scene of a corpus: its position (from 1), family, seed and movable objects."""

    index: int
    family: str
    seed: int
    objects: int

    @property
    def name(self) -> str:
        return f"{self.family}_{self.index:03d}"

    @property
    def file(self) -> str:
        return f"{self.name}.yaml"

    def params(self) -> Any:
        """The family's parameters for this scene (raises `ParameterError` if invalid)."""
        return family(self.family).params(objects=self.objects, name=self.name)


def corpus_plan(count: int, families: Sequence[str], objects: tuple[int, int], seed: int) -> tuple[CorpusEntry, ...]:
    """The scenes of a corpus (see the module docstring), checked to be valid parameters.

    Raises:
        ParameterError: a count below 1, no or an unknown family, a bad object range, or an
            object count a family refuses (naming the scene).
    """
    lo, hi = objects
    if not isinstance(count, int) or count < 1:
        raise ParameterError(f"the corpus needs at least 1 scene, not {count!r}")
    if not families:
        raise ParameterError("the corpus needs at least one family")
    for name in families:
        family(name)
    if not (isinstance(lo, int) and isinstance(hi, int) and 1 <= lo <= hi):
        raise ParameterError(f"objects must be a range LO-HI of whole numbers 1 <= LO <= HI, not {lo}-{hi}")
    rng = np.random.default_rng(seed)
    seeds = rng.integers(0, SEED_LIMIT, size=count)
    counts = rng.integers(lo, hi + 1, size=count)
    plan = tuple(CorpusEntry(i + 1, families[i % len(families)], int(seeds[i]), int(counts[i])) for i in range(count))
    for entry in plan:
        try:
            entry.params()
        except ParameterError as exc:
            raise ParameterError(f"scene {entry.name} ({entry.objects} objects): {exc}") from None
    return plan


@dataclass(frozen=True, slots=True)
class _Job:
    entry: CorpusEntry
    folder: str
    domain: str | None
    grasps: bool


def _make_scene(job: _Job) -> tuple[dict, float]:
    """Generate and write one scene; its row of the index and the seconds it took."""
    entry = job.entry
    chosen, params = family(entry.family), entry.params()
    domain = Path(job.domain) if job.domain is not None else shipped_root() / "domains" / "envmanip.pddl"
    models = family_models(chosen, params, domain)
    try:
        checked = generate(chosen, params, models, np.random.default_rng(entry.seed), grasps=job.grasps)
    except GenerationError as exc:
        raise GenerationError(f"scene {entry.name} ({entry.objects} objects, seed {entry.seed}): {exc}") from None
    output = str(Path(job.folder) / entry.file)
    command = command_line(entry.family, entry.objects, entry.seed, output, domain=job.domain, grasps=job.grasps)
    write_atomic(Path(output), scene_text(checked, command))
    g = checked.generated
    row = {"file": entry.file, "name": entry.name, "family": entry.family, "seed": entry.seed,
           "objects": entry.objects, "floor": list(g.document["bounds"][1]), "doors": len(g.doors),
           "door_blockers": len(g.blockers), "drawn": checked.attempts, "checks": len(checked.checks)}
    return row, checked.seconds


def write_corpus(folder: Path, plan: Sequence[CorpusEntry], *, command: str, seed: int, domain: str | None = None,
                 grasps: bool = True, jobs: int = 1,
                 on_scene: Callable[[dict, float], None] | None = None) -> dict:
    """Generate and write every scene of ``plan`` into ``folder`` (each file atomically),
    then the index; returns the index.

    Args:
        command: the command line that makes this corpus, recorded in the index.
        seed: the master seed the plan came from, recorded in the index.
        domain: the domain file whose geometry gives the types, as the user named it (None:
            the shipped one).
        grasps: run the grasp checks (they load the robot and its reachable area).
        jobs: scenes generated at once, each in its own process.
        on_scene: called with each scene's index row and its seconds as it is written, in
            plan order.

    Raises:
        GenerationError: a scene passed no check (naming it); the scenes before it are written.
        InputError: the domain's geometry lacks a type or the robot.
    """
    work = [_Job(entry, str(folder), domain, grasps) for entry in plan]
    with contextlib.ExitStack() as stack:
        if jobs <= 1:
            results = map(_make_scene, work)
        else:  # spawned: no copy of this process's simulator or planner state
            pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))
            results = stack.enter_context(pool).map(_make_scene, work)
        rows = [_report(row, seconds, on_scene) for row, seconds in results]
    index = {"format": CORPUS_FORMAT, "command": command, "seed": seed, "scenes": rows}
    write_atomic(Path(folder) / INDEX, json.dumps(index, indent=1) + "\n")
    return index


def _report(row: dict, seconds: float, on_scene: Callable[[dict, float], None] | None) -> dict:
    if on_scene is not None:
        on_scene(row, seconds)
    return row


def read_corpus(folder: Path) -> dict:
    """The index of a corpus folder (``corpus.json``) as written by `write_corpus`."""
    return json.loads((Path(folder) / INDEX).read_text(encoding="utf-8"))

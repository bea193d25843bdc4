"""The one registry of samplers, by the names the domain files declare them under.

An entry holds everything a strategy needs of a sampler: its implementation (the *stream*,
a ``module:function`` imported on first use, so that reading and checking a domain does not
load the geometric backends), the predicate it certifies (its outputs become facts through
the domain's ``:certified`` atoms, which must name that predicate), what it produces
optimistically before it is called, its retry policy and the plan context it needs when
bound. The `backtrack` strategy reads samplers from here and nowhere else.

Samplers come from this package (`BUILTIN`) or from plugins: any installed Python package
exposing `SamplerEntry` values under the entry-point group `ENTRY_POINT_GROUP`, one entry
point per sampler, named like it (``pushing-motion = my_plugin:PUSHING_MOTION``).
`check_domain_samplers` verifies at load time that every sampler a domain declares is
registered, is of the declared kind and certifies what the domain says.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from importlib.metadata import entry_points
from types import MappingProxyType
from typing import Literal

from envmanip_tamp.errors import EnvmanipError, InputError, InputProblem
from envmanip_tamp.symbolic import Domain

ENTRY_POINT_GROUP = "envmanip_tamp.samplers"
"""The entry-point group under which plugin packages expose their `SamplerEntry` values."""


class PluginError(EnvmanipError):
    """A sampler plugin that cannot be loaded or clashes with another sampler."""


@dataclass(frozen=True, slots=True)
class RetryPolicy:
    """How often a sampler instance is called, and what a retry is told.

    Attributes:
        calls_per_level: calls of one instance per search level (each level adds this many).
        attempts_per_object: retries count per object and pose (the first two inputs)
            rather than per instance, so that a new instance (another stance) still gets
            the next mode of the search.
        avoid_previous: the stream takes ``previous``: the outputs the instance made so
            far, to sample elsewhere.
    """

    calls_per_level: int = 1
    attempts_per_object: bool = False
    avoid_previous: bool = False

    def __post_init__(self) -> None:
        if self.calls_per_level < 1:
            raise ValueError(f"calls_per_level: expected >= 1, got {self.calls_per_level}")


ONCE_PER_LEVEL = RetryPolicy()


@dataclass(frozen=True, slots=True)
class InputRule:
    """Which input tuples of a sampler are worth instantiating (beyond its ``:domain``).

    Attributes:
        scene_pose: index of a pose input that must be where the scene puts the object
            (each object is displaced once at most), or None.
        same_call: indices of two inputs that must come from one call of one sampler
            (a release where the displacement put the object), or None.
        grasp_grouped: one call covers every grasp of the object (input 2 is the grasp;
            the stream takes ``alternatives`` and certifies the grasp it picks, its first
            output's ``stance.grasp``): one optimistic instance per object and pose.
    """

    scene_pose: int | None = None
    same_call: tuple[int, int] | None = None
    grasp_grouped: bool = False


ANY_INPUTS = InputRule()

PathEstimate = Literal["walk", "zero"]
"""Optimistic ``path-length`` of a path output: ``walk``, the task graph's walking distance
between the instance's two configurations (else their straight distance); ``zero``."""


@dataclass(frozen=True, slots=True)
class SamplerEntry:
    """A registered sampler or test.

    Attributes:
        name: the name used in ``(:sampler NAME ...)`` / ``(:test NAME ...)``.
        kind: ``sampler`` (makes outputs) or ``test`` (decides a fact of its inputs).
        certifies: the predicate whose facts it certifies.
        stream: ``module:function`` implementing it. A sampler's stream is called as
            ``f(world, input_values, context, attempt=n, **extras) -> Outcome[tuple]`` (one
            value per declared output); a test's as ``f(world, path, obj, pose) -> bool``.
        paper: the section of Okada et al. (IROS 2004) it implements, or ``""``.
        retry: its `RetryPolicy`.
        inputs: its `InputRule`.
        path_estimate: the optimistic length of its path outputs (`PathEstimate`).
        plan_context: the stream takes ``keep_free`` (the sweeps of the later paths of the
            plan), ``moved`` (the objects moved from now on) and ``walked_from`` (where the
            robot stood before its last walk).
    """

    name: str
    kind: Literal["sampler", "test"]
    certifies: str
    stream: str
    paper: str = ""
    retry: RetryPolicy = ONCE_PER_LEVEL
    inputs: InputRule = ANY_INPUTS
    path_estimate: PathEstimate = "zero"
    plan_context: bool = False

    def __post_init__(self) -> None:
        if self.kind not in ("sampler", "test"):
            raise ValueError(f"sampler {self.name!r}: kind {self.kind!r}, expected 'sampler' or 'test'")
        if ":" not in self.stream:
            raise ValueError(f"sampler {self.name!r}: stream {self.stream!r}, expected 'module:function'")

    def load(self) -> Callable:
        """The implementing function (imported on first use)."""
        return _load(self.stream)


@cache
def _load(target: str) -> Callable:
    module, _, function = target.partition(":")
    return getattr(importlib.import_module(module), function)


_STREAMS = "envmanip_tamp.strategies.streams"

BUILTIN: Mapping[str, SamplerEntry] = MappingProxyType({
    entry.name: entry
    for entry in (
        SamplerEntry("walking-path", "sampler", "walk-path", f"{_STREAMS}:walking_path", "VI-B",
                     path_estimate="walk"),
        SamplerEntry("footprint-collision", "test", "path-collides", f"{_STREAMS}:footprint_collision",
                     "V, VII-A"),
        SamplerEntry("standing-location", "sampler", "stance", f"{_STREAMS}:standing_location", "VI-A",
                     retry=RetryPolicy(calls_per_level=3, avoid_previous=True),
                     inputs=InputRule(scene_pose=1, grasp_grouped=True)),
        SamplerEntry("whole-body-reach", "sampler", "reach-motion", f"{_STREAMS}:whole_body_reach", "VII-B"),
        SamplerEntry("displacing-location", "sampler", "displacement", f"{_STREAMS}:displacing_location",
                     "VII-A", retry=RetryPolicy(attempts_per_object=True, avoid_previous=True),
                     inputs=InputRule(scene_pose=1), plan_context=True),
        SamplerEntry("whole-body-release", "sampler", "release-motion", f"{_STREAMS}:whole_body_release",
                     "VII-B", inputs=InputRule(same_call=(1, 3))),
    )
})
"""The samplers shipped with the package (those of ``domains/envmanip.pddl``)."""

SAMPLERS = BUILTIN
"""Alias of `BUILTIN` (the shipped samplers); `registry()` adds the plugins'."""


def plugin_entries() -> dict[str, SamplerEntry]:
    """The samplers installed packages expose under `ENTRY_POINT_GROUP`.

    Raises:
        PluginError: an entry point that does not load, is not a `SamplerEntry`, is named
            unlike its sampler or redefines another one.
    """
    found: dict[str, SamplerEntry] = {}
    for point in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda p: p.name):
        where = f"entry point '{point.name} = {point.value}' of group {ENTRY_POINT_GROUP}"
        try:
            entry = point.load()
        except Exception as exc:  # noqa: BLE001 - a broken plugin must not crash the command with a traceback
            raise PluginError(f"{where} does not load: {type(exc).__name__}: {exc}") from None
        if not isinstance(entry, SamplerEntry):
            raise PluginError(f"{where} is a {type(entry).__name__} (expected a SamplerEntry)")
        if entry.name != point.name:
            raise PluginError(f"{where} holds sampler {entry.name!r} (expected the entry point's name)")
        if entry.name in BUILTIN or entry.name in found:
            raise PluginError(f"{where} redefines the sampler {entry.name!r}")
        found[entry.name] = entry
    return found


@cache
def registry() -> Mapping[str, SamplerEntry]:
    """Every sampler: the shipped ones and the plugins' (read once per process)."""
    return MappingProxyType({**BUILTIN, **plugin_entries()})


def sampler(name: str) -> SamplerEntry:
    """The entry of ``name``; an unknown name raises `KeyError` listing the known ones."""
    known = registry()
    try:
        return known[name]
    except KeyError:
        raise KeyError(f"unknown sampler {name!r}; known: {', '.join(sorted(known))}") from None


def check_domain_samplers(domain: Domain) -> None:
    """Every sampler the domain declares is registered, of its declared kind, and certifies
    its predicate.

    Raises:
        InputError: at the declaration's file and line (a plugin that fails to load is
            reported at the first declaration).
    """
    problems = []
    try:
        known = registry()
    except PluginError as exc:
        file = str(domain.source_files[0])
        raise InputError(InputProblem(file, str(exc), None, expected="an installed sampler plugin that loads")) from None
    for decl in domain.samplers:
        where = decl.source
        file, line = (where.file, where.line) if where is not None else (str(domain.source_files[0]), None)
        entry = known.get(decl.name)
        if entry is None:
            problems.append(InputProblem(
                file, f"sampler '{decl.name}' has no implementation", line,
                expected=f"one of the registered samplers [{', '.join(sorted(known))}], or a plugin "
                         f"package exposing it under the entry-point group {ENTRY_POINT_GROUP}"))
            continue
        if entry.kind != decl.kind:
            problems.append(InputProblem(file, f"'{decl.name}' is declared as a {decl.kind}", line,
                                    expected=f"(:{entry.kind} {decl.name} ...), what its implementation is"))
            continue
        certified = {atom.predicate for atom in decl.certified}
        if certified != {entry.certifies}:
            problems.append(InputProblem(
                file, f"sampler '{decl.name}' certifies {sorted(certified)}", line,
                expected=f"(:certified ({entry.certifies} ...)), what its implementation certifies"))
    if problems:
        raise InputError(problems)

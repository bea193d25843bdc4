"""The registry of samplers, by the names the domain files declare them under.

Each entry names the predicate it certifies and the function that implements it.
Functions are imported on first use, so that reading and checking a domain does not
load the geometric backends. `check_domain_samplers` verifies at load time that every
sampler a domain declares is implemented here and certifies what the domain says.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType

from envmanip_tamp.errors import InputError, Problem
from envmanip_tamp.symbolic import Domain


@dataclass(frozen=True, slots=True)
class SamplerEntry:
    """A registered sampler.

    Attributes:
        name: the name used in ``(:sampler NAME ...)`` / ``(:test NAME ...)``.
        certifies: the predicate whose facts it certifies.
        target: ``module:function`` implementing it.
        paper: the section of Okada et al. (IROS 2004) it implements.
    """

    name: str
    certifies: str
    target: str
    paper: str

    def load(self) -> Callable:
        """The implementing function."""
        module, _, function = self.target.partition(":")
        return getattr(importlib.import_module(module), function)


SAMPLERS: MappingProxyType[str, SamplerEntry] = MappingProxyType({
    entry.name: entry
    for entry in (
        SamplerEntry("walking-path", "walk-path",
                     "envmanip_tamp.samplers.walking_path:sample_walking_path", "VI-B"),
        SamplerEntry("footprint-collision", "path-collides",
                     "envmanip_tamp.samplers.corridor:sample_path_collides", "V, VII-A"),
        SamplerEntry("standing-location", "stance",
                     "envmanip_tamp.samplers.standing_location:search_standing_location", "VI-A"),
        SamplerEntry("whole-body-reach", "reach-motion",
                     "envmanip_tamp.samplers.motion_phases:reach_motion", "VII-B"),
        SamplerEntry("displacing-location", "displacement",
                     "envmanip_tamp.samplers.displacement_location:search_displacement_location", "VII-A"),
        SamplerEntry("whole-body-release", "release-motion",
                     "envmanip_tamp.samplers.motion_phases:release_motion", "VII-B"),
    )
})


def sampler(name: str) -> SamplerEntry:
    """The entry of ``name``; an unknown name raises listing the known ones."""
    try:
        return SAMPLERS[name]
    except KeyError:
        raise KeyError(f"unknown sampler {name!r}; known: {', '.join(sorted(SAMPLERS))}") from None


def check_domain_samplers(domain: Domain) -> None:
    """Every sampler the domain declares exists here and certifies its predicate.

    Raises:
        InputError: at the declaration's file and line.
    """
    problems = []
    for decl in domain.samplers:
        where = decl.source
        file, line = (where.file, where.line) if where is not None else (str(domain.source_files[0]), None)
        entry = SAMPLERS.get(decl.name)
        if entry is None:
            problems.append(Problem(file, f"sampler '{decl.name}' has no implementation", line,
                                    expected=f"one of the registered samplers [{', '.join(sorted(SAMPLERS))}]"))
            continue
        certified = {atom.predicate for atom in decl.certified}
        if certified != {entry.certifies}:
            problems.append(Problem(
                file, f"sampler '{decl.name}' certifies {sorted(certified)}", line,
                expected=f"(:certified ({entry.certifies} ...)), what its implementation certifies"))
    if problems:
        raise InputError(problems)

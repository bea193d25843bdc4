"""The domain terms the `backtrack` strategy relies on, and the scene facts that state them.

The problem a scene poses under a domain: for every predicate and numeric function of the
domain that the scene decides, a provider here (`PREDICATES`, `FUNCTIONS`) states its
initial facts from the scene's objects; the goal is `GOAL_PREDICATE` of the goal
configuration. Static predicates no sampler certifies and no provider states, or numeric
functions of objects nobody reports, are rejected by `check_domain_terms` at
``envmanip check``: a domain that asks for a fact the scene cannot state cannot be planned.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

from envmanip_tamp.errors import InputError, InputProblem
from envmanip_tamp.symbolic import Domain
from envmanip_tamp.symbolic import model as m

ROBOT_AT = "robot-at"
"""Where the robot is: ``(robot-at ?q - conf)``; the goal is ``(robot-at <goal>)``."""
OBJECT_AT = "object-at"
"""Where an object stands: ``(object-at ?o - movable ?p - pose)`` (the state's geometry)."""
GOAL_PREDICATE = ROBOT_AT
PATH_LENGTH = "path-length"
"""``(path-length ?t - path)``, m: reported for every path a sampler makes."""

REQUIRED: Mapping[str, tuple[str, ...]] = MappingProxyType({
    ROBOT_AT: ("conf",), OBJECT_AT: ("movable", "pose")})
"""Predicates the strategy reads the state through, with their parameter types."""


@dataclass(frozen=True, slots=True)
class SceneObjects:
    """The problem's objects made from a scene: the start and goal configurations, each
    movable object's pose object and grasp objects, and the scene's movable objects
    (``movables``: name -> the scene's `MovableObject`)."""

    start: str
    goal: str
    poses: Mapping[str, str]
    grasps: Mapping[str, tuple[str, ...]]
    movables: Mapping[str, object]


Facts = Callable[[SceneObjects], Iterable[tuple[str, ...]]]
Numbers = Callable[[SceneObjects], Iterable[tuple[tuple[str, ...], float]]]

PREDICATES: Mapping[str, Facts] = MappingProxyType({
    ROBOT_AT: lambda s: [(s.start,)],
    "hand-empty": lambda s: [()],
    OBJECT_AT: lambda s: [(o, p) for o, p in s.poses.items()],
    "grasp-of": lambda s: [(o, g) for o, gs in s.grasps.items() for g in gs],
})
"""Initial facts by predicate (arguments only): the robot at its start with its hands
empty, each object where the scene puts it, the grasps of each object's type."""

FUNCTIONS: Mapping[str, Numbers] = MappingProxyType({
    "mass": lambda s: [((o,), float(obj.mass)) for o, obj in s.movables.items()],
    "workload-factor": lambda s: [((o,), float(obj.type.workload_factor)) for o, obj in s.movables.items()],
})
"""Initial numeric facts by function: kg and the manipulation's workload factor per object."""


def initial_facts(domain: Domain, objects: SceneObjects
                  ) -> tuple[set[tuple[str, ...]], set[tuple[str, ...]], dict[tuple[str, ...], float]]:
    """The initial fluents, the static facts and the numeric facts the scene states for the
    predicates and functions ``domain`` declares."""
    static = domain.static_predicates()
    fluents: set[tuple[str, ...]] = set()
    facts: set[tuple[str, ...]] = set()
    for predicate in domain.predicates:
        provider = PREDICATES.get(predicate.name)
        if provider is None:
            continue
        into = facts if predicate.name in static else fluents
        into.update((predicate.name, *args) for args in provider(objects))
    numeric: dict[tuple[str, ...], float] = {}
    for function in domain.functions:
        provider = FUNCTIONS.get(function.name)
        if provider is not None:
            numeric.update({(function.name, *args): value for args, value in provider(objects)})
    return fluents, facts, numeric


def goal_atom(objects: SceneObjects) -> m.Atom:
    """The goal: the robot at the goal configuration."""
    return m.Atom(GOAL_PREDICATE, (objects.goal,))


def moves_object(action: m.Action) -> bool:
    """Whether ``action`` is a displacement: it puts an object somewhere (adds `OBJECT_AT`)."""
    return any(isinstance(e, m.AddEffect) and e.atom.predicate == OBJECT_AT for e in m.iter_effects(action.effects))


def check_domain_terms(domain: Domain) -> None:
    """The domain declares the predicates the strategy reads, and every fact it asks the
    problem for is one the scene states.

    Raises:
        InputError: at the declaration's file and line.
    """
    problems = []

    def at(decl) -> tuple[str, int | None]:
        where = decl.source if decl is not None else None
        return (where.file, where.line) if where is not None else (str(domain.source_files[0]), None)

    names = {p.name: p for p in domain.predicates}
    for name, types in REQUIRED.items():
        found = names.get(name)
        if found is None or len(found.params) != len(types) or not all(
                domain.has_type(p.type) and domain.is_subtype(p.type, t) for p, t in zip(found.params, types)):
            problems.append(InputProblem(*at(found)[:1], f"predicate '{name}' is missing or differs", at(found)[1],
                                    expected=f"({name} {' '.join(f'?{t[0]} - {t}' for t in types)})"))
    for name in sorted(domain.initial_fact_predicates() - set(PREDICATES)):
        decl = names[name]
        problems.append(InputProblem(*at(decl)[:1], f"static predicate '{name}' is neither certified by a sampler "
                                f"nor stated by the scene", at(decl)[1],
                                expected=f"a sampler certifying it, or one of the scene's facts "
                                         f"[{', '.join(sorted(PREDICATES))}]"))
    for function in domain.functions:
        if function.params and function.name not in FUNCTIONS and function.name != PATH_LENGTH:
            problems.append(InputProblem(*at(function)[:1], f"function '{function.name}' has no values",
                                    at(function)[1],
                                    expected=f"a metric fluent (no parameters), {PATH_LENGTH}, or one of the "
                                             f"scene's numbers [{', '.join(sorted(FUNCTIONS))}]"))
    if problems:
        raise InputError(problems)

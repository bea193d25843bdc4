"""What the `backtrack` strategy knows: real objects with their values and facts, the
sampler instances and their calls, and the roles of configurations in the domain's actions."""

from __future__ import annotations

import itertools
import logging
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

from envmanip_tamp.samplers.registry import SamplerEntry, registry
from envmanip_tamp.strategies.domain_terms import PATH_LENGTH, ROBOT_AT
from envmanip_tamp.strategies.streams import (
    ConfValue,
    GraspValue,
    PathValue,
    PoseValue,
    StreamWorld,
)
from envmanip_tamp.strategies.task_graph_model import TaskGraph
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.problem import GroundAtom

log = logging.getLogger(__name__)

START, GOAL = "q0", "qG"
"""The names of the start and goal configurations."""


@dataclass(frozen=True, slots=True)
class Instance:
    """A sampler applied to input objects: ``sampler`` (its declaration) and ``inputs``."""

    sampler: m.SamplerDecl
    inputs: tuple[str, ...]

    @property
    def key(self) -> tuple[str, tuple[str, ...]]:
        return (self.sampler.name, self.inputs)

    def __str__(self) -> str:
        return f"{self.sampler.name}({' '.join(self.inputs)})"


@dataclass
class Knowledge:
    """The real objects, their values and facts, and the bookkeeping of sampler calls;
    ``samplers`` is the sampler registry it reads (default: `registry()`, the shipped
    samplers and the plugins')."""

    domain: m.Domain
    world: StreamWorld
    roles: Roles
    values: dict[str, object] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    facts: set[GroundAtom] = field(default_factory=set)
    numeric: dict[tuple[str, ...], float] = field(default_factory=dict)
    init: set[GroundAtom] = field(default_factory=set)
    calls: dict[tuple, int] = field(default_factory=dict)
    failed: dict[tuple, int] = field(default_factory=dict)
    outputs: dict[tuple, list[tuple]] = field(default_factory=dict)
    sources: set[str] = field(default_factory=set)
    targets: set[str] = field(default_factory=set)
    initial_pose: dict[str, str] = field(default_factory=dict)
    origin: dict[str, tuple] = field(default_factory=dict)
    graph: TaskGraph | None = None
    node: dict[str, str] = field(default_factory=dict)
    movables: frozenset[str] = frozenset()
    samplers: Mapping[str, SamplerEntry] = field(default_factory=registry)
    _counter: Iterator[int] = field(default_factory=lambda: itertools.count(1))

    def entry(self, name: str) -> SamplerEntry:
        """The registry entry of sampler ``name``; `KeyError` lists the known ones (a domain
        that passed ``envmanip check`` declares registered samplers only)."""
        try:
            return self.samplers[name]
        except KeyError:
            raise KeyError(f"unknown sampler {name!r}; known: {', '.join(sorted(self.samplers))}") from None

    # -- objects --
    def add(self, prefix: str, kind: str, value: object) -> str:
        name = f"{prefix}{next(self._counter)}"
        self.values[name] = value
        self.types[name] = kind
        if kind == "path":
            self.numeric[(PATH_LENGTH, name)] = float(value.length_m)
            for pose_name, pose in self._poses():
                self._test_collision(name, value, pose_name, pose)
        elif kind == "pose":
            for path_name, path in self._paths():
                self._test_collision(path_name, path, name, value)
        return name

    def _poses(self):
        return [(n, v) for n, v in self.values.items() if self.types[n] == "pose"]

    def _paths(self):
        return [(n, v) for n, v in self.values.items() if self.types[n] == "path"]

    def _test_collision(self, path_name: str, path: PathValue, pose_name: str, pose: PoseValue) -> None:
        for decl in self.domain.samplers:
            if decl.kind != "test":
                continue
            if (pose.obj, pose.pose) in path.free_of:
                continue  # the sampler made the path around the object standing there
            if self.entry(decl.name).load()(self.world, path, pose.obj, pose):
                binding = dict(zip((v.name for v in decl.inputs), (path_name, pose.obj, pose_name)))
                for atom in decl.certified:
                    self.facts.add((atom.predicate, *(binding.get(a, a) for a in atom.args)))

    # -- sampler calls --
    def offered(self, key: tuple, level: int) -> bool:
        """Whether instance ``key`` may be called (again) at ``level``."""
        allowed = level * self.entry(key[0]).retry.calls_per_level
        return self.calls.get(key, 0) < allowed and self.failed.get(key) != level

    def evaluate(self, instance: Instance, context: dict, level: int, **extra) -> tuple[str, ...] | None:
        """Call the sampler on real inputs in ``context``; the new real outputs, or None."""
        key = instance.key
        attempt = self.calls.get(key, 0)
        self.calls[key] = attempt + 1
        entry = self.entry(instance.sampler.name)
        if entry.retry.attempts_per_object:
            # retries escalate per object and pose, whichever stance they start from
            attempt = sum(n for (name, inputs), n in self.calls.items()
                          if name == key[0] and inputs[:2] == key[1][:2]) - 1
        stream = entry.load()
        values = [self.values[n] for n in instance.inputs]
        previous = self.outputs.setdefault(key, [])
        kwargs = dict(extra)
        if entry.retry.avoid_previous:
            kwargs["previous"] = [tuple(self.values[n] for n in out) for out in previous]
        outcome = stream(self.world, values, context, attempt=attempt, **kwargs)
        if not outcome.ok:
            self.failed[key] = level
            log.debug("%s failed: %s", instance, outcome)
            return None
        names = []
        for var, value in zip(instance.sampler.outputs, outcome.value):
            names.append(self.add(PREFIX[var.type], var.type, value))
        inputs = instance.inputs
        if entry.inputs.grasp_grouped:
            inputs = self._chosen_grasp(inputs, outcome.value[0])
        binding = dict(zip((v.name for v in instance.sampler.inputs), inputs))
        binding.update(zip((v.name for v in instance.sampler.outputs), names))
        for atom in instance.sampler.certified:
            self.facts.add((atom.predicate, *(binding.get(a, a) for a in atom.args)))
        self._roles(instance.sampler, binding)
        previous.append(tuple(names))
        for name in names:
            self.origin[name] = key
            if self.types[name] == "conf" and instance.inputs[0] in self.movables:
                self.node[name] = instance.inputs[0]
        log.debug("%s -> %s", instance, " ".join(names))
        return tuple(names)

    def alternatives(self, instance: Instance, level: int) -> list[tuple]:
        """The instances of the same stance search for the object's other grasps that are
        still offered: one search covers them all."""
        obj, pose, grasp = instance.inputs
        grasps = sorted(f[2] for f in self.facts if f[0] == "grasp-of" and f[1] == obj and f[2] != grasp)
        keys = [(instance.sampler.name, (obj, pose, g)) for g in grasps]
        return [key for key in keys if self.offered(key, level)]

    def _chosen_grasp(self, inputs: tuple[str, ...], conf: ConfValue) -> tuple[str, ...]:
        """A stance search over several grasps certifies the grasp it chose."""
        obj, pose, _grasp = inputs
        for name, value in self.values.items():
            if (isinstance(value, GraspValue) and value.obj == obj
                    and value.spec.name == conf.stance.grasp.name):
                return (obj, pose, name)
        return inputs

    def _roles(self, decl: m.SamplerDecl, binding: dict[str, str]) -> None:
        """Configurations the robot can be at after an action (walk sources) and ones an
        action needs it at (walk targets), from the certified facts' argument places."""
        for atom in decl.certified:
            for place, arg in enumerate(atom.args):
                name = binding.get(arg)
                if name is not None and self.types.get(name) == "conf":
                    assign_role(self.roles, atom.predicate, place, name, self.sources, self.targets)

    def forget(self, names: set[str]) -> None:
        """Drop every fact about the objects ``names`` (values found wanting)."""
        self.facts = {f for f in self.facts if not names & set(f[1:])}


def assign_role(roles: Roles, predicate: str, place: int, conf: str, sources: set[str],
                targets: set[str]) -> None:
    """File configuration ``conf``, at ``place`` of a certified ``predicate`` fact, among the
    walk sources or targets (a source is never a target: actions reach it themselves)."""
    role = roles.places.get((predicate, place))
    if role == "source":
        sources.add(conf)
        targets.discard(conf)
    elif role == "target" and conf not in sources:
        targets.add(conf)


PREFIX = {"conf": "q", "pose": "p", "path": "t", "traj": "tr", "grasp": "g"}


@dataclass(frozen=True, slots=True)
class Roles:
    """What the domain's actions say about configurations.

    Attributes:
        places: for a (certified predicate, argument place), ``target`` if an action needs
            the robot at a configuration there (its ``robot-at`` precondition), ``source``
            if an action leaves the robot there (its ``robot-at`` effect).
        connectors: the samplers whose facts let a *walk* (an action moving the robot
            between two configurations that are both inputs of one sampler) connect a
            source to a target; they are instantiated for source-target pairs only.
    """

    places: dict[tuple[str, int], str]
    connectors: frozenset[str]


def derive_roles(domain: m.Domain) -> Roles:
    """The `Roles` of ``domain``'s actions."""
    by_predicate = {a.predicate: s for s in domain.samplers if s.kind == "sampler" for a in s.certified}
    places: dict[tuple[str, int], str] = {}
    connectors: set[str] = set()
    for action in domain.actions:
        pre = list(_atoms(action.precondition))
        needs = {a.args[0] for a in pre if a.predicate == ROBOT_AT}
        leaves = {e.atom.args[0] for e in m.iter_effects(action.effects)
                  if isinstance(e, m.AddEffect) and e.atom.predicate == ROBOT_AT} - needs
        certified = [a for a in pre if a.predicate in by_predicate]
        walk = _walk_connector(certified, by_predicate, needs, leaves)
        if walk is not None:
            connectors.add(walk.name)
            continue
        for atom in certified:
            for place, arg in enumerate(atom.args):
                if arg in leaves:
                    places[(atom.predicate, place)] = "source"
                elif arg in needs:
                    places.setdefault((atom.predicate, place), "target")
    return Roles(places, frozenset(connectors))


def _walk_connector(certified: list[m.Atom], by_predicate: dict[str, m.SamplerDecl], needs: set[str],
                    leaves: set[str]) -> m.SamplerDecl | None:
    """The (last) sampler certifying one of an action's preconditions ``certified`` whose
    inputs hold both the configurations the action needs the robot at and those it leaves
    it at: the action is then a walk that sampler connects."""
    walk = None
    for atom in certified:
        decl = by_predicate[atom.predicate]
        inputs = {v.name for v in decl.inputs}
        given = {arg for arg, place in zip(atom.args, _places(decl, atom)) if place in inputs}
        if needs and leaves and needs | leaves <= given:
            walk = decl
    return walk


def _places(decl: m.SamplerDecl, atom: m.Atom) -> list[str]:
    """For each argument of an action's atom, the variable of ``decl``'s certified atom of
    the same predicate at that place."""
    for mine in decl.certified:
        if mine.predicate == atom.predicate:
            return list(mine.args)
    return [""] * len(atom.args)


def _atoms(formula: m.Formula) -> Iterator[m.Atom]:
    """The positive atoms of a conjunction."""
    if isinstance(formula, m.Atom):
        yield formula
    elif isinstance(formula, m.And):
        for part in formula.parts:
            yield from _atoms(part)

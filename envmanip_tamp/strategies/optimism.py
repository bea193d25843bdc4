"""The optimistic layer of the `backtrack` strategy: for every sampler instance still
offered, objects standing for the values it might produce, with its certified facts."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass, field

from envmanip_tamp.samplers.base import stop_if_past
from envmanip_tamp.samplers.registry import SamplerEntry
from envmanip_tamp.strategies.domain_terms import PATH_LENGTH
from envmanip_tamp.strategies.knowledge import PREFIX, Instance, Knowledge, assign_role
from envmanip_tamp.strategies.streams import (
    ConfValue,
    GraspValue,
    PoseValue,
)
from envmanip_tamp.strategies.task_graph_model import TaskGraph
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.problem import GroundAtom

MAX_DEPTH = 3
"""Optimistic values made from optimistic values, at most this many sampler calls deep
(stance -> displacement -> release is three)."""


@dataclass
class Layer:
    """The optimistic objects of one search: names -> types, facts, numeric facts, and
    for each object the instance and output index that would make it."""

    objects: dict[str, str] = field(default_factory=dict)
    facts: set[GroundAtom] = field(default_factory=set)
    numeric: dict[tuple[str, ...], float] = field(default_factory=dict)
    producer: dict[str, tuple[Instance, int]] = field(default_factory=dict)
    made: dict[tuple, list[str]] = field(default_factory=dict)


def optimistic_layer(k: Knowledge, level: int, deadline: float | None = None) -> Layer:
    """Optimistic outputs of every sampler instance still offered at ``level``, up to
    `MAX_DEPTH` sampler calls deep. ``deadline`` (``time.perf_counter()``) is checked between
    samplers (`envmanip_tamp.samplers.base.TimeLimitReached`)."""
    build = _LayerBuild(k, level)
    for d in range(1, MAX_DEPTH + 1):
        for decl in k.domain.samplers:
            if decl.kind != "sampler":
                continue
            entry = k.entry(decl.name)  # `check_domain_samplers` has made sure it is registered
            stop_if_past(deadline, "making the optimistic sampler outputs")
            build.sampler(decl, entry, d)
    return build.layer


class _LayerBuild:
    """The state of `optimistic_layer`: the layer so far, and what is known of every object,
    given and optimistic: its type, how deep it was made, where it stands, whose it is."""

    def __init__(self, k: Knowledge, level: int) -> None:
        self.k, self.level = k, level
        self.layer = Layer()
        self.depth: dict[str, int] = {}
        self.counter = itertools.count(1)
        self.types = dict(k.types)
        self.facts = set(k.facts)
        self.sources, self.targets = set(k.sources), set(k.targets)
        self.position = {n: v.pose for n, v in k.values.items() if isinstance(v, ConfValue)}
        self.owner = {n: v.obj for n, v in k.values.items() if isinstance(v, (PoseValue, GraspValue))}
        self.made_by: dict[str, tuple] = dict(k.origin)
        self.node = dict(k.node)
        self.grouped: set[tuple[str, ...]] = set()

    def sampler(self, decl: m.SamplerDecl, entry: SamplerEntry, d: int) -> None:
        """The optimistic outputs of every offered instance of sampler ``decl`` at depth ``d``."""
        k = self.k
        pairs = (self.sources, self.targets) if decl.name in k.roles.connectors else None
        for inputs in _input_bindings(k.domain, decl, entry, self.types, self.facts, self.depth, d - 1,
                                      self.owner, pairs, k.initial_pose, self.made_by):
            inst = Instance(decl, inputs)
            if self._offered(inst, entry, inputs, pairs):
                self._make(inst, entry, d)

    def _offered(self, inst: Instance, entry: SamplerEntry, inputs: tuple[str, ...], pairs) -> bool:
        if not self.k.offered(inst.key, self.level):
            return False
        if pairs is not None and not _adjacent(self.k.graph, self.node, inputs, self.level):
            return False
        if entry.inputs.grasp_grouped:
            # one search covers all of an object's grasps: offer one optimistic stance
            if inputs[:2] in self.grouped:
                return False
            self.grouped.add(inputs[:2])
        return True

    def _make(self, inst: Instance, entry: SamplerEntry, d: int) -> None:
        decl, inputs, layer = inst.sampler, inst.inputs, self.layer
        names = [f"#{PREFIX[v.type]}{next(self.counter)}" for v in decl.outputs]
        layer.made[inst.key] = names
        binding = dict(zip((v.name for v in decl.inputs), inputs))
        binding.update(zip((v.name for v in decl.outputs), names))
        for i, (var, name) in enumerate(zip(decl.outputs, names)):
            self.types[name] = layer.objects[name] = var.type
            self.depth[name] = d
            layer.producer[name] = (inst, i)
            self.made_by[name] = inst.key
            if var.type == "path":
                layer.numeric[(PATH_LENGTH, name)] = (_estimate(self.k.graph, self.node, inputs, self.position)
                                                      if entry.path_estimate == "walk" else 0.0)
            elif var.type in ("pose", "grasp"):
                self.owner[name] = inputs[0]
            elif var.type == "conf" and inputs[0] in self.k.movables:
                self.node[name] = inputs[0]
        for atom in decl.certified:
            self._certify(atom, binding, names, inputs)

    def _certify(self, atom, binding: dict[str, str], names: list[str], inputs: tuple[str, ...]) -> None:
        fact = (atom.predicate, *(binding.get(a, a) for a in atom.args))
        self.facts.add(fact)
        self.layer.facts.add(fact)
        for place, arg in enumerate(fact[1:]):
            if arg not in names or self.types.get(arg) != "conf":
                continue
            assign_role(self.k.roles, atom.predicate, place, arg, self.sources, self.targets)
            proxy = _proxy(self.k, inputs, self.position)
            if proxy is not None:
                self.position.setdefault(arg, proxy)


def _proxy(k: Knowledge, inputs: tuple[str, ...], position: dict):
    """An estimated position of an optimistic configuration: that of a configuration
    among the instance's inputs, else where an input pose's object stands."""
    for name in inputs:
        if name in position:
            return position[name]
    for name in inputs:
        value = k.values.get(name)
        if isinstance(value, PoseValue):
            return value.pose
    return None


def _adjacent(graph: TaskGraph | None, node: dict[str, str], inputs: tuple[str, ...], level: int) -> bool:
    """Whether an optimistic walk between two configurations is offered: at the first
    level only where the task graph joins their nodes (the objects they stand by, the
    start, the goal: paper V, from the free-space regions), later everywhere."""
    if graph is None or level > 1:
        return True
    a, b = (node.get(n) for n in inputs)
    return a is None or b is None or a == b or graph.graph.has_edge(a, b)


def _estimate(graph: TaskGraph | None, node: dict[str, str], inputs: tuple[str, ...], position: dict) -> float:
    """An estimate of an optimistic walk's length (m): the task graph's walking distance
    between the nodes of its two configurations (a geodesic round the fixed geometry), else
    the straight distance between their positions when known, else 0."""
    if len(inputs) != 2:
        return 0.0
    a, b = (node.get(n) for n in inputs)
    if graph is not None and a is not None and b is not None and a != b and graph.graph.has_edge(a, b):
        return float(graph.graph.edges[a, b]["walk"])
    known = [position[n] for n in inputs if n in position]
    return known[0].distance_to(known[1]) if len(known) == 2 else 0.0


def _input_bindings(domain: m.Domain, decl: m.SamplerDecl, entry: SamplerEntry, types: dict[str, str],
                    facts: set[GroundAtom],
                    depth: dict[str, int], at_depth: int, owner: dict[str, str],
                    pairs: tuple[set[str], set[str]] | None, initial_pose: dict[str, str],
                    made_by: dict[str, tuple]) -> Iterator[tuple[str, ...]]:
    """Input tuples of ``decl`` whose deepest input is ``at_depth`` deep and whose
    ``:domain`` facts hold, restricted to meaningful ones: poses and grasps of the object
    given, an object moved from where it stands in the scene (each object is displaced
    once at most), walks from a source to a target configuration (``pairs``), a release
    where the displacement put the object.

    A ``:domain`` atom that mentions every input gives the tuples directly (a join on its
    facts); otherwise the inputs are enumerated by type, a pose or grasp only among those
    of the object already chosen."""
    names = [v.name for v in decl.inputs]
    for atom in decl.domain:
        if set(names) <= set(atom.args):
            places = [atom.args.index(n) for n in names]
            for fact in sorted(f for f in facts if f[0] == atom.predicate and len(f) == len(atom.args) + 1):
                combo = tuple(fact[1 + i] for i in places)
                if _admissible(domain, decl, entry, combo, facts, depth, at_depth, types, owner, initial_pose,
                               made_by):
                    yield combo
            return
    by_type: dict[str, list[str]] = {}
    for name, kind in types.items():
        by_type.setdefault(kind, []).append(name)
    owned: dict[str, list[str]] = {}
    for name, obj in owner.items():
        owned.setdefault(obj, []).append(name)
    pools = [sorted(n for t, ns in by_type.items() if domain.is_subtype(t, var.type) for n in ns)
             for var in decl.inputs]
    if pairs is not None:
        pools = [sorted(pairs[0] & set(pools[0])), sorted(pairs[1] & set(pools[1]))]

    same = entry.inputs.same_call

    def extend(prefix: tuple[str, ...]) -> Iterator[tuple[str, ...]]:
        i = len(prefix)
        if i == len(pools):
            if _admissible(domain, decl, entry, prefix, facts, depth, at_depth, types, owner, initial_pose,
                           made_by):
                yield prefix
            return
        pool = pools[i]
        obj = next((n for n in prefix if domain.has_type(types.get(n, "")) and
                    domain.is_subtype(types[n], "movable")), None)
        if obj is not None and decl.inputs[i].type in ("pose", "grasp"):
            mine = set(owned.get(obj, ()))
            pool = [n for n in pool if n in mine]
        elif same is not None and i == same[1]:
            pool = [n for n in pool if made_by.get(n) is not None and made_by.get(n) == made_by.get(prefix[same[0]])]
        for name in pool:
            yield from extend((*prefix, name))

    yield from extend(())


def _admissible(domain: m.Domain, decl: m.SamplerDecl, entry: SamplerEntry, combo: tuple[str, ...],
                facts: set[GroundAtom],
                depth: dict[str, int], at_depth: int, types: dict[str, str], owner: dict[str, str],
                initial_pose: dict[str, str], made_by: dict[str, tuple]) -> bool:
    if max((depth.get(n, 0) for n in combo), default=0) != at_depth or len(set(combo)) != len(combo):
        return False
    binding = dict(zip((v.name for v in decl.inputs), combo))
    if not all((a.predicate, *(binding.get(x, x) for x in a.args)) in facts for a in decl.domain):
        return False
    return _meaningful(domain, entry, combo, types, owner, initial_pose, made_by)


def _meaningful(domain: m.Domain, entry: SamplerEntry, combo: tuple[str, ...], types: dict[str, str],
                owner: dict[str, str], initial_pose: dict[str, str], made_by: dict[str, tuple]) -> bool:
    objects = [n for n in combo if domain.has_type(types.get(n, "")) and domain.is_subtype(types[n], "movable")]
    obj = objects[0] if objects else None
    if any(types.get(n) in ("pose", "grasp") and owner.get(n) != obj for n in combo):
        return False
    rule = entry.inputs
    if rule.scene_pose is not None and combo[rule.scene_pose] != initial_pose.get(obj):
        return False
    if rule.same_call is not None:
        a, b = (made_by.get(combo[i]) for i in rule.same_call)
        return a is not None and a == b
    return True

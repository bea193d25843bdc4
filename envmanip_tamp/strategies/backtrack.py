"""The `backtrack` strategy: a generic task-and-motion search over the domain's actions.

It plans with the PDDL domain itself (walk, grasp, displace, release and whatever a
project's domain adds), not with the task graph, so it also solves problems the graph
cannot: an object moved only to make room for another (non-monotone problems). In the
spirit of PDDLStream's focused and adaptive algorithms (Garrett et al., ICAPS 2018/2020):

1. **Knowledge.** Real objects carry values (`streams`): the start and goal
   configurations, each object's pose and grasps, and what samplers made so far. Their
   facts are the problem's static facts; the ``footprint-collision`` test is evaluated
   for every real path against every real object pose (``path-collides``), so the
   symbolic layer knows which objects block which walks.
2. **Optimism.** For every sampler instance whose inputs exist (real, or optimistic up to
   `MAX_DEPTH` levels) and that has not used its calls of this *level*, optimistic output
   objects ("#3") stand for values the sampler might produce, with its certified facts.
   Optimistic paths cross no object; their length is the straight distance between the
   configurations' estimated positions (a lower bound, so that skeletons come in an
   optimistic cost order).
3. **Skeleton.** A* over real and optimistic facts, under the chosen cost criterion, gives
   the cheapest plan skeleton.
4. **Binding.** The skeleton's optimistic values are bound lazily, in plan order, by
   calling the samplers in the state each action is taken in (where the objects stand
   then). A sampler that fails, or a value that makes a later action inapplicable, ends
   the binding. What was learned (new real facts, used-up instances) is kept either way,
   and the search runs again: a skeleton made of real values only, the cheapest of all
   skeletons under the optimistic lower bounds, is the plan once its whole-body motions
   are checked against the objects where they stand at each step.
5. **Levels.** When no skeleton remains, every sampler instance gets one more call (and a
   retry samples differently: another stance, another place, the displacement against
   fixed geometry only), up to `MAX_LEVEL`; the search stops at the time limit.

Cheap samplers with real inputs (standing locations of the objects where they stand,
walks from the start to them) are evaluated at once, so that the skeletons see real
positions and real blocking facts from the first search.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

from envmanip_tamp.plan.model import DisplaceStep, GraspStep, ReleaseStep, Step, WalkStep
from envmanip_tamp.samplers.walking_path import GoalRegion, path_exists_proof
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.samplers.base import TimeLimitReached
from envmanip_tamp.strategies.refine import TIME_LIMIT, Refinement, past
from envmanip_tamp.strategies.streams import (
    STREAMS, TESTS, ConfValue, GraspValue, PathValue, PoseValue, StreamWorld, TrajValue, motion_valid,
)
from envmanip_tamp.strategies.task_graph import StrategyResult
from envmanip_tamp.strategies.task_graph_model import GOAL as GOAL_NODE
from envmanip_tamp.strategies.task_graph_model import START as START_NODE
from envmanip_tamp.strategies.task_graph_model import TaskGraph, build_task_graph
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.costs import cost_criterion
from envmanip_tamp.symbolic.problem import GroundAtom, Problem
from envmanip_tamp.symbolic.search import plan_search
from envmanip_tamp.symbolic.state import State
from envmanip_tamp.symbolic.successors import GroundAction, Task

log = logging.getLogger(__name__)

MAX_DEPTH = 3
"""Optimistic values made from optimistic values, at most this many sampler calls deep
(stance -> displacement -> release is three)."""
MAX_LEVEL = 6
"""Calls per sampler instance at most (each level adds one); the time limit usually ends
the search first."""
CALLS_PER_LEVEL = {"standing-location": 3}
"""Calls per level of the samplers cheap enough to retry more often than once a level
(another stance when the reach from one fails)."""
PER_OBJECT_ATTEMPTS = ("displacing-location",)
"""Samplers whose retries count per object and pose rather than per instance (a new stance
makes a new instance; the place search should still try its next mode)."""
MAX_ROUNDS = 400
"""Skeletons searched at most (a safety net: each round spends at least one sampler call)."""
MAX_EXPANSIONS = 50_000
"""States one skeleton search may expand."""
START, GOAL = "q0", "qG"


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


class _BindingFailed(Exception):
    """Binding a skeleton stopped (a sampler failed or an action became inapplicable)."""


@dataclass
class _Layer:
    """The optimistic objects of one search: names -> types, facts, numeric facts, and
    for each object the instance and output index that would make it."""

    objects: dict[str, str] = field(default_factory=dict)
    facts: set[GroundAtom] = field(default_factory=set)
    numeric: dict[tuple[str, ...], float] = field(default_factory=dict)
    producer: dict[str, tuple[Instance, int]] = field(default_factory=dict)
    made: dict[tuple, list[str]] = field(default_factory=dict)


@dataclass
class Knowledge:
    """The real objects, their values and facts, and the bookkeeping of sampler calls."""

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
    _counter: Iterator[int] = field(default_factory=lambda: itertools.count(1))

    # -- objects --
    def add(self, prefix: str, kind: str, value: object) -> str:
        name = f"{prefix}{next(self._counter)}"
        self.values[name] = value
        self.types[name] = kind
        if kind == "path":
            self.numeric[("path-length", name)] = float(value.length_m)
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
            if decl.kind != "test" or decl.name not in TESTS:
                continue
            if (pose.obj, pose.pose) in path.free_of:
                continue  # the sampler made the path around the object standing there
            if TESTS[decl.name](self.world, path, pose.obj, pose):
                binding = dict(zip((v.name for v in decl.inputs), (path_name, pose.obj, pose_name)))
                for atom in decl.certified:
                    self.facts.add((atom.predicate, *(binding.get(a, a) for a in atom.args)))

    # -- sampler calls --
    def offered(self, key: tuple, level: int) -> bool:
        """Whether instance ``key`` may be called (again) at ``level``."""
        allowed = level * CALLS_PER_LEVEL.get(key[0], 1)
        return self.calls.get(key, 0) < allowed and self.failed.get(key) != level

    def evaluate(self, instance: Instance, context: dict, level: int, **extra) -> tuple[str, ...] | None:
        """Call the sampler on real inputs in ``context``; the new real outputs, or None."""
        key = instance.key
        attempt = self.calls.get(key, 0)
        self.calls[key] = attempt + 1
        if instance.sampler.name in PER_OBJECT_ATTEMPTS:
            # retries escalate per object and pose, whichever stance they start from
            attempt = sum(n for (name, inputs), n in self.calls.items()
                          if name == key[0] and inputs[:2] == key[1][:2]) - 1
        stream = STREAMS[instance.sampler.name]
        values = [self.values[n] for n in instance.inputs]
        previous = self.outputs.setdefault(key, [])
        kwargs = dict(extra)
        if instance.sampler.name in ("standing-location", "displacing-location"):
            kwargs["previous"] = [tuple(self.values[n] for n in out) for out in previous]
        outcome = stream(self.world, values, context, attempt=attempt, **kwargs)
        if not outcome.ok:
            self.failed[key] = level
            log.debug("%s failed: %s", instance, outcome)
            return None
        names = []
        for var, value in zip(instance.sampler.outputs, outcome.value):
            names.append(self.add(_PREFIX[var.type], var.type, value))
        inputs = instance.inputs
        if instance.sampler.name == "standing-location":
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
        obj, pose, grasp = inputs
        for name, value in self.values.items():
            if isinstance(value, GraspValue) and value.obj == obj and value.spec.name == conf.stance.grasp.name:
                return (obj, pose, name)
        return inputs

    def _roles(self, decl: m.SamplerDecl, binding: dict[str, str]) -> None:
        """Configurations the robot can be at after an action (walk sources) and ones an
        action needs it at (walk targets), from the certified facts' argument places."""
        for atom in decl.certified:
            for place, arg in enumerate(atom.args):
                name = binding.get(arg)
                if name is None or self.types.get(name) != "conf":
                    continue
                role = self.roles.places.get((atom.predicate, place))
                if role == "source":
                    self.sources.add(name)
                    self.targets.discard(name)
                elif role == "target" and name not in self.sources:
                    self.targets.add(name)


_PREFIX = {"conf": "q", "pose": "p", "path": "t", "traj": "tr", "grasp": "g"}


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
        needs = {a.args[0] for a in pre if a.predicate == "robot-at"}
        leaves = {e.atom.args[0] for e in m.iter_effects(action.effects)
                  if isinstance(e, m.AddEffect) and e.atom.predicate == "robot-at"} - needs
        certified = [a for a in pre if a.predicate in by_predicate]
        walk = None
        for atom in certified:
            decl = by_predicate[atom.predicate]
            inputs = {v.name for v in decl.inputs}
            given = {arg for arg, place in zip(atom.args, _places(decl, atom)) if place in inputs}
            if needs and leaves and needs | leaves <= given:
                walk = decl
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


# --- the strategy ---------------------------------------------------------------------------

DISPLACEMENT_PENALTY_M = 0.5
"""Under ``distance``, the skeleton search charges each displacement this many metres of
walking (the plan reports the true distance): sampled walks are several per cent longer
than the shortest ones, and a displacement that saves less than this is a manipulation
for nothing."""


@dataclass(frozen=True, slots=True)
class _SearchCost:
    """The criterion's cost vector of an action, with `DISPLACEMENT_PENALTY_M` added to
    the walking distance when it is the first term."""

    criterion: object

    def __call__(self, action: GroundAction) -> tuple[float, ...]:
        vector = self.criterion(action)
        if self.criterion.fluents[0] == "walk-distance" and action.increments.get("displacements"):
            return (vector[0] + DISPLACEMENT_PENALTY_M * action.increments["displacements"], *vector[1:])
        return vector

    @property
    def fluents(self) -> tuple[str, ...]:
        return self.criterion.fluents

    @property
    def zero(self) -> tuple[float, ...]:
        return self.criterion.zero


EAGER_AT_START = False
"""Whether the cheap samplers are called for every object before the first search (real
positions for the first skeletons) or only as skeletons need them (the task graph's
walking distances already order the first skeletons well)."""
EAGER = ("standing-location",)
"""Samplers cheap enough to call at once for every instance with real inputs (besides the
walks from the start, see `_eager`)."""


def solve_backtrack(ctx: PlanningContext, cost: str, *, deadline: float) -> StrategyResult:
    """Plan with the generic search under ``cost``; stop at ``deadline`` (``perf_counter``)."""
    scene = ctx.scene
    if past(deadline):
        return StrategyResult("timeout", f"{TIME_LIMIT} before planning", None)
    everything = tuple(obj.name for obj in scene.movable)
    try:
        proof = path_exists_proof(ctx.walking, scene.start, GoalRegion.of_goal(scene.goal), ignore=everything,
                                  cache=ctx.cache, deadline=deadline)
    except TimeLimitReached as stop:
        return StrategyResult("timeout", f"{TIME_LIMIT} {str(stop).removeprefix(TIME_LIMIT).strip()}", None)
    if proof.no_path:
        return StrategyResult("unsolvable", f"disconnected: even with every movable object removed, {proof.detail}",
                              None)
    if ctx.domain is None:
        raise ValueError("the backtrack strategy needs the planning context's domain (ctx.domain)")
    criterion = _SearchCost(cost_criterion(cost))
    try:
        graph = build_task_graph(scene, deadline=deadline)
        with ctx.collision.saved():
            return _search(ctx, ctx.domain, criterion, deadline, graph)
    except TimeLimitReached as stop:
        return StrategyResult("timeout", f"{TIME_LIMIT} {str(stop).removeprefix(TIME_LIMIT).strip()}", None)


def _initial_knowledge(ctx: PlanningContext, domain: m.Domain, deadline: float | None = None) -> Knowledge:
    scene = ctx.scene
    k = Knowledge(domain, StreamWorld(ctx, deadline), derive_roles(domain),
                  movables=frozenset(o.name for o in scene.movable))
    k.values[START], k.types[START] = ConfValue(scene.start), "conf"
    k.values[GOAL], k.types[GOAL] = ConfValue(scene.goal.pose(scene.start.yaw), goal=True), "conf"
    k.sources.add(START)
    k.targets.add(GOAL)
    k.node.update({START: START_NODE, GOAL: GOAL_NODE})
    k.init |= {("robot-at", START), ("hand-empty",)}
    for obj in scene.movable:
        k.types[obj.name] = obj.type.name
        k.values[obj.name] = obj.name
        k.numeric[("mass", obj.name)] = float(obj.mass)
        k.numeric[("workload-factor", obj.name)] = float(obj.type.workload_factor)
        pose = k.add("p", "pose", PoseValue(obj.name, obj.pose))
        k.initial_pose[obj.name] = pose
        k.init.add(("object-at", obj.name, pose))
        for spec in obj.type.grasps:
            g = k.add("g", "grasp", GraspValue(obj.name, spec))
            k.facts.add(("grasp-of", obj.name, g))
    return k


def _search(ctx: PlanningContext, domain: m.Domain, criterion, deadline: float,
            graph: TaskGraph | None = None) -> StrategyResult:
    k = _initial_knowledge(ctx, domain, deadline)
    k.graph = graph
    if graph is not None:
        k.world.regions = graph.grid
        k.world.initial = {obj.name: obj.pose for obj in ctx.scene.movable}
    initial = {obj.name: obj.pose for obj in ctx.scene.movable}
    level = 1
    if EAGER_AT_START:
        _eager(k, initial, level, deadline)
    for round_ in range(MAX_ROUNDS):
        if past(deadline):
            return StrategyResult("timeout", f"{TIME_LIMIT} after {round_} skeleton(s), level {level}", None)
        layer = _optimistic(k, level)
        problem = Problem(domain, {**k.types, **layer.objects}, frozenset(k.init | k.facts | layer.facts),
                          {**k.numeric, **layer.numeric}, m.Atom("robot-at", (GOAL,)), source="<backtrack>")
        result = plan_search(problem, criterion, heuristic="hmax", max_expansions=MAX_EXPANSIONS)
        if result.plan is None:
            if level >= MAX_LEVEL:
                return StrategyResult("unsolvable", f"no plan: no skeleton binds within {MAX_LEVEL} sampler calls "
                                                    f"per instance ({round_} skeleton(s) tried; {result.reason})",
                                      None)
            level += 1
            log.info("no skeleton at level %d: level %d", level - 1, level)
            continue
        log.info("round %d, level %d: skeleton %s", round_, level, " ".join(map(str, result.plan)))
        optimistic = any(a.startswith("#") for action in result.plan for a in action.args)
        try:
            bound, contexts = _bind(k, layer, result.plan, level, deadline)
            if optimistic:
                continue  # bound: search again, the real plan competes with the other skeletons
            _accept(k, bound, contexts)
            refinement = _refinement(k, bound)
            _validated(ctx, k, bound, refinement)
        except _BindingFailed as why:
            log.info("binding failed: %s", why)
            if past(deadline):
                return StrategyResult("timeout", f"{TIME_LIMIT} while binding a skeleton ({why})", None)
            continue
        return StrategyResult("solved", None, refinement)
    return StrategyResult("timeout", f"gave up after {MAX_ROUNDS} skeletons", None)


def _eager(k: Knowledge, context: dict, level: int, deadline: float) -> None:
    """Evaluate the cheap samplers at once: a standing location for each object where it
    stands (one search over all its grasps, certifying the grasp it picks), then walks
    from the start to every target configuration."""
    for decl in k.domain.samplers:
        if decl.name not in EAGER or decl.kind != "sampler":
            continue
        for obj in k.world.ctx.scene.movable:
            if past(deadline):
                return
            grasps = sorted(f[2] for f in k.facts if f[0] == "grasp-of" and f[1] == obj.name)
            pose = k.initial_pose[obj.name]
            instances = [Instance(decl, (obj.name, pose, g)) for g in grasps]
            k.evaluate(instances[0], context, level, alternatives=[k.values[g] for g in grasps[1:]])
            for other in instances[1:]:
                k.calls[other.key] = k.calls.get(other.key, 0) + 1
    for decl in k.domain.samplers:
        if decl.name not in k.roles.connectors:
            continue
        for target in sorted(k.targets):
            if past(deadline):
                return
            inst = Instance(decl, (START, target))
            if k.offered(inst.key, level):
                k.evaluate(inst, context, level)


def _optimistic(k: Knowledge, level: int) -> _Layer:
    """Optimistic outputs of every sampler instance still offered at ``level``, up to
    `MAX_DEPTH` sampler calls deep."""
    layer = _Layer()
    depth: dict[str, int] = {}
    counter = itertools.count(1)
    types = dict(k.types)
    facts = set(k.facts)
    sources, targets = set(k.sources), set(k.targets)
    position = {n: v.pose for n, v in k.values.items() if isinstance(v, ConfValue)}
    owner = {n: v.obj for n, v in k.values.items() if isinstance(v, (PoseValue, GraspValue))}
    made_by: dict[str, tuple] = dict(k.origin)
    node = dict(k.node)
    movables = k.movables
    grouped: set[tuple[str, ...]] = set()
    for d in range(1, MAX_DEPTH + 1):
        for decl in k.domain.samplers:
            if decl.kind != "sampler" or decl.name not in STREAMS:
                continue
            pairs = (sources, targets) if decl.name in k.roles.connectors else None
            for inputs in _input_bindings(k.domain, decl, types, facts, depth, d - 1, owner, pairs,
                                          k.initial_pose, made_by):
                inst = Instance(decl, inputs)
                if not k.offered(inst.key, level):
                    continue
                if pairs is not None and not _adjacent(k.graph, node, inputs, level):
                    continue
                if decl.name in EAGER:
                    # one search covers all of an object's grasps: offer one optimistic stance
                    if inputs[:2] in grouped:
                        continue
                    grouped.add(inputs[:2])
                names = [f"#{_PREFIX[v.type]}{next(counter)}" for v in decl.outputs]
                layer.made[inst.key] = names
                binding = dict(zip((v.name for v in decl.inputs), inputs))
                binding.update(zip((v.name for v in decl.outputs), names))
                for i, (var, name) in enumerate(zip(decl.outputs, names)):
                    types[name] = layer.objects[name] = var.type
                    depth[name] = d
                    layer.producer[name] = (inst, i)
                    made_by[name] = inst.key
                    if var.type == "path":
                        layer.numeric[("path-length", name)] = _estimate(k.graph, node, inputs, position)
                    elif var.type in ("pose", "grasp"):
                        owner[name] = inputs[0]
                    elif var.type == "conf" and inputs[0] in movables:
                        node[name] = inputs[0]
                for atom in decl.certified:
                    fact = (atom.predicate, *(binding.get(a, a) for a in atom.args))
                    facts.add(fact)
                    layer.facts.add(fact)
                    for place, arg in enumerate(fact[1:]):
                        if arg not in names or types.get(arg) != "conf":
                            continue
                        role = k.roles.places.get((atom.predicate, place))
                        if role == "source":
                            sources.add(arg)
                            targets.discard(arg)
                        elif role == "target" and arg not in sources:
                            targets.add(arg)
                        proxy = _proxy(k, inputs, position)
                        if proxy is not None:
                            position.setdefault(arg, proxy)
    return layer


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


def _input_bindings(domain: m.Domain, decl: m.SamplerDecl, types: dict[str, str], facts: set[GroundAtom],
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
                if _admissible(domain, decl, combo, facts, depth, at_depth, types, owner, initial_pose, made_by):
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

    def extend(prefix: tuple[str, ...]) -> Iterator[tuple[str, ...]]:
        i = len(prefix)
        if i == len(pools):
            if _admissible(domain, decl, prefix, facts, depth, at_depth, types, owner, initial_pose, made_by):
                yield prefix
            return
        pool = pools[i]
        obj = next((n for n in prefix if domain.has_type(types.get(n, "")) and
                    domain.is_subtype(types[n], "movable")), None)
        if obj is not None and decl.inputs[i].type in ("pose", "grasp"):
            mine = set(owned.get(obj, ()))
            pool = [n for n in pool if n in mine]
        elif decl.name == "whole-body-release" and decl.inputs[i].type == "conf" and len(prefix) > 1:
            pool = [n for n in pool if made_by.get(n) is not None and made_by.get(n) == made_by.get(prefix[1])]
        for name in pool:
            yield from extend((*prefix, name))

    yield from extend(())


def _admissible(domain: m.Domain, decl: m.SamplerDecl, combo: tuple[str, ...], facts: set[GroundAtom],
                depth: dict[str, int], at_depth: int, types: dict[str, str], owner: dict[str, str],
                initial_pose: dict[str, str], made_by: dict[str, tuple]) -> bool:
    if max((depth.get(n, 0) for n in combo), default=0) != at_depth or len(set(combo)) != len(combo):
        return False
    binding = dict(zip((v.name for v in decl.inputs), combo))
    if not all((a.predicate, *(binding.get(x, x) for x in a.args)) in facts for a in decl.domain):
        return False
    return _meaningful(domain, decl.name, combo, types, owner, initial_pose, made_by)


def _meaningful(domain: m.Domain, sampler: str, combo: tuple[str, ...], types: dict[str, str],
                owner: dict[str, str], initial_pose: dict[str, str], made_by: dict[str, tuple]) -> bool:
    objects = [n for n in combo if domain.has_type(types.get(n, "")) and domain.is_subtype(types[n], "movable")]
    obj = objects[0] if objects else None
    if any(types.get(n) in ("pose", "grasp") and owner.get(n) != obj for n in combo):
        return False
    if sampler in ("standing-location", "displacing-location"):
        return combo[1] == initial_pose.get(obj)
    if sampler == "whole-body-release":
        return made_by.get(combo[1]) is not None and made_by.get(combo[1]) == made_by.get(combo[3])
    return True


# --- binding a skeleton ---------------------------------------------------------------------


@dataclass
class _Binder:
    """Binds one skeleton: optimistic names -> real names, in plan order."""

    k: Knowledge
    layer: _Layer
    plan: Sequence[GroundAction]
    level: int
    deadline: float
    mapping: dict[str, str] = field(default_factory=dict)
    index: int = 0
    context: dict = field(default_factory=dict)

    def resolve(self, name: str) -> str:
        if not name.startswith("#"):
            return name
        if name in self.mapping:
            return self.mapping[name]
        if past(self.deadline):
            raise _BindingFailed(TIME_LIMIT)
        inst, _ = self.layer.producer[name]
        real = Instance(inst.sampler, tuple(self.resolve(n) for n in inst.inputs))
        if not self.k.offered(real.key, self.level):
            raise _BindingFailed(f"{real} has no call left at level {self.level}")
        extra: dict = {}
        covered: list[tuple] = []
        if inst.sampler.name == "displacing-location":
            extra["keep_free"] = self.later_sweeps()
            extra["moved"] = self.moved_from_now()
            extra["walked_from"] = self.walked_from()
        elif inst.sampler.name in EAGER:
            covered = self.k.alternatives(real, self.level)
            extra["alternatives"] = [self.k.values[key[1][2]] for key in covered]
        outputs = self.k.evaluate(real, self.context, self.level, **extra)
        for key in covered:
            self.k.calls[key] = self.k.calls.get(key, 0) + 1
        if outputs is None:
            raise _BindingFailed(f"{real} failed")
        if covered and not any(f[0] == "stance" and f[1:4] == real.inputs and f[4] == outputs[0]
                               for f in self.k.facts):
            raise _BindingFailed(f"{real}: the stance found is for another grasp")
        for optimistic, actual in zip(self.layer.made[inst.key], outputs):
            self.mapping[optimistic] = actual
        return self.mapping[name]

    def walked_from(self):
        """Where the robot stood before its last walk (the walk to the goal the
        displacement keeps free starts there, paper VII-A), or None."""
        for action in reversed(self.plan[:self.index]):
            if action.name == "walk":
                value = self.k.values.get(self.mapping.get(action.args[0], action.args[0]))
                return value.pose if isinstance(value, ConfValue) else None
        return None

    def moved_from_now(self) -> tuple[str, ...]:
        """The objects the skeleton displaces from the current action on."""
        return tuple(sorted({a.args[0] for a in self.plan[self.index:] if a.name == "displace"}))

    def later_sweeps(self) -> list:
        """The corridors of the real paths later actions of the skeleton take."""
        out = []
        for action in self.plan[self.index + 1:]:
            for arg in action.args:
                value = self.k.values.get(self.mapping.get(arg, arg))
                if isinstance(value, PathValue):
                    out.append(value.sweep)
                    if value.object_sweep is not None:
                        out.append(value.object_sweep)
        return out


def _bind(k: Knowledge, layer: _Layer, plan: Sequence[GroundAction], level: int,
          deadline: float) -> tuple[list[tuple[str, tuple[str, ...]]], list[dict]]:
    """The skeleton with every optimistic object replaced by a sampler's real output, each
    sampler called in the state its action is taken in; `_BindingFailed` if one fails or
    an action is not applicable with the values found."""
    binder = _Binder(k, layer, plan, level, deadline)
    checker = _Checker(k)
    bound: list[tuple[str, tuple[str, ...]]] = []
    contexts: list[dict] = []
    for index, action in enumerate(plan):
        binder.index = index
        binder.context = checker.context()
        contexts.append(binder.context)
        args = tuple(binder.resolve(a) for a in action.args)
        checker.step(action.name, args)
        bound.append((action.name, args))
    if not checker.goal_reached():
        raise _BindingFailed("the bound plan does not reach the goal")
    return bound, contexts


class _Checker:
    """Replays bound actions on the real facts with the symbolic engine."""

    def __init__(self, k: Knowledge):
        self.k = k
        self.atoms = frozenset(k.init)
        self._task: Task | None = None
        self._size = -1

    def task(self) -> Task:
        size = len(self.k.facts) + len(self.k.values)
        if self._task is None or size != self._size:
            problem = Problem(self.k.domain, dict(self.k.types), frozenset(self.k.init | self.k.facts),
                              dict(self.k.numeric), m.Atom("robot-at", (GOAL,)), source="<backtrack>")
            self._task, self._size = Task(problem), size
        return self._task

    def context(self) -> dict:
        """Where each object stands in the current state."""
        return {a[1]: self.k.values[a[2]].pose for a in self.atoms if a[0] == "object-at"}

    def step(self, name: str, args: tuple[str, ...]) -> None:
        """Apply ``(name args)`` if it is applicable in the current state, else raise."""
        task = self.task()
        state = State(self.atoms, task.initial_state.metrics)
        for action in task.applicable(state):
            if action.name == name and action.args == args:
                self.atoms = task.apply(state, action).atoms
                return
        raise _BindingFailed(f"({name} {' '.join(args)}) is not applicable with the values found")

    def goal_reached(self) -> bool:
        return ("robot-at", GOAL) in self.atoms


def _accept(k: Knowledge, bound: Sequence[tuple[str, tuple[str, ...]]], contexts: Sequence[dict]) -> None:
    """Check the whole-body motions of a bound plan against the objects where they stand
    at each step (``contexts``; a motion found in one state may be used in another); a
    motion that fails loses its facts and the plan is rejected."""
    for (name, args), context in zip(bound, contexts):
        for arg in args:
            value = k.values[arg]
            if isinstance(value, TrajValue) and not motion_valid(k.world, value, context):
                k.facts = {f for f in k.facts if arg not in f[1:]}
                raise _BindingFailed(f"the motion {arg} of ({name} ...) collides where the objects stand then")


def _validated(ctx: PlanningContext, k: Knowledge, bound: Sequence[tuple[str, tuple[str, ...]]],
               refinement: Refinement) -> None:
    """Validate the plan as `envmanip validate` would (``ctx.check_plan``); on a violation the
    values of the step at fault lose their facts and the plan is rejected."""
    if ctx.check_plan is None:
        return
    violation = ctx.check_plan(refinement)
    if violation is None:
        return
    step = getattr(violation, "step", None)
    if step is not None and 0 <= step < len(bound):
        faulty = {a for a in bound[step][1] if isinstance(k.values.get(a), (PathValue, TrajValue))}
        k.facts = {f for f in k.facts if not faulty & set(f[1:])}
    raise _BindingFailed(f"the plan fails validation: {violation}")


def _refinement(k: Knowledge, bound: Sequence[tuple[str, tuple[str, ...]]]) -> Refinement:
    """The plan steps of a bound plan and its measures."""
    steps: list[Step] = []
    displaced: list[str] = []
    walked = workload = 0.0
    for name, args in bound:
        text = "(" + " ".join((name, *args)) + ")"
        values = {a: k.values.get(a) for a in args}
        paths = [v for v in values.values() if isinstance(v, PathValue)]
        trajs = [v for v in values.values() if isinstance(v, TrajValue)]
        if name == "walk":
            steps.append(WalkStep(text, paths[0].waypoints))
            walked += paths[0].length_m
        elif name == "grasp":
            conf = next(v for v in values.values() if isinstance(v, ConfValue))
            steps.append(GraspStep(text, args[0], conf.pose.as_tuple(), tuple(map(tuple, trajs[0].motion.joints()))))
        elif name == "displace":
            obj = args[0]
            p1, p2 = k.values[args[1]], k.values[args[2]]
            carry = paths[0]
            steps.append(DisplaceStep(text, obj, p1.pose.as_tuple(), p2.pose.as_tuple(), carry.waypoints,
                                      tuple(p.as_tuple() for p in carry.object_path),
                                      tuple(map(tuple, trajs[0].motion.joints()))))
            walked += carry.length_m
            movable = k.world.ctx.scene.movable_named(obj)
            workload += movable.workload
            displaced.append(obj)
        elif name == "release":
            steps.append(ReleaseStep(text, args[0], tuple(map(tuple, trajs[0].motion.joints()))))
        else:
            raise ValueError(f"the plan model has no step for action '{name}'")
    return Refinement(tuple(steps), tuple(displaced), walked, workload)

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

Outcomes: ``solved``; ``unsolvable`` only when the complete check proves that even with
every movable object removed no walk joins start and goal (the proof's statement is the
reason); ``failed`` when the search gives up without such a proof (no skeleton left at
`MAX_LEVEL`, or `MAX_ROUNDS` skeletons tried; the reason says how far it got); ``timeout``
at the deadline.

The parts: `knowledge` (real objects, facts, sampler calls, the roles of configurations),
`optimism` (the optimistic layer), `binding` (binding a skeleton and checking the bound
plan), `streams` (the samplers bound to the world); this module runs the loop.

A first walk between configurations in different regions of the task graph's free space
(with every object where the scene puts it) goes straight to the walk round the fixed
geometry, whose crossings say what blocks it. Samplers are called only as skeletons need
them: the task graph's walking distances already order the first skeletons well.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from envmanip_tamp.samplers.base import TIME_LIMIT, TimeLimitReached, past
from envmanip_tamp.samplers.walking_path import GoalRegion, path_exists_proof
from envmanip_tamp.strategies.binding import (
    BindingFailed,
    bind_skeleton,
    check_motions,
    check_plan,
    refinement_of,
)
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.domain_terms import GOAL_PREDICATE, SceneObjects, initial_facts, moves_object
from envmanip_tamp.strategies.knowledge import GOAL, START, Knowledge, derive_roles
from envmanip_tamp.strategies.optimism import optimistic_layer
from envmanip_tamp.strategies.streams import (
    ConfValue,
    GraspValue,
    PoseValue,
    StreamWorld,
)
from envmanip_tamp.strategies.task_graph import StrategyResult, context_task_graph
from envmanip_tamp.strategies.task_graph_model import GOAL as GOAL_NODE
from envmanip_tamp.strategies.task_graph_model import START as START_NODE
from envmanip_tamp.strategies.task_graph_model import TaskGraph
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.costs import COSTS, cost_criterion
from envmanip_tamp.symbolic.problem import Problem
from envmanip_tamp.symbolic.search import plan_search
from envmanip_tamp.symbolic.successors import GroundAction

log = logging.getLogger(__name__)

FAILED = "failed"
"""The status of a search that gave up without a proof (`docs/contract.md` section 3): only the
complete check with every movable object removed may say ``unsolvable``."""

MAX_LEVEL = 6
"""Calls per sampler instance at most (each level adds one); the time limit usually ends
the search first."""

MAX_ROUNDS = 400
"""Skeletons searched at most (a safety net: each round spends at least one sampler call)."""
MAX_EXPANSIONS = 50_000
"""States one skeleton search may expand."""

# --- the strategy ---------------------------------------------------------------------------

DISPLACEMENT_PENALTY_M = 0.5
"""Under ``distance``, the skeleton search charges each displacement this many metres of
walking (the plan reports the true distance): sampled walks are several per cent longer
than the shortest ones, and a displacement that saves less than this is a manipulation
for nothing."""

WALKING = COSTS["distance"].fluents[0]
"""The metric fluent of walking distance (the ``distance`` criterion's)."""


@dataclass(frozen=True, slots=True)
class _SearchCost:
    """The criterion's cost vector of an action, with `DISPLACEMENT_PENALTY_M` added to
    the walking distance when it is the first term and the action is a displacement (its
    schema in the domain puts an object somewhere: `domain_terms.moves_object`)."""

    criterion: object
    displacements: frozenset[str] = frozenset()

    def __call__(self, action: GroundAction) -> tuple[float, ...]:
        vector = self.criterion(action)
        if self.criterion.fluents[0] == WALKING and action.name in self.displacements:
            return (vector[0] + DISPLACEMENT_PENALTY_M, *vector[1:])
        return vector

    @property
    def fluents(self) -> tuple[str, ...]:
        return self.criterion.fluents

    @property
    def zero(self) -> tuple[float, ...]:
        return self.criterion.zero


def solve_backtrack(ctx: PlanningContext, cost: str, *, deadline: float) -> StrategyResult:
    """Plan with the generic search under ``cost``; stop at ``deadline`` (``perf_counter``)."""
    scene = ctx.scene
    if past(deadline):
        return StrategyResult("timeout", f"{TIME_LIMIT} before planning", None)
    if ctx.domain is None:
        raise ValueError("the backtrack strategy needs the planning context's domain (ctx.domain)")
    everything = tuple(obj.name for obj in scene.movable)
    try:
        proof = path_exists_proof(ctx.walking, scene.start, GoalRegion.of_goal(scene.goal), ignore=everything,
                                  cache=ctx.cache, deadline=deadline)
        if proof.no_path:
            return StrategyResult("unsolvable", "disconnected: even with every movable object removed, "
                                                f"{proof.detail}", None)
        graph = context_task_graph(ctx, deadline)
        with ctx.collision.saved():
            moving = frozenset(a.name for a in ctx.domain.actions if moves_object(a))
            return _search(ctx, ctx.domain, _SearchCost(cost_criterion(cost), moving), deadline, graph)
    except TimeLimitReached as stop:
        return StrategyResult("timeout", str(stop), None)


def _initial_knowledge(ctx: PlanningContext, domain: m.Domain, deadline: float | None = None) -> Knowledge:
    scene = ctx.scene
    k = Knowledge(domain, StreamWorld(ctx, deadline), derive_roles(domain),
                  movables=frozenset(o.name for o in scene.movable))
    k.values[START], k.types[START] = ConfValue(scene.start), "conf"
    k.values[GOAL], k.types[GOAL] = ConfValue(scene.goal.pose(scene.start.yaw), goal=True), "conf"
    k.sources.add(START)
    k.targets.add(GOAL)
    k.node.update({START: START_NODE, GOAL: GOAL_NODE})
    grasps: dict[str, tuple[str, ...]] = {}
    for obj in scene.movable:
        k.types[obj.name] = obj.type.name
        k.values[obj.name] = obj.name
        k.initial_pose[obj.name] = k.add("p", "pose", PoseValue(obj.name, obj.pose))
        grasps[obj.name] = tuple(k.add("g", "grasp", GraspValue(obj.name, spec)) for spec in obj.type.grasps)
    objects = SceneObjects(START, GOAL, dict(k.initial_pose), grasps, {o.name: o for o in scene.movable})
    fluents, facts, numeric = initial_facts(domain, objects)
    k.init |= fluents
    k.facts |= facts
    k.numeric.update(numeric)
    return k


def _fingerprint(k: Knowledge) -> tuple[int, ...]:
    """What the knowledge holds, in counts: it changes whenever a binding learns anything
    (new values or facts, sampler calls made or failed, facts forgotten)."""
    return (len(k.values), len(k.facts), len(k.init), sum(k.calls.values()), len(k.failed))


def _search(ctx: PlanningContext, domain: m.Domain, criterion, deadline: float,
            graph: TaskGraph | None = None) -> StrategyResult:
    k = _initial_knowledge(ctx, domain, deadline)
    k.graph = graph
    if graph is not None:
        k.world.regions = graph.grid
        k.world.initial = {obj.name: obj.pose for obj in ctx.scene.movable}
    level = 1
    tried: set[tuple] = set()
    for round_ in range(MAX_ROUNDS):
        if past(deadline):
            return StrategyResult("timeout", f"{TIME_LIMIT} after {round_} skeleton(s), level {level}", None)
        layer = optimistic_layer(k, level, deadline)
        problem = Problem(domain, {**k.types, **layer.objects}, frozenset(k.init | k.facts | layer.facts),
                          {**k.numeric, **layer.numeric}, m.Atom(GOAL_PREDICATE, (GOAL,)), source="<backtrack>")
        result = plan_search(problem, criterion, heuristic="hmax", max_expansions=MAX_EXPANSIONS, deadline=deadline)
        if past(deadline):
            return StrategyResult("timeout", f"{TIME_LIMIT} while searching for a skeleton (round {round_}, "
                                             f"level {level})", None)
        if result.plan is None:
            if level >= MAX_LEVEL:  # sampling gave up: not a proof that no plan exists
                why = (f"gave up: no skeleton binds within {MAX_LEVEL} sampler calls per instance "
                       f"({round_} skeleton(s) tried; {result.reason})")
                return StrategyResult(FAILED, why, None)
            level += 1
            log.info("no skeleton at level %d: level %d", level - 1, level)
            continue
        signature = (tuple(map(str, result.plan)), _fingerprint(k))
        if signature in tried:
            # the same skeleton again and nothing learnt since it failed: binding it again would
            # fail alike; the samplers get one more call per instance instead
            if level >= MAX_LEVEL:
                return StrategyResult(FAILED, f"gave up: the skeleton {' '.join(map(str, result.plan))} came "
                                              f"back with nothing learnt at level {level}", None)
            level += 1
            log.info("skeleton repeats with nothing learnt: level %d", level)
            continue
        tried.add(signature)
        log.info("round %d, level %d: skeleton %s", round_, level, " ".join(map(str, result.plan)))
        optimistic = any(a.startswith("#") for action in result.plan for a in action.args)
        try:
            bound, contexts = bind_skeleton(k, layer, result.plan, level, deadline)
            if optimistic:
                continue  # bound: search again, the real plan competes with the other skeletons
            check_motions(k, bound, contexts)
            refinement = refinement_of(k, bound)
            check_plan(ctx, k, bound, refinement)
        except BindingFailed as why:
            log.info("binding failed: %s", why)
            if past(deadline):
                return StrategyResult("timeout", f"{TIME_LIMIT} while binding a skeleton ({why})", None)
            continue
        return StrategyResult("solved", None, refinement)
    return StrategyResult(FAILED, f"gave up: {MAX_ROUNDS} skeletons tried, none bound into a valid plan "
                                  f"(level {level})", None)

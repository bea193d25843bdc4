"""An admissible heuristic: h_max of the delete relaxation, with lexicographic cost vectors.

The relaxed task is built once per task and cost criterion. Ground actions come from joining
each action's *static* precondition atoms against the static facts (parameters those leave
unbound are enumerated over their type), so its size is about the number of certified facts,
not the number of object tuples. Their preconditions become AND/OR conditions over fluent
*literals*: ``(robot-at q)`` and, for negative preconditions, ``not (object-at o p)``, a fact
of its own that holds initially when the atom is false and is added by every action that
deletes the atom. Static atoms and equalities are decided when grounding. A derived atom is
expanded into its rule bodies, their existential variables bound by joining their static
atoms, so ``(not (path-blocked t))`` becomes "not (object-at o p) for every (o, p) with
(path-collides t o p)". Whatever is not expanded (recursive derived predicates, quantifiers
over too many objects) is replaced by *true*, which only relaxes the task further.
Conditional effects become cost-free relaxed actions (precondition and condition together).

``h(state)`` is the lexicographically cheapest cost, in the relaxation, of the goal when
every precondition costs as much as the dearest of its parts (h_max): a generalised Dijkstra
over facts and actions. It never overestimates and is consistent (the searches' requirement;
lexicographic vectors form an ordered group, so the scalar proofs carry over); ``None``
means the goal is unreachable even relaxed, a dead end the searches prune.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

from envmanip_tamp.errors import EnvmanipError
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.problem import GroundAtom
from envmanip_tamp.symbolic.state import Facts, Query, State
from envmanip_tamp.symbolic.successors import GroundAction, Task

__all__ = [
    "FF",
    "HEURISTICS",
    "MAX_GROUNDINGS",
    "MAX_GROUND_ACTIONS",
    "HAdd",
    "HMax",
    "UnknownHeuristicError",
    "blind",
    "heuristic_for",
]

MAX_GROUNDINGS = 20_000  # bindings one quantifier may expand to before it is relaxed to true
MAX_GROUND_ACTIONS = 200_000  # beyond this the heuristic gives up: it returns zero (blind)
_TRUE, _FALSE = -1, -2


@dataclass(frozen=True, slots=True)
class _Lit:
    atom: GroundAtom
    positive: bool


class _GiveUp(Exception):
    """A condition too large to expand: it is relaxed to true."""


class HMax:
    """``HMax(task, cost)(state)``: the h_max cost vector of ``state``'s goal, or ``None``.

    ``degraded`` is true if the relaxed task had more than :data:`MAX_GROUND_ACTIONS` ground
    actions: the heuristic then returns zero (uninformed but still admissible).
    """

    additive = False
    relaxed_plan = False

    def __init__(self, task: Task, cost: Callable[[GroundAction], tuple[float, ...]]):
        self.task = task
        self._static = task.static
        self._empty = Facts(State(frozenset()), task.static)
        self._lits: dict[_Lit, int] = {}
        self._aux: dict[tuple, int] = {}
        self._n = 0
        self._ops: list[tuple[tuple[int, ...], list[GroundAtom], list[GroundAtom], object]] = []
        self._zero_ops: list[tuple[tuple[int, ...], tuple[int, ...], tuple]] = []
        self._expanded: dict[tuple[GroundAtom, bool], object] = {}
        self._goal = self._node(self._condition(task.problem.goal, {}, True))
        actions = self._ground_actions(cost)
        self.degraded = actions is None
        try:
            self._build(actions or [])
        except _GiveUp:
            self.degraded = True
            self._ops.clear()
            self._build([])
        if self.degraded:
            self._goal = _TRUE

    # -- evaluation --
    def __call__(self, state: State) -> tuple[float, ...] | None:
        if self._goal == _TRUE:
            return self._zero_vector
        if self._goal == _FALSE:
            return None
        n, zero, add = self._n, self._zero, self._add
        plan = self.relaxed_plan
        dist, heap, support = self._seed(state)
        waiting = list(self._pre_count)
        done = [False] * n
        goal, users, costs, effects = self._goal, self._users, self._cost, self._effects
        additive = self.additive
        acc: list = [None] * len(costs) if additive else []
        pop, push = heapq.heappop, heapq.heappush
        while heap:
            d, i = pop(heap)
            if done[i]:
                continue
            done[i] = True
            if i == goal:
                if plan:
                    d = self._plan_cost(goal, support)
                return (d,) if self._scalar else d
            for op in users[i]:
                if additive:
                    acc[op] = d if acc[op] is None else add(acc[op], d)
                waiting[op] -= 1
                if waiting[op] == 0:
                    c = costs[op]
                    nd = acc[op] if additive else d
                    if c is not zero:
                        nd = add(nd, c)
                    for e in effects[op]:
                        old = dist[e]
                        if old is None or nd < old:
                            dist[e] = nd
                            push(heap, (nd, e))
                            if plan:
                                support[e] = op
        return None

    def _seed(self, state: State) -> tuple[list, list, list]:
        """The evaluation's start: the literals true in ``state`` at cost zero and the effects
        of the operators without preconditions at their cost, as distances, the heap of them
        and (for a relaxed plan) the best supporters."""
        atoms = state.atoms
        n, zero = self._n, self._zero
        dist: list = [None] * n
        heap = []
        for atom in atoms:
            i = self._positive.get(atom)
            if i is not None:
                dist[i] = zero
                heap.append((zero, i))
        for atom, i in self._negative:
            if atom not in atoms:
                dist[i] = zero
                heap.append((zero, i))
        plan = self.relaxed_plan
        support: list = [None] * n if plan else []
        for op in self._free_ops:
            c = self._cost[op]
            for e in self._effects[op]:
                if dist[e] is None or c < dist[e]:
                    dist[e] = c
                    heap.append((c, e))
                    if plan:
                        support[e] = op
        heapq.heapify(heap)
        return dist, heap, support

    def _plan_cost(self, goal: int, support: list):
        """The summed cost of the actions of the relaxed plan the best supporters form."""
        total, seen, stack = self._zero, set(), [goal]
        pre, costs, zero, add = self._pre, self._cost, self._zero, self._add
        while stack:
            op = support[stack.pop()]
            if op is None or op in seen:
                continue  # true in the state
            seen.add(op)
            if costs[op] is not zero:
                total = add(total, costs[op])
            stack.extend(pre[op])
        return total

    # -- conditions: formula -> AND/OR trees of literals --
    def _condition(self, formula: m.Formula, b: dict[str, str], positive: bool):
        """A tree ``("and"|"or", children)``, a :class:`_Lit`, or True/False."""
        static = self._static
        match formula:
            case m.Atom(predicate=pred, args=args):
                ground = (pred, *(b.get(a, a) for a in args))
                if pred in static.static_predicates:
                    return (ground[1:] in static.index.args(pred)) == positive
                if pred in static.derived_predicates:
                    return self._derived(ground, positive)
                return _Lit(ground, positive)
            case m.Equals(left=left, right=right):
                return (b.get(left, left) == b.get(right, right)) == positive
            case m.Not(body=body):
                return self._condition(body, b, not positive)
            case m.And(parts=parts) | m.Or(parts=parts):
                kind = "and" if isinstance(formula, m.And) == positive else "or"
                return (kind, tuple(self._condition(p, b, positive) for p in parts))
            case m.Imply(condition=c, consequence=d):
                return self._condition(m.Or((m.Not(c), d)), b, positive)
            case m.Exists():
                return self._exists(formula, b, positive)
            case m.ForAll(variables=vs, body=body):
                return self._exists(m.Exists(vs, m.Not(body)), b, not positive)
        raise TypeError(f"not a formula: {formula!r}")

    def _exists(self, formula: m.Exists, b: dict[str, str], positive: bool):
        tree = self._alternatives(self._static.compile(formula), b)
        return tree if positive else _negate(tree)

    def _derived(self, atom: GroundAtom, positive: bool):
        key = (atom, positive)
        if key not in self._expanded:
            self._expanded[key] = self._expand(atom, positive)
        return self._expanded[key]

    def _expand(self, atom: GroundAtom, positive: bool):
        pred = atom[0]
        if pred in self._static.recursive:
            return True
        alternatives = []
        for rule in self._static.rules.get(pred, ()):
            if all(self.task.problem.is_of_type(a, v.type)
                   for a, v in zip(atom[1:], rule.params)):
                binding = {v.name: a for v, a in zip(rule.params, atom[1:])}
                alternatives.append(self._alternatives(rule.queries, binding))
        tree = ("or", tuple(alternatives))
        return tree if positive else _negate(tree)

    def _alternatives(self, queries: tuple[Query, ...], b: dict[str, str]):
        """OR over the bindings of the queries' static atoms of the AND of their other parts;
        true if that is too large to expand."""
        try:
            alternatives = []
            for query in queries:
                static_query, rest = self._split(query)
                for k, binding in enumerate(self._empty.solve(static_query, b)):
                    if k >= MAX_GROUNDINGS:
                        raise _GiveUp
                    alternatives.append(("and", tuple(
                        self._condition(part, binding, True) for part in rest)))
        except (_GiveUp, RecursionError):
            return True
        return ("or", tuple(alternatives))

    def _split(self, query: Query) -> tuple[Query, list[m.Formula]]:
        """The query's static atoms as a query, and its other conjuncts."""
        static = self._static.static_predicates
        keep = [k for k, a in enumerate(query.positives) if a.predicate in static]
        rest = [a for a in query.positives if a.predicate not in static]
        rest += [f for f, _ in query.filters]
        return (Query(query.variables, tuple(query.positives[k] for k in keep),
                      tuple(query.checks[k] for k in keep), (), query.given), rest)

    # -- ground actions --
    def _ground_actions(self, cost):
        """``(precondition node, effects, binding, cost)`` per ground action; ``None`` if
        there are more than :data:`MAX_GROUND_ACTIONS`."""
        problem = self.task.problem
        out = []
        for action in problem.domain.actions:
            names = [v.name for v in action.parameters]
            for query in self._static.compile(action.precondition, action.parameters):
                static_query, _ = self._split(query)
                seen = set()
                for b in self._empty.solve(static_query, {}):
                    if len(out) >= MAX_GROUND_ACTIONS:
                        return None
                    args = tuple(b[n] for n in names)
                    if args in seen:
                        continue
                    seen.add(args)
                    binding = dict(zip(names, args))
                    pre = self._node(self._condition(action.precondition, binding, True))
                    if pre == _FALSE:
                        continue
                    increments: dict[str, float] = {}
                    for effect in action.effects:
                        if isinstance(effect, m.Increase):
                            increments[effect.fluent.function] = increments.get(
                                effect.fluent.function, 0.0) + self.task.evaluate(
                                effect.amount, binding, f"({action.name} {' '.join(args)})")
                    c = tuple(cost(GroundAction(action.name, args, increments=increments)))
                    out.append((pre, action.effects, binding, c))
        return out

    def _node(self, tree) -> int:
        if tree is True:
            return _TRUE
        if tree is False:
            return _FALSE
        if isinstance(tree, _Pre):
            return tree.node
        if isinstance(tree, _Lit):
            if tree not in self._lits:
                self._lits[tree] = self._new()
            return self._lits[tree]
        kind, children = tree
        ids = {self._node(c) for c in children}
        absorbing, neutral = (_FALSE, _TRUE) if kind == "and" else (_TRUE, _FALSE)
        if absorbing in ids:
            return absorbing
        ids.discard(neutral)
        if not ids:
            return neutral
        if len(ids) == 1:
            return ids.pop()
        key = (kind, frozenset(ids))
        if key not in self._aux:
            node = self._aux[key] = self._new()
            if kind == "and":
                self._zero_ops.append((tuple(sorted(ids)), (node,), ()))
            else:
                self._zero_ops.extend(((i,), (node,), ()) for i in sorted(ids))
        return self._aux[key]

    def _new(self) -> int:
        self._n += 1
        return self._n - 1

    def _effects_of(self, effects, b, pre: int, adds: list, dels: list) -> None:
        for effect in effects:
            match effect:
                case m.AddEffect(atom=a):
                    adds.append((a.predicate, *(b.get(t, t) for t in a.args)))
                case m.DelEffect(atom=a):
                    dels.append((a.predicate, *(b.get(t, t) for t in a.args)))
                case m.ConditionalEffect(condition=cond, effects=inner):
                    both = self._node(("and", (self._condition(cond, b, True),
                                               _Pre(pre))))
                    if both != _FALSE:
                        a2, d2 = [], []
                        self._effects_of(inner, b, both, a2, d2)
                        self._ops.append(((() if both == _TRUE else (both,)), a2, d2, ()))
                case m.ForAllEffect(variables=vs, effects=inner):
                    domains = [self._static.objects_by_type.get(v.type, ()) for v in vs]
                    if math.prod(map(len, domains)) > MAX_GROUNDINGS:
                        raise _GiveUp  # dropping effects would overestimate: give up
                    for combo in itertools.product(*domains):
                        self._effects_of(inner, {**b, **{v.name: o for v, o in
                                                         zip(vs, combo)}}, pre, adds, dels)

    def _build(self, actions) -> None:
        dims = max((len(c) for *_, c in actions), default=0)
        self._zero_vector = (0.0,) * dims
        # one criterion: plain floats (much faster than 1-tuples); several: tuples
        self._scalar = dims == 1
        zero = self._zero = 0.0 if self._scalar else self._zero_vector
        self._add = float.__add__ if self._scalar else _vector_add
        for pre, effects, binding, c in actions:
            adds, dels = [], []
            self._effects_of(effects, binding, pre, adds, dels)
            self._ops.append(((() if pre == _TRUE else (pre,)), adds, dels, c))
        self._index(*self._op_lists(zero))

    def _op_lists(self, zero) -> tuple[list, list, list]:
        """Each operator's precondition nodes, effect nodes and cost: the zero-cost ones first."""
        pre_lists, eff_lists, costs = [], [], []
        for pre, eff, _ in self._zero_ops:
            pre_lists.append(pre)
            eff_lists.append(eff)
            costs.append(zero)
        for pre, adds, dels, c in self._ops:
            effs = {self._lits[x] for x in (_Lit(a, True) for a in adds) if x in self._lits}
            effs |= {self._lits[x] for x in (_Lit(a, False) for a in dels) if x in self._lits}
            pre_lists.append(pre)
            eff_lists.append(tuple(sorted(effs)))
            costs.append((c[0] if self._scalar else tuple(c)) if c and any(c) else zero)
        return pre_lists, eff_lists, costs

    def _index(self, pre_lists: list, eff_lists: list, costs: list) -> None:
        """The tables the evaluation runs on: literal nodes, each node's users, the counts."""
        self._positive = {lit.atom: i for lit, i in self._lits.items() if lit.positive}
        self._negative = [(lit.atom, i) for lit, i in self._lits.items() if not lit.positive]
        self._users: list[list[int]] = [[] for _ in range(self._n)]
        for op, pre in enumerate(pre_lists):
            for i in pre:
                self._users[i].append(op)
        self._pre_count = [len(p) for p in pre_lists]
        self._pre = pre_lists
        self._free_ops = [op for op, p in enumerate(pre_lists) if not p]
        self._effects = eff_lists
        self._cost = costs


@dataclass(frozen=True, slots=True)
class _Pre:
    """An already built node used inside a condition tree."""

    node: int


def _vector_add(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(x + y for x, y in zip(a, b))


def _negate(tree):
    if isinstance(tree, bool):
        return not tree
    if isinstance(tree, _Lit):
        return _Lit(tree.atom, not tree.positive)
    kind, children = tree
    return ("or" if kind == "and" else "and", tuple(_negate(c) for c in children))


class HAdd(HMax):
    """h_add: a condition costs the *sum* of its parts. Better informed, not admissible:
    plans are found faster but may cost more than the optimum."""

    additive = True


class FF(HMax):
    """The FF heuristic: the cost of a relaxed plan built from h_add's best supporters (each
    action counted once). Well informed and cheap; not admissible."""

    additive = True
    relaxed_plan = True


class UnknownHeuristicError(EnvmanipError, ValueError):
    """A heuristic name that is not in :data:`HEURISTICS`."""


def blind(task: Task, cost) -> Callable[[State], tuple[float, ...]]:
    """The zero heuristic: uniform-cost search."""
    return lambda state: ()


HEURISTICS: Mapping[str, Callable] = MappingProxyType(
    {"blind": blind, "ff": FF, "hadd": HAdd, "hmax": HMax})


def heuristic_for(name: str, task: Task, cost) -> Callable[[State], tuple[float, ...] | None]:
    """The heuristic ``name`` built for ``task`` and ``cost``; unknown names list the known."""
    try:
        factory = HEURISTICS[name]
    except KeyError:
        raise UnknownHeuristicError(f"unknown heuristic {name!r}; known: "
                                    f"[{', '.join(sorted(HEURISTICS))}]") from None
    return factory(task, cost)

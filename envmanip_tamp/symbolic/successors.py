"""Applicable ground actions of a state, found by joins instead of full grounding.

For each action, its precondition is compiled once to a
:class:`~envmanip_tamp.symbolic.state.Query` over the action's parameters (one per disjunct of
a top-level ``or``). In a state, the positive atoms are joined against the static facts, the
state's fluents and (on demand) derived atoms, most selective first (see
:mod:`envmanip_tamp.symbolic.state`): ``walk`` binds ``?q1`` from the one ``robot-at`` fact,
then reads ``(walk-path q1 ?q2 ?t)`` from the bucket of walk paths leaving ``q1``, then tests
``(not (path-blocked ?t))``. Parameters no positive atom binds are enumerated over their type.

Effects follow PDDL: conditional effects test their condition in the state before the action,
``forall`` effects range over the typed objects, deletes are applied before adds (an atom both
deleted and added is true afterwards). ``increase`` targets must be 0-ary metric fluents; their
amounts are evaluated from the problem's numeric facts, so an action's cost is known when it is
generated. An amount that reads an undefined numeric fact is an input error (a sampler that
certified a path without reporting its ``path-length``), not a silently inapplicable action.

:class:`Task` is the search protocol over a problem (``initial_state``, ``goal_reached``,
``successors``, ``key``); it memoises each state's applicable actions.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from envmanip_tamp.errors import InputError
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.problem import GroundAtom, Problem, atom_text
from envmanip_tamp.symbolic.state import Facts, Query, State, StaticContext

__all__ = ["GroundAction", "Task", "plan_text"]


@dataclass(frozen=True, slots=True)
class GroundAction:
    """An action instance: its effects in the state it was generated in, and its increments.

    ``increments`` maps each metric fluent the action increases to the amount (absent: 0).
    ``str(action)`` is the PDDL text ``(displace chair_1 p0 p1 g q1 q2 t12 tr1)``.
    """

    name: str
    args: tuple[str, ...]
    adds: frozenset[GroundAtom] = frozenset()
    deletes: frozenset[GroundAtom] = frozenset()
    increments: Mapping[str, float] = field(default_factory=dict, compare=False, hash=False)
    _increments: tuple[tuple[str, float], ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        items = tuple(sorted(self.increments.items()))
        object.__setattr__(self, "increments", MappingProxyType(dict(items)))
        object.__setattr__(self, "_increments", items)

    def __str__(self) -> str:
        return "(" + " ".join((self.name, *self.args)) + ")"


def plan_text(plan) -> str:
    """A plan as PDDL text, one action a line."""
    return "\n".join(str(a) for a in plan)


@dataclass(frozen=True, slots=True)
class _Schema:
    action: m.Action
    queries: tuple[Query, ...]
    names: tuple[str, ...]
    state_dependent: bool  # conditional effects: the ground effects depend on the state


@dataclass(frozen=True, slots=True, eq=False)
class Task:
    """The search protocol over ``problem``: states, goal test, successors.

    ``key(state)`` is what duplicate detection compares (the fluent atoms). Each state's
    applicable actions are memoised, and ground actions without conditional effects are
    shared between states (one object per action instance).
    """

    problem: Problem
    static: StaticContext = field(init=False, repr=False, compare=False)
    initial_state: State = field(init=False, repr=False, compare=False)
    _schemas: tuple[_Schema, ...] = field(init=False, repr=False, compare=False)
    _applicable: dict = field(init=False, repr=False, compare=False)
    _ground_actions: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        static = StaticContext(self.problem)
        set_ = object.__setattr__
        set_(self, "static", static)
        set_(self, "initial_state", static.initial_state())
        _check_increases(self.problem, static.metrics)
        set_(self, "_schemas", tuple(
            _Schema(a, static.compile(a.precondition, a.parameters),
                    tuple(v.name for v in a.parameters),
                    any(isinstance(e, m.ConditionalEffect) for e in m.iter_effects(a.effects)))
            for a in self.problem.domain.actions))
        set_(self, "_applicable", {})
        set_(self, "_ground_actions", {})

    # -- the search protocol --
    def key(self, state: State) -> frozenset[GroundAtom]:
        return state.atoms

    def goal_reached(self, state: State) -> bool:
        return self.facts(state).holds(self.problem.goal, {})

    def successors(self, state: State) -> list[tuple[GroundAction, State]]:
        """``(action, next state)`` for every applicable action, sorted by action text."""
        return [(a, self.apply(state, a)) for a in self.applicable(state)]

    # -- pieces --
    def facts(self, state: State) -> Facts:
        return Facts(state, self.static)

    def applicable(self, state: State) -> tuple[GroundAction, ...]:
        """The ground actions applicable in ``state``, sorted by ``(name, args)``."""
        cached = self._applicable.get(state.atoms)
        if cached is None:
            facts = self.facts(state)
            found = []
            for schema in self._schemas:
                seen: set[tuple[str, ...]] = set()
                for query in schema.queries:
                    for b in facts.solve(query, {}):
                        args = tuple(b[n] for n in schema.names)
                        if args in seen:
                            continue
                        seen.add(args)
                        if schema.state_dependent:
                            found.append(self._ground(schema, args, b, facts))
                            continue
                        key = (schema.action.name, args)
                        action = self._ground_actions.get(key)
                        if action is None:
                            action = self._ground_actions[key] = self._ground(schema, args, b,
                                                                              facts)
                        found.append(action)
            cached = self._applicable[state.atoms] = tuple(
                sorted(found, key=lambda a: (a.name, a.args)))
        return cached

    def apply(self, state: State, action: GroundAction) -> State:
        """The state after ``action`` (deletes first, then adds; metrics increased)."""
        inc = action.increments
        return State((state.atoms - action.deletes) | action.adds,
                     tuple(v + inc.get(f, 0.0) for f, v in zip(self.static.metrics,
                                                               state.metrics)))

    def _ground(self, schema: _Schema, args: tuple[str, ...], binding: Mapping[str, str],
                facts: Facts) -> GroundAction:
        adds: set[GroundAtom] = set()
        deletes: set[GroundAtom] = set()
        increments: dict[str, float] = defaultdict(float)
        text = "(" + " ".join((schema.action.name, *args)) + ")"
        binding = {n: binding[n] for n in schema.names}

        def run(effects: tuple[m.Effect, ...], b: Mapping[str, str]) -> None:
            for effect in effects:
                match effect:
                    case m.AddEffect(atom=atom):
                        adds.add((atom.predicate, *(b.get(t, t) for t in atom.args)))
                    case m.DelEffect(atom=atom):
                        deletes.add((atom.predicate, *(b.get(t, t) for t in atom.args)))
                    case m.Increase(fluent=fluent, amount=amount):
                        increments[fluent.function] += self.evaluate(amount, b, text)
                    case m.ConditionalEffect(condition=condition, effects=inner):
                        if facts.holds(condition, b):
                            run(inner, b)
                    case m.ForAllEffect(variables=vs, effects=inner):
                        names = [v.name for v in vs]
                        domains = [self.static.objects_by_type.get(v.type, ()) for v in vs]
                        for combo in itertools.product(*domains):
                            run(inner, {**b, **dict(zip(names, combo))})

        run(schema.action.effects, binding)
        return GroundAction(schema.action.name, args, frozenset(adds), frozenset(deletes),
                            increments)

    def evaluate(self, expr: m.NumExpr, b: Mapping[str, str], action: str) -> float:
        """The value of ``expr`` under ``b`` from the numeric facts (``action``: for messages)."""
        match expr:
            case m.NumConst(value=value):
                return value
            case m.FluentRef(function=function, args=args):
                key = (function, *(b.get(t, t) for t in args))
                value = self.problem.numeric.get(key)
                if value is None:
                    raise InputError.at(
                        self.problem.source, f"numeric fact {atom_text(key)} is undefined; "
                        f"{action} needs it", expected="a value for it in the problem's "
                        "numeric facts (samplers report path-length with each path)")
                return value
            case m.BinOp(op=op, left=left, right=right):
                x, y = self.evaluate(left, b, action), self.evaluate(right, b, action)
                if op == "+":
                    return x + y
                if op == "-":
                    return x - y
                if op == "*":
                    return x * y
                if y == 0:
                    raise InputError.at(self.problem.source, f"division by zero in {expr} "
                                        f"for {action}", expected="a non-zero divisor")
                return x / y
        raise TypeError(f"not a numeric expression: {expr!r}")


def _check_increases(problem: Problem, metrics: tuple[str, ...]) -> None:
    """Increase targets are 0-ary; amounts read no metric fluent (so costs are per action)."""
    issues = []

    def reads(expr: m.NumExpr) -> set[str]:
        match expr:
            case m.FluentRef(function=function):
                return {function}
            case m.BinOp(left=left, right=right):
                return reads(left) | reads(right)
        return set()

    for action in problem.domain.actions:
        where = action.source.file if action.source else problem.source
        line = action.source.line if action.source else None
        for effect in m.iter_effects(action.effects):
            if not isinstance(effect, m.Increase):
                continue
            if effect.fluent.args:
                issues.append(f"action '{action.name}' increases {effect.fluent}, which has "
                              "arguments: only 0-ary metric fluents are supported")
            bad = reads(effect.amount) & set(metrics)
            if bad:
                issues.append(f"action '{action.name}' increases by {effect.amount}, which "
                              f"reads the metric fluent(s) {sorted(bad)}")
        if issues:
            raise InputError.at(where, "; ".join(issues), line=line,
                                expected="(increase (metric) amount) with the amount read "
                                         "from static numeric facts")

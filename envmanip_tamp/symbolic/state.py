"""States, the facts true in a state, derived predicates and formula evaluation.

A :class:`State` is the set of *fluent* ground atoms true in it (predicates some action changes)
plus the values of the metric fluents (the 0-ary functions actions increase: ``walk-distance``,
``workload``, ...). Static facts live once in a :class:`StaticContext`, built per problem;
derived atoms are never stored in a state: :class:`Facts` computes them on demand.

Conjunctive queries. A conjunction (an action's precondition, a derived rule's body, an
``exists``) is compiled to a :class:`~envmanip_tamp.symbolic.query.Query`: its positive atoms,
joined against indexed facts, and *filters* (negations, equalities, disjunctions, ...), each
checked as soon as all its variables are bound. At every step of the join the atom with the
fewest candidate facts under the current binding goes next: a fully bound atom is a
membership test; otherwise the smallest index bucket ``(predicate, position, value)`` among
its bound positions is scanned, static facts winning ties. Variables no positive atom binds
are enumerated over the objects of their type (rare: ``?o`` of ``carry-blocked``, which only
an inequality mentions).

Derived predicates (PDDL axioms) are stratified: a derived predicate may depend negatively only
on fluents, static facts and derived predicates of a lower stratum; a domain that breaks this
is rejected when its context is built. :class:`Facts` evaluates them lazily: a ground query
``(path-blocked t)`` of a non-recursive predicate runs its rule bodies with the head bound
(memoised per state); a predicate joined with unbound arguments, or a recursive one, is
materialised: its strongly connected component of mutually recursive predicates is iterated to
a fixpoint over the lower strata. :func:`derive` materialises them all.
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType

from envmanip_tamp.errors import InputError
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.problem import GroundAtom, Problem
from envmanip_tamp.symbolic.query import Query, compile_conjunction, free_variables, substitute

__all__ = [
    "FactIndex",
    "Facts",
    "Query",
    "State",
    "StaticContext",
    "derive",
    "free_variables",
    "holds",
    "substitute",
]  # Query, free_variables, substitute: from .query

_LAZY = 1 << 30  # join-order estimate of an unmaterialised derived predicate: join it last


@dataclass(frozen=True, slots=True)
class State:
    """Fluent atoms true in the state and the metric fluents' values (order: ``metrics``).

    Two states with the same atoms but different metric values are the same search node:
    metric fluents only accumulate cost (no precondition reads them), so :attr:`key` omits them.
    """

    atoms: frozenset[GroundAtom]
    metrics: tuple[float, ...] = ()

    @property
    def key(self) -> frozenset[GroundAtom]:
        return self.atoms


class FactIndex:
    """Ground atoms indexed by predicate and by ``(predicate, position, value)``.

    Stores argument tuples (the atom without its predicate). The positional index of a
    predicate is built the first time it is asked for.
    """

    __slots__ = ("_args", "_by_arg")

    def __init__(self, atoms: Iterable[GroundAtom]):
        args: dict[str, set[tuple[str, ...]]] = defaultdict(set)
        for atom in atoms:
            args[atom[0]].add(atom[1:])
        self._args = dict(args)
        self._by_arg: dict[str, dict[tuple[int, str], list[tuple[str, ...]]]] = {}

    def args(self, predicate: str) -> set[tuple[str, ...]] | frozenset:
        return self._args.get(predicate, frozenset())

    def bucket(self, predicate: str, position: int, value: str) -> list[tuple[str, ...]]:
        table = self._by_arg.get(predicate)
        if table is None:
            table = defaultdict(list)
            for args in self._args.get(predicate, ()):
                for pos, val in enumerate(args):
                    table[pos, val].append(args)
            table = self._by_arg[predicate] = dict(table)
        return table.get((position, value), [])


# ------------------------------------------------------------------------ static context


@dataclass(frozen=True, slots=True)
class _Rule:
    predicate: str
    params: tuple[m.Variable, ...]
    queries: tuple[Query, ...]


class StaticContext:
    """What a problem fixes for every state: static facts, objects by type, compiled rules.

    Build once per problem. ``metrics`` orders the metric fluents of :attr:`State.metrics`.
    Compiled queries are memoised per formula (a private cache; the context is otherwise
    immutable).
    """

    def __init__(self, problem: Problem):
        domain = problem.domain
        self.problem = problem
        self.domain = domain
        self.static_predicates = domain.static_predicates()
        self.derived_predicates = domain.derived_predicates()
        self.fluent_predicates = domain.fluent_predicates()
        self.index = FactIndex(a for a in problem.init if a[0] in self.static_predicates)
        self.objects_by_type: Mapping[str, tuple[str, ...]] = MappingProxyType(
            {t.name: problem.objects_of_type(t.name) for t in domain.types})
        self.metrics = problem.metric_fluents()
        self._queries: dict[tuple[m.Formula, tuple[m.Variable, ...]], tuple[Query, ...]] = {}
        rules: dict[str, list[_Rule]] = defaultdict(list)
        for rule in domain.derived:
            rules[rule.predicate].append(
                _Rule(rule.predicate, rule.params, self.compile(rule.body, rule.params)))
        self.rules: Mapping[str, tuple[_Rule, ...]] = MappingProxyType(
            {p: tuple(r) for p, r in rules.items()})
        self.components, self.recursive = self._stratify()

    def initial_state(self) -> State:
        problem = self.problem
        return State(frozenset(a for a in problem.init if a[0] in self.fluent_predicates),
                     tuple(problem.numeric.get((f,), 0.0) for f in self.metrics))

    def compile(self, formula: m.Formula, variables: tuple[m.Variable, ...] = ()
                ) -> tuple[Query, ...]:
        """``formula`` as queries binding ``variables`` (one per disjunct of a top-level or)."""
        key = (formula, variables)
        if key not in self._queries:
            alternatives = formula.parts if isinstance(formula, m.Or) else (formula,)
            self._queries[key] = tuple(
                compile_conjunction(self.domain, f, variables, self.static_predicates)
                for f in alternatives)
        return self._queries[key]

    def _stratify(self):
        """Components of mutually recursive derived predicates; reject negative cycles."""
        deps: dict[str, set[tuple[str, bool]]] = {p: set() for p in self.rules}
        for rule in self.domain.derived:
            _derived_uses(rule.body, True, deps[rule.predicate], self.rules)
        reach = _closure({p: {q for q, _ in deps[p]} for p in deps})
        components = {p: frozenset({p} | {q for q in reach[p] if p in reach[q]}) for p in deps}
        for p, ds in deps.items():
            for q, positive in ds:
                if not positive and q in components[p]:
                    self._negative_cycle(p, q)
        recursive = frozenset(p for p in deps if p in reach[p])
        return MappingProxyType(components), recursive

    def _negative_cycle(self, p: str, q: str) -> None:
        rule = next(r for r in self.domain.derived if r.predicate == p)
        raise InputError.at(
            rule.source.file if rule.source else self.problem.source,
            f"derived predicate '{p}' depends negatively on '{q}', which depends "
            f"on '{p}': the rules are not stratified",
            expected="negation only of fluents, static facts or derived "
                     "predicates that do not depend back on this one",
            line=rule.source.line if rule.source else None)


def _derived_uses(formula: m.Formula, positive: bool, out: set, rules) -> None:
    """Add to ``out`` the derived predicates (those of ``rules``) that ``formula`` uses, each
    with whether it is used positively."""
    match formula:
        case m.Atom(predicate=pred) if pred in rules:
            out.add((pred, positive))
        case m.Not(body=body):
            _derived_uses(body, not positive, out, rules)
        case m.Imply(condition=c, consequence=d):
            _derived_uses(c, not positive, out, rules)
            _derived_uses(d, positive, out, rules)
        case m.And(parts=parts) | m.Or(parts=parts):
            for p in parts:
                _derived_uses(p, positive, out, rules)
        case m.Exists(body=body) | m.ForAll(body=body):
            _derived_uses(body, positive, out, rules)


def _closure(reach: dict[str, set[str]]) -> dict[str, set[str]]:
    """The transitive closure of ``reach`` (predicate -> those it uses), in place."""
    changed = True
    while changed:  # a few derived predicates
        changed = False
        for uses in reach.values():
            extra = set().union(*(reach[q] for q in uses)) - uses
            if extra:
                uses |= extra
                changed = True
    return reach


# ------------------------------------------------------------------------------ facts


class Facts:
    """Everything true in one state: static facts, its fluents, derived atoms on demand.

    Derived atoms are memoised in the object (one per state, short-lived).
    """

    __slots__ = ("_derived", "_fluents", "_memo", "state", "static")

    def __init__(self, state: State, static: StaticContext):
        self.state = state
        self.static = static
        self._fluents = FactIndex(state.atoms)
        self._derived: dict[str, FactIndex] = {}
        self._memo: dict[GroundAtom, bool] = {}

    # -- lookups --
    def _index(self, predicate: str) -> FactIndex:
        if predicate in self.static.static_predicates:
            return self.static.index
        if predicate in self.static.derived_predicates:
            return self.extension(predicate)
        return self._fluents

    def extension(self, predicate: str) -> FactIndex:
        """The (materialised) facts of ``predicate``; derived ones computed to a fixpoint."""
        if predicate not in self.static.derived_predicates:
            return self._index(predicate)
        if predicate not in self._derived:
            self._materialise(self.static.components[predicate])
        return self._derived[predicate]

    def contains(self, predicate: str, args: tuple[str, ...]) -> bool:
        static = self.static
        if predicate in static.static_predicates:
            return args in static.index.args(predicate)
        if predicate not in static.derived_predicates:
            return args in self._fluents.args(predicate)
        if predicate in self._derived or predicate in static.recursive:
            return args in self.extension(predicate).args(predicate)
        key = (predicate, *args)
        if key not in self._memo:
            self._memo[key] = any(self._rule_holds(rule, args)
                                  for rule in static.rules.get(predicate, ()))
        return self._memo[key]

    def _rule_holds(self, rule: _Rule, args: tuple[str, ...]) -> bool:
        problem = self.static.problem
        if not all(problem.is_of_type(a, v.type) for a, v in zip(args, rule.params)):
            return False
        binding = {v.name: a for v, a in zip(rule.params, args)}
        return any(next(self.solve(q, binding), None) is not None for q in rule.queries)

    def _materialise(self, component: frozenset[str]) -> None:
        work: dict[str, set[tuple[str, ...]]] = {p: set() for p in component}
        while True:
            for p in component:
                self._derived[p] = FactIndex((p, *a) for a in work[p])
            grown = False
            for p in sorted(component):
                for rule in self.static.rules.get(p, ()):
                    names = [v.name for v in rule.params]
                    for query in rule.queries:
                        for b in self.solve(query, {}):
                            args = tuple(b[n] for n in names)
                            if args not in work[p]:
                                work[p].add(args)
                                grown = True
            if not grown:
                return

    # -- joins --
    def solve(self, query: Query, binding: Mapping[str, str]) -> Iterator[dict[str, str]]:
        """Every extension of ``binding`` to the query's variables that satisfies it."""
        b = {k: v for k, v in binding.items() if k not in query.local}
        yield from self._join(query, tuple(range(len(query.positives))), b,
                              list(query.filters))

    def _join(self, query: Query, remaining: tuple[int, ...], b: dict[str, str],
              pending: list) -> Iterator[dict[str, str]]:
        keys = b.keys()
        waiting = []
        for formula, names in pending:
            if names <= keys:
                if not self.holds(formula, b):
                    return
            else:
                waiting.append((formula, names))
        if not remaining:
            yield from self._enumerate(query, b, waiting)
            return
        best, best_size, best_facts = -1, -1, ()
        for i in remaining:
            size, facts = self._candidates(query.positives[i], b)
            if best < 0 or size < best_size:
                best, best_size, best_facts = i, size, facts
                if size <= 1:
                    break  # a test or a single fact: nothing is more selective
        if best_size == 0:
            return
        atom, checks = query.positives[best], query.checks[best]
        rest = tuple(i for i in remaining if i != best)
        problem = self.static.problem
        types = None
        for args in best_facts:
            nb = dict(b)
            ok = True
            for term, value, check in zip(atom.args, args, checks):
                if term[0] == "?":
                    old = nb.get(term)
                    if old is None:
                        if check:
                            types = types or {v.name: v.type for v in query.variables}
                            if not problem.is_of_type(value, types[term]):
                                ok = False
                                break
                        nb[term] = value
                    elif old != value:
                        ok = False
                        break
                elif term != value:
                    ok = False
                    break
            if ok:
                yield from self._join(query, rest, nb, waiting)

    def _candidates(self, atom: m.Atom, b: Mapping[str, str]):
        """``(estimated count, candidate argument tuples)`` of ``atom`` under ``b``."""
        pred = atom.predicate
        values: list[str | None] = []
        free = False
        for term in atom.args:
            if term[0] == "?":
                value = b.get(term)
                free = free or value is None
                values.append(value)
            else:
                values.append(term)
        if not free:
            args = tuple(values)
            return (1, (args,)) if self.contains(pred, args) else (0, ())
        if pred in self.static.derived_predicates and pred not in self._derived:
            return _LAZY, _Deferred(self, atom, b)
        index = self._index(pred)
        best = None
        for k, value in enumerate(values):
            if value is not None:
                facts = index.bucket(pred, k, value)
                if best is None or len(facts) < len(best):
                    best = facts
                    if not facts:
                        break
        if best is None:
            best = index.args(pred)
        return len(best), best

    def _enumerate(self, query: Query, b: dict[str, str], pending: list
                   ) -> Iterator[dict[str, str]]:
        """Bind the variables no positive atom bound to every object of their type."""
        free = [v for v in query.variables if v.name not in b]
        if not free:
            if all(self.holds(f, b) for f, _ in pending):
                yield b
            return
        var = free[0]
        for obj in self.static.objects_by_type.get(var.type, ()):
            yield from self._join(query, (), {**b, var.name: obj}, pending)

    # -- formulas --
    def holds(self, formula: m.Formula, binding: Mapping[str, str]) -> bool:
        """Truth of ``formula`` in this state; ``binding`` gives its free variables."""
        match formula:
            case m.Atom(predicate=pred, args=args):
                return self.contains(pred, tuple(_value(a, binding) for a in args))
            case m.Equals(left=left, right=right):
                return _value(left, binding) == _value(right, binding)
            case m.Not(body=body):
                return not self.holds(body, binding)
            case m.And(parts=parts):
                return all(self.holds(p, binding) for p in parts)
            case m.Or(parts=parts):
                return any(self.holds(p, binding) for p in parts)
            case m.Imply(condition=c, consequence=d):
                return not self.holds(c, binding) or self.holds(d, binding)
            case m.Exists():
                return any(next(self.solve(q, binding), None) is not None
                           for q in self.static.compile(formula))
            case m.ForAll(variables=vs, body=body):
                domains = [self.static.objects_by_type.get(v.type, ()) for v in vs]
                names = [v.name for v in vs]
                return all(self.holds(body, {**binding, **dict(zip(names, combo))})
                           for combo in itertools.product(*domains))
        raise TypeError(f"not a formula: {formula!r}")


class _Deferred:
    """Candidates of a derived atom joined before its predicate was materialised."""

    __slots__ = ("atom", "binding", "facts")

    def __init__(self, facts: Facts, atom: m.Atom, binding: Mapping[str, str]):
        self.facts, self.atom, self.binding = facts, atom, binding

    def __iter__(self):
        pred = self.atom.predicate
        index = self.facts.extension(pred)
        bound = [(k, self.binding.get(t, t)) for k, t in enumerate(self.atom.args)
                 if not t.startswith("?") or t in self.binding]
        if not bound:
            return iter(index.args(pred))
        return iter(min((index.bucket(pred, k, v) for k, v in bound), key=len))


def _value(term: str, binding: Mapping[str, str]) -> str:
    value = binding.get(term, term)
    if value.startswith("?"):
        raise ValueError(f"variable {term} is not bound")
    return value


def holds(formula: m.Formula, binding: Mapping[str, str], state: State,
          static: StaticContext) -> bool:
    """Truth of ``formula`` (free variables from ``binding``) in ``state``."""
    return Facts(state, static).holds(formula, binding)


def derive(state: State, static: StaticContext) -> frozenset[GroundAtom]:
    """Every derived atom true in ``state`` (all strata materialised)."""
    facts = Facts(state, static)
    return frozenset((p, *args) for p in sorted(static.rules)
                     for args in facts.extension(p).args(p))

"""A planning problem over a :class:`~envmanip_tamp.symbolic.model.Domain`: objects, facts, goal.

Ground atoms and ground fluents are plain tuples, the cheapest hashable value Python has:

``GroundAtom = tuple[str, ...]``
    ``(predicate, arg1, arg2, ...)``, e.g. ``("walk-path", "q0", "q1", "t01")``; a 0-ary atom
    is ``("hand-empty",)``. Sets of them are the states and the static facts.
``GroundFluent = tuple[str, ...]``
    ``(function, arg1, ...)``, e.g. ``("path-length", "t01")`` or ``("walk-distance",)``.

A :class:`Problem` is validated when built: every object's type is a domain type, every fact
uses a declared predicate (not a derived one) or function with the right number of arguments
of the right types, and the goal mentions only known objects (and quantified variables). All
problems found are reported together in one :class:`~envmanip_tamp.errors.InputError`,
``SOURCE: what (expected ...)``. The domain's constants are objects of every problem.

:func:`make_problem` builds one from the short forms tests and samplers like to write:
``"q0 q1 - conf chair_1 - chair"`` for objects, ``"(walk-path q0 q1 t01)"`` for a fact and
``"(and (robot-at qg) (displaced chair_1))"`` for a goal.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from envmanip_tamp.errors import InputError, InputProblem
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.sexpr import SList, Symbol, read_sexprs, show

__all__ = ["GroundAtom", "GroundFluent", "Problem", "atom_text", "make_problem",
           "parse_ground_atom", "parse_ground_goal", "parse_objects"]

GroundAtom = tuple[str, ...]
GroundFluent = tuple[str, ...]


def atom_text(atom: GroundAtom) -> str:
    """``("walk-path", "q0", "q1", "t")`` -> ``"(walk-path q0 q1 t)"``."""
    return "(" + " ".join(atom) + ")"


@dataclass(frozen=True, slots=True)
class Problem:
    """A validated problem: ``objects`` maps each object name to its type.

    ``init`` holds every true fact of the initial state (fluents and static facts, including
    the ones samplers certified); ``numeric`` the numeric facts (a 0-ary metric fluent that is
    absent starts at 0); ``goal`` is a ground formula (quantifiers allowed). ``source`` names
    where the problem came from, for messages.
    """

    domain: m.Domain
    objects: Mapping[str, str]
    init: frozenset[GroundAtom]
    numeric: Mapping[GroundFluent, float]
    goal: m.Formula
    source: str = "<problem>"
    _ancestors: Mapping[str, frozenset[str]] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        objects = dict(self.objects)
        issues: list[InputProblem] = []
        for const in self.domain.constants:
            if objects.setdefault(const.name, const.type) != const.type:
                issues.append(self._issue(
                    f"object {const.name!r} is declared '{objects[const.name]}' but the domain "
                    f"declares the constant as '{const.type}'", f"type '{const.type}'"))
        known_types = [t.name for t in self.domain.types]
        for name, kind in objects.items():
            if not self.domain.has_type(kind):
                issues.append(self._issue(
                    f"type {kind!r} of object {name!r} is not in the domain's types "
                    f"{_listing(known_types)}", _suggest(kind, known_types, "a domain type")))
        set_(self, "objects", MappingProxyType(objects))
        set_(self, "init", frozenset(tuple(a) for a in self.init))
        set_(self, "numeric", MappingProxyType({tuple(k): float(v)
                                                for k, v in self.numeric.items()}))
        set_(self, "_ancestors", MappingProxyType({
            name: frozenset(self.domain.type_ancestors(kind))
            for name, kind in objects.items() if self.domain.has_type(kind)}))
        if not issues:
            issues = self._check_facts()
        if issues:
            raise InputError(issues)

    # -- queries --
    def is_of_type(self, obj: str, kind: str) -> bool:
        """True if object ``obj`` exists and its type is ``kind`` or a subtype of it."""
        return kind in self._ancestors.get(obj, ())

    def objects_of_type(self, kind: str) -> tuple[str, ...]:
        """The objects of type ``kind`` or a subtype, sorted by name."""
        return tuple(sorted(o for o, anc in self._ancestors.items() if kind in anc))

    def metric_fluents(self) -> tuple[str, ...]:
        """The 0-ary functions some action increases, sorted: the plan's cost measures."""
        return tuple(sorted({e.fluent.function for a in self.domain.actions
                             for e in m.iter_effects(a.effects) if isinstance(e, m.Increase)}))

    def with_facts(self, init: Iterable[GroundAtom] = (),
                   numeric: Mapping[GroundFluent, float] | None = None,
                   objects: Mapping[str, str] | None = None) -> Problem:
        """A copy with more objects, initial facts and numeric facts (e.g. newly certified)."""
        return Problem(self.domain, {**self.objects, **(objects or {})},
                       self.init | frozenset(init), {**self.numeric, **(numeric or {})},
                       self.goal, self.source)

    # -- validation --
    def _issue(self, what: str, expected: str | None = None) -> InputProblem:
        return InputProblem(self.source, what, expected=expected)

    def _check_args(self, what: str, args: tuple[str, ...], decl, bound=frozenset()
                    ) -> list[InputProblem]:
        if len(args) != decl.arity:
            return [self._issue(f"{what}: '{decl.name}' takes {decl.arity} argument(s), got "
                                f"{len(args)}", decl.signature())]
        issues = []
        for k, (arg, param) in enumerate(zip(args, decl.params), 1):
            if arg in bound:
                continue
            if arg not in self.objects:
                issues.append(self._issue(
                    f"{what}: argument {k} {arg!r} is not an object of the problem",
                    _suggest(arg, self.objects, f"an object of type '{param.type}'")))
            elif not self.is_of_type(arg, param.type):
                issues.append(self._issue(
                    f"{what}: argument {k} {arg!r} is a '{self.objects[arg]}', not a "
                    f"'{param.type}'", f"a {param.type} (or a subtype) as in {decl.signature()}"))
        return issues

    def _check_atom(self, what: str, atom: GroundAtom, *, bound=frozenset(),
                    allow_derived: bool = False) -> list[InputProblem]:
        if not atom or not isinstance(atom, tuple) or not all(isinstance(a, str) for a in atom):
            return [self._issue(f"{what}: {atom!r} is not a ground atom",
                                "a tuple (predicate, arg, ...) of strings")]
        predicates = [p.name for p in self.domain.predicates]
        if atom[0] not in predicates:
            return [self._issue(f"{what}: unknown predicate {atom[0]!r}",
                                _suggest(atom[0], predicates, "a declared predicate"))]
        if not allow_derived and atom[0] in self.domain.derived_predicates():
            return [self._issue(f"{what}: {atom[0]!r} is a derived predicate: the planner "
                                "computes it, the problem must not state it",
                                "only fluent and static facts in init")]
        return self._check_args(what, atom[1:], self.domain.predicate(atom[0]), bound)

    def _check_facts(self) -> list[InputProblem]:
        issues: list[InputProblem] = []
        for atom in sorted(self.init):
            issues += self._check_atom(f"init fact {atom_text(atom)}", atom)
        functions = [f.name for f in self.domain.functions]
        for fluent, value in sorted(self.numeric.items()):
            what = f"numeric fact {atom_text(fluent)}"
            if not fluent or fluent[0] not in functions:
                issues.append(self._issue(f"{what}: unknown function {fluent[:1]!r}",
                                          _suggest(fluent[0] if fluent else "", functions,
                                                   "a declared function")))
            elif not math.isfinite(value):
                issues.append(self._issue(f"{what}: value {value} is not finite",
                                          "a finite number"))
            else:
                issues += self._check_args(what, fluent[1:], self.domain.function(fluent[0]))
        issues += self._check_goal(self.goal, frozenset())
        return issues

    def _check_goal(self, formula: m.Formula, bound: frozenset[str]) -> list[InputProblem]:
        match formula:
            case m.Atom(predicate=pred, args=args):
                return self._check_atom(f"goal atom {formula}", (pred, *args), bound=bound,
                                        allow_derived=True)
            case m.Equals(left=left, right=right):
                return [self._issue(f"goal {formula}: {t!r} is not an object", "an object")
                        for t in (left, right) if t not in bound and t not in self.objects]
            case m.Not(body=body):
                return self._check_goal(body, bound)
            case m.And(parts=parts) | m.Or(parts=parts):
                return [i for p in parts for i in self._check_goal(p, bound)]
            case m.Imply(condition=cond, consequence=cons):
                return self._check_goal(cond, bound) + self._check_goal(cons, bound)
            case m.Exists(variables=vs, body=body) | m.ForAll(variables=vs, body=body):
                bad = [self._issue(f"goal {formula}: unknown type {v.type!r}", "a domain type")
                       for v in vs if not self.domain.has_type(v.type)]
                return bad + self._check_goal(body, bound | {v.name for v in vs})
        return [self._issue(f"goal: {formula!r} is not a formula", "an atom, and, or, not, "
                            "imply, exists, forall or =")]


# ------------------------------------------------------------------------------- building


def parse_objects(text: str, source: str = "<objects>") -> dict[str, str]:
    """A PDDL typed list ``"q0 q1 - conf chair_1 - chair"`` -> ``{name: type}``."""
    names: list[str] = []
    out: dict[str, str] = {}
    words = text.lower().split()
    i = 0
    while i < len(words):
        if words[i] == "-":
            if i + 1 >= len(words) or not names:
                raise InputError.at(source, f"bad typed list {text!r}",
                                    expected="NAME ... - TYPE")
            out.update(dict.fromkeys(names, words[i + 1]))
            names, i = [], i + 2
        else:
            names.append(words[i])
            i += 1
    out.update(dict.fromkeys(names, m.ROOT_TYPE))
    return out


def _symbols(node, source: str) -> GroundAtom:
    if not isinstance(node, SList) or not node.items or not all(
            isinstance(i, Symbol) and not i.quoted for i in node.items):
        raise InputError.at(source, f"expected a ground atom, found {show(node)}",
                            expected="(predicate arg ...)")
    return tuple(i.text for i in node.items)


def parse_ground_atom(text: str, source: str = "<fact>") -> GroundAtom:
    """``"(walk-path q0 q1 t01)"`` -> ``("walk-path", "q0", "q1", "t01")``."""
    nodes = read_sexprs(text, source)
    if len(nodes) != 1:
        raise InputError.at(source, f"expected one atom, found {text!r}",
                            expected="(predicate arg ...)")
    return _symbols(nodes[0], source)


def parse_ground_goal(text: str, source: str = "<goal>") -> m.Formula:
    """A ground goal of atoms, ``and``, ``or``, ``not`` and ``=`` -> a formula.

    Quantified goals are built from the model's classes directly.
    """
    nodes = read_sexprs(text, source)
    if len(nodes) != 1:
        raise InputError.at(source, f"expected one formula, found {text!r}",
                            expected="(and (predicate arg ...) ...)")

    def build(node) -> m.Formula:
        head = node.head if isinstance(node, SList) else None
        if head in ("and", "or"):
            parts = tuple(build(n) for n in node.items[1:])
            return m.And(parts) if head == "and" else m.Or(parts)
        if head == "not" and len(node.items) == 2:
            return m.Not(build(node.items[1]))
        if head == "=" and len(node.items) == 3:
            _, left, right = _symbols(node, source)
            return m.Equals(left, right)
        atom = _symbols(node, source)
        return m.Atom(atom[0], atom[1:])

    return build(nodes[0])


def make_problem(domain: m.Domain, objects: Mapping[str, str] | str,
                 init: Iterable[GroundAtom | str], goal: m.Formula | GroundAtom | str,
                 numeric: Mapping[GroundFluent | str, float] | None = None,
                 source: str = "<problem>") -> Problem:
    """Build a :class:`Problem`, accepting text for objects, facts, fluents and the goal.

    ``objects`` is a mapping or a typed list; each fact a tuple or ``"(p a b)"``; each numeric
    key a tuple or ``"(path-length t01)"``; the goal a formula, one ground atom (tuple) or text
    (see :func:`parse_ground_goal`).
    """
    objs = parse_objects(objects, source) if isinstance(objects, str) else dict(objects)
    facts = frozenset(parse_ground_atom(a, source) if isinstance(a, str) else tuple(a)
                      for a in init)
    values = {(parse_ground_atom(k, source) if isinstance(k, str) else tuple(k)): v
              for k, v in (numeric or {}).items()}
    if isinstance(goal, str):
        goal = parse_ground_goal(goal, source)
    elif isinstance(goal, tuple):
        goal = m.Atom(goal[0], tuple(goal[1:]))
    return Problem(domain, objs, facts, values, goal, source)


def _listing(names) -> str:
    return "[" + ", ".join(sorted(names)) + "]"


def _suggest(name: str, known, fallback: str) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"{fallback}; did you mean '{close[0]}'?" if close else fallback

"""The immutable PDDL model: types, predicates, formulas, effects, actions, samplers, domain.

Every class is a frozen, slotted dataclass; collections are tuples, so a model value can be
shared and hashed freely. Names are lower-case. A term (an argument of an atom or a fluent)
is a string: a variable starts with ``?``, anything else is a constant.

Every declaration and every atom carries ``source``, the :class:`SourceLoc` it was read from.
``source`` takes no part in equality or hashing: two atoms written on different lines are the
same atom.

Besides plain PDDL, the model holds our sampler declarations (:class:`SamplerDecl`), the
PDDLStream-style statement of which geometric sampler certifies which static predicate.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

__all__ = [
    "ROOT_TYPE",
    "Action",
    "AddEffect",
    "And",
    "Atom",
    "BinOp",
    "ConditionalEffect",
    "Constant",
    "DelEffect",
    "DerivedPredicate",
    "Domain",
    "Effect",
    "Equals",
    "Exists",
    "FluentRef",
    "ForAll",
    "ForAllEffect",
    "Formula",
    "Function",
    "Imply",
    "Increase",
    "Not",
    "NumConst",
    "NumExpr",
    "Or",
    "Predicate",
    "SamplerDecl",
    "SourceLoc",
    "Type",
    "Variable",
    "iter_effects",
]

ROOT_TYPE = "object"


def _loc() -> SourceLoc | None:
    return field(default=None, compare=False, repr=False)  # type: ignore[return-value]


@dataclass(frozen=True, slots=True)
class SourceLoc:
    """Where a model element was written: ``file:line``."""

    file: str
    line: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}"


@dataclass(frozen=True, slots=True)
class Type:
    """A type; ``parent`` is ``None`` only for the root type ``object``."""

    name: str
    parent: str | None
    source: SourceLoc | None = _loc()


@dataclass(frozen=True, slots=True)
class Variable:
    """A typed variable ``?name - type`` (a parameter or a quantified variable)."""

    name: str
    type: str

    def __post_init__(self) -> None:
        if not self.name.startswith("?"):
            raise ValueError(f"variable name {self.name!r} must start with '?'")

    def __str__(self) -> str:
        return f"{self.name} - {self.type}"


@dataclass(frozen=True, slots=True)
class Constant:
    """A domain constant ``name - type``."""

    name: str
    type: str
    source: SourceLoc | None = _loc()


@dataclass(frozen=True, slots=True)
class Predicate:
    """A predicate declaration ``(name ?x - t ...)``."""

    name: str
    params: tuple[Variable, ...]
    source: SourceLoc | None = _loc()

    @property
    def arity(self) -> int:
        return len(self.params)

    def signature(self) -> str:
        return "(" + " ".join([self.name, *map(str, self.params)]) + ")"


@dataclass(frozen=True, slots=True)
class Function:
    """A numeric function (fluent) declaration ``(name ?x - t ...) - number``."""

    name: str
    params: tuple[Variable, ...]
    source: SourceLoc | None = _loc()

    @property
    def arity(self) -> int:
        return len(self.params)

    def signature(self) -> str:
        return "(" + " ".join([self.name, *map(str, self.params)]) + ")"


# ---------------------------------------------------------------------------------- formulas


def _subst(term: str, binding: Mapping[str, str]) -> str:
    return binding.get(term, term)


@dataclass(frozen=True, slots=True)
class Atom:
    """``(predicate arg ...)``; an argument is a variable ``?x`` or a constant."""

    predicate: str
    args: tuple[str, ...]
    source: SourceLoc | None = _loc()

    def substitute(self, binding: Mapping[str, str]) -> Atom:
        """This atom with variables replaced by ``binding[var]`` (unbound ones kept)."""
        return Atom(self.predicate, tuple(_subst(a, binding) for a in self.args), self.source)

    def __str__(self) -> str:
        return "(" + " ".join((self.predicate, *self.args)) + ")"


@dataclass(frozen=True, slots=True)
class Not:
    body: Formula

    def __str__(self) -> str:
        return f"(not {self.body})"


@dataclass(frozen=True, slots=True)
class And:
    """A conjunction; ``And(())`` is *true*."""

    parts: tuple[Formula, ...]

    def __str__(self) -> str:
        return "(" + " ".join(["and", *map(str, self.parts)]) + ")"


@dataclass(frozen=True, slots=True)
class Or:
    """A disjunction; ``Or(())`` is *false*."""

    parts: tuple[Formula, ...]

    def __str__(self) -> str:
        return "(" + " ".join(["or", *map(str, self.parts)]) + ")"


@dataclass(frozen=True, slots=True)
class Imply:
    condition: Formula
    consequence: Formula

    def __str__(self) -> str:
        return f"(imply {self.condition} {self.consequence})"


@dataclass(frozen=True, slots=True)
class Exists:
    variables: tuple[Variable, ...]
    body: Formula

    def __str__(self) -> str:
        return f"(exists ({' '.join(map(str, self.variables))}) {self.body})"


@dataclass(frozen=True, slots=True)
class ForAll:
    variables: tuple[Variable, ...]
    body: Formula

    def __str__(self) -> str:
        return f"(forall ({' '.join(map(str, self.variables))}) {self.body})"


@dataclass(frozen=True, slots=True)
class Equals:
    """``(= a b)`` between two terms."""

    left: str
    right: str

    def __str__(self) -> str:
        return f"(= {self.left} {self.right})"


Formula = Atom | Not | And | Or | Imply | Exists | ForAll | Equals

# ------------------------------------------------------------------------ numeric expressions


@dataclass(frozen=True, slots=True)
class NumConst:
    value: float

    def __str__(self) -> str:
        return f"{self.value:g}"


@dataclass(frozen=True, slots=True)
class FluentRef:
    """``(function arg ...)`` used as a value or as the target of an ``increase``."""

    function: str
    args: tuple[str, ...]
    source: SourceLoc | None = _loc()

    def substitute(self, binding: Mapping[str, str]) -> FluentRef:
        return FluentRef(self.function, tuple(_subst(a, binding) for a in self.args), self.source)

    def __str__(self) -> str:
        return "(" + " ".join((self.function, *self.args)) + ")"


@dataclass(frozen=True, slots=True)
class BinOp:
    """``(op left right)`` with ``op`` one of ``+ - * /``."""

    op: Literal["+", "-", "*", "/"]
    left: NumExpr
    right: NumExpr

    def __post_init__(self) -> None:
        if self.op not in ("+", "-", "*", "/"):
            raise ValueError(f"unknown numeric operator {self.op!r}")

    def __str__(self) -> str:
        return f"({self.op} {self.left} {self.right})"


NumExpr = NumConst | FluentRef | BinOp

# ----------------------------------------------------------------------------------- effects


@dataclass(frozen=True, slots=True)
class AddEffect:
    atom: Atom

    def __str__(self) -> str:
        return str(self.atom)


@dataclass(frozen=True, slots=True)
class DelEffect:
    atom: Atom

    def __str__(self) -> str:
        return f"(not {self.atom})"


@dataclass(frozen=True, slots=True)
class Increase:
    fluent: FluentRef
    amount: NumExpr

    def __str__(self) -> str:
        return f"(increase {self.fluent} {self.amount})"


@dataclass(frozen=True, slots=True)
class ConditionalEffect:
    """``(when condition (and effect ...))``."""

    condition: Formula
    effects: tuple[Effect, ...]


@dataclass(frozen=True, slots=True)
class ForAllEffect:
    """``(forall (?x - t ...) (and effect ...))``."""

    variables: tuple[Variable, ...]
    effects: tuple[Effect, ...]


Effect = AddEffect | DelEffect | Increase | ConditionalEffect | ForAllEffect


def iter_effects(effects: tuple[Effect, ...]):
    """Every effect, descending into ``when`` and ``forall`` effects."""
    for effect in effects:
        yield effect
        if isinstance(effect, (ConditionalEffect, ForAllEffect)):
            yield from iter_effects(effect.effects)


# ------------------------------------------------------------------- actions, rules, samplers


@dataclass(frozen=True, slots=True)
class Action:
    name: str
    parameters: tuple[Variable, ...]
    precondition: Formula
    effects: tuple[Effect, ...]
    source: SourceLoc | None = _loc()

    def changed_predicates(self) -> frozenset[str]:
        """Names of the predicates this action adds or deletes (also conditionally)."""
        return frozenset(e.atom.predicate for e in iter_effects(self.effects)
                         if isinstance(e, (AddEffect, DelEffect)))


@dataclass(frozen=True, slots=True)
class DerivedPredicate:
    """``(:derived (predicate ?x - t ...) body)``; several rules for one predicate are OR-ed."""

    predicate: str
    params: tuple[Variable, ...]
    body: Formula
    source: SourceLoc | None = _loc()


@dataclass(frozen=True, slots=True)
class SamplerDecl:
    """A sampler (``kind='sampler'``) or a boolean test (``kind='test'``, no outputs).

    Given values for ``inputs`` satisfying the ``domain`` facts, the sampler produces values
    for ``outputs`` for which all ``certified`` facts hold. A test only decides whether its
    ``certified`` facts hold for the inputs.
    """

    name: str
    kind: Literal["sampler", "test"]
    inputs: tuple[Variable, ...]
    domain: tuple[Atom, ...]
    outputs: tuple[Variable, ...]
    certified: tuple[Atom, ...]
    source: SourceLoc | None = _loc()

    def certified_predicates(self) -> frozenset[str]:
        return frozenset(a.predicate for a in self.certified)


def _index(items, key: str, what: str) -> Mapping:
    table: dict = {}
    for item in items:
        name = getattr(item, key)
        if name in table:
            raise ValueError(f"duplicate {what} {name!r}")
        table[name] = item
    return MappingProxyType(table)


@dataclass(frozen=True, slots=True)
class Domain:
    """A whole domain, its included files merged in. Build it with ``parse_domain``."""

    name: str
    requirements: tuple[str, ...]
    types: tuple[Type, ...]
    constants: tuple[Constant, ...]
    predicates: tuple[Predicate, ...]
    functions: tuple[Function, ...]
    actions: tuple[Action, ...]
    derived: tuple[DerivedPredicate, ...]
    samplers: tuple[SamplerDecl, ...]
    source_files: tuple[str, ...]
    source: SourceLoc | None = _loc()
    _types: Mapping[str, Type] = field(init=False, repr=False, compare=False)
    _predicates: Mapping[str, Predicate] = field(init=False, repr=False, compare=False)
    _functions: Mapping[str, Function] = field(init=False, repr=False, compare=False)
    _actions: Mapping[str, Action] = field(init=False, repr=False, compare=False)
    _samplers: Mapping[str, SamplerDecl] = field(init=False, repr=False, compare=False)
    _certifiers: Mapping[str, SamplerDecl] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        types = _index(self.types, "name", "type")
        for t in self.types:
            if (t.parent is None) != (t.name == ROOT_TYPE) or (t.parent and t.parent not in types):
                raise ValueError(f"type {t.name!r} has a bad parent {t.parent!r}")
        certifiers: dict[str, SamplerDecl] = {}
        for sampler in self.samplers:
            for pred in sampler.certified_predicates():
                if certifiers.setdefault(pred, sampler) is not sampler:
                    raise ValueError(f"predicate {pred!r} is certified by two samplers")
        set_ = object.__setattr__
        set_(self, "_types", types)
        set_(self, "_predicates", _index(self.predicates, "name", "predicate"))
        set_(self, "_functions", _index(self.functions, "name", "function"))
        set_(self, "_actions", _index(self.actions, "name", "action"))
        set_(self, "_samplers", _index(self.samplers, "name", "sampler"))
        set_(self, "_certifiers", MappingProxyType(certifiers))

    def __reduce__(self):
        """Pickle the declarations only (process pools); the indexes are rebuilt."""
        return (Domain, (self.name, self.requirements, self.types, self.constants,
                         self.predicates, self.functions, self.actions, self.derived,
                         self.samplers, self.source_files, self.source))

    # -- lookups (KeyError for unknown names: asking for one is a bug, user input is checked
    #    by the parser) --
    def type(self, name: str) -> Type:
        return self._types[name]

    def predicate(self, name: str) -> Predicate:
        return self._predicates[name]

    def function(self, name: str) -> Function:
        return self._functions[name]

    def action(self, name: str) -> Action:
        return self._actions[name]

    def sampler(self, name: str) -> SamplerDecl:
        return self._samplers[name]

    def has_type(self, name: str) -> bool:
        return name in self._types

    # -- the type hierarchy --
    def type_ancestors(self, name: str) -> tuple[str, ...]:
        """``name`` itself, its parent, ... up to ``object``."""
        chain = [name]
        while (parent := self._types[chain[-1]].parent) is not None:
            chain.append(parent)
        return tuple(chain)

    def is_subtype(self, name: str, parent: str) -> bool:
        """True if ``name`` is ``parent`` or a (transitive) subtype of it."""
        return parent in self.type_ancestors(name)

    def subtypes_of(self, name: str) -> tuple[str, ...]:
        """The strict (transitive) subtypes of ``name``, sorted; ``name`` itself excluded."""
        self._types[name]  # KeyError for an unknown type
        return tuple(sorted(t.name for t in self.types
                            if t.name != name and self.is_subtype(t.name, name)))

    # -- facts and who establishes them --
    def derived_predicates(self) -> frozenset[str]:
        return frozenset(rule.predicate for rule in self.derived)

    def fluent_predicates(self) -> frozenset[str]:
        """Predicates some action adds or deletes."""
        return frozenset().union(*(a.changed_predicates() for a in self.actions))

    def static_predicates(self) -> frozenset[str]:
        """Predicates no action changes and no derived rule defines.

        Each is either certified by a sampler (see :meth:`certifier_of`) or, if not, a fact
        the problem states in its initial state (see :meth:`initial_fact_predicates`).
        """
        return (frozenset(self._predicates) - self.fluent_predicates()
                - self.derived_predicates())

    def certifier_of(self, predicate: str) -> SamplerDecl | None:
        """The sampler or test that certifies ``predicate``, or ``None`` if none does."""
        return self._certifiers.get(predicate)

    def initial_fact_predicates(self) -> frozenset[str]:
        """Static predicates no sampler certifies: the problem's initial state lists them."""
        return frozenset(p for p in self.static_predicates() if p not in self._certifiers)

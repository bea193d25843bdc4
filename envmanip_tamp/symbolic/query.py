"""Conjunctive queries: formulas compiled for joining against indexed facts.

A conjunction (an action's precondition, a derived rule's body, an ``exists``) becomes a
:class:`Query`: the positive atoms to join (static ones first) and the other conjuncts as
*filters*, each with its free variables, so the join can check it as soon as they are bound.
Nested ``and`` is flattened and ``exists`` pulled up, its variables renamed apart from the
ones in scope. :mod:`envmanip_tamp.symbolic.state` runs the joins.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from envmanip_tamp.symbolic import model as m

__all__ = ["Query", "compile_conjunction", "free_variables", "substitute"]


def free_variables(formula: m.Formula) -> frozenset[str]:
    """The variables of ``formula`` no quantifier inside it binds."""
    match formula:
        case m.Atom(args=args):
            return frozenset(a for a in args if a.startswith("?"))
        case m.Equals(left=left, right=right):
            return frozenset(a for a in (left, right) if a.startswith("?"))
        case m.Not(body=body):
            return free_variables(body)
        case m.And(parts=parts) | m.Or(parts=parts):
            return frozenset().union(*map(free_variables, parts))
        case m.Imply(condition=c, consequence=d):
            return free_variables(c) | free_variables(d)
        case m.Exists(variables=vs, body=body) | m.ForAll(variables=vs, body=body):
            return free_variables(body) - {v.name for v in vs}
    raise TypeError(f"not a formula: {formula!r}")


def substitute(formula: m.Formula, binding: Mapping[str, str]) -> m.Formula:
    """``formula`` with its free variables replaced by ``binding`` (quantified ones kept)."""
    match formula:
        case m.Atom():
            return formula.substitute(binding)
        case m.Equals(left=left, right=right):
            return m.Equals(binding.get(left, left), binding.get(right, right))
        case m.Not(body=body):
            return m.Not(substitute(body, binding))
        case m.And(parts=parts):
            return m.And(tuple(substitute(p, binding) for p in parts))
        case m.Or(parts=parts):
            return m.Or(tuple(substitute(p, binding) for p in parts))
        case m.Imply(condition=c, consequence=d):
            return m.Imply(substitute(c, binding), substitute(d, binding))
        case m.Exists(variables=vs, body=body) | m.ForAll(variables=vs, body=body):
            inner = {k: v for k, v in binding.items() if k not in {x.name for x in vs}}
            return type(formula)(vs, substitute(body, inner))
    raise TypeError(f"not a formula: {formula!r}")


@dataclass(frozen=True, slots=True)
class Query:
    """A conjunction compiled for joining.

    ``variables`` are the ones the query binds: the given ones (an action's parameters, a
    rule's head), which a caller may bind beforehand, then the existential ones pulled up from
    ``exists`` (renamed apart), which are always the query's own; ``positives`` the atoms
    to join, static ones first;
    ``checks[i][k]`` tells whether the value bound at position ``k`` of atom ``i`` needs a type
    check (the predicate's declared type is wider than the variable's); ``filters`` the other
    conjuncts with their free variables.
    """

    variables: tuple[m.Variable, ...]
    positives: tuple[m.Atom, ...]
    checks: tuple[tuple[bool, ...], ...]
    filters: tuple[tuple[m.Formula, frozenset[str]], ...]
    given: int = 0
    local: frozenset[str] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "local",
                           frozenset(v.name for v in self.variables[self.given:]))


def _conjuncts(formula: m.Formula, variables: list[m.Variable], parts: list[m.Formula]) -> None:
    """Flatten ``and`` and pull up ``exists`` (renaming clashing variables) into ``parts``."""
    if isinstance(formula, m.And):
        for part in formula.parts:
            _conjuncts(part, variables, parts)
    elif isinstance(formula, m.Exists):
        taken = {v.name for v in variables}
        renames, fresh = {}, []
        for v in formula.variables:
            name, k = v.name, 0
            while name in taken:
                k += 1
                name = f"{v.name}~{k}"
            taken.add(name)
            fresh.append(m.Variable(name, v.type))
            if name != v.name:
                renames[v.name] = name
        variables.extend(fresh)
        _conjuncts(substitute(formula.body, renames) if renames else formula.body,
                   variables, parts)
    else:
        parts.append(formula)


def compile_conjunction(domain: m.Domain, formula: m.Formula, variables: tuple[m.Variable, ...],
                        static_predicates: frozenset[str]) -> Query:
    """``formula`` (a conjunction, possibly under ``exists``) as a query binding ``variables``
    and the existential variables."""
    all_vars, parts = list(variables), []
    _conjuncts(formula, all_vars, parts)
    types = {v.name: v.type for v in all_vars}
    atoms = [p for p in parts if isinstance(p, m.Atom)]
    atoms.sort(key=lambda a: a.predicate not in static_predicates)
    checks = tuple(
        tuple(a in types and not domain.is_subtype(param.type, types[a])
              for a, param in zip(atom.args, domain.predicate(atom.predicate).params))
        for atom in atoms)
    filters = tuple((p, free_variables(p)) for p in parts if not isinstance(p, m.Atom))
    return Query(tuple(all_vars), tuple(atoms), checks, filters, len(variables))

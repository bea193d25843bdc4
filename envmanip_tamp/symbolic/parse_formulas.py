"""Reading the formulas of a PDDL domain (`envmanip_tamp.symbolic.parser`): terms and atoms
against their declarations, formulas, effects, numeric expressions and the conjunctions of a
sampler declaration, each in a `Scope` of visible variables. `FormulaReader` is a part of the
parser's builder: it uses the builder's declarations (``predicates``, ``functions``,
``constants``, ``types``) and its error helpers (``err``, ``loc``, ``name``)."""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass

from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.sexpr import SExpr, SList, Symbol, show


def listing(names) -> str:
    """Names for a message: ``[a, b, c]``, sorted."""
    return "[" + ", ".join(sorted(names)) + "]"


def suggest(name: str, known, fallback: str) -> str:
    """``fallback``, and the closest of the ``known`` names to ``name`` if one is close."""
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"{fallback}; did you mean '{close[0]}'?" if close else fallback


@dataclass(frozen=True, slots=True)
class Scope:
    """The variables visible in a formula, and how to describe them in messages."""

    variables: dict[str, str]  # name -> type
    owner: str  # "action 'walk'"
    kinds: str  # "a parameter or quantified variable"

    def extend(self, variables: Sequence[m.Variable]) -> Scope:
        return Scope({**self.variables, **{v.name: v.type for v in variables}},
                      self.owner, self.kinds)


class FormulaReader:
    """The formula-reading part of the parser's builder (see the module docstring)."""

    def term(self, node: SExpr, scope: Scope) -> tuple[str, str]:
        """(term, its type)."""
        if not isinstance(node, Symbol) or node.quoted:
            raise self.err(node, f"expected a variable or constant in {scope.owner}, found "
                           f"{show(node)}", "?x or a constant name")
        if node.text.startswith("?"):
            if node.text not in scope.variables:
                names = ", ".join(scope.variables) or "none declared"
                raise self.err(node, f"undeclared variable {node.text} in {scope.owner}",
                               f"{scope.kinds}: {names}")
            return node.text, scope.variables[node.text]
        if node.text not in self.constants:
            raise self.err(node, f"unknown constant '{node.text}' in {scope.owner}",
                           "a variable ?x or a constant declared in :constants "
                           + listing(self.constants) if self.constants else
                           "a variable ?x; the domain declares no constants")
        return node.text, self.constants[node.text].type

    def args(self, node: SList, decl: m.Predicate | m.Function, scope: Scope,
             ) -> tuple[str, ...]:
        given = node.items[1:]
        if len(given) != decl.arity:
            raise self.err(node, f"'{decl.name}' takes {decl.arity} argument(s), got "
                           f"{len(given)} in {scope.owner}", decl.signature())
        out = []
        for k, (arg, param) in enumerate(zip(given, decl.params, strict=True), 1):
            text, kind = self.term(arg, scope)
            if not self.is_subtype(kind, param.type):
                raise self.err(arg, f"argument {k} of '{decl.name}' is {text} of type "
                               f"'{kind}', which is not a '{param.type}'",
                               f"a {param.type} (or a subtype) as in {decl.signature()}")
            out.append(text)
        return tuple(out)

    def atom(self, node: SExpr, scope: Scope) -> m.Atom:
        name = node.head if isinstance(node, SList) else None
        if name is None:
            raise self.err(node, f"expected an atom in {scope.owner}, found {show(node)}",
                           "(predicate arg ...)")
        if name not in self.predicates:
            raise self.err(node, f"unknown predicate '{name}' in {scope.owner}; declared: "
                           f"{listing(self.predicates)}",
                           suggest(name, self.predicates, "a predicate of :predicates"))
        return m.Atom(name, self.args(node, self.predicates[name], scope), self.loc(node))

    def arity(self, node: SList, n: int, scope: Scope) -> tuple[SExpr, ...]:
        if len(node.items) != n + 1:
            raise self.err(node, f"'{node.head}' takes {n} argument(s), got "
                           f"{len(node.items) - 1} in {scope.owner}")
        return node.items[1:]

    def quantified(self, node: SList, scope: Scope) -> tuple[tuple[m.Variable, ...], Scope]:
        spec, _ = self.arity(node, 2, scope)
        variables = self.variables(spec, f"({node.head} ...) in {scope.owner}", "variable",
                                   taken=tuple(scope.variables))
        return variables, scope.extend(variables)

    def formula(self, node: SExpr, scope: Scope) -> m.Formula:
        head = node.head if isinstance(node, SList) else None
        if head in ("and", "or"):
            parts = tuple(self.formula(x, scope) for x in node.items[1:])
            return m.And(parts) if head == "and" else m.Or(parts)
        if head == "not":
            return m.Not(self.formula(self.arity(node, 1, scope)[0], scope))
        if head == "imply":
            cond, then = self.arity(node, 2, scope)
            return m.Imply(self.formula(cond, scope), self.formula(then, scope))
        if head in ("exists", "forall"):
            variables, inner = self.quantified(node, scope)
            body = self.formula(node.items[2], inner)
            return m.Exists(variables, body) if head == "exists" else m.ForAll(variables, body)
        if head == "=":
            left, right = self.arity(node, 2, scope)
            return m.Equals(self.term(left, scope)[0], self.term(right, scope)[0])
        if head in ("<", "<=", ">", ">="):
            raise self.err(node, f"numeric comparison '{head}' is not supported",
                           "a formula over atoms")
        return self.atom(node, scope)

    def effects(self, node: SExpr, scope: Scope) -> tuple[m.Effect, ...]:
        head = node.head if isinstance(node, SList) else None
        if head == "and":
            return tuple(e for x in node.items[1:] for e in self.effects(x, scope))
        if head == "when":
            cond, then = self.arity(node, 2, scope)
            return (m.ConditionalEffect(self.formula(cond, scope), self.effects(then, scope)),)
        if head == "forall":
            variables, inner = self.quantified(node, scope)
            return (m.ForAllEffect(variables, self.effects(node.items[2], inner)),)
        if head == "increase":
            target, amount = self.arity(node, 2, scope)
            fluent = self.numeric(target, scope)
            if not isinstance(fluent, m.FluentRef):
                raise self.err(target, f"increase needs a fluent, found {show(target)}",
                               "(increase (function ...) amount)")
            return (m.Increase(fluent, self.numeric(amount, scope)),)
        if head in ("decrease", "assign", "scale-up", "scale-down"):
            raise self.err(node, f"effect '{head}' is not supported",
                           "add, (not ...), (when ...), (forall ...) or (increase ...)")
        atom = self.atom(self.arity(node, 1, scope)[0] if head == "not" else node, scope)
        if atom.predicate in {d.predicate for d in self.derived}:
            raise self.err(node, f"derived predicate '{atom.predicate}' cannot be an effect "
                           f"of {scope.owner}", "effects on predicates no :derived rule defines")
        return (m.DelEffect(atom) if head == "not" else m.AddEffect(atom),)

    def numeric(self, node: SExpr, scope: Scope) -> m.NumExpr:
        if isinstance(node, Symbol):
            try:
                return m.NumConst(float(node.text))
            except ValueError:
                raise self.err(node, f"expected a number or (function ...) in {scope.owner}, "
                               f"found {show(node)}") from None
        head = node.head
        if head in ("+", "*") and len(node.items) >= 3:
            value = self.numeric(node.items[1], scope)
            for item in node.items[2:]:
                value = m.BinOp(head, value, self.numeric(item, scope))
            return value
        if head in ("-", "/", "+", "*"):
            left, right = self.arity(node, 2, scope)
            return m.BinOp(head, self.numeric(left, scope), self.numeric(right, scope))
        if head not in self.functions:
            declared = listing(self.functions) if self.functions else "none"
            raise self.err(node, f"unknown function '{head}' in {scope.owner}; declared: "
                           f"{declared}",
                           suggest(str(head), self.functions, "a function of :functions"))
        return m.FluentRef(head, self.args(node, self.functions[head], scope), self.loc(node))

    def conjunction(self, node: SExpr, scope: Scope) -> tuple[m.Atom, ...]:
        parts = node.items[1:] if isinstance(node, SList) and node.head == "and" else (node,)
        for part in parts:
            head = part.head if isinstance(part, SList) else None
            if head in ("and", "or", "not", "imply", "exists", "forall", "=", "when"):
                raise self.err(part, f"({head} ...) is not allowed in {scope.owner}",
                               "a conjunction of atoms: (and (p ?x ...) ...)")
        return tuple(self.atom(p, scope) for p in parts)

"""PDDL domain files -> :class:`~envmanip_tamp.symbolic.model.Domain`, with semantic checks.

Supported: ``(define (domain NAME) ...)`` with ``:requirements``, ``:types`` (``object`` is the
implicit root), ``:constants``, ``:predicates``, ``:functions`` (``- number``), ``:action``
(``:parameters``, ``:precondition``, ``:effect``; formulas ``and or not imply exists forall =``;
effects ``and not when forall increase``), ``:derived``. Names are case-insensitive.
Requirements are checked for spelling, not against the features used.

Our two extensions:

``(:include "other.pddl")``
    At the top level of ``define``: merge every declaration of another domain file, which
    must lie in the *same folder* (a bare file name: no directory part, not absolute). Include
    cycles are errors; a file included twice is read once. Declarations then merge by name:
    a type, predicate, function or constant may be re-declared identically by another file
    (a new type may subtype an included one); a different parent or signature is an error.
    Actions and samplers are defined once. The domain's name is the including file's.

``(:sampler NAME :inputs (?a - t ...) :domain F :outputs (?b - t ...) :certified F)``
``(:test NAME :inputs (...) :domain F :certified F)``
    PDDLStream-style declarations of the geometric samplers: given inputs for which the
    ``:domain`` facts hold, a sampler yields outputs for which the ``:certified`` facts hold;
    a test has no outputs and decides its certified facts. ``:domain`` and ``:certified`` are
    conjunctions of atoms. Checked: inputs and outputs are disjoint; certified atoms use only
    inputs and outputs and every output appears in one; domain atoms use only inputs; both
    name static predicates (no action changes them, no ``:derived`` rule defines them); no
    predicate is certified by two samplers.

Every error is an :class:`~envmanip_tamp.errors.InputError` reading ``FILE:LINE: what
(expected ...)``. Problems in different sections are collected and reported together.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from envmanip_tamp.errors import InputError, Problem
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.sexpr import (
    NAME,
    DomainFile,
    SExpr,
    SList,
    Symbol,
    load_domain_files,
    show,
)

__all__ = ["REQUIRED_TYPE", "REQUIREMENTS", "parse_domain"]

REQUIREMENTS = (":action-costs", ":adl", ":conditional-effects", ":derived-predicates",
                ":disjunctive-preconditions", ":equality", ":existential-preconditions",
                ":negative-preconditions", ":numeric-fluents", ":quantified-preconditions",
                ":strips", ":typing", ":universal-preconditions")
REQUIRED_TYPE = "movable"  # the planner's object types are the subtypes of this one
_RESERVED = frozenset({"and", "or", "not", "imply", "exists", "forall", "when", "increase",
                       "either", "define", "domain", "number"})


def parse_domain(path: str | Path) -> m.Domain:
    """Read the domain file ``path`` and the files it includes; validate; build the model.

    Raises :class:`~envmanip_tamp.errors.InputError` listing every problem found.
    """
    return _Builder(load_domain_files(Path(path))).build()


def _listing(names) -> str:
    return "[" + ", ".join(sorted(names)) + "]"


def _suggest(name: str, known, fallback: str) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"{fallback}; did you mean '{close[0]}'?" if close else fallback


# ---------------------------------------------------------------------------- the builder


@dataclass(frozen=True, slots=True)
class _Scope:
    """The variables visible in a formula, and how to describe them in messages."""

    variables: dict[str, str]  # name -> type
    owner: str  # "action 'walk'"
    kinds: str  # "a parameter or quantified variable"

    def extend(self, variables: Sequence[m.Variable]) -> _Scope:
        return _Scope({**self.variables, **{v.name: v.type for v in variables}},
                      self.owner, self.kinds)


class _Builder:
    def __init__(self, files: list[DomainFile]):
        self.files = files
        self.file = files[-1].path
        self.problems: list[Problem] = []
        self.requirements: set[str] = set()
        self.types: dict[str, m.Type] = {m.ROOT_TYPE: m.Type(m.ROOT_TYPE, None)}
        self.constants: dict[str, m.Constant] = {}
        self.predicates: dict[str, m.Predicate] = {}
        self.functions: dict[str, m.Function] = {}
        self.derived: list[m.DerivedPredicate] = []
        self.actions: dict[str, m.Action] = {}
        self.samplers: dict[str, m.SamplerDecl] = {}

    def build(self) -> m.Domain:
        self._stage((":requirements",), self._requirements)
        self._stage((":types",), self._types)
        self._check_type_hierarchy()
        self._stage((":constants",), self._constants)
        self._stage((":predicates",), self._predicates)
        self._stage((":functions",), self._functions)
        self._stage((":derived",), self._derived)
        self._stage((":action",), self._action)
        self._stage((":sampler", ":test"), self._sampler)
        self._check_samplers()
        top = self.files[-1]
        return m.Domain(top.name, tuple(sorted(self.requirements)), tuple(self.types.values()),
                        tuple(self.constants.values()), tuple(self.predicates.values()),
                        tuple(self.functions.values()), tuple(self.actions.values()),
                        tuple(self.derived), tuple(self.samplers.values()),
                        tuple(f.path for f in self.files), m.SourceLoc(top.path, top.line))

    def _stage(self, heads: tuple[str, ...], handle: Callable[[SList], None]) -> None:
        """Run ``handle`` on every section with one of ``heads``; raise what went wrong."""
        for f in self.files:
            for sec in f.sections:
                if sec.head in heads:
                    self.file = f.path
                    try:
                        handle(sec)
                    except InputError as exc:
                        self.problems.extend(exc.problems)
        if self.problems:
            raise InputError(self.problems)

    def problem(self, at: SExpr | m.SourceLoc | None, what: str,
                expected: str | None = None) -> Problem:
        if isinstance(at, m.SourceLoc):
            return Problem(at.file, what, at.line, expected=expected)
        return Problem(self.file, what, at.line if at else None, expected=expected)

    def err(self, at: SExpr | m.SourceLoc | None, what: str,
            expected: str | None = None) -> InputError:
        return InputError(self.problem(at, what, expected))

    def loc(self, node: SExpr) -> m.SourceLoc:
        return m.SourceLoc(self.file, node.line)

    # -- names, typed lists --
    def name(self, node: SExpr, what: str, *, variable: bool = False) -> str:
        ok = (isinstance(node, Symbol) and not node.quoted
              and node.text.startswith("?") == variable)
        text = node.text[1:] if ok and variable else getattr(node, "text", "")
        if ok and not variable and text in _RESERVED:
            raise self.err(node, f"expected {what}, found the keyword '{text}'",
                           "a name that is not a PDDL keyword")
        if not ok or not NAME.match(text):
            shape = "?name" if variable else "a name"
            raise self.err(node, f"expected {what}, found {show(node)}",
                           f"{shape} of letters, digits, '-' and '_', starting with a letter")
        return node.text

    def typed_list(self, items: Sequence[SExpr], what: str, *, variables: bool,
                   ) -> list[tuple[Symbol, Symbol | None]]:
        """``a b - t c`` -> [(a, t), (b, t), (c, None)]; ``None`` means ``object``."""
        out: list[tuple[Symbol, Symbol | None]] = []
        pending: list[Symbol] = []
        i = 0
        while i < len(items):
            item = items[i]
            if isinstance(item, Symbol) and item.text == "-" and not item.quoted:
                kind = items[i + 1] if i + 1 < len(items) else None
                if not pending or not isinstance(kind, Symbol) or kind.quoted:
                    found = "nothing" if kind is None else show(kind)
                    raise self.err(item, f"bad '-' in {what}: found {found} after it"
                                   if pending else f"'-' with no name before it in {what}",
                                   "NAME ... - TYPE (either-types are not supported)")
                out += [(p, kind) for p in pending]
                pending, i = [], i + 2
                continue
            self.name(item, "a variable" if variables else "a name", variable=variables)
            pending.append(item)  # type: ignore[arg-type]
            i += 1
        return out + [(p, None) for p in pending]

    def type_name(self, node: Symbol | None, of: str) -> str:
        name = m.ROOT_TYPE if node is None else node.text
        if name not in self.types:
            raise self.err(node, f"type '{name}' of {of} is not in the domain's types "
                           f"{_listing(self.types)}", _suggest(name, self.types,
                                                                 "a type declared in :types"))
        return name

    def variables(self, node: SExpr, what: str, kind: str,
                  taken: Sequence[str] = ()) -> tuple[m.Variable, ...]:
        if not isinstance(node, SList):
            raise self.err(node, f"expected a list of variables for {what}, found {show(node)}",
                           "(?x - type ...)")
        out: list[m.Variable] = []
        for sym, kind_sym in self.typed_list(node.items, what, variables=True):
            if sym.text in taken or any(v.name == sym.text for v in out):
                raise self.err(sym, f"variable {sym.text} is declared twice in {what}",
                               "distinct variable names")
            out.append(m.Variable(sym.text, self.type_name(kind_sym, f"{kind} {sym.text}")))
        return tuple(out)

    def is_subtype(self, name: str, parent: str) -> bool:
        while name is not None:
            if name == parent:
                return True
            name = self.types[name].parent  # type: ignore[assignment]
        return False

    # -- declarations --
    def _requirements(self, sec: SList) -> None:
        for item in sec.items[1:]:
            if not isinstance(item, Symbol) or item.text not in REQUIREMENTS:
                raise self.err(item, f"unknown requirement {show(item)}",
                               "one of " + ", ".join(REQUIREMENTS))
            self.requirements.add(item.text)

    def _types(self, sec: SList) -> None:
        for sym, parent_sym in self.typed_list(sec.items[1:], "the :types section",
                                               variables=False):
            parent = m.ROOT_TYPE if parent_sym is None else parent_sym.text
            if sym.text == m.ROOT_TYPE:
                if parent_sym is not None:
                    raise self.err(sym, "the root type 'object' cannot have a parent")
                continue
            new = m.Type(sym.text, parent, self.loc(sym))
            self._declare(self.types, new, sym, "type", lambda t: f"parent '{t.parent}'")

    def _declare(self, table: dict, new, node: SExpr, kind: str, shape: Callable) -> None:
        """Add ``new`` to ``table``; an identical declaration in another file is merged."""
        old = table.get(new.name)
        if old is None:
            table[new.name] = new
        elif old.source.file == self.file:
            raise self.err(node, f"{kind} '{new.name}' is declared twice (first at "
                           f"{old.source})", f"each {kind} declared once per file")
        elif shape(old) != shape(new):
            raise self.err(node, f"{kind} '{new.name}' is redeclared with {shape(new)}, but "
                           f"{old.source} declares it with {shape(old)}",
                           "the same declaration as the included file, or a new name")

    def _check_type_hierarchy(self) -> None:
        for t in self.types.values():
            if t.parent is not None and t.parent not in self.types:
                self.problems.append(self.problem(
                    t.source, f"parent type '{t.parent}' of type '{t.name}' is not in the "
                    f"domain's types {_listing(self.types)}",
                    _suggest(t.parent, self.types, "a declared type")))
        if self.problems:
            raise InputError(self.problems)
        for t in self.types.values():
            chain = [t.name]
            while (parent := self.types[chain[-1]].parent) is not None:
                if parent in chain:
                    cycle = " -> ".join(chain[chain.index(parent):] + [parent])
                    raise self.err(self.types[parent].source, "the type hierarchy has a "
                                   f"cycle: {cycle}", "every type to descend from 'object'")
                chain.append(parent)
        if REQUIRED_TYPE not in self.types:
            top = self.files[-1]
            raise self.err(m.SourceLoc(top.path, top.line), f"the domain declares no type "
                           f"'{REQUIRED_TYPE}'", f"a type '{REQUIRED_TYPE}' whose subtypes are "
                           "the object types (chair, box, ...) that scenes may use")

    def _constants(self, sec: SList) -> None:
        for sym, kind in self.typed_list(sec.items[1:], "the :constants section",
                                         variables=False):
            new = m.Constant(sym.text, self.type_name(kind, f"constant '{sym.text}'"),
                             self.loc(sym))
            self._declare(self.constants, new, sym, "constant", lambda c: f"type '{c.type}'")

    def _skeleton(self, node: SExpr, kind: str) -> tuple[str, tuple[m.Variable, ...]]:
        if not isinstance(node, SList) or not node.items:
            raise self.err(node, f"expected a {kind} declaration, found {show(node)}",
                           "(name ?x - type ...)")
        name = self.name(node.items[0], f"a {kind} name")
        params = self.variables(SList(node.items[1:], node.line), f"{kind} '{name}'",
                                "parameter")
        return name, params

    def _predicates(self, sec: SList) -> None:
        for item in sec.items[1:]:
            name, params = self._skeleton(item, "predicate")
            self._declare(self.predicates, m.Predicate(name, params, self.loc(item)), item,
                          "predicate", lambda p: "signature " + p.signature())

    def _functions(self, sec: SList) -> None:
        items, i = sec.items[1:], 0
        while i < len(items):
            item = items[i]
            if isinstance(item, Symbol) and item.text == "-":
                kind = items[i + 1] if i + 1 < len(items) else None
                if not (isinstance(kind, Symbol) and kind.text == "number"):
                    raise self.err(item, "a function's type must be 'number', found "
                                   + ("nothing" if kind is None else show(kind)), "- number")
                i += 2
                continue
            name, params = self._skeleton(item, "function")
            self._declare(self.functions, m.Function(name, params, self.loc(item)), item,
                          "function", lambda f: "signature " + f.signature())
            i += 1

    # -- formulas, effects, numeric expressions --
    def term(self, node: SExpr, scope: _Scope) -> tuple[str, str]:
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
                           + _listing(self.constants) if self.constants else
                           "a variable ?x; the domain declares no constants")
        return node.text, self.constants[node.text].type

    def args(self, node: SList, decl: m.Predicate | m.Function, scope: _Scope,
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

    def atom(self, node: SExpr, scope: _Scope) -> m.Atom:
        name = node.head if isinstance(node, SList) else None
        if name is None:
            raise self.err(node, f"expected an atom in {scope.owner}, found {show(node)}",
                           "(predicate arg ...)")
        if name not in self.predicates:
            raise self.err(node, f"unknown predicate '{name}' in {scope.owner}; declared: "
                           f"{_listing(self.predicates)}",
                           _suggest(name, self.predicates, "a predicate of :predicates"))
        return m.Atom(name, self.args(node, self.predicates[name], scope), self.loc(node))

    def arity(self, node: SList, n: int, scope: _Scope) -> tuple[SExpr, ...]:
        if len(node.items) != n + 1:
            raise self.err(node, f"'{node.head}' takes {n} argument(s), got "
                           f"{len(node.items) - 1} in {scope.owner}")
        return node.items[1:]

    def quantified(self, node: SList, scope: _Scope) -> tuple[tuple[m.Variable, ...], _Scope]:
        spec, _ = self.arity(node, 2, scope)
        variables = self.variables(spec, f"({node.head} ...) in {scope.owner}", "variable",
                                   taken=tuple(scope.variables))
        return variables, scope.extend(variables)

    def formula(self, node: SExpr, scope: _Scope) -> m.Formula:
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

    def effects(self, node: SExpr, scope: _Scope) -> tuple[m.Effect, ...]:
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

    def numeric(self, node: SExpr, scope: _Scope) -> m.NumExpr:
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
            declared = _listing(self.functions) if self.functions else "none"
            raise self.err(node, f"unknown function '{head}' in {scope.owner}; declared: "
                           f"{declared}",
                           _suggest(str(head), self.functions, "a function of :functions"))
        return m.FluentRef(head, self.args(node, self.functions[head], scope), self.loc(node))

    # -- rules, actions, samplers --
    def keyed(self, items: Sequence[SExpr], allowed: tuple[str, ...], owner: str,
              ) -> dict[str, SExpr]:
        out: dict[str, SExpr] = {}
        for i in range(0, len(items), 2):
            key = items[i]
            text = key.text if isinstance(key, Symbol) and not key.quoted else None
            if text not in allowed:
                raise self.err(key, f"unexpected {show(key)} in {owner}",
                               "one of " + ", ".join(allowed))
            if text in out:
                raise self.err(key, f"{text} appears twice in {owner}")
            if i + 1 >= len(items):
                raise self.err(key, f"{text} has no value in {owner}")
            out[text] = items[i + 1]
        return out

    def _derived(self, sec: SList) -> None:
        if len(sec.items) != 3 or not isinstance(sec.items[1], SList):
            raise self.err(sec, "bad :derived rule", "(:derived (predicate ?x - type ...) F)")
        name, params = self._skeleton(sec.items[1], "predicate")
        if name not in self.predicates:
            raise self.err(sec.items[1], f"derived predicate '{name}' is not declared in "
                           ":predicates", _suggest(name, self.predicates,
                                          f"({name} ?x - type ...) in :predicates"))
        declared = self.predicates[name]
        if tuple(p.type for p in params) != tuple(p.type for p in declared.params):
            rule = m.Predicate(name, params).signature()
            raise self.err(sec.items[1], f"derived rule head {rule} does not match the "
                           f"declaration at {declared.source}", declared.signature())
        scope = _Scope({p.name: p.type for p in params}, f"the :derived rule for '{name}'",
                       "a parameter of the rule or a quantified variable")
        body = self.formula(sec.items[2], scope)
        self.derived.append(m.DerivedPredicate(name, params, body, self.loc(sec)))

    def _action(self, sec: SList) -> None:
        if len(sec.items) < 2:
            raise self.err(sec, "an action needs a name", "(:action NAME :parameters (...) ...)")
        name = self.name(sec.items[1], "an action name")
        if name in self.actions:
            raise self.err(sec.items[1], f"action '{name}' is already defined at "
                           f"{self.actions[name].source}", "each action defined once")
        owner = f"action '{name}'"
        keys = self.keyed(sec.items[2:], (":parameters", ":precondition", ":effect"), owner)
        if ":parameters" not in keys:
            raise self.err(sec, f"{owner} has no :parameters",
                           ":parameters (?x - type ...) after the action name")
        params = self.variables(keys[":parameters"], owner, "parameter")
        scope = _Scope({p.name: p.type for p in params}, owner,
                       "a parameter or quantified variable")
        pre = self.formula(keys[":precondition"], scope) if ":precondition" in keys else m.And(())
        effects = self.effects(keys[":effect"], scope) if ":effect" in keys else ()
        self.actions[name] = m.Action(name, params, pre, effects, self.loc(sec))

    def conjunction(self, node: SExpr, scope: _Scope) -> tuple[m.Atom, ...]:
        parts = node.items[1:] if isinstance(node, SList) and node.head == "and" else (node,)
        for part in parts:
            head = part.head if isinstance(part, SList) else None
            if head in ("and", "or", "not", "imply", "exists", "forall", "=", "when"):
                raise self.err(part, f"({head} ...) is not allowed in {scope.owner}",
                               "a conjunction of atoms: (and (p ?x ...) ...)")
        return tuple(self.atom(p, scope) for p in parts)

    def _sampler(self, sec: SList) -> None:
        kind = sec.head[1:]  # "sampler" | "test"
        if len(sec.items) < 2:
            raise self.err(sec, f"a {kind} needs a name", f"({sec.head} NAME :inputs ...)")
        name = self.name(sec.items[1], f"a {kind} name")
        if name in self.samplers:
            raise self.err(sec.items[1], f"sampler '{name}' is already defined at "
                           f"{self.samplers[name].source}", "each sampler defined once")
        owner = f"{kind} '{name}'"
        allowed = (":inputs", ":domain", ":outputs", ":certified")
        keys = self.keyed(sec.items[2:], allowed if kind == "sampler" else
                          (":inputs", ":domain", ":certified"), owner)
        inputs = self.variables(keys.get(":inputs", SList((), sec.line)), owner, "input")
        outputs = ()
        if kind == "sampler":
            if ":outputs" not in keys:
                raise self.err(sec, f"{owner} has no :outputs", "(:outputs (?x - type ...)); "
                               "a check without outputs is declared with (:test ...)")
            for sym in keys[":outputs"].items if isinstance(keys[":outputs"], SList) else ():
                if isinstance(sym, Symbol) and sym.text in {v.name for v in inputs}:
                    raise self.err(sym, f"{sym.text} is both an input and an output of {owner}",
                                   "inputs and outputs with distinct names")
            outputs = self.variables(keys[":outputs"], owner, "output")
        if ":certified" not in keys:
            raise self.err(sec, f"{owner} has no :certified facts", ":certified (and (p ...))")
        ins = _Scope({v.name: v.type for v in inputs}, f"the :domain of {owner}", "an input")
        domain = self.conjunction(keys[":domain"], ins) if ":domain" in keys else ()
        both = _Scope({**ins.variables, **{v.name: v.type for v in outputs}},
                      f"the :certified facts of {owner}", "an input or output")
        certified = self.conjunction(keys[":certified"], both)
        used = {a for atom in certified for a in atom.args}
        for out in outputs:
            if out.name not in used:
                raise self.err(keys[":outputs"], f"output {out.name} of {owner} appears in no "
                               ":certified fact", "every output in some certified fact")
        self.samplers[name] = m.SamplerDecl(name, kind, inputs, domain, outputs, certified,
                                            self.loc(sec))

    def _check_samplers(self) -> None:
        changers = {p: a for a in self.actions.values() for p in sorted(a.changed_predicates())}
        derived = {d.predicate for d in self.derived}
        certifier: dict[str, m.SamplerDecl] = {}
        for s in self.samplers.values():
            for part, atoms in (("certifies", s.certified), ("has in its :domain", s.domain)):
                for atom in atoms:
                    p = atom.predicate
                    why = ("a derived predicate" if p in derived else
                           f"which action '{changers[p].name}' changes" if p in changers else None)
                    if why:
                        self.problems.append(self.problem(
                            atom.source, f"{s.kind} '{s.name}' {part} '{p}', {why}",
                            "a static predicate: no action changes it, no :derived rule "
                            "defines it"))
            for atom in s.certified:
                first = certifier.setdefault(atom.predicate, s)
                if first is not s:
                    self.problems.append(self.problem(
                        atom.source, f"'{atom.predicate}' is certified by both "
                        f"'{first.name}' ({first.source}) and '{s.name}'",
                        "one sampler per certified predicate"))
        if self.problems:
            raise InputError(self.problems)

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

from collections.abc import Callable, Sequence
from pathlib import Path

from envmanip_tamp.errors import InputError, InputProblem
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.parse_formulas import FormulaReader, Scope, listing, suggest
from envmanip_tamp.symbolic.parse_samplers import SamplerReader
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


# ---------------------------------------------------------------------------- the builder


class _Builder(FormulaReader, SamplerReader):
    """The domain model built from the files' sections, with every problem found; formulas are
    read by `FormulaReader`, sampler declarations by `SamplerReader`."""

    def __init__(self, files: list[DomainFile]):
        self.files = files
        self.file = files[-1].path
        self.problems: list[InputProblem] = []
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
                expected: str | None = None) -> InputProblem:
        if isinstance(at, m.SourceLoc):
            return InputProblem(at.file, what, at.line, expected=expected)
        return InputProblem(self.file, what, at.line if at else None, expected=expected)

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
                           f"{listing(self.types)}", suggest(name, self.types,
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
                    f"domain's types {listing(self.types)}",
                    suggest(t.parent, self.types, "a declared type")))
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
                           ":predicates", suggest(name, self.predicates,
                                          f"({name} ?x - type ...) in :predicates"))
        declared = self.predicates[name]
        if tuple(p.type for p in params) != tuple(p.type for p in declared.params):
            rule = m.Predicate(name, params).signature()
            raise self.err(sec.items[1], f"derived rule head {rule} does not match the "
                           f"declaration at {declared.source}", declared.signature())
        scope = Scope({p.name: p.type for p in params}, f"the :derived rule for '{name}'",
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
        scope = Scope({p.name: p.type for p in params}, owner,
                       "a parameter or quantified variable")
        pre = self.formula(keys[":precondition"], scope) if ":precondition" in keys else m.And(())
        effects = self.effects(keys[":effect"], scope) if ":effect" in keys else ()
        self.actions[name] = m.Action(name, params, pre, effects, self.loc(sec))

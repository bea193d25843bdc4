"""Reading the sampler and test declarations of a PDDL domain (`envmanip_tamp.symbolic.parser`,
the ``(:sampler ...)`` and ``(:test ...)`` extension) and checking them against the rest of the
domain. `SamplerReader` is a part of the parser's builder, as `FormulaReader` is."""

from __future__ import annotations

from envmanip_tamp.errors import InputError
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.parse_formulas import Scope
from envmanip_tamp.symbolic.sexpr import SList, Symbol


class SamplerReader:
    """The sampler-reading part of the parser's builder (see the module docstring)."""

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
        ins = Scope({v.name: v.type for v in inputs}, f"the :domain of {owner}", "an input")
        domain = self.conjunction(keys[":domain"], ins) if ":domain" in keys else ()
        both = Scope({**ins.variables, **{v.name: v.type for v in outputs}},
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

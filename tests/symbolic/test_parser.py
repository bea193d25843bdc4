"""The PDDL reader and parser: accepted constructs, and one bad domain per kind of error.

Each bad snippet marks the line the error must point at with ``;!`` (a comment, so the marker
does not change the parse); the test checks that exact line, a key phrase, and that the
message reads ``FILE:LINE: ...``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from envmanip_tamp.errors import InputError
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic import parse_domain
from envmanip_tamp.symbolic.sexpr import SList, Symbol, read_sexprs

FIXTURES = Path(__file__).parent / "fixtures"

# A small valid domain; BAD snippets are built from it by textual edits or written out whole.
HEADER = """\
(define (domain mini)
  (:requirements :strips :typing :negative-preconditions :derived-predicates)
  (:types movable - object chair - movable conf path)
  (:predicates (at ?q - conf) (on ?o - movable ?q - conf) (link ?q1 ?q2 - conf ?t - path)
               (blocked ?t - path) (hit ?t - path ?o - movable))
"""
ACTION = """\
  (:action walk
    :parameters (?a ?b - conf ?t - path)
    :precondition (and (at ?a) (link ?a ?b ?t) (not (blocked ?t)))
    :effect (and (not (at ?a)) (at ?b)))
"""
SAMPLER = """\
  (:sampler linker
    :inputs (?a ?b - conf)
    :outputs (?t - path)
    :certified (link ?a ?b ?t))
"""


def mini(*parts: str) -> str:
    return HEADER + "".join(parts) + ")\n"


BAD = {
    # -- syntax --
    "unclosed-paren-before-next-section": (
        mini("  (:action a :parameters ()\n    :precondition (and (at ?q) ;!\n",
             "  (:action b :parameters ()))\n"),
        "'(' is never closed"),
    "unclosed-paren-at-eof": ("(define (domain mini) ;!\n  (:types movable)\n",
                              "'(' is never closed"),
    "stray-close-paren": (mini(ACTION) + ") ;!\n", "unexpected ')'"),
    "unterminated-string": (mini('  (:include "envmanip.pddl) ;!\n'), "unterminated string"),
    "empty-file": ("; nothing here ;!\n", "the file is empty"),
    "not-a-domain": ("(define (problem p) ;!\n  (:domain mini))\n", "not a domain definition"),
    "two-top-level-forms": (mini() + "(define (domain again)) ;!\n", "after the domain"),
    "unknown-section": (mini("  (:actions walk) ;!\n"), "unknown section ':actions'"),
    "unexpected-token": (mini("  walk ;!\n"), "unexpected 'walk'"),
    "unknown-requirement": (HEADER.replace(":derived-predicates)", ":derived-predicates\n"
                                           "    :typin) ;!") + ")", "unknown requirement ':typin'"),
    # -- types --
    "unknown-type-of-parameter": (
        mini("  (:action a\n    :parameters (?o - chiar) ;!\n    :effect (and))\n"),
        "type 'chiar' of parameter ?o is not in the domain's types [chair, conf,"),
    "unknown-parent-type": (mini("  (:types stool - moveable) ;!\n"),
                            "parent type 'moveable' of type 'stool'"),
    "type-cycle": (mini("  (:types a - b ;!\n   b - a)\n"), "the type hierarchy has a cycle"),
    "duplicate-type": (mini("  (:types chair - conf) ;!\n"), "type 'chair' is declared twice"),
    "object-with-parent": (mini("  (:types object - conf) ;!\n"), "root type 'object'"),
    "missing-movable": ("(define (domain mini) ;!\n  (:types chair conf))\n",
                        "declares no type 'movable'"),
    "either-type": (mini("  (:constants c - (either chair conf)) ;!\n"), "bad '-'"),
    # -- predicates, functions, constants --
    "duplicate-predicate": (mini("  (:predicates (at ?x - conf)) ;!\n"),
                            "predicate 'at' is declared twice"),
    "bad-predicate-name": (mini("  (:predicates (?at)) ;!\n"), "expected a predicate name"),
    "reserved-name": (mini("  (:predicates (and)) ;!\n"), "found the keyword 'and'"),
    "function-not-number": (mini("  (:functions (cost) - int) ;!\n"), "must be 'number'"),
    "constant-unknown-type": (mini("  (:constants home - plaec) ;!\n"), "type 'plaec'"),
    # -- actions --
    "duplicate-action": (mini(ACTION, ACTION.replace("(:action walk", "(:action walk ;!")),
                         "action 'walk' is already defined at"),
    "missing-parameters": (mini("  (:action a ;!\n    :effect (at ?q))\n"),
                           "action 'a' has no :parameters"),
    "unknown-action-key": (mini("  (:action a :parameters ()\n    :precondtion (and)) ;!\n"),
                           "unexpected ':precondtion' in action 'a'"),
    "key-without-value": (mini("  (:action a :parameters () :effect) ;!\n"), "has no value"),
    "duplicate-parameter": (mini("  (:action a :parameters (?q ?q - conf)) ;!\n"),
                            "variable ?q is declared twice"),
    "unknown-predicate": (
        mini(ACTION.replace("(link ?a ?b ?t)", "(lnk ?a ?b ?t) ;!\n")),
        "unknown predicate 'lnk'"),
    "wrong-arity": (mini(ACTION.replace("(link ?a ?b ?t)", "(link ?a ?b) ;!\n")),
                    "'link' takes 3 argument(s), got 2"),
    "argument-type": (mini(ACTION.replace("(link ?a ?b ?t)", "(link ?a ?t ?b) ;!\n")),
                      "argument 2 of 'link' is ?t of type 'path', which is not a 'conf'"),
    "undeclared-variable": (mini(ACTION.replace("(at ?b)))", "(at ?c))) ;!")),
                            "undeclared variable ?c in action 'walk'"),
    "unknown-constant": (mini(ACTION.replace("(at ?b)))", "(at home))) ;!")),
                         "unknown constant 'home'"),
    "shadowed-variable": (mini(ACTION.replace("(not (blocked ?t))",
                                              "(exists (?t - path) (blocked ?t)) ;!\n")),
                          "variable ?t is declared twice"),
    "not-arity": (mini(ACTION.replace("(not (blocked ?t))", "(not (blocked ?t) (at ?a)) ;!\n")),
                  "'not' takes 1 argument(s), got 2"),
    "numeric-comparison": (mini(ACTION.replace("(not (blocked ?t))", "(< 1 2) ;!\n")),
                           "numeric comparison '<' is not supported"),
    "unknown-function": (mini(ACTION.replace("(at ?b)))", "(at ?b)\n (increase (cost) 1))) ;!")),
                         "unknown function 'cost'"),
    "unsupported-effect": (mini(ACTION.replace("(at ?b)))", "(at ?b)\n (decrease (c) 1))) ;!")),
                           "effect 'decrease' is not supported"),
    "derived-in-effect": (
        mini("  (:derived (blocked ?t - path) (exists (?o - movable) (hit ?t ?o)))\n",
             ACTION.replace("(at ?b)))", "(at ?b)\n (blocked ?t))) ;!")),
        "derived predicate 'blocked' cannot be an effect"),
    # -- derived rules --
    "derived-undeclared": (mini("  (:derived (free ?t - path) (and)) ;!\n"),
                           "derived predicate 'free' is not declared"),
    "derived-head-mismatch": (mini("  (:derived (blocked ?t - conf) (and)) ;!\n"),
                              "does not match the declaration"),
    "derived-undeclared-variable": (
        mini("  (:derived (blocked ?t - path)\n    (hit ?t ?o)) ;!\n"),
        "undeclared variable ?o in the :derived rule for 'blocked'"),
    # -- samplers and tests --
    "sampler-unknown-predicate": (mini(ACTION, SAMPLER.replace("(link ?a ?b ?t)",
                                                               "(linked ?a ?b ?t) ;!\n")),
                                  "unknown predicate 'linked'"),
    "sampler-foreign-variable": (mini(ACTION, SAMPLER.replace("(link ?a ?b ?t)",
                                                              "(link ?a ?c ?t) ;!\n")),
                                 "undeclared variable ?c in the :certified facts of sampler"),
    "sampler-domain-uses-output": (
        mini(ACTION, SAMPLER.replace(":outputs", ":domain (link ?a ?b ?t) ;!\n    :outputs")),
        "undeclared variable ?t in the :domain of sampler 'linker'"),
    "sampler-input-is-output": (mini(ACTION, SAMPLER.replace("(?t - path)",
                                                             "(?a ;!\n ?t - path)")),
                                "?a is both an input and an output"),
    "sampler-unused-output": (mini(ACTION, SAMPLER.replace("(?t - path)",
                                                           "(?t - path ?u - conf) ;!")),
                              "output ?u of sampler 'linker' appears in no :certified fact"),
    "sampler-without-outputs": (mini(ACTION, "  (:sampler s ;!\n    :inputs (?t - path)\n"
                                     "    :certified (blocked ?t))\n"),
                                "sampler 's' has no :outputs"),
    "sampler-without-certified": (mini("  (:sampler s ;!\n    :outputs (?t - path))\n"),
                                  "has no :certified facts"),
    "test-with-outputs": (mini("  (:test t :inputs (?t - path)\n    :outputs (?u - path) ;!\n"
                               "    :certified (blocked ?t))\n"), "unexpected ':outputs'"),
    "sampler-not-conjunction": (mini("  (:test t :inputs (?t - path)\n"
                                     "    :certified (not (blocked ?t))) ;!\n"),
                                "(not ...) is not allowed in the :certified facts of test 't'"),
    "sampler-certifies-fluent": (mini(ACTION, "  (:test t :inputs (?q - conf)\n"
                                      "    :certified (at ?q)) ;!\n"),
                                 "test 't' certifies 'at', which action 'walk' changes"),
    "sampler-certifies-derived": (
        mini("  (:derived (blocked ?t - path) (exists (?o - movable) (hit ?t ?o)))\n",
             "  (:test t :inputs (?t - path)\n    :certified (blocked ?t)) ;!\n"),
        "certifies 'blocked', a derived predicate"),
    "sampler-domain-fluent": (mini(ACTION, SAMPLER.replace(":outputs",
                                                           ":domain (at ?a) ;!\n    :outputs")),
                              "has in its :domain 'at', which action 'walk' changes"),
    "certified-twice": (mini(SAMPLER, SAMPLER.replace("linker\n", "linker2\n").replace(
        "(link ?a ?b ?t))", "(link ?a ?b ?t)) ;!")),
        "'link' is certified by both 'linker'"),
    "duplicate-sampler": (mini(SAMPLER, SAMPLER.replace("linker\n", "linker ;!\n")),
                          "sampler 'linker' is already defined"),
    # -- includes --
    "include-unquoted": (mini("  (:include envmanip.pddl) ;!\n"), "bad include"),
    "include-parent-folder": (mini('  (:include "../envmanip.pddl") ;!\n'),
                              "is not a file of this folder"),
    "include-subfolder": (mini('  (:include "sub/x.pddl") ;!\n'), "is not a file of this folder"),
    "include-absolute": (mini('  (:include "/etc/x.pddl") ;!\n'), "is not a file of this folder"),
    "include-missing": (mini('  (:include "nowhere.pddl") ;!\n'), "does not exist"),
}


def marked_line(text: str) -> int:
    lines = [i for i, line in enumerate(text.splitlines(), 1) if ";!" in line]
    assert len(lines) == 1, "a snippet marks exactly one line"
    return lines[0]


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def parse_error(path: Path) -> InputError:
    with pytest.raises(InputError) as info:
        parse_domain(path)
    return info.value


def test_the_base_snippet_is_valid(tmp_path):
    domain = parse_domain(write(tmp_path, "mini.pddl", mini(ACTION, SAMPLER)))
    assert domain.certifier_of("link").name == "linker"


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_domain(tmp_path, case):
    text, phrase = BAD[case]
    path = write(tmp_path, "bad.pddl", text)
    error = parse_error(path)
    assert len(error.problems) == 1, str(error)
    message = str(error.problems[0])
    assert message.startswith(f"{path}:{marked_line(text)}: "), message
    assert phrase in message


def test_unknown_names_get_suggestions_and_listings(tmp_path):
    path = write(tmp_path, "bad.pddl", mini("  (:action a :parameters (?o - chiar))\n"))
    message = str(parse_error(path))
    assert "[chair, conf, movable, object, path]" in message
    assert "(expected a type declared in :types; did you mean 'chair'?)" in message
    path = write(tmp_path, "bad.pddl", mini("  (:requirements :strip)\n"))
    assert "(expected one of :action-costs, :adl," in str(parse_error(path))


def test_problems_in_different_sections_are_reported_together(tmp_path):
    text = mini(ACTION.replace("(at ?b)))", "(at ?c)))"), "  (:action b :parameters (?x - cnof))\n")
    error = parse_error(write(tmp_path, "bad.pddl", text))
    assert [p.line for p in error.problems] == [9, 10]


def test_missing_file_is_an_input_error(tmp_path):
    error = parse_error(tmp_path / "absent.pddl")
    assert str(error) == f"{tmp_path / 'absent.pddl'}: domain file not found " \
                         "(expected an existing .pddl file)"


# ------------------------------------------------------------------------------- includes


BASE = mini(ACTION)


def test_include_merges_and_extends_types(tmp_path):
    write(tmp_path, "base.pddl", BASE)
    top = write(tmp_path, "top.pddl", '(define (domain top)\n  (:include "base.pddl")\n'
                '  (:types movable - object stool - chair)\n  (:predicates (at ?q - conf)))\n')
    domain = parse_domain(top)
    assert domain.name == "top"
    assert domain.source_files == (str(tmp_path / "base.pddl"), str(top))
    assert domain.type_ancestors("stool") == ("stool", "chair", "movable", "object")
    assert domain.action("walk").source == m.SourceLoc(str(tmp_path / "base.pddl"), 6)


def test_diamond_include_reads_a_file_once(tmp_path):
    write(tmp_path, "base.pddl", BASE)
    for side in ("left", "right"):
        write(tmp_path, f"{side}.pddl", f'(define (domain {side}) (:include "base.pddl"))')
    top = write(tmp_path, "top.pddl",
                '(define (domain top) (:include "left.pddl") (:include "right.pddl"))')
    assert len(parse_domain(top).source_files) == 4


def test_include_cycle(tmp_path):
    a = write(tmp_path, "a.pddl", mini('  (:include "b.pddl")\n'))
    b = write(tmp_path, "b.pddl", '(define (domain b)\n\n  (:include "a.pddl"))\n')
    message = str(parse_error(a))
    assert message.startswith(f"{b}:3: include cycle: {a} -> {b} -> {a}"), message


@pytest.mark.parametrize("redefinition, phrase", [
    ("(:predicates (at ?x - path))", "predicate 'at' is redeclared with signature (at ?x - path)"),
    ("(:types chair - conf)", "type 'chair' is redeclared with parent 'conf'"),
    (ACTION, "action 'walk' is already defined at"),
])
def test_include_redefinition(tmp_path, redefinition, phrase):
    write(tmp_path, "base.pddl", BASE)
    top = write(tmp_path, "top.pddl",
                f'(define (domain top)\n  (:include "base.pddl")\n  {redefinition})\n')
    message = str(parse_error(top))
    assert message.startswith(f"{top}:3: "), message
    assert phrase in message


def test_error_in_included_file_names_that_file(tmp_path):
    base = write(tmp_path, "base.pddl", BASE.replace("(at ?b)))", "(at ?c)))"))
    top = write(tmp_path, "top.pddl", '(define (domain top) (:include "base.pddl"))')
    assert str(parse_error(top)).startswith(f"{base}:9: undeclared variable ?c")


# ------------------------------------------------------------------------ accepted syntax


def test_every_supported_construct_parses():
    domain = parse_domain(FIXTURES / "features.pddl")
    assert domain.name == "features"  # names are lower-cased
    move = domain.action("move")
    assert [str(v) for v in move.parameters] == ["?from - place", "?to - place"]
    pre = move.precondition
    assert isinstance(pre, m.And)
    assert [type(p).__name__ for p in pre.parts] == ["Atom", "Not", "Atom", "Or", "Exists"]
    assert str(pre.parts[3]) == "(or (clear ?to) (imply (free ?to) (at home)))"
    forall, increase = move.effects[2], move.effects[3]
    assert isinstance(forall, m.ForAllEffect)
    assert isinstance(forall.effects[0], m.ConditionalEffect)
    assert str(increase) == "(increase (total-cost) (+ (+ 1 2.5) (* 2 (- 3 (/ 4 2)))))"
    assert domain.derived[0].predicate == "clear"
    assert domain.fluent_predicates() == {"at", "marked"}
    assert domain.static_predicates() == {"on", "free", "near"}
    assert domain.initial_fact_predicates() == {"on"}
    assert domain.certifier_of("near").kind == "test"
    assert domain.certifier_of("on") is None
    assert domain.constants == (m.Constant("home", "place"),)


def test_reader_keeps_lines_strings_and_lowercases_symbols():
    (top,) = read_sexprs('; comment (\n(A "Keep.PDDL"\n  (b))', "x")
    assert isinstance(top, SList) and top.line == 2 and top.head == "a"
    assert top.items[1] == Symbol("Keep.PDDL", 2, quoted=True)
    assert top.items[2].line == 3


def test_model_is_immutable_and_source_is_not_part_of_equality():
    atom = m.Atom("at", ("?q",), m.SourceLoc("f", 1))
    assert atom == m.Atom("at", ("?q",), m.SourceLoc("g", 9))
    assert hash(atom) == hash(m.Atom("at", ("?q",)))
    assert atom.substitute({"?q": "q0"}) == m.Atom("at", ("q0",))
    with pytest.raises(dataclasses.FrozenInstanceError):
        atom.predicate = "other"  # type: ignore[misc]
    with pytest.raises(ValueError):
        m.Variable("q", "conf")

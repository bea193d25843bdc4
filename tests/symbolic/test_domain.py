"""The shipped domain `domains/envmanip.pddl`, and extending it as `domains/README.md` says."""

from __future__ import annotations

import dataclasses
import pickle
import re
import shutil
from pathlib import Path

import pytest

from envmanip_tamp.errors import InputError
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic import parse_domain

REPO = Path(__file__).resolve().parents[2]
DOMAIN_FILE = REPO / "domains" / "envmanip.pddl"
README = REPO / "domains" / "README.md"


@pytest.fixture
def domain(shipped_domain) -> m.Domain:
    return shipped_domain  # tests/conftest.py parses domains/envmanip.pddl once per session


def readme_pddl_blocks() -> list[str]:
    """The complete domain files shown in domains/README.md (```pddl blocks with a define)."""
    blocks = re.findall(r"```pddl\n(.*?)```", README.read_text(encoding="utf-8"), re.DOTALL)
    return [b for b in blocks if "(define" in b]


def test_types(domain):
    assert domain.name == "envmanip"
    assert domain.subtypes_of("movable") == ("box", "chair", "table", "trash_box")
    for name in ("conf", "pose", "grasp", "path", "traj", "movable"):
        assert domain.type(name).parent == "object"
    assert domain.is_subtype("trash_box", "movable")
    assert not domain.is_subtype("conf", "movable")


@pytest.mark.parametrize("action, parameters", [
    ("walk", "?q1 - conf ?q2 - conf ?t - path"),
    ("grasp", "?o - movable ?p - pose ?g - grasp ?q - conf ?tr - traj"),
    ("displace", ("?o - movable ?p1 - pose ?p2 - pose ?g - grasp ?q1 - conf ?q2 - conf "
                 "?t - path ?tr - traj")),
    ("release", "?o - movable ?p - pose ?g - grasp ?q - conf ?tr - traj"),
])
def test_action_signatures(domain, action, parameters):
    assert " ".join(map(str, domain.action(action).parameters)) == parameters


CERTIFIERS = {
    "walk-path": ("walking-path", "sampler"),
    "stance": ("standing-location", "sampler"),
    "reach-motion": ("whole-body-reach", "sampler"),
    "displacement": ("displacing-location", "sampler"),
    "release-motion": ("whole-body-release", "sampler"),
    "path-collides": ("footprint-collision", "test"),
}


def test_samplers_certify_the_geometric_facts(domain):
    assert {(s.name, s.kind) for s in domain.samplers} == set(CERTIFIERS.values())
    for predicate, (name, _) in CERTIFIERS.items():
        assert domain.certifier_of(predicate) is domain.sampler(name)
    for sampler in domain.samplers:
        for atom in sampler.certified:
            assert domain.predicate(atom.predicate).arity == len(atom.args)


def test_fluents_static_and_derived_predicates(domain):
    assert domain.fluent_predicates() == {"robot-at", "hand-empty", "holding", "object-at",
                                          "displaced"}
    assert domain.static_predicates() == set(CERTIFIERS) | {"grasp-of"}
    assert domain.initial_fact_predicates() == {"grasp-of"}
    assert domain.derived_predicates() == {"path-blocked", "carry-blocked"}


def predicates_in(formula: m.Formula) -> set[str]:
    if isinstance(formula, m.Atom):
        return {formula.predicate}
    if isinstance(formula, (m.And, m.Or)):
        return set().union(*map(predicates_in, formula.parts))
    if isinstance(formula, (m.Not, m.Exists, m.ForAll)):
        return predicates_in(formula.body)
    if isinstance(formula, m.Imply):
        return predicates_in(formula.condition) | predicates_in(formula.consequence)
    return set()


def test_every_geometric_precondition_is_certified(domain):
    used = set().union(*(predicates_in(a.precondition) for a in domain.actions),
                       *(predicates_in(r.body) for r in domain.derived))
    static = used & domain.static_predicates()
    assert static == set(CERTIFIERS)
    assert all(domain.certifier_of(p) is not None for p in static)


def test_header_table_matches_the_declarations(domain):
    """The table in the domain's header comment is what the declarations say."""
    rows = re.findall(r"^;;;   ([a-z-]+) +\S+ +([a-z-]+) +(V\S*)", DOMAIN_FILE.read_text(),
                      re.MULTILINE)
    assert {p: s for p, s, _ in rows} == {p: s for p, (s, _) in CERTIFIERS.items()}


def increases(action: m.Action) -> dict[str, str]:
    return {e.fluent.function: str(e.amount) for e in action.effects
            if isinstance(e, m.Increase)}


def test_costs(domain):
    assert increases(domain.action("walk")) == {"walk-distance": "(path-length ?t)",
                                                "execution-time": "(* 4 (path-length ?t))",
                                                "total-cost": "(path-length ?t)"}
    assert increases(domain.action("displace")) == {
        "workload": "(* (mass ?o) (workload-factor ?o))",
        "walk-distance": "(path-length ?t)",
        "displacements": "1",
        "execution-time": "(* 6 (path-length ?t))",
        "total-cost": "(+ (path-length ?t) (* (mass ?o) (workload-factor ?o)))",
    }
    assert increases(domain.action("grasp")) == {"execution-time": "4"}
    assert increases(domain.action("release")) == {"execution-time": "4"}


def test_names_are_case_insensitive(domain, tmp_path):
    upper = tmp_path / "ENVMANIP.PDDL"
    upper.write_text(DOMAIN_FILE.read_text().upper())
    shouting = parse_domain(upper)
    assert shouting.actions == domain.actions
    assert shouting.samplers == domain.samplers


def test_model_is_immutable(domain):
    with pytest.raises(dataclasses.FrozenInstanceError):
        domain.name = "other"  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        domain.action("walk").precondition = m.And(())  # type: ignore[misc]
    assert isinstance(domain.actions, tuple)
    with pytest.raises(TypeError):
        domain._actions["fly"] = domain.action("walk")  # type: ignore[index]
    assert hash(domain) == hash(parse_domain(DOMAIN_FILE))


def test_domain_pickles_for_worker_processes(domain):
    copy = pickle.loads(pickle.dumps(domain))
    assert copy == domain
    assert copy.certifier_of("stance").name == "standing-location"
    assert copy.action("walk").source == domain.action("walk").source


# --------------------------------------------------------------------- extending the domain


def copy_domain(folder: Path) -> None:
    shutil.copy(DOMAIN_FILE, folder / "envmanip.pddl")


@pytest.mark.parametrize("block", readme_pddl_blocks(), ids=["stool", "cart"])
def test_readme_examples_parse(tmp_path, block):
    copy_domain(tmp_path)
    name = re.search(r"\(domain ([a-z-]+)\)", block).group(1)
    (tmp_path / "extension.pddl").write_text(block)
    extended = parse_domain(tmp_path / "extension.pddl")
    assert extended.name == name
    assert extended.source_files == (str(tmp_path / "envmanip.pddl"),
                                     str(tmp_path / "extension.pddl"))
    new_type = re.search(r"\(:types (\w+) - movable\)", block).group(1)
    assert extended.is_subtype(new_type, "movable")
    assert new_type in extended.subtypes_of("movable")
    assert {a.name for a in extended.actions} >= {"walk", "grasp", "displace", "release"}


def test_stool_with_a_misspelt_parent(tmp_path):
    copy_domain(tmp_path)
    stool = tmp_path / "stool.pddl"
    stool.write_text('(define (domain envmanip-stool)\n  (:include "envmanip.pddl")\n'
                     "  (:types stool - moveable))\n")
    with pytest.raises(InputError) as info:
        parse_domain(stool)
    assert str(info.value).startswith(f"{stool}:3: parent type 'moveable' of type 'stool'")
    assert "did you mean 'movable'?" in str(info.value)


def test_include_from_another_folder_is_refused(tmp_path):
    (tmp_path / "mine").mkdir()
    mine = tmp_path / "mine" / "stool.pddl"
    mine.write_text(f'(define (domain s)\n  (:include "{DOMAIN_FILE}"))\n')
    with pytest.raises(InputError) as info:
        parse_domain(mine)
    assert str(info.value).startswith(f"{mine}:2: include ")

"""The sampler registry: every sampler the shipped domain declares is implemented and
certifies the predicate the domain says; a domain declaring an unknown sampler is
rejected at its line."""

from __future__ import annotations

import pytest

from envmanip_tamp.errors import InputError
from envmanip_tamp.samplers.registry import SAMPLERS, check_domain_samplers, sampler
from envmanip_tamp.symbolic import parse_domain
from tests.conftest import DOMAIN


@pytest.mark.parametrize("name", sorted(SAMPLERS))
def test_every_registered_sampler_is_importable_and_callable(name):
    assert callable(SAMPLERS[name].load())


def test_the_shipped_domain_declares_exactly_the_registered_samplers(shipped_domain):
    check_domain_samplers(shipped_domain)
    declared = {d.name: {a.predicate for a in d.certified} for d in shipped_domain.samplers}
    assert declared == {name: {e.certifies} for name, e in SAMPLERS.items()}


def test_unknown_sampler_names_list_the_known_ones():
    with pytest.raises(KeyError, match="known: displacing-location"):
        sampler("teleport")


def domain_with(tmp_path, text: str):
    (tmp_path / "envmanip.pddl").write_text(DOMAIN.read_text())
    path = tmp_path / "extra.pddl"
    path.write_text(text)
    return path, parse_domain(path)


def test_a_declared_sampler_without_implementation_is_rejected_at_its_line(tmp_path):
    path, domain = domain_with(tmp_path, """\
(define (domain extra)
  (:include "envmanip.pddl")
  (:predicates (push-motion ?o - movable ?p1 ?p2 - pose))
  (:sampler pushing
    :inputs (?o - movable ?p1 - pose)
    :outputs (?p2 - pose)
    :certified (push-motion ?o ?p1 ?p2)))
""")
    with pytest.raises(InputError) as info:
        check_domain_samplers(domain)
    (problem,) = info.value.problems
    assert problem.file == str(path) and problem.line == 4
    assert "sampler 'pushing' has no implementation" in problem.what


def test_an_action_without_a_plan_step_is_rejected_at_its_line(tmp_path):
    from envmanip_tamp.strategies.action_steps import check_domain_actions

    path, domain = domain_with(tmp_path, """\
(define (domain extra)
  (:include "envmanip.pddl")
  (:action wave
    :parameters (?q - conf)
    :precondition (robot-at ?q)
    :effect (hand-empty)))
""")
    with pytest.raises(InputError) as info:
        check_domain_actions(domain)
    (problem,) = info.value.problems
    assert (problem.file, problem.line) == (str(path), 3)
    assert "action 'wave' has no plan step" in problem.what and "push" in problem.expected


def test_a_static_fact_neither_certified_nor_stated_by_the_scene_is_rejected(tmp_path):
    from envmanip_tamp.strategies.domain_terms import check_domain_terms

    path, domain = domain_with(tmp_path, """\
(define (domain extra)
  (:include "envmanip.pddl")
  (:predicates (fragile ?o - movable)))
""")
    with pytest.raises(InputError) as info:
        check_domain_terms(domain)
    (problem,) = info.value.problems
    assert problem.file == str(path) and "static predicate 'fragile'" in problem.what


def test_the_shipped_domain_passes_the_action_and_term_checks(shipped_domain):
    from envmanip_tamp.strategies.action_steps import check_domain_actions
    from envmanip_tamp.strategies.domain_terms import check_domain_terms

    check_domain_actions(shipped_domain)
    check_domain_terms(shipped_domain)

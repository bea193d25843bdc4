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

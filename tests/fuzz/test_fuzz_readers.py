"""Fuzzing the three readers (scene YAML, domain PDDL, plan JSON) with structural
corruptions of the shipped files: each corrupted file is read or rejected with an
`InputError` of one-line problems (what the command line prints as ``error:`` lines, exit
2), never another exception, in bounded time.

The short runs are part of the default suite (derandomized: the same cases every run); the
long runs (10 000 cases per reader) are marked ``slow``: ``python -m pytest tests/fuzz -m slow``.
"""

from __future__ import annotations

import json

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz.mutations import mutated_pddl, mutated_text, mutated_tree_text
from tests.fuzz.readers import DOMAIN, PLAN, SCENES, assert_clean, read_domain, read_plan_bytes, read_scene

SHORT_EXAMPLES = 80
LONG_EXAMPLES = 10_000


def _settings(examples: int) -> settings:
    return settings(max_examples=examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much], print_blob=True)


SHORT = _settings(SHORT_EXAMPLES)
LONG = _settings(LONG_EXAMPLES)

_SCENE_BYTES = {path.name: path.read_bytes() for path in SCENES}
_SCENE_DATA = {name: yaml.safe_load(data) for name, data in _SCENE_BYTES.items()}
_DOMAIN_TEXT = DOMAIN.read_text(encoding="utf-8")
_PLAN_BYTES = PLAN.read_bytes()
_PLAN_DATA = json.loads(_PLAN_BYTES)

corrupted_scenes = st.sampled_from(sorted(_SCENE_BYTES)).flatmap(
    lambda name: st.one_of(mutated_tree_text(_SCENE_DATA[name], "yaml"), mutated_text(_SCENE_BYTES[name])))
"""A shipped scene, structurally edited or edited as text."""

corrupted_domains = st.one_of(mutated_pddl(_DOMAIN_TEXT), mutated_text(_DOMAIN_TEXT.encode()))
"""The shipped domain, edited token by token or as text."""

corrupted_plans = st.one_of(mutated_tree_text(_PLAN_DATA, "json"), mutated_text(_PLAN_BYTES))
"""The paper_lab plan, structurally edited or edited as text."""


def test_the_pristine_files_are_read():
    for data in _SCENE_BYTES.values():
        read_scene(data)  # raises if a shipped scene were rejected
    read_domain(_DOMAIN_TEXT.encode())
    read_plan_bytes(_PLAN_BYTES)


@SHORT
@given(corrupted_scenes)
def test_a_corrupted_scene_is_read_or_rejected_cleanly(data):
    assert_clean(read_scene, data)


@SHORT
@given(corrupted_domains)
def test_a_corrupted_domain_is_read_or_rejected_cleanly(data):
    assert_clean(read_domain, data)


@SHORT
@given(corrupted_plans)
def test_a_corrupted_plan_is_read_or_rejected_cleanly(data):
    assert_clean(read_plan_bytes, data)


@pytest.mark.long
@LONG
@given(corrupted_scenes)
def test_long_run_corrupted_scenes(data):
    assert_clean(read_scene, data)


@pytest.mark.long
@LONG
@given(corrupted_domains)
def test_long_run_corrupted_domains(data):
    assert_clean(read_domain, data)


@pytest.mark.long
@LONG
@given(corrupted_plans)
def test_long_run_corrupted_plans(data):
    assert_clean(read_plan_bytes, data)

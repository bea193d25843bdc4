"""The backtrack layers on the tiny world (`tests.strategies.tiny_world`): the optimistic
layer offers what the registry entry says, binding calls the samplers in plan order and
keeps what it learns, and bound actions become plan steps through the action registry."""

from __future__ import annotations

import math

import pytest

from envmanip_tamp.plan.model import WalkStep
from envmanip_tamp.strategies.binding import BindingFailed, bind_skeleton, refinement_of
from envmanip_tamp.strategies.knowledge import GOAL, START
from envmanip_tamp.strategies.optimism import optimistic_layer
from envmanip_tamp.symbolic import model as m
from envmanip_tamp.symbolic.costs import cost_criterion
from envmanip_tamp.symbolic.problem import Problem
from envmanip_tamp.symbolic.search import plan_search
from tests.strategies.tiny_world import tiny_knowledge


def skeleton(k, layer):
    problem = Problem(k.domain, {**k.types, **layer.objects}, frozenset(k.init | k.facts | layer.facts),
                      {**k.numeric, **layer.numeric}, m.Atom("robot-at", (GOAL,)), source="<test>")
    return plan_search(problem, cost_criterion("distance")).plan


def test_the_layer_offers_one_optimistic_path_per_source_target_pair_with_its_certified_fact(tmp_path):
    k = tiny_knowledge(tmp_path)
    layer = optimistic_layer(k, level=1)
    (path,) = layer.objects
    assert layer.objects[path] == "path" and path.startswith("#")
    assert layer.facts == {("hop-path", START, GOAL, path)}
    inst, index = layer.producer[path]
    assert (inst.sampler.name, inst.inputs, index) == ("hop", (START, GOAL), 0)


def test_a_walk_estimate_is_the_straight_distance_between_known_configurations(tmp_path):
    k = tiny_knowledge(tmp_path, goal_x=4.0)
    layer = optimistic_layer(k, level=1)
    (path,) = layer.objects
    assert layer.numeric[("path-length", path)] == pytest.approx(4.0)


def test_binding_replaces_the_optimistic_path_by_the_samplers_real_one(tmp_path):
    k = tiny_knowledge(tmp_path)
    layer = optimistic_layer(k, level=1)
    plan = skeleton(k, layer)
    bound, contexts = bind_skeleton(k, layer, plan, level=1, deadline=math.inf)
    ((name, (q1, q2, t)),) = bound
    assert (name, q1, q2) == ("walk", START, GOAL) and not t.startswith("#")
    assert ("hop-path", START, GOAL, t) in k.facts
    assert k.numeric[("path-length", t)] == pytest.approx(3.0)
    assert contexts == [{}]


def test_a_failing_sampler_ends_the_binding_and_uses_up_its_call(tmp_path):
    k = tiny_knowledge(tmp_path, failing=[0])
    layer = optimistic_layer(k, level=1)
    with pytest.raises(BindingFailed, match="hop"):
        bind_skeleton(k, layer, skeleton(k, layer), level=1, deadline=math.inf)
    assert k.calls == {("hop", (START, GOAL)): 1}
    assert not k.offered(("hop", (START, GOAL)), 1)  # failed at this level


def test_the_registry_retry_policy_sets_the_calls_per_level(tmp_path):
    k = tiny_knowledge(tmp_path)
    key = ("hop", (START, GOAL))
    k.calls[key] = 1
    assert k.offered(key, 1)  # the tiny entry allows two calls a level
    k.calls[key] = 2
    assert not k.offered(key, 1) and k.offered(key, 2)


def test_retries_are_told_their_attempt(tmp_path):
    k = tiny_knowledge(tmp_path, failing=[0])
    layer = optimistic_layer(k, level=1)
    with pytest.raises(BindingFailed):
        bind_skeleton(k, layer, skeleton(k, layer), level=1, deadline=math.inf)
    layer = optimistic_layer(k, level=2)
    bind_skeleton(k, layer, skeleton(k, layer), level=2, deadline=math.inf)
    assert [attempt for _, _, attempt in k.world.calls] == [0, 1]


def test_a_bound_walk_becomes_a_walk_step_through_the_action_registry(tmp_path):
    k = tiny_knowledge(tmp_path)
    layer = optimistic_layer(k, level=1)
    bound, _ = bind_skeleton(k, layer, skeleton(k, layer), level=1, deadline=math.inf)
    refinement = refinement_of(k, bound)
    (step,) = refinement.steps
    assert isinstance(step, WalkStep) and step.path == ((0.0, 0.0, 0.0), (3.0, 0.0, 0.0))
    assert refinement.walk_distance == pytest.approx(3.0) and refinement.displaced == ()


def test_an_unknown_sampler_names_the_known_ones(tmp_path):
    k = tiny_knowledge(tmp_path)
    with pytest.raises(KeyError, match="known: hop"):
        k.entry("teleport")

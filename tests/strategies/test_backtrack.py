"""The generic `backtrack` strategy: how it reads the domain, its optimistic layer, and
end-to-end solves of the shipped scenes checked against the catalogue (each plan is
validated by the planner and again here from its JSON, as `envmanip validate` reads it)."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.plan.reader import read_plan
from envmanip_tamp.strategies.backtrack import _initial_knowledge
from envmanip_tamp.strategies.knowledge import GOAL, START, Instance, derive_roles
from envmanip_tamp.strategies.optimism import optimistic_layer
from envmanip_tamp.strategies.registry import STRATEGIES
from envmanip_tamp.symbolic import parse_domain
from tests.conftest import DOMAIN, SCENES
from tests.strategies.expectations import CATALOGUE, assert_catalogued_answer, solve_cases


def test_backtrack_is_registered_beside_the_task_graph():
    assert set(STRATEGIES) == {"task-graph", "backtrack"}


def test_roles_say_walks_connect_where_actions_leave_the_robot_to_where_they_need_it():
    roles = derive_roles(parse_domain(DOMAIN))
    assert roles.connectors == {"walking-path"}
    # (stance ?o ?p ?g ?q): grasp needs the robot at ?q
    assert roles.places[("stance", 3)] == "target"
    # (displacement ?o ?p1 ?p2 ?g ?q1 ?q2 ?t ?tr): displace needs ?q1, leaves the robot at ?q2
    assert roles.places[("displacement", 4)] == "target"
    assert roles.places[("displacement", 5)] == "source"
    assert ("walk-path", 0) not in roles.places


def test_the_optimistic_layer_offers_one_stance_search_per_object_and_walks_between_its_confs(doorway):
    k = _initial_knowledge(doorway, doorway.domain)
    layer = optimistic_layer(k, level=1)
    samplers = {inst.sampler.name for inst, _ in layer.producer.values()}
    assert samplers == {"standing-location", "whole-body-reach", "displacing-location", "whole-body-release",
                        "walking-path"}
    stances = {inst.inputs for inst, _ in layer.producer.values() if inst.sampler.name == "standing-location"}
    # one search covers all of an object's grasps (it certifies the grasp it picks)
    assert sorted(obj for obj, _, _ in stances) == sorted(o.name for o in doorway.scene.movable)
    walks = {inst.inputs for inst, _ in layer.producer.values() if inst.sampler.name == "walking-path"}
    assert (START, GOAL) in walks
    assert all(a != GOAL and b != START for a, b in walks)  # from sources to targets only
    # an optimistic path is assumed to cross nothing: no path-collides fact for it
    assert not any(f[0] == "path-collides" and f[1].startswith("#") for f in layer.facts)


def test_a_used_instance_is_not_offered_again_until_the_next_level(doorway):
    k = _initial_knowledge(doorway, doorway.domain)
    walk = Instance(doorway.domain.sampler("walking-path"), (START, GOAL))
    assert k.offered(walk.key, 1)
    k.calls[walk.key] = 1
    assert not k.offered(walk.key, 1)
    assert k.offered(walk.key, 2)
    k.failed[walk.key] = 2
    assert not k.offered(walk.key, 2)


class _NoSkeleton:
    plan = None
    reason = "no plan within 50000 expansions"


def test_running_out_of_levels_is_failed_not_unsolvable(doorway, monkeypatch):
    from envmanip_tamp.strategies import backtrack

    monkeypatch.setattr(backtrack, "plan_search", lambda *args, **kwargs: _NoSkeleton())
    monkeypatch.setattr(backtrack, "MAX_LEVEL", 2)
    result = backtrack.solve_backtrack(doorway, "distance", deadline=time.perf_counter() + 60.0)
    assert result.status == "failed" and result.refinement is None
    assert result.reason.startswith("gave up: no skeleton binds within 2 sampler calls per instance")
    assert "no plan within 50000 expansions" in result.reason


def test_running_out_of_rounds_is_failed_not_a_timeout(doorway, monkeypatch):
    from envmanip_tamp.strategies import backtrack

    monkeypatch.setattr(backtrack, "MAX_ROUNDS", 0)
    result = backtrack.solve_backtrack(doorway, "distance", deadline=time.perf_counter() + 60.0)
    assert (result.status, result.reason) == ("failed", ("gave up: 0 skeletons tried, none bound into a valid "
                                                        "plan (level 1)"))


def run_cli(scene: str, cost: str, tmp_path, seed: int = 0):
    out = tmp_path / "plan.json"
    result = subprocess.run([sys.executable, "-m", "envmanip_tamp", "solve", str(DOMAIN), str(SCENES / scene),
                             "--strategy", "backtrack", "--cost", cost, "--seed", str(seed), "-o", str(out)],
                            capture_output=True, text=True, timeout=900)
    assert result.returncode in (0, 1), result.stderr
    return load_inputs(DOMAIN, SCENES / scene), read_plan(out), result


CASES = solve_cases("backtrack")


@pytest.mark.parametrize("scene,cost", CASES)
def test_backtrack_gives_the_catalogued_answer(scene, cost, tmp_path):
    inputs, plan, _ = run_cli(scene, cost, tmp_path)
    assert CATALOGUE[scene]["strategies"]["backtrack"] == "solved"
    assert_catalogued_answer(plan, inputs, scene, cost)


def test_unsolvable_scene_is_proven_so_by_backtrack_too(tmp_path):
    _, plan, result = run_cli("unsolvable.yaml", "distance", tmp_path)
    assert result.returncode == 1
    assert plan.status == "unsolvable" and plan.reason.startswith("disconnected")
    assert plan.steps == ()


def test_backtrack_same_seed_same_plan_apart_from_timings(tmp_path):
    outputs = []
    for k in range(2):
        run_dir = tmp_path / str(k)
        run_dir.mkdir()
        _, _, result = run_cli("doorway_chair.yaml", "distance", run_dir, seed=2)
        assert result.returncode == 0, result.stderr
        text = (run_dir / "plan.json").read_text()
        outputs.append([line for line in text.splitlines() if "planning_time_s" not in line])
    assert outputs[0] == outputs[1]


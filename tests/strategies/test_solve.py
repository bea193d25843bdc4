"""End-to-end solves of the shipped scenes with the task-graph strategy, checked against
the catalogue; every solved plan has passed validation (the planner validates it) and is
validated again here from its JSON, as `envmanip validate` reads it."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.plan.reader import read_plan
from envmanip_tamp.planner import solve
from tests.conftest import DOMAIN, SCENES
from tests.strategies.expectations import assert_catalogued_answer, solve_cases

CASES = solve_cases("task-graph")


def run(scene: str, cost: str, seed: int = 0):
    inputs = load_inputs(DOMAIN, SCENES / scene)
    return inputs, solve(inputs, strategy="task-graph", cost=cost, seed=seed, time_limit_s=120)


def run_cli(scene: str, cost: str, tmp_path, seed: int = 0):
    """Solve in a fresh process, as users run it: OMPL is seeded once per process, so a
    plan depends on the seed and on nothing run before it."""
    out = tmp_path / "plan.json"
    result = subprocess.run([sys.executable, "-m", "envmanip_tamp", "solve", str(DOMAIN), str(SCENES / scene),
                             "--cost", cost, "--seed", str(seed), "-o", str(out)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode in (0, 1), result.stderr
    return load_inputs(DOMAIN, SCENES / scene), read_plan(out)


@pytest.mark.parametrize("scene,cost", CASES)
def test_task_graph_gives_the_catalogued_answer(scene, cost, tmp_path):
    inputs, plan = run_cli(scene, cost, tmp_path)  # as written to and read from its JSON file
    assert_catalogued_answer(plan, inputs, scene, cost)


def test_unsolvable_scene_is_proven_so_at_once():
    inputs = load_inputs(DOMAIN, SCENES / "unsolvable.yaml")
    start = time.perf_counter()
    plan = solve(inputs, strategy="task-graph", cost="distance", seed=0, time_limit_s=60)
    assert plan.status == "unsolvable" and plan.reason.startswith("disconnected")
    assert plan.steps == ()
    assert time.perf_counter() - start < 60  # a proof, not a timeout (the speed is benchmarked)


def test_non_monotone_scene_has_no_task_graph_plan_and_says_why_without_claiming_a_proof():
    _, plan = run("non_monotone.yaml", "distance")
    assert plan.status == "failed"  # a plan exists (backtrack finds it): never "unsolvable"
    assert plan.reason.startswith("every task-graph route failed") and "table_1" in plan.reason


def test_same_seed_same_plan_byte_for_byte_apart_from_timings(tmp_path):
    # OMPL is seeded once per process: a fresh process per run, as the CLI is used
    outputs = []
    for k in range(2):
        out = tmp_path / f"plan{k}.json"
        result = subprocess.run([sys.executable, "-m", "envmanip_tamp", "solve", str(DOMAIN),
                                 str(SCENES / "doorway_chair.yaml"), "--seed", "3", "-o", str(out)],
                                capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr
        outputs.append([line for line in out.read_text().splitlines() if "planning_time_s" not in line])
    assert outputs[0] == outputs[1]

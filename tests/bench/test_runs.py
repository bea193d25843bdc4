"""The run matrix, option lists, and rows as values that survive JSON."""

from __future__ import annotations

import pytest

from envmanip_tamp.bench.runs import (
    RunOutcome,
    RunRow,
    SceneRef,
    names_from_option,
    plan_row,
    run_matrix,
    spec_row,
)
from envmanip_tamp.errors import InputError
from envmanip_tamp.plan.model import Metrics, Plan, WalkStep
from tests.bench.conftest import fake_spec


def test_matrix_has_every_scene_strategy_cost_and_seed_once_scenes_outermost():
    scenes = [SceneRef("s1.yaml", "one", 1), SceneRef("s2.yaml", "two", 4)]
    specs = run_matrix("d.pddl", scenes, ["task-graph", "backtrack"], ["distance", "workload"], range(3), 7.5)
    assert len(specs) == 2 * 2 * 2 * 3
    assert len({s.key for s in specs}) == len(specs)
    assert specs[0].key == ("one", "task-graph", "distance", 0)
    assert specs[1].key == ("one", "task-graph", "distance", 1)
    assert specs[-1].key == ("two", "backtrack", "workload", 2)
    assert [s.scene for s in specs[:12]] == ["one"] * 12
    assert {(s.scene_file, s.movables) for s in specs} == {("s1.yaml", 1), ("s2.yaml", 4)}
    assert all(s.time_limit_s == 7.5 and s.domain == "d.pddl" for s in specs)


def test_option_lists_keep_order_drop_duplicates_and_reject_unknown_names():
    known = ["task-graph", "backtrack"]
    assert names_from_option("backtrack, task-graph,backtrack", known, "--strategies", "strategy") == (
        "backtrack",
        "task-graph",
    )
    with pytest.raises(InputError) as info:
        names_from_option("task-graph,astar", known, "--strategies", "strategy")
    (problem,) = info.value.problems
    assert str(problem) == (
        "--strategies: unknown strategy 'astar' (expected a comma-separated list of task-graph, backtrack)"
    )
    with pytest.raises(InputError):
        names_from_option(" , ", known, "--strategies", "strategy")


def test_row_survives_json_and_keeps_counts_sorted():
    row = spec_row(
        fake_spec("a", 2),
        "solved",
        None,
        planning_time_s=1.5,
        cost_value=3.0,
        walk_distance_m=6.0,
        workload=2.0,
        displaced=["chair", "box"],
        sampler_calls={"z": 2, "a": 5},
        sampler_successes={"a": 4},
    )
    assert row.sampler_calls == (("a", 5), ("z", 2))
    again = RunOutcome.from_json(RunOutcome(row, '{"plan": 1}').to_json())
    assert again == RunOutcome(row, '{"plan": 1}')
    assert RunRow.from_dict(row.to_dict()) == row
    with pytest.raises(ValueError):
        RunRow.from_dict({**row.to_dict(), "colour": "red"})
    with pytest.raises(ValueError):
        spec_row(fake_spec(), "crashed", "no such status")


def test_a_plans_row_carries_its_walk_efficiency_and_a_failed_plan_is_a_failed_row():
    solved = Plan(status="solved", scene="a", domain="envmanip", strategy="task-graph", cost="distance",
                  seed=0,
                  metrics=Metrics(cost=8.0, walk_distance=8.0, workload=0.0, walk_bound=6.4,
                                  walk_efficiency=1.25, walk_efficiency_max=1.5),
                  steps=(WalkStep("(walk q0 q1)", [(0.0, 0.0, 0.0), (8.0, 0.0, 0.0)]),))
    row = plan_row(fake_spec(), solved, 1.0)
    assert (row.walk_bound_m, row.walk_efficiency, row.walk_efficiency_max) == (6.4, 1.25, 1.5)
    assert RunRow.from_dict(row.to_dict()) == row
    failed = Plan(status="failed", reason="gave up: no skeleton binds", scene="a", domain="envmanip",
                  strategy="backtrack", cost="distance", seed=0)
    row = plan_row(fake_spec(), failed, 1.0)
    assert (row.status, row.reason, row.walk_efficiency) == ("failed", "gave up: no skeleton binds", None)
    assert not row.solved


def test_rows_of_an_older_sweep_load_without_the_shortest_walk_they_had():
    row = spec_row(fake_spec(), "solved", None, walk_distance_m=8.0)
    old = {k: v for k, v in row.to_dict().items() if not k.startswith("walk_")}
    old.update(walk_distance_m=8.0, shortest_walk_m=6.0, path_efficiency=0.75)
    again = RunRow.from_dict(old)
    assert again.walk_distance_m == 8.0 and again.walk_efficiency is None

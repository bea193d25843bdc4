"""The run matrix, option lists, and rows as values that survive JSON."""

from __future__ import annotations

from dataclasses import replace

import pytest

from envmanip_tamp.bench.runs import (
    DEFAULT_WALK_PLANNER,
    RunOutcome,
    RunRow,
    SceneRef,
    execute_run,
    names_from_option,
    plan_row,
    run_matrix,
    spec_row,
)
from envmanip_tamp.errors import InputError
from envmanip_tamp.plan.model import Metrics, Plan, WalkStep
from envmanip_tamp.samplers.walking_path import LATTICE
from tests.bench.conftest import fake_spec
from tests.conftest import DOMAIN, SCENES


def test_matrix_has_every_scene_strategy_cost_and_seed_once_scenes_outermost():
    scenes = [SceneRef("s1.yaml", "one", 1), SceneRef("s2.yaml", "two", 4)]
    specs = run_matrix("d.pddl", scenes, ["task-graph", "backtrack"], ["distance", "workload"], range(3), 7.5)
    assert len(specs) == 2 * 2 * 2 * 3
    assert len({s.key for s in specs}) == len(specs)
    assert specs[0].key == ("one", "task-graph", "lattice", "distance", 0)
    assert specs[1].key == ("one", "task-graph", "lattice", "distance", 1)
    assert specs[-1].key == ("two", "backtrack", "lattice", "workload", 2)
    assert [s.scene for s in specs[:12]] == ["one"] * 12
    assert {(s.scene_file, s.movables) for s in specs} == {("s1.yaml", 1), ("s2.yaml", 4)}
    assert all(s.time_limit_s == 7.5 and s.domain == "d.pddl" for s in specs)


def test_the_walk_planner_axis_multiplies_the_runs_inside_each_strategy():
    scenes = [SceneRef("s1.yaml", "one", 1), SceneRef("s2.yaml", "two", 4)]
    walks = ["lattice", "rrtconnect", "rrtstar"]
    specs = run_matrix("d.pddl", scenes, ["task-graph", "backtrack"], ["distance"], range(2), 5.0, walks)
    assert len(specs) == 2 * 2 * 3 * 1 * 2
    assert len({s.key for s in specs}) == len(specs)
    assert [s.key[1:3] for s in specs[:6:2]] == [
        ("task-graph", "lattice"),
        ("task-graph", "rrtconnect"),
        ("task-graph", "rrtstar"),
    ]
    assert specs[6].key == ("one", "backtrack", "lattice", "distance", 0)
    assert specs[4].label == "one task-graph/rrtstar distance seed 0"
    assert specs[0].label == "one task-graph distance seed 0"  # the default walk planner is not named
    assert DEFAULT_WALK_PLANNER == LATTICE  # spelled out in runs.py, so that rows import no sampler


def test_the_walk_planner_reaches_the_planner():
    spec = replace(
        fake_spec("doorway_chair", walk_planner="nowhere"),
        domain=str(DOMAIN),
        scene_file=str(SCENES / "doorway_chair.yaml"),
    )
    row = execute_run(spec).row
    assert row.status == "error" and row.walk_planner == "nowhere"
    assert "unknown walking planner 'nowhere'" in row.reason and "rrtconnect" in row.reason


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


def test_a_row_records_its_overrun_past_the_time_limit_and_whether_it_broke_the_rule():
    def timed(planning_time_s, limit=10.0):
        return spec_row(fake_spec(time_limit_s=limit), "timeout", "time limit reached",
                        planning_time_s=planning_time_s, wall_s=planning_time_s + 1.0)

    assert timed(9.0).overrun_s == 0.0 and not timed(9.0).over_time_limit
    assert timed(10.9).overrun_s == pytest.approx(0.9) and not timed(10.9).over_time_limit  # S + 5 % + 0.5
    assert timed(11.1).overrun_s == pytest.approx(1.1) and timed(11.1).over_time_limit
    assert spec_row(fake_spec(), "error", "died").overrun_s is None
    data = timed(11.1).to_dict()
    assert data["overrun_s"] == pytest.approx(1.1) and data["wall_s"] == pytest.approx(12.1)
    assert RunRow.from_dict(data) == timed(11.1)  # the overrun is derived, not read back


def test_rows_of_an_older_sweep_load_without_the_shortest_walk_they_had():
    row = spec_row(fake_spec(), "solved", None, walk_distance_m=8.0)
    old = {k: v for k, v in row.to_dict().items() if not k.startswith("walk_")}
    old.update(walk_distance_m=8.0, shortest_walk_m=6.0, path_efficiency=0.75)
    again = RunRow.from_dict(old)
    assert again.walk_distance_m == 8.0 and again.walk_efficiency is None


def test_rows_from_before_the_walk_planner_axis_load_as_lattice_runs():
    row = spec_row(fake_spec("a", 3), "solved", None, planning_time_s=1.0)
    old = {k: v for k, v in row.to_dict().items() if k not in ("walk_planner", "wall_s", "overrun_s")}
    again = RunRow.from_dict(old)
    assert again == row and again.key == ("a", "task-graph", "lattice", "distance", 3)
    assert again.wall_s is None

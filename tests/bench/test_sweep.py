"""A sweep records each row as its run ends, survives crashing runs and interrupts, and
``--resume`` runs only what is missing."""

from __future__ import annotations

import csv
import json

import pytest

from envmanip_tamp.bench.executors import Isolation, LocalExecutor
from envmanip_tamp.bench.results import ResultStore, plan_file_name, read_rows
from envmanip_tamp.bench.runs import SceneRef, run_matrix
from envmanip_tamp.bench.sweep import run_sweep
from envmanip_tamp.errors import InputError
from tests.bench.conftest import fake_spec
from tests.bench.fakes import TARGET

SPECS = [fake_spec("a"), fake_spec("b"), fake_spec("c")]


def executor(name: str, jobs: int = 1) -> LocalExecutor:
    return LocalExecutor(jobs, Isolation(target=TARGET + name, kill_margin_s=5.0))


def on_disk(folder) -> list[tuple[str, str]]:
    """(scene, status) of the rows of results.json, checked to agree with results.csv."""
    rows = read_rows(folder / "results.json")
    with open(folder / "results.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert [(r["scene"], r["status"]) for r in table] == [(r.scene, r.status) for r in rows]
    return [(r.scene, r.status) for r in rows]


def test_each_row_is_on_disk_when_its_run_ends_and_a_crash_does_not_stop_the_sweep(tmp_path, run_log):
    store = ResultStore.open(tmp_path, resume=False)
    seen: list[list[tuple[str, str]]] = []
    summary = run_sweep(
        SPECS,
        store,
        executor("raises_on_second_scene"),
        on_row=lambda done, total, row: seen.append(on_disk(tmp_path)),
    )
    assert seen == [
        [("a", "solved")],
        [("a", "solved"), ("b", "error")],
        [("a", "solved"), ("b", "error"), ("c", "solved")],
    ]
    assert summary.ran == 3 and summary.skipped == 0
    assert dict(summary.statuses) == {"solved": 2, "error": 1}
    crashed = read_rows(tmp_path / "results.json")[1]
    assert crashed.reason == "RuntimeError: boom in the planner"
    first = read_rows(tmp_path / "results.json")[0]
    assert first.walk_efficiency == pytest.approx(1.25) and first.walk_efficiency_max == pytest.approx(1.5)


def test_an_interrupted_sweep_keeps_its_finished_rows_and_resume_runs_only_the_rest(tmp_path, run_log):
    def interrupt_after_first(done, total, row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(
            SPECS,
            ResultStore.open(tmp_path, resume=False),
            executor("solved"),
            on_row=interrupt_after_first,
        )
    assert on_disk(tmp_path) == [("a", "solved")]
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())  # no temporary file left

    with pytest.raises(InputError):  # without --resume, earlier results are not overwritten
        ResultStore.open(tmp_path, resume=False)
    resumed = ResultStore.open(tmp_path, resume=True)
    summary = run_sweep(SPECS, resumed, executor("solved"))
    assert summary.ran == 2 and summary.skipped == 1
    assert sorted(on_disk(tmp_path)) == [("a", "solved"), ("b", "solved"), ("c", "solved")]
    starts = run_log.starts()
    assert starts.count("a task-graph distance seed 0") == 1  # run once, before the interrupt
    assert set(starts) == {s.label for s in SPECS}  # (b may have begun before the interrupt killed it)

    again = run_sweep(SPECS, ResultStore.open(tmp_path, resume=True), executor("solved"))
    assert again.ran == 0 and again.skipped == 3
    assert run_log.starts() == starts


def test_a_results_file_that_is_not_ours_is_a_one_line_input_error(tmp_path):
    (tmp_path / "results.json").write_text(json.dumps({"format": "other", "rows": []}))
    with pytest.raises(InputError) as info:
        ResultStore.open(tmp_path, resume=True)
    assert len(info.value.problems) == 1
    assert "not a results file" in str(info.value.problems[0])


def test_rows_carry_their_walk_planner_and_times_in_both_tables(tmp_path, run_log):
    specs = [fake_spec("a", walk_planner="lattice"), fake_spec("a", walk_planner="rrtconnect")]
    run_sweep(specs, ResultStore.open(tmp_path, resume=False), executor("solved"))
    rows = read_rows(tmp_path / "results.json")
    assert sorted(r.walk_planner for r in rows) == ["lattice", "rrtconnect"]
    assert all(r.wall_s is not None and 0 < r.wall_s <= r.run_time_s for r in rows)  # the worker's own clock
    with open(tmp_path / "results.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert sorted(line["walk_planner"] for line in table) == ["lattice", "rrtconnect"]
    assert all(float(line["overrun_s"]) == 0.0 and float(line["wall_s"]) > 0 for line in table)
    data = json.loads((tmp_path / "results.json").read_text())
    assert all(row["overrun_s"] == 0.0 for row in data["rows"])
    assert plan_file_name(specs[1].key) == "plans/a.task-graph.rrtconnect.distance.seed0.json"


def test_resume_counts_rows_without_a_walk_planner_as_lattice_runs(tmp_path, run_log):
    old = fake_spec("a").to_dict()
    row = {k: old[k] for k in ("scene", "scene_file", "movables", "strategy", "cost", "seed", "time_limit_s")}
    row.update(status="solved", planning_time_s=1.0, run_time_s=2.0, displaced=["chair"])
    (tmp_path / "results.json").write_text(json.dumps({"format": "envmanip-bench/1", "rows": [row]}))
    specs = run_matrix(
        "domain.pddl", [SceneRef("a.yaml", "a", 2)], ["task-graph"], ["distance"], [0], 5.0,
        ["lattice", "rrtconnect"],
    )
    summary = run_sweep(specs, ResultStore.open(tmp_path, resume=True), executor("solved"))
    assert (summary.ran, summary.skipped) == (1, 1)
    assert run_log.starts() == ["a task-graph/rrtconnect distance seed 0"]
    rows = {r.walk_planner: r for r in read_rows(tmp_path / "results.json")}
    assert set(rows) == {"lattice", "rrtconnect"}
    assert rows["lattice"].planning_time_s == 1.0 and rows["lattice"].wall_s is None  # kept as it was

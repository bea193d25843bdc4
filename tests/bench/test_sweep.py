"""A sweep records each row as its run ends, survives crashing runs and interrupts, and
``--resume`` runs only what is missing."""

from __future__ import annotations

import csv
import json

import pytest

from envmanip_tamp.bench.executors import Isolation, LocalExecutor
from envmanip_tamp.bench.results import ResultStore, read_rows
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

"""Each run in its own process: crashes, deaths and hangs become rows; an interrupted
executor leaves no run behind."""

from __future__ import annotations

import os
import time

from envmanip_tamp.bench.executors import KILL_MARGIN_S, Isolation, LocalExecutor, run_isolated
from envmanip_tamp.bench.runs import RunSpec
from tests.bench.conftest import fake_spec
from tests.bench.fakes import TARGET
from tests.conftest import DOMAIN, SCENES


def fake(name: str, margin_s: float = 5.0) -> Isolation:
    return Isolation(target=TARGET + name, kill_margin_s=margin_s)


def test_a_run_returns_its_row_from_its_own_process(run_log):
    outcome = run_isolated(fake_spec("a", 1), fake("solved"))
    row = outcome.row
    assert row.status == "solved" and row.key == ("a", "task-graph", "lattice", "distance", 1)
    assert row.sampler_calls == (("walking-path", 3),) and row.sampler_successes == (("walking-path", 2),)
    assert row.run_time_s is not None and row.run_time_s > 0
    (line,) = run_log.path.read_text().splitlines()
    assert int(line.rsplit(" ", 1)[1]) != os.getpid()


def test_a_run_that_raises_is_an_error_row_with_the_message(run_log):
    row = run_isolated(fake_spec("b"), fake("raises_on_second_scene")).row
    assert row.status == "error"
    assert row.reason == "RuntimeError: boom in the planner"


def test_a_run_whose_process_dies_is_an_error_row_saying_how(run_log):
    row = run_isolated(fake_spec("a"), fake("exits_hard")).row
    assert row.status == "error"
    assert row.reason == "run process exited with status 3: native library: fatal error"


def test_a_run_past_its_hard_limit_is_killed_and_is_a_timeout_row(run_log):
    started = time.perf_counter()
    row = run_isolated(fake_spec("a", time_limit_s=0.5), fake("hangs", margin_s=1.0)).row
    assert time.perf_counter() - started < 30  # killed, not slept out (120 s)
    assert row.status == "timeout"
    assert row.reason.startswith("killed at the hard limit of 1.5 s (time limit 0.5 s + 1 s)")
    assert run_log.starts() == ["a task-graph distance seed 0"]
    assert row.overrun_s >= 1.0 and row.over_time_limit and row.wall_s is None  # no word from the run
    assert KILL_MARGIN_S == 30.0 and Isolation().kill_after_s(fake_spec(time_limit_s=60.0)) == 90.0


def test_the_planners_own_time_limit_gives_a_timeout_row():
    spec = RunSpec(
        str(DOMAIN),
        str(SCENES / "doorway_chair.yaml"),
        "doorway_chair",
        1,
        "task-graph",
        "lattice",
        "distance",
        0,
        0.001,
    )
    row = run_isolated(spec).row
    assert row.status == "timeout", row.reason
    assert "time limit" in row.reason
    assert row.cost_value is None and row.displaced == ()


def test_closing_the_executor_kills_the_runs_still_going(run_log):
    specs = [fake_spec("a", time_limit_s=60.0), fake_spec("b", time_limit_s=60.0)]
    results = LocalExecutor(jobs=2, isolation=fake("hangs_on_scene_b")).results(specs)
    first = next(results)  # a's row; b is still running
    assert first.row.scene == "a" and first.row.status == "solved"
    deadline = time.monotonic() + 20
    while "b task-graph distance seed 0" not in run_log.starts() and time.monotonic() < deadline:
        time.sleep(0.05)
    pid_b = next(
        int(line.rsplit(" ", 1)[1]) for line in run_log.path.read_text().splitlines() if " b " in line
    )
    started = time.perf_counter()
    results.close()  # what an interrupt of the sweep does
    assert time.perf_counter() - started < 20
    assert not _alive(pid_b)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True

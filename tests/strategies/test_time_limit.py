"""The time limit is honoured: the deadline reaches every step of the task-graph strategy.

No test here asserts a wall-clock bound on planning speed. A deadline is injected either
already past (then nothing may be done at all) or passed on purpose by a sampler that waits
for it (then the refinement must stop at its next step); only the CLI test compares the
reported planning time with the limit, with a generous slack (the overruns themselves are
measured in benchmarks/test_bench_time_limit.py).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.planner import solve
from envmanip_tamp.samplers.base import TIME_LIMIT, Budget, Failure, Outcome, SamplerStats
from envmanip_tamp.strategies import refine, task_graph
from envmanip_tamp.strategies.context import PlanningContext
from envmanip_tamp.strategies.task_graph import solve_task_graph
from tests.conftest import DOMAIN, SCENES


class RecordingStats(SamplerStats):
    """Sampler statistics that also note each call's name, start time and budget."""

    __slots__ = ("started",)

    def __init__(self) -> None:
        super().__init__()
        self.started: list[tuple[str, float, Budget]] = []

    def call(self, name, fn, *args, **kwargs):
        self.started.append((name, time.perf_counter(), kwargs.get("budget")))
        return super().call(name, fn, *args, **kwargs)


@pytest.fixture(scope="module")
def lab():
    return load_inputs(DOMAIN, SCENES / "paper_lab.yaml")


@pytest.fixture()
def lab_context(lab):
    ctx = PlanningContext.build(lab.scene, seed=0)
    yield ctx



def test_a_deadline_already_past_times_out_at_once_with_no_sampler_work(lab_context):
    result = solve_task_graph(lab_context, "distance", deadline=time.perf_counter() - 1.0)
    assert result.status == "timeout"
    assert result.reason.startswith(TIME_LIMIT)
    assert result.refinement is None
    assert lab_context.stats.calls() == {}


def test_a_deadline_passing_mid_refinement_stops_it_before_the_next_sampler_call(lab_context, monkeypatch):
    task_graph.context_task_graph(lab_context, None)  # the walking lattice, built before routes are refined
    deadline = time.perf_counter() + 2.0
    original = refine.search_standing_location

    def overrunning_stance_search(*args, **kwargs):
        outcome = original(*args, **kwargs)
        while time.perf_counter() <= deadline:  # the deadline passes during this call
            time.sleep(0.005)
        return outcome

    monkeypatch.setattr(refine, "search_standing_location", overrunning_stance_search)
    lab_context.stats = stats = RecordingStats()
    with lab_context.collision.saved():
        out = refine.refine_route(lab_context, ("brown_box_5", "red_chair_2", "red_chair_3"), deadline=deadline)
    assert out.failure == Failure.BUDGET and out.detail.startswith(TIME_LIMIT), out
    assert "standing-location" in [name for name, _, _ in stats.started]  # stopped mid-refinement
    assert all(t <= deadline for _, t, _ in stats.started)  # no sampler call began after the deadline


def test_a_route_cut_short_by_the_deadline_is_a_timeout_not_a_failed_route(lab_context, monkeypatch):
    deadline = time.perf_counter() + 2.0
    routes_tried = []

    def overrunning_refinement(ctx, route, *, deadline, ruled_out=None):
        routes_tried.append(route)
        while time.perf_counter() <= deadline:
            time.sleep(0.005)
        return Outcome.fail(Failure.BUDGET, f"{TIME_LIMIT} in a test")

    monkeypatch.setattr(task_graph, "refine_route", overrunning_refinement)
    result = task_graph.solve_task_graph(lab_context, "distance", deadline=deadline)
    assert result.status == "timeout" and result.reason.startswith(TIME_LIMIT)
    assert len(routes_tried) <= 1 and result.attempts == ()


def test_every_sampler_budget_of_a_refinement_carries_the_run_deadline(lab_context):
    lab_context.stats = stats = RecordingStats()
    deadline = time.perf_counter() + 3600.0
    with lab_context.collision.saved():
        out = refine.refine_route(lab_context, ("brown_box_5", "red_chair_2", "red_chair_3"), deadline=deadline)
    assert out.ok, out
    budgets = [budget for _, _, budget in stats.started]
    assert budgets and all(b.stop_at is not None and b.stop_at <= deadline for b in budgets)


def test_solve_with_an_expired_limit_reports_timeout_with_a_reason(lab):
    plan = solve(lab, strategy="task-graph", cost="distance", seed=0, time_limit_s=1e-9)
    assert plan.status == "timeout"
    assert plan.reason.startswith(TIME_LIMIT)
    assert plan.steps == ()


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_cli_time_limit_half_a_second_on_paper_lab_times_out_near_the_limit(tmp_path):
    out = tmp_path / "plan.json"
    result = subprocess.run([sys.executable, "-m", "envmanip_tamp", "solve", str(DOMAIN), str(SCENES / "paper_lab.yaml"),
                             "--time-limit", "0.5", "-o", str(out)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 1, result.stderr
    plan = json.loads(out.read_text())
    assert plan["status"] == "timeout" and plan["reason"].startswith(TIME_LIMIT)
    # the contract's rule: the run (reading the inputs and building the world included) returns
    # within the limit + 5 % + 0.5 s
    assert plan["metrics"]["planning_time_s"] <= 0.5 * 1.05 + 0.5


def test_the_time_limit_counts_from_when_the_run_started_not_from_planning(lab):
    # the command line passes its own start: reading the inputs counts against the limit
    started = time.perf_counter() - 10.0
    plan = solve(lab, strategy="task-graph", cost="distance", seed=0, time_limit_s=5.0, started=started)
    assert plan.status == "timeout"
    assert plan.metrics.sampler_calls == {}
    assert plan.metrics.planning_time_s >= 10.0


def test_an_ompl_walking_planner_can_be_chosen_and_an_unknown_one_is_refused(lab):
    from envmanip_tamp.errors import EnvmanipError

    inputs = load_inputs(DOMAIN, SCENES / "doorway_chair.yaml")
    plan = solve(inputs, strategy="task-graph", cost="distance", seed=0, time_limit_s=60.0,
                 walk_planner="rrtconnect")
    assert plan.status == "solved" and plan.displaced == ("red_chair_1",)
    with pytest.raises(EnvmanipError, match="unknown walking planner 'teleport'; known: lattice"):
        solve(inputs, strategy="task-graph", cost="distance", seed=0, time_limit_s=60.0, walk_planner="teleport")

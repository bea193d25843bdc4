"""Strategies validate a plan before they report it (`PlanningContext.check_plan`): a
refinement that fails is a failed attempt, never an answer."""

from __future__ import annotations

import time

import pytest

from envmanip_tamp.strategies.backtrack import solve_backtrack
from envmanip_tamp.strategies.task_graph import solve_task_graph


def rejecting(checked: list):
    def reject(refinement):
        checked.append(refinement)
        return "step 0: base_collision: injected"
    return reject


def test_a_route_whose_plan_fails_validation_is_recorded_and_not_reported(doorway):
    checked: list = []
    doorway.check_plan = rejecting(checked)
    result = solve_task_graph(doorway, "distance", deadline=time.perf_counter() + 60)
    assert checked, "the strategy never asked for validation"
    assert result.status == "failed"  # given up without a proof: never "unsolvable"
    assert "fails validation" in result.reason and "injected" in result.reason
    assert all("fails validation" in why for _, why in result.attempts)


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_backtrack_never_reports_a_plan_that_fails_validation(doorway):
    checked: list = []
    doorway.check_plan = rejecting(checked)
    result = solve_backtrack(doorway, "distance", deadline=time.perf_counter() + 8.0)
    assert checked, "the strategy never asked for validation"
    assert result.status in ("timeout", "failed")


def test_a_plan_that_passes_validation_is_reported(doorway):
    doorway.check_plan = lambda refinement: None
    result = solve_task_graph(doorway, "distance", deadline=time.perf_counter() + 60)
    assert result.status == "solved"
    assert result.refinement.displaced == ("red_chair_1",)

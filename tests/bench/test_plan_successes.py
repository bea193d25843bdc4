"""Sampler successes in a plan's metrics: written, read back, optional in older plans, and
never more than the calls."""

from __future__ import annotations

import json

import pytest

from envmanip_tamp.errors import InputError
from envmanip_tamp.plan import Metrics, Plan, plan_to_json, read_plan
from envmanip_tamp.plan.reader import plan_from_json
from tests.conftest import REPO

OLD_PLAN = REPO / "tests" / "fixtures" / "plans" / "doorway_solved.json"


def unsolved(metrics: Metrics) -> Plan:
    return Plan(
        status="timeout",
        reason="time limit",
        scene="s",
        domain="d",
        strategy="task-graph",
        cost="distance",
        seed=0,
        metrics=metrics,
    )


def test_successes_are_written_and_read_back():
    plan = unsolved(
        Metrics(
            planning_time_s=1.0,
            sampler_calls={"walking-path": 3, "stance": 1},
            sampler_successes={"walking-path": 2, "stance": 0},
        )
    )
    text = plan_to_json(plan)
    assert json.loads(text)["metrics"]["sampler_successes"] == {"stance": 0, "walking-path": 2}
    assert plan_from_json(text).metrics.sampler_successes == {"stance": 0, "walking-path": 2}


def test_a_plan_without_successes_still_reads_and_writes_back_unchanged():
    plan = read_plan(OLD_PLAN)
    assert plan.metrics.sampler_successes == {}
    assert plan_to_json(plan) == OLD_PLAN.read_text()


def test_more_successes_than_calls_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="successes"):
        Metrics(sampler_calls={"stance": 1}, sampler_successes={"stance": 2})
    data = json.loads(plan_to_json(unsolved(Metrics(sampler_calls={"stance": 1}))))
    data["metrics"]["sampler_successes"] = {"stance": 2, "ik": 1}
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError) as info:
        read_plan(path)
    assert sorted(p.field for p in info.value.problems) == [
        "metrics.sampler_successes.ik",
        "metrics.sampler_successes.stance",
    ]

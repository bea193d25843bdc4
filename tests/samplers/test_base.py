"""What every sampler shares: outcomes carry a value or a failure, budgets scale, and
statistics count and time calls per sampler."""

from __future__ import annotations

import math
import time

import pytest

from envmanip_tamp.samplers.base import (
    Budget,
    Failure,
    Outcome,
    SamplerStats,
    TimeLimitReached,
    seconds_left,
    stop_if_past,
)


def test_an_outcome_has_either_a_value_or_a_failure():
    assert Outcome.success(3).ok and Outcome.success(3).value == 3
    failed = Outcome.fail(Failure.NO_PATH, "walled off")
    assert not failed.ok and str(failed) == "no path: walled off"
    with pytest.raises(ValueError):
        Outcome()
    with pytest.raises(ValueError):
        Outcome(value=1, failure=Failure.BUDGET)


def test_budgets_grow_for_backtracking():
    b = Budget(attempts=10, time_s=0.5).scaled(2.0)
    assert b == Budget(attempts=20, time_s=1.0)
    assert Budget(attempts=1, time_s=0.1).scaled(0.1).attempts == 1


def test_stats_count_calls_successes_failures_and_time():
    stats = SamplerStats()

    def sampler(x: int) -> Outcome[int]:
        return Outcome.success(x) if x > 0 else Outcome.fail(Failure.NO_CANDIDATE)

    assert stats.call("stance", sampler, 2).value == 2
    assert not stats.call("stance", sampler, -1).ok
    stats.call("path", sampler, 1)
    assert stats.calls() == {"path": 1, "stance": 2}
    counter = stats.as_dict()["stance"]
    assert counter["calls"] == 2 and counter["successes"] == 1
    assert counter["failures"] == {"no candidate": 1}
    assert counter["time_s"] >= 0.0


def test_until_caps_a_budget_at_the_earlier_deadline_and_keeps_it_when_scaled():
    now = time.perf_counter()
    b = Budget(attempts=5, time_s=100.0).until(now + 1.0)
    assert b.stop_at == now + 1.0 and b.deadline() <= now + 1.0
    assert b.until(now + 50.0).stop_at == now + 1.0  # the earlier deadline stays
    assert b.until(None) is b
    assert b.scaled(2.0).stop_at == now + 1.0 and b.with_attempts(0).stop_at == now + 1.0
    assert Budget(time_s=0.5).deadline() <= time.perf_counter() + 0.5  # no deadline: time_s alone


def test_a_budget_past_its_deadline_is_expired():
    assert Budget().until(time.perf_counter() - 1.0).expired()
    assert not Budget().until(time.perf_counter() + 60.0).expired()
    assert not Budget().expired()


def test_stop_if_past_raises_time_limit_reached_only_after_the_deadline():
    stop_if_past(None, "nothing")
    stop_if_past(time.perf_counter() + 60.0, "early")
    with pytest.raises(TimeLimitReached, match="time limit reached while building"):
        stop_if_past(time.perf_counter() - 1.0, "building")
    assert seconds_left(None) == math.inf and seconds_left(time.perf_counter() - 1.0) == 0.0

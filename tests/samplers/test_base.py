"""What every sampler shares: outcomes carry a value or a failure, budgets scale, and
statistics count and time calls per sampler."""

from __future__ import annotations

import pytest

from envmanip_tamp.samplers.base import Budget, Failure, Outcome, SamplerStats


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

"""How closely ``--time-limit`` is honoured: paper_lab under limits shorter than a solve.

Run with ``pytest -p no:cacheprovider --benchmark-enable benchmarks/test_bench_time_limit.py``.
Each round solves paper_lab in this process with the given limit; ``extra_info`` carries the
status of the last round and the overruns (s) of the runs that timed out: how long after the
limit ``solve`` returned (the world build counts towards the limit; a solved plan is
validated after planning, which is not an overrun). Target (issue 4): within 10 % of the limit.
"""

from __future__ import annotations

import time

import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.planner import solve
from tests.conftest import DOMAIN, SCENES


@pytest.fixture(scope="module")
def lab():
    return load_inputs(DOMAIN, SCENES / "paper_lab.yaml")


@pytest.mark.parametrize("cost", ["distance", "workload"])
@pytest.mark.parametrize("limit", [0.5, 1.0, 2.0, 3.0])
def test_bench_time_limit_paper_lab(benchmark, lab, limit, cost):
    overruns: list[float] = []
    statuses: list[str] = []

    def run():
        started = time.perf_counter()
        plan = solve(lab, strategy="task-graph", cost=cost, seed=0, time_limit_s=limit)
        ended = time.perf_counter() - started
        statuses.append(plan.status)
        if plan.status == "timeout":
            overruns.append(ended - limit)
            assert plan.reason.startswith("time limit reached")
        return plan

    plan = benchmark.pedantic(run, rounds=3, iterations=1)
    assert plan.status in ("timeout", "solved")
    benchmark.extra_info.update({
        "limit_s": limit, "statuses": statuses, "overruns_s": [round(o, 4) for o in overruns],
        "max_overrun_fraction": round(max(overruns) / limit, 4) if overruns else None,
    })

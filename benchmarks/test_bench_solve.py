"""End-to-end planning on paper_lab with each strategy, and the task graph alone.

Run with ``pytest -p no:cacheprovider --benchmark-enable benchmarks/test_bench_solve.py``.
``extra_info`` carries the plan's measures and the sampler calls. Targets (issue 4): the
task graph on paper_lab end to end <= 2 s, the graph search alone <= 50 ms, backtrack
within 5x of the task graph.
"""

from __future__ import annotations

import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.planner import solve
from envmanip_tamp.strategies.task_graph_model import build_task_graph, routes
from tests.conftest import DOMAIN, SCENES


@pytest.fixture(scope="module")
def lab():
    return load_inputs(DOMAIN, SCENES / "paper_lab.yaml")


@pytest.mark.parametrize("strategy", ["task-graph", "backtrack"])
@pytest.mark.parametrize("cost", ["distance", "workload"])
def test_bench_solve_paper_lab(benchmark, lab, cost, strategy):
    plan = benchmark.pedantic(
        lambda: solve(lab, strategy=strategy, cost=cost, seed=0, time_limit_s=120), rounds=3, iterations=1)
    assert plan.status == "solved"
    benchmark.extra_info.update({"displaced": list(plan.displaced), "walk_distance_m": plan.metrics.walk_distance,
                                 "workload": plan.metrics.workload, "sampler_calls": dict(plan.metrics.sampler_calls)})


def test_bench_task_graph_build(benchmark, lab):
    graph = benchmark.pedantic(lambda: build_task_graph(lab.scene), rounds=3, iterations=1)
    benchmark.extra_info["arcs"] = graph.graph.number_of_edges()


@pytest.mark.parametrize("cost", ["distance", "workload"])
def test_bench_graph_search(benchmark, lab, cost):
    graph = build_task_graph(lab.scene)
    route = benchmark(lambda: next(routes(graph, cost)))
    benchmark.extra_info["route"] = list(route.objects)

"""Scaling of the task-graph strategy: end-to-end `envmanip solve` on the generated scenes of
`scenes/scaling/` (made by `tools/generate_scene.py`): the ``rooms`` family's clutter scenes
of 10, 30, 100 and 300 movable objects and the ``walls`` family's of 100 and 300 (every door
shut by a table), cost ``distance``, seed 0.

Run with ``pytest benchmarks/test_bench_scale.py -p no:cacheprovider --benchmark-enable``
(a few minutes on 2 cores). Each round solves in a fresh process, as a user's run does (its
own world, reachable-area load and OMPL seed), so the time includes start-up and loading;
``extra_info`` carries the planner's own ``planning_time_s``, the objects displaced and the
process's peak resident set size (``peak_rss_mb``, from ``getrusage`` in that process).
Targets (issue 5): clutter_100 <= 10 s and clutter_300 <= 60 s end to end (medians); the
walls scenes are measured against the same bounds.
"""

from __future__ import annotations

import json

import pytest

from tests.conftest import DOMAIN, SCENES
from tests.measure import run_measured

ROUNDS = {"clutter_10": 3, "clutter_30": 3, "clutter_100": 3, "clutter_300": 1, "walls_100": 3, "walls_300": 1}
"""Rounds per scene (``scenes/scaling/NAME.yaml``): the 300-object scenes once (they are the slow ones)."""


def _solve(scene: str, plan_path) -> dict:
    status, peak_gib, stderr = run_measured(
        ["solve", str(DOMAIN), str(SCENES / "scaling" / scene), "--strategy", "task-graph", "--cost", "distance",
         "--seed", "0", "--time-limit", "300", "-q", "-o", str(plan_path)], own_cache=False)
    assert status == 0, stderr[-2000:]
    rss_kb = peak_gib * 1024 * 1024
    plan = json.loads(plan_path.read_text())
    return {"rss_kb": rss_kb, "plan": plan}


@pytest.mark.parametrize("scene", list(ROUNDS))
def test_bench_task_graph_scale(benchmark, tmp_path, scene):
    objects = int(scene.split("_")[1])
    runs: list[dict] = []
    benchmark.pedantic(lambda: runs.append(_solve(f"{scene}.yaml", tmp_path / "plan.json")),
                       rounds=ROUNDS[scene], iterations=1)
    plan = runs[-1]["plan"]
    assert plan["status"] == "solved"
    assert all(r["plan"]["displaced"] == plan["displaced"] for r in runs)  # same seed, same plan
    times = sorted(r["plan"]["metrics"]["planning_time_s"] for r in runs)
    benchmark.extra_info.update({
        "scene": scene,
        "objects": objects,
        "displaced": plan["displaced"],
        "walk_distance_m": plan["metrics"]["walk_distance"],
        "planning_time_s_median": times[len(times) // 2],
        "peak_rss_mb": max(r["rss_kb"] for r in runs) / 1024.0,
        "sampler_calls": plan["metrics"]["sampler_calls"],
    })

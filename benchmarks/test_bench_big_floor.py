"""Bounded memory on big floors (issue 13, item 1): ``envmanip solve`` on the 60 x 40 m office
floor with 300 objects (``tests/fixtures/scenes/office_60x40.yaml``, made by
``tools/generate_scene.py --family walls --objects 300 --floor 60 40 --seed 0``) under
``--memory-limit 4``, with each strategy, and the refusal of a 2000 x 2000 m floor.

Run with ``pytest benchmarks/test_bench_big_floor.py -p no:cacheprovider --benchmark-enable``
(a few minutes on 2 cores). Each round is a fresh process, as a user's run; ``extra_info``
carries its status, ``planning_time_s``, the process's peak resident set size (``peak_rss_gb``,
GB of 2^30 bytes, from ``getrusage`` in that process) and the planner's estimate
(``estimate_gb``, `envmanip_tamp.samplers.memory_budget.estimate_memory`). Targets: the
office planned in <= 60 s within 4 GB; the huge floor refused (exit 2, one line) at start-up
speed, nothing allocated.
"""

from __future__ import annotations

import json

import pytest
import yaml

from envmanip_tamp.samplers.memory_budget import GB, estimate_memory
from tests.conftest import DOMAIN, REPO, SCENES
from tests.measure import run_measured

OFFICE = REPO / "tests" / "fixtures" / "scenes" / "office_60x40.yaml"

def _solve(scene, *options: str) -> dict:
    status, peak_gib, stderr = run_measured(["solve", str(DOMAIN), str(scene), "-q", *options])
    return {"status": status, "rss_gb": peak_gib * 2**30 / GB, "stderr": stderr}




@pytest.mark.parametrize("strategy", ["task-graph", "backtrack"])
def test_bench_office_60x40_within_4_gb(benchmark, tmp_path, strategy):
    out = tmp_path / "plan.json"
    runs: list[dict] = []
    benchmark.pedantic(lambda: runs.append(_solve(OFFICE, "--strategy", strategy, "--time-limit", "60",
                                                  "--memory-limit", "4", "-o", str(out))),
                       rounds=1, iterations=1)
    run = runs[-1]
    assert run["status"] in (0, 1), run["stderr"][-2000:]  # planned within the bound, not refused
    plan = json.loads(out.read_text())
    bounds = yaml.safe_load(OFFICE.read_text())["bounds"]
    benchmark.extra_info.update({
        "scene": "office_60x40", "strategy": strategy, "status": plan["status"], "reason": plan["reason"],
        "displaced": plan["displaced"], "planning_time_s": plan["metrics"]["planning_time_s"],
        "peak_rss_gb": run["rss_gb"], "estimate_gb": estimate_memory(bounds).gb,
    })
    assert run["rss_gb"] <= 4.0


def test_bench_huge_floor_refused(benchmark, tmp_path):
    data = yaml.safe_load((SCENES / "free_walk.yaml").read_text())
    data["name"], data["bounds"] = "huge_floor", [[0.0, 0.0], [2000.0, 2000.0]]
    scene = tmp_path / "huge.yaml"
    scene.write_text(yaml.safe_dump(data, sort_keys=False))
    runs: list[dict] = []
    benchmark.pedantic(lambda: runs.append(_solve(scene, "--memory-limit", "12", "-o", str(tmp_path / "plan.json"))),
                       rounds=3, iterations=1)
    run = runs[-1]
    lines = run["stderr"].strip().splitlines()[:-1]  # the driver's RSS line last
    assert run["status"] == 2 and len(lines) == 1 and "needs about" in lines[0], lines
    assert not (tmp_path / "plan.json").exists()
    benchmark.extra_info.update({"line": lines[0], "peak_rss_gb": max(r["rss_gb"] for r in runs)})

"""``envmanip bench`` end to end with the real planner: the files of contract section 6, bad
input as one line with exit 2 and nothing written, and the same rows on a Dask cluster."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys

import pytest

from envmanip_tamp.bench.results import read_rows
from envmanip_tamp.cli import main
from envmanip_tamp.samplers.walking_path import walk_planners
from envmanip_tamp.strategies.registry import STRATEGIES
from tests.conftest import DOMAIN, REPO

SCENES = ["scenes/free_walk.yaml", "scenes/doorway_chair.yaml", "scenes/unsolvable.yaml"]
TIMING = ("planning_time_s", "run_time_s", "wall_s", "overrun_s")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """The issue's end-to-end command, run as users run it (time limit lowered for CI)."""
    out = tmp_path_factory.mktemp("bench") / "out"
    options = ["--seeds", "1", "--jobs", "2", "--time-limit", "30", "-o", str(out)]
    command = [sys.executable, "-m", "envmanip_tamp", "bench", "domains/envmanip.pddl", *SCENES, *options]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=900, check=False)
    assert result.returncode == 0, result.stderr
    return out, result


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_sweep_writes_every_file_of_the_contract(sweep):
    out, result = sweep
    for name in (
        "results.csv",
        "results.json",
        "report.md",
        "report.html",
        "time_per_scene.png",
        "success_rate.png",
        "cost_comparison.png",
        "time_vs_objects.png",
        "best_free_walk.png",
        "best_doorway_chair.png",
    ):
        assert (out / name).is_file(), name
    assert result.stdout.startswith("bench: ")
    overrun = r"^time limit: worst overrun \d+\.\d\d s \(run .+\), runs over S \+ 5 % \+ 0\.5 s: \d+ of 12$"
    assert re.search(overrun, result.stdout, re.MULTILINE), result.stdout
    assert f"wrote {out / 'results.csv'}" in result.stdout
    assert "Traceback" not in result.stderr


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_sweep_has_a_row_per_scene_strategy_cost_and_seed_with_the_catalogued_outcome(sweep):
    out, _ = sweep
    rows = read_rows(out / "results.json")
    assert sorted(r.key for r in rows) == sorted(
        (scene, strategy, "lattice", cost, 0)
        for scene in ("free_walk", "doorway_chair", "unsolvable")
        for strategy in STRATEGIES
        for cost in ("distance", "workload")
    )
    for row in rows:
        assert row.walk_planner == "lattice"
        assert 0 < row.wall_s <= row.run_time_s  # the run's own clock, inside the sweep's
        assert row.overrun_s is not None
        if row.scene == "unsolvable":
            assert row.status == "unsolvable" and row.walk_bound_m is None and row.walk_efficiency is None
            continue
        assert row.status == "solved", (row.key, row.reason)
        if (
            row.strategy == "task-graph"
        ):  # the catalogue's answer (other strategies may trade walking for a push)
            assert row.displaced == (() if row.scene == "free_walk" else ("red_chair_1",))
        assert row.walk_efficiency >= 1.0 - 1e-9  # walked over a lower bound of each walk
        assert row.walk_efficiency_max is None or row.walk_efficiency_max >= 1.0 - 1e-9
        assert row.movables == (5 if row.scene == "free_walk" else 1)
        assert dict(row.sampler_calls)["walking-path"] >= dict(row.sampler_successes)["walking-path"] >= 1
        plan = json.loads((out / row.plan_file).read_text())
        assert plan["status"] == "solved" and plan["metrics"]["sampler_successes"] == dict(
            row.sampler_successes
        )
        assert plan["metrics"]["walk_efficiency"] == pytest.approx(row.walk_efficiency)


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_report_has_a_table_line_per_group_and_embeds_its_pictures(sweep):
    out, _ = sweep
    md = (out / "report.md").read_text()
    for scene, objects in (("free_walk", 5), ("doorway_chair", 1), ("unsolvable", 3)):
        for strategy in STRATEGIES:
            for cost in ("distance", "workload"):
                assert f"| {scene} | {objects} | {strategy} | {cost} | 1 |" in md
    assert "| doorway_chair | 1 | task-graph | distance | 1 | 100 % | 1 solved |" in md
    assert "walk planner" not in md  # only the default swept: no column
    assert "## Time limit\n\ntime limit: worst overrun " in md
    assert "--walk-planners lattice --costs distance,workload" in md
    assert "![doorway_chair: " in md
    page = (out / "report.html").read_text()
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) == 6
    assert all(base64.b64decode(i).startswith(b"\x89PNG") for i in images)


@pytest.mark.parametrize(
    "option,value,message",
    [
        (
            "--strategies",
            "task-graph,astar",
            "error: --strategies: unknown strategy 'astar' (expected a comma-",
        ),
        (
            "--costs",
            "distance,beauty",
            "error: --costs: unknown cost 'beauty' (expected a comma-separated list of ",
        ),
        (
            "--walk-planners",
            "lattice,astar",
            "error: --walk-planners: unknown walk planner 'astar' (expected a comma-separated list of "
            + ", ".join(walk_planners()),
        ),
        ("--seeds", "0", "error: --seeds: not a number of seeds: 0 (expected at least 1)"),
    ],
)
def test_bad_option_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, option, value, message):
    out = tmp_path / "out"
    assert main(["bench", str(DOMAIN), str(REPO / SCENES[0]), option, value, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(message), err
    assert not out.exists()


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_walk_planners_are_an_axis_of_the_sweep_with_real_runs(tmp_path, capsys):
    out = tmp_path / "out"
    options = ["--strategies", "task-graph", "--costs", "distance", "--walk-planners", "lattice,rrtconnect"]
    options += ["--time-limit", "30", "-o", str(out)]
    assert main(["bench", str(DOMAIN), str(REPO / SCENES[0]), *options]) == 0
    rows = read_rows(out / "results.json")
    assert sorted(r.key for r in rows) == [
        ("free_walk", "task-graph", "lattice", "distance", 0),
        ("free_walk", "task-graph", "rrtconnect", "distance", 0),
    ]
    assert all(r.status == "solved" for r in rows), [r.reason for r in rows]
    assert {r.plan_file for r in rows} == {
        "plans/free_walk.task-graph.lattice.distance.seed0.json",
        "plans/free_walk.task-graph.rrtconnect.distance.seed0.json",
    }
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert {"walk_planner", "wall_s", "overrun_s"} <= set(header)
    md = (out / "report.md").read_text()
    assert "| free_walk | 5 | task-graph | rrtconnect | distance | 1 | 100 % |" in md
    assert "| free_walk | 5 | task-graph | lattice | distance | 1 | 100 % |" in md
    assert "time limit: worst overrun " in capsys.readouterr().out


def test_missing_scene_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    missing = tmp_path / "nowhere.yaml"
    assert main(["bench", str(DOMAIN), str(REPO / SCENES[0]), str(missing), "-o", str(out)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"error: {missing}:") and "not found" in line
    assert not out.exists()


def test_earlier_results_without_resume_and_dask_missing_are_refused(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text('{"format": "envmanip-bench/1", "rows": []}')
    assert main(["bench", str(DOMAIN), str(REPO / SCENES[0]), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    expected = (
        f"error: {out / 'results.json'}: holds the results of an earlier sweep "
        "(expected --resume to continue it, or a new folder)"
    )
    assert err == [expected]
    monkeypatch.setattr("envmanip_tamp.bench.executors.dask_available", lambda: False)
    assert (
        main(["bench", str(DOMAIN), str(REPO / SCENES[0]), "--executor", "dask", "-o", str(tmp_path / "d")])
        == 2
    )
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("error: --executor: dask is not installed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_dask_cluster_gives_the_same_rows_as_local_processes(sweep, tmp_path):
    distributed = pytest.importorskip("distributed")
    out, _ = sweep
    local = {r.key: r for r in read_rows(out / "results.json")}
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None, silence_logs=40
    ) as cluster:
        code = main(
            [
                "bench",
                str(DOMAIN),
                str(REPO / "scenes/free_walk.yaml"),
                str(REPO / "scenes/unsolvable.yaml"),
                "--strategies",
                "task-graph",
                "--costs",
                "distance",
                "--executor",
                "dask",
                "--scheduler",
                cluster.scheduler_address,
                "--time-limit",
                "30",
                "-o",
                str(tmp_path / "dask"),
            ]
        )
    assert code == 0
    rows = read_rows(tmp_path / "dask" / "results.json")
    assert len(rows) == 2
    for row in rows:
        mine, theirs = row.to_dict(), local[row.key].to_dict()
        for field in (*TIMING, "scene_file"):
            mine.pop(field), theirs.pop(field)
        assert mine == theirs

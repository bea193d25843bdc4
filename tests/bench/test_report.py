"""The report: statistics per scene x strategy x cost, the same tables in markdown and HTML,
the plots written and embedded."""

from __future__ import annotations

import base64
import re

import pytest

from envmanip_tamp.bench.report import write_report
from envmanip_tamp.bench.runs import spec_row
from envmanip_tamp.bench.summary import (
    Ordering,
    TimeLimitSummary,
    best_rows,
    sampler_totals,
    summarise,
    time_limit_summaries,
)
from tests.bench.conftest import fake_spec

PNG = b"\x89PNG\r\n\x1a\n"


def rows():
    def solved(scene, seed, time_s, cost, strategy="task-graph"):
        return spec_row(
            fake_spec(scene, seed, strategy=strategy),
            "solved",
            None,
            planning_time_s=time_s,
            cost_value=cost,
            walk_distance_m=cost,
            workload=3.0,
            displaced=("chair",),
            sampler_calls={"walking-path": 4},
            sampler_successes={"walking-path": 3},
            walk_bound_m=cost / 1.25,
            walk_efficiency=1.25,
            walk_efficiency_max=1.5 + seed,
            plan_file=f"plans/{scene}.{seed}.json",
        )

    return [
        solved("room", 0, 1.0, 10.0),
        solved("room", 1, 3.0, 12.0),
        solved("room", 2, 2.0, 11.0),
        spec_row(fake_spec("room", 3), "timeout", "time limit reached", planning_time_s=60.0),
        solved("room", 0, 5.0, 9.0, strategy="backtrack"),
        spec_row(fake_spec("wall"), "unsolvable", "disconnected: no door", planning_time_s=0.2),
        spec_row(fake_spec("wall", 1), "failed", "gave up: no skeleton binds", planning_time_s=0.4),
    ]


def test_groups_have_success_rate_time_median_and_spread_and_cost_of_solved_runs():
    ordering = Ordering.of(rows(), scenes=["room", "wall"], strategies=["task-graph", "backtrack"])
    room, room_backtrack, wall = summarise(rows(), ordering)
    assert (room.scene, room.strategy, room.cost, room.runs, room.solved) == (
        "room",
        "task-graph",
        "distance",
        4,
        3,
    )
    assert room.success_rate == pytest.approx(0.75)
    assert (room.time_s.median, room.time_s.low, room.time_s.high) == (2.5, 1.0, 60.0)
    assert (room.cost_value.median, room.cost_value.low, room.cost_value.high) == (11.0, 10.0, 12.0)
    assert dict(room.statuses) == {"solved": 3, "timeout": 1}
    assert room.displaced == ("chair",)
    assert room_backtrack.strategy == "backtrack" and room_backtrack.runs == 1
    assert wall.success_rate == 0 and wall.cost_value.median is None and wall.displaced is None
    assert dict(wall.statuses) == {"unsolvable": 1, "failed": 1}  # a proof and a give-up, apart
    assert list(dict(wall.statuses)) == ["unsolvable", "failed"]
    assert room.walk_efficiency.median == pytest.approx(1.25)
    assert (room.walk_efficiency_max.low, room.walk_efficiency_max.high) == (1.5, 3.5)
    assert wall.walk_efficiency.median is None
    (total_tg, total_bt) = sampler_totals(rows(), ordering)
    assert (total_tg.strategy, total_tg.calls, total_tg.successes) == ("task-graph", 12, 9)
    assert total_bt.calls == 4
    assert best_rows(rows(), ordering)["room"].strategy == "backtrack"  # cost 9 beats 10


def test_report_files_hold_the_table_rows_and_the_plots(tmp_path):
    data = rows()
    ordering = Ordering.of(data, scenes=["room", "wall"], strategies=["task-graph", "backtrack"])
    files = write_report(tmp_path, data, {}, ordering, command="envmanip bench d.pddl room.yaml -o out")
    names = [f.name for f in files]
    assert names[:2] == ["report.md", "report.html"]
    assert set(names[2:]) == {
        "time_per_scene.png",
        "success_rate.png",
        "cost_comparison.png",
        "time_vs_objects.png",
    }
    assert all((tmp_path / n).read_bytes().startswith(PNG) for n in names[2:])
    md = (tmp_path / "report.md").read_text()
    assert (
        "| room | 2 | task-graph | distance | 4 | 75 % | 3 solved, 1 timeout | 2.50 | 1.00–60.00 | 11.00 |"
        in md
    )
    assert "| wall | 2 | task-graph | distance | 2 | 0 % | 1 unsolvable, 1 failed | 0.30 |" in md
    assert "| wall | task-graph | distance | 0 | unsolvable | 0.20 | disconnected: no door |" in md
    assert "| wall | task-graph | distance | 1 | failed | 0.40 | gave up: no skeleton binds |" in md
    header = next(line for line in md.splitlines() if line.startswith("| scene | objects"))
    assert "| walk (m) | walk efficiency | worst walk | displaced |" in header
    assert "| 11.00 | 1.25 | 3.50 | chair |" in md  # room, task-graph: median efficiency, worst walk
    assert "*walk efficiency*: the distance walked divided by the summed lower bounds" in md
    assert "| task-graph | walking-path | 12 | 9 | 75 % |" in md
    assert "Made by `envmanip bench d.pddl room.yaml -o out`" in md
    assert "![Success rate](success_rate.png)" in md
    page = (tmp_path / "report.html").read_text()
    assert "<td>room</td><td class=num>2</td><td>task-graph</td><td>distance</td>" in page
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) == 4 and all(base64.b64decode(i).startswith(PNG) for i in images)
    assert "<script" not in page and "http" not in page  # self-contained


def walk_planner_rows():
    def run(walk_planner, seed, time_s, limit=2.0, status="solved", wall_s=None):
        return spec_row(
            fake_spec("room", seed, walk_planner=walk_planner, time_limit_s=limit),
            status,
            None if status == "solved" else "time limit reached",
            planning_time_s=time_s,
            wall_s=wall_s,
            cost_value=10.0 if status == "solved" else None,
            walk_distance_m=10.0 if status == "solved" else None,
            sampler_calls={"walking-path": 2},
            sampler_successes={"walking-path": 1},
        )

    return [
        run("lattice", 0, 1.0, wall_s=2.2),
        run("lattice", 1, 1.5, wall_s=2.9),
        run("rrtconnect", 0, 2.4, status="timeout", wall_s=3.6),  # 0.4 s over: within 2 + 5 % + 0.5
        run("rrtconnect", 1, 2.7, status="timeout", wall_s=3.9),  # 0.7 s over: past it
        run("rrtconnect", 2, 33.0, status="timeout"),  # killed at the hard limit, no wall time
    ]


def test_groups_and_tables_split_by_walk_planner_when_more_than_one_is_swept(tmp_path):
    data = walk_planner_rows()
    ordering = Ordering.of(
        data, scenes=["room"], strategies=["task-graph"], walk_planners=["lattice", "rrtconnect"]
    )
    assert ordering.series == (("task-graph", "lattice"), ("task-graph", "rrtconnect"))
    lattice, rrt = summarise(data, ordering)
    assert (lattice.walk_planner, lattice.runs, lattice.solved) == ("lattice", 2, 2)
    assert (rrt.walk_planner, rrt.runs, rrt.solved) == ("rrtconnect", 3, 0)
    assert [(t.walk_planner, t.calls) for t in sampler_totals(data, ordering)] == [
        ("lattice", 4),
        ("rrtconnect", 6),
    ]
    write_report(tmp_path, data, {}, ordering)
    md = (tmp_path / "report.md").read_text()
    assert "## Results per scene, strategy, walk planner and cost" in md
    assert "| scene | objects | strategy | walk planner | cost | runs | solved |" in md
    assert "| room | 2 | task-graph | lattice | distance | 2 | 100 % | 2 solved | 1.25 |" in md
    assert "| room | 2 | task-graph | rrtconnect | distance | 3 | 0 % | 3 timeout | 2.70 |" in md
    assert "| room | task-graph | rrtconnect | distance | 1 | timeout | 2.70 | time limit reached |" in md
    assert "| task-graph | rrtconnect | walking-path | 6 | 3 | 50 % |" in md
    assert "5 runs: 1 scenes x 1 strategies x 2 walk planners x 1 costs x 3 seeds" in md


def test_the_walk_planner_column_is_left_out_when_only_the_lattice_is_swept(tmp_path):
    data = [r for r in walk_planner_rows() if r.walk_planner == "lattice"]
    ordering = Ordering.of(data, scenes=["room"], strategies=["task-graph"], walk_planners=["lattice"])
    assert not ordering.shows_walk_planner and ordering.series_label("task-graph", "lattice") == "task-graph"
    write_report(tmp_path, data, {}, ordering)
    md = (tmp_path / "report.md").read_text()
    assert "walk planner" not in md and "| room | 2 | task-graph | distance | 2 | 100 % |" in md


def test_time_limit_summary_names_the_worst_overrun_and_counts_the_runs_past_the_rule(tmp_path):
    data = walk_planner_rows()
    ordering = Ordering.of(data, walk_planners=["lattice", "rrtconnect"])
    lattice, rrt = time_limit_summaries(data, ordering)
    assert (lattice.walk_planner, lattice.runs, lattice.over) == ("lattice", 2, 0)
    assert lattice.worst_overrun_s == 0.0
    assert lattice.worst.seed == 1  # closest to its limit
    assert lattice.wall_overrun_s == pytest.approx(0.9)
    assert (rrt.runs, rrt.over, rrt.worst.seed) == (3, 2, 2)
    assert rrt.worst_overrun_s == pytest.approx(31.0)
    assert rrt.wall_overrun_s == pytest.approx(1.9)  # the killed run has no wall time
    line = TimeLimitSummary.of(data).describe()
    assert line == (
        "time limit: worst overrun 31.00 s (run room task-graph/rrtconnect distance seed 2), "
        "runs over S + 5 % + 0.5 s: 2 of 5"
    )
    write_report(tmp_path, data, {}, ordering)
    md = (tmp_path / "report.md").read_text()
    assert f"## Time limit\n\n{line}.\n" in md
    assert (
        "| strategy | walk planner | runs | worst overrun (s) | worst run | runs over S + 5 % + 0.5 s |"
        " worst wall-clock overrun (s) |" in md
    )
    assert "| task-graph | lattice | 2 | 0.00 | room distance seed 1 | 0 | 0.90 |" in md
    assert "| task-graph | rrtconnect | 3 | 31.00 | room distance seed 2 | 2 | 1.90 |" in md
    assert "worst overrun 31.00 s" in (tmp_path / "report.html").read_text()

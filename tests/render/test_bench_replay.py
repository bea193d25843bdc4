"""``envmanip bench`` writes the HTML replay of each scene's best plan beside report.html and
links it from both reports (issue 12, item 5)."""

from __future__ import annotations

import shutil

from envmanip_tamp.bench.report import write_report
from envmanip_tamp.bench.runs import RunSpec, spec_row
from envmanip_tamp.bench.summary import Ordering
from tests.render.conftest import DATA


def test_the_report_links_the_replay_of_the_best_plan_written_beside_it(paper_lab, paper_lab_plan, tmp_path):
    (tmp_path / "plans").mkdir()
    shutil.copyfile(DATA / "paper_lab_plan.json", tmp_path / "plans" / "paper_lab.json")
    spec = RunSpec("domain.pddl", "paper_lab.yaml", "paper_lab", len(paper_lab.movable), "task-graph",
                   "lattice", "distance", 0, 60.0)
    row = spec_row(spec, "solved", None, planning_time_s=5.0, cost_value=paper_lab_plan.metrics.cost,
                   walk_distance_m=paper_lab_plan.metrics.walk_distance, workload=paper_lab_plan.metrics.workload,
                   displaced=paper_lab_plan.displaced, plan_file="plans/paper_lab.json")
    files = write_report(tmp_path, [row], {"paper_lab": paper_lab}, Ordering.of([row]))
    replay = tmp_path / "best_paper_lab.html"
    assert replay in files and replay.is_file()
    assert "window.envmanipReplay" in replay.read_text(encoding="utf-8")
    assert '<a href="best_paper_lab.html">3-D replay</a>' in (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "[3-D replay](best_paper_lab.html)" in (tmp_path / "report.md").read_text(encoding="utf-8")


def test_a_best_plan_without_a_readable_file_gets_no_replay_and_no_link(paper_lab, tmp_path):
    spec = RunSpec("domain.pddl", "paper_lab.yaml", "paper_lab", len(paper_lab.movable), "task-graph",
                   "lattice", "distance", 0, 60.0)
    row = spec_row(spec, "solved", None, planning_time_s=5.0, cost_value=1.0, walk_distance_m=1.0,
                   workload=0.0, displaced=(), plan_file="plans/missing.json")
    write_report(tmp_path, [row], {"paper_lab": paper_lab}, Ordering.of([row]))
    assert not (tmp_path / "best_paper_lab.html").exists()
    assert "3-D replay" not in (tmp_path / "report.html").read_text(encoding="utf-8")

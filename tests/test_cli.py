"""The command line: exit codes, one-line errors without tracebacks, nothing written
on bad input, and the commands' outputs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from envmanip_tamp.cli import main
from tests.conftest import DOMAIN, REPO

FIXTURE_SCENE = REPO / "tests" / "fixtures" / "scenes" / "doorway.yaml"


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "envmanip_tamp", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def test_check_prints_a_one_line_summary(capsys):
    assert main(["check", str(DOMAIN), str(FIXTURE_SCENE)]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("ok: domain 'envmanip'")
    assert "scene 'doorway'" in out[0]


def test_bad_scene_gives_one_error_line_per_problem_and_exit_2(tmp_path):
    scene = tmp_path / "bad.yaml"
    text = FIXTURE_SCENE.read_text()
    scene.write_text(text.replace("type: chair", "type: chiar", 1).replace("format: envmanip-scene/1", "format: x"))
    result = run_cli("check", str(DOMAIN), str(scene))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 2, result.stderr
    assert all(line.startswith(f"error: {scene}:") for line in lines)
    assert "Traceback" not in result.stderr
    assert result.stdout == ""  # no pybullet banner or anything else


def test_bad_domain_gives_file_and_line(tmp_path):
    domain = tmp_path / "broken.pddl"
    domain.write_text(DOMAIN.read_text().replace("(:action walk", "(:acton walk", 1))
    result = run_cli("check", str(domain), str(FIXTURE_SCENE))
    assert result.returncode == 2
    line = next(i for i, t in enumerate(domain.read_text().splitlines(), 1) if ":acton" in t)
    assert result.stderr.startswith(f"error: {domain}:{line}:"), result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.slow  # a dozen subprocess runs: in .ci/run's second step
def test_missing_files_and_usage_errors_exit_2(tmp_path):
    assert run_cli("check", str(DOMAIN), str(tmp_path / "none.yaml")).returncode == 2
    assert run_cli("check", str(tmp_path / "none.pddl"), str(FIXTURE_SCENE)).returncode == 2
    assert run_cli("frobnicate").returncode == 2
    assert run_cli("render", str(FIXTURE_SCENE)).returncode == 2  # -o is required


def test_debug_shows_the_traceback(tmp_path):
    result = run_cli("--debug", "check", str(DOMAIN), str(tmp_path / "none.yaml"))
    assert result.returncode != 0 and "Traceback" in result.stderr


def test_render_writes_a_png(tmp_path, capsys):
    out = tmp_path / "scene.png"
    assert main(["render", str(FIXTURE_SCENE), "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(tmp_path.iterdir()) == [out]  # no temporary files left behind


def test_render_3d_view_writes_a_png(tmp_path):
    out = tmp_path / "scene3d.png"
    assert main(["render", str(FIXTURE_SCENE), "--view", "3d", "-o", str(out)]) == 0
    assert out.stat().st_size > 10_000


def test_render_with_a_plan(tmp_path):
    out = tmp_path / "plan.png"
    plan = REPO / "tests" / "fixtures" / "plans" / "doorway_solved.json"
    assert main(["render", str(FIXTURE_SCENE), "--plan", str(plan), "-o", str(out)]) == 0
    assert out.stat().st_size > 10_000


@pytest.mark.parametrize("target", ["scene.jpg", "missing_folder/scene.png"])
def test_render_rejects_bad_output_and_writes_nothing(tmp_path, target):
    result = run_cli("render", str(FIXTURE_SCENE), "-o", str(tmp_path / target))
    assert result.returncode == 2 and result.stderr.startswith("error: ")
    assert list(tmp_path.iterdir()) == []


def test_render_of_a_bad_scene_writes_nothing(tmp_path):
    scene = tmp_path / "bad.yaml"
    scene.write_text(FIXTURE_SCENE.read_text().replace("type: chair", "type: sofa", 1))
    out = tmp_path / "out.png"
    result = run_cli("render", str(scene), "-o", str(out))
    assert result.returncode == 2
    assert not out.exists()


def test_render_rejects_a_plan_for_another_scene(tmp_path):
    plan = tmp_path / "plan.json"
    source = REPO / "tests" / "fixtures" / "plans" / "doorway_solved.json"
    plan.write_text(source.read_text().replace('"scene": "doorway"', '"scene": "elsewhere"'))
    out = tmp_path / "out.png"
    result = run_cli("render", str(FIXTURE_SCENE), "--plan", str(plan), "-o", str(out))
    assert result.returncode == 2 and "elsewhere" in result.stderr
    assert not out.exists()


# --- solve: statuses, exit codes and the summary ---------------------------------------------


def _plan_returned(monkeypatch, plan) -> None:
    """Make ``envmanip solve`` return ``plan`` without planning."""
    monkeypatch.setattr("envmanip_tamp.planner.solve", lambda inputs, **options: plan)


def test_a_failed_plan_prints_failed_with_its_reason_writes_the_file_and_exits_1(monkeypatch, tmp_path,
                                                                                 capsys):
    from envmanip_tamp.plan import Metrics, Plan, read_plan

    failed = Plan(status="failed", reason="gave up: no skeleton binds within 6 sampler calls per instance",
                  scene="doorway", domain="envmanip", strategy="backtrack", cost="distance", seed=0,
                  metrics=Metrics(planning_time_s=1.5, sampler_calls={"walking-path": 3}))
    _plan_returned(monkeypatch, failed)
    out = tmp_path / "plan.json"
    assert main(["solve", str(DOMAIN), str(FIXTURE_SCENE), "--strategy", "backtrack", "-o", str(out)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "failed: scene 'doorway', strategy backtrack, cost distance, seed 0"
    assert lines[1] == "  reason: gave up: no skeleton binds within 6 sampler calls per instance"
    assert read_plan(out) == failed


def test_a_solved_plan_prints_its_walk_efficiency_and_worst_walk(monkeypatch, capsys):
    from dataclasses import replace

    from envmanip_tamp.plan import read_plan

    plan = read_plan(REPO / "tests" / "fixtures" / "plans" / "doorway_solved.json")
    metrics = replace(plan.metrics, walk_bound=5.0, walk_efficiency=1.04, walk_efficiency_max=1.12)
    _plan_returned(monkeypatch, replace(plan, metrics=metrics))
    assert main(["solve", str(DOMAIN), str(FIXTURE_SCENE)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("solved: scene 'doorway'")
    assert ", walk efficiency 1.04 (worst walk 1.12)\n" in out


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_solve_records_the_walk_efficiency_of_the_plan_it_makes(tmp_path):
    from envmanip_tamp.plan import read_plan

    out = tmp_path / "plan.json"
    result = run_cli("solve", str(DOMAIN), str(FIXTURE_SCENE), "-o", str(out))
    assert result.returncode == 0, result.stderr
    m = read_plan(out).metrics
    assert m.walk_bound is not None and 0 < m.walk_bound <= m.walk_distance + 1e-6
    assert m.walk_efficiency == pytest.approx(m.walk_distance / m.walk_bound, rel=1e-5)
    assert m.walk_efficiency >= 1.0 - 1e-6 and m.walk_efficiency_max >= 1.0 - 1e-6
    summary = f"walk efficiency {m.walk_efficiency:.2f} (worst walk {m.walk_efficiency_max:.2f})"
    assert summary in result.stdout

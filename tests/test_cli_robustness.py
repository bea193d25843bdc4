"""Never a traceback at the edges of the machine (issue 13, item 2): out of memory, Ctrl-C,
an output path that cannot be written, a cache folder that cannot be written, a full disk.
Each ends with one line on stderr and the contract's exit status; nothing half-written."""

from __future__ import annotations

import errno
import io
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp import atomic, planner
from envmanip_tamp.cli import main
from envmanip_tamp.plan.model import Plan
from envmanip_tamp.plan.reader import plan_from_json, read_plan
from envmanip_tamp.plan.writer import plan_to_json
from tests.conftest import DOMAIN, REPO, SCENES

SMALL = SCENES / "free_walk.yaml"
BIG = SCENES / "scaling" / "clutter_100.yaml"


def stderr_lines(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


# --- out of memory --------------------------------------------------------------------------

def test_running_out_of_memory_while_planning_is_one_error_line_exit_2_and_writes_nothing(
        monkeypatch, tmp_path, capsys):
    def allocate_too_much(*args, **kwargs):
        np.zeros((10**7, 10**7), dtype=np.float64)  # 800 TB: numpy's _ArrayMemoryError, for real
        raise AssertionError("the allocation should have failed")

    monkeypatch.setattr(planner, "solve", allocate_too_much)
    out = tmp_path / "plan.json"
    assert main(["solve", str(DOMAIN), str(SMALL), "-o", str(out)]) == 2
    lines = stderr_lines(capsys)
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"error: {SMALL}: out of memory during 'solve': Unable to allocate")
    assert "smaller floor" in lines[0] and "bounds" in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_out_of_memory_with_debug_re_raises(monkeypatch):
    def allocate_too_much(*args, **kwargs):
        raise MemoryError("no memory left")

    monkeypatch.setattr(planner, "solve", allocate_too_much)
    with pytest.raises(MemoryError):
        main(["--debug", "solve", str(DOMAIN), str(SMALL)])


def _limit_address_space() -> None:  # runs in the child, before exec
    import resource

    limit = 6 * 2**30
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_AS as on Linux")
def test_a_huge_floor_under_a_memory_cap_ends_with_one_error_line_not_a_traceback(tmp_path):
    """A 2000 x 2000 m floor, in a process capped at 6 GB of address space: whether the
    planner refuses it up front or an allocation fails, one error line and exit 2."""
    text = (SCENES / "free_walk.yaml").read_text()
    scene = tmp_path / "huge.yaml"
    import yaml

    data = yaml.safe_load(text)
    data["name"] = "huge_floor"
    data["bounds"] = [[0.0, 0.0], [2000.0, 2000.0]]
    scene.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "plan.json"
    result = subprocess.run([sys.executable, "-m", "envmanip_tamp", "solve", str(DOMAIN), str(scene), "-o",
                             str(out), "--time-limit", "120"], capture_output=True, text=True, timeout=300,
                            preexec_fn=_limit_address_space)
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert not out.exists()


# --- Ctrl-C ------------------------------------------------------------------------------

@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_ctrl_c_exits_130_with_one_line_and_the_plan_file_says_interrupted(tmp_path):
    out = tmp_path / "plan.json"
    process = subprocess.Popen([sys.executable, "-m", "envmanip_tamp", "solve", str(DOMAIN), str(BIG),
                                "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2.0)
    assert process.poll() is None, "clutter_100 planned in under 2 s: the test needs a bigger scene"
    process.send_signal(signal.SIGINT)
    _stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, (process.returncode, stderr)
    assert "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted (Ctrl-C)"), lines
    plan = read_plan(out)
    assert plan.status == "interrupted" and "Ctrl-C" in plan.reason
    assert plan.steps == () and plan.displaced == ()
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]  # no temporary file left


def test_ctrl_c_while_reading_the_inputs_still_writes_an_interrupted_plan(monkeypatch, tmp_path, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("envmanip_tamp.inputs.load_inputs", interrupted)
    out = tmp_path / "plan.json"
    assert main(["solve", str(DOMAIN), str(SMALL), "-o", str(out)]) == 130
    assert stderr_lines(capsys) == [f"interrupted (Ctrl-C): wrote {out} (status interrupted)"]
    plan = read_plan(out)
    assert (plan.status, plan.scene, plan.domain) == ("interrupted", "free_walk", "envmanip")
    assert "before planning began" in plan.reason


def test_ctrl_c_without_an_output_writes_nothing_and_exits_130(monkeypatch, tmp_path, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(planner, "solve", interrupted)
    monkeypatch.chdir(tmp_path)
    assert main(["solve", str(DOMAIN), str(SMALL)]) == 130
    assert stderr_lines(capsys) == ["interrupted (Ctrl-C)"]
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_plan_round_trips_through_the_plan_file():
    plan = Plan(status="interrupted", reason="interrupted by the user (Ctrl-C) while planning, after 2.00 s",
                scene="paper_lab", domain="envmanip", strategy="task-graph", cost="distance", seed=0)
    assert plan_from_json(plan_to_json(plan)) == plan


# --- an output path that cannot be written -----------------------------------------------------

def _refused_before_planning(argv: list[str], monkeypatch, capsys) -> str:
    def no_planning(*args, **kwargs):
        raise AssertionError("planning started before the output was checked")

    monkeypatch.setattr(planner, "solve", no_planning)
    assert main(argv) == 2
    lines = stderr_lines(capsys)
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    return lines[0]


def test_an_output_under_a_regular_file_is_refused_before_planning(monkeypatch, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    out = blocker / "plan.json"
    line = _refused_before_planning(["solve", str(DOMAIN), str(SMALL), "-o", str(out)], monkeypatch, capsys)
    assert line.startswith(f"error: {out}: -o: output folder does not exist")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_an_output_that_is_a_folder_is_refused_before_planning(monkeypatch, tmp_path, capsys):
    out = tmp_path / "plan.json"
    out.mkdir()
    line = _refused_before_planning(["solve", str(DOMAIN), str(SMALL), "-o", str(out)], monkeypatch, capsys)
    assert "is a folder" in line
    assert list(out.iterdir()) == []


def test_an_output_folder_that_refuses_new_files_is_refused_before_planning(read_only_folder, monkeypatch,
                                                                           capsys):
    """A read-only folder (`tests.conftest.read_only_folder`)."""
    out = read_only_folder / "plan.json"
    line = _refused_before_planning(["solve", str(DOMAIN), str(SMALL), "-o", str(out)], monkeypatch, capsys)
    assert line.startswith(f"error: {out}: -o: cannot write in its folder:")
    assert list(read_only_folder.iterdir()) == []


# --- a full disk -------------------------------------------------------------------------------

def test_a_full_disk_while_writing_the_plan_is_one_error_line_and_leaves_no_file(monkeypatch, tmp_path, capsys):
    """The write gets half the plan onto the disk, then ENOSPC: the temporary file is removed
    and the destination never appears."""
    real_open = open

    class HalfFull(io.FileIO):
        def write(self, data):
            super().write(bytes(data)[: len(data) // 2])
            raise OSError(errno.ENOSPC, "No space left on device")

    def opener(path, mode="r", *args, **kwargs):
        if "w" in mode and Path(path).parent == tmp_path:
            return HalfFull(path, "w")
        return real_open(path, mode, *args, **kwargs)

    out = tmp_path / "plan.json"
    monkeypatch.setattr(atomic, "open", opener, raising=False)
    assert main(["solve", str(DOMAIN), str(SMALL), "-o", str(out)]) == 2
    lines = stderr_lines(capsys)
    assert lines == [(f"error: {out}: -o: could not write the file: No space left on device "
                     "(expected free space and a writable folder)")]
    assert list(tmp_path.iterdir()) == []  # neither the plan nor the temporary file


# --- a cache folder that cannot be written ----------------------------------------------------

def test_a_cache_folder_that_cannot_be_written_warns_and_returns_the_map_uncached(tmp_path, caplog):
    """ENVMANIP_CACHE under a regular file (a folder nobody can create, root included)."""
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
    from envmanip_tamp.samplers.reach_map import ReachGrid
    from envmanip_tamp.samplers.reachable_area import load_or_build
    from envmanip_tamp.world.robot import load_robot_description

    geometry = REPO / "geometry"
    robot = PinocchioRobot(load_robot_description(geometry / "robots" / "hrp2.yaml", allowed_roots=[geometry]))
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    grid = ReachGrid(x=(0.2, 0.4), y=(-0.3, -0.1), z=(0.8, 1.0), step=0.1)  # 27 cells, not shipped
    with caplog.at_level(logging.WARNING, logger="envmanip_tamp.samplers.reachable_area"):
        area = load_or_build(robot, blocker / "cache", grid=grid, workers=1)
    assert area.count("right") == 27
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "going on without caching" in warnings[0], warnings
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_solve_with_an_unusable_cache_folder_plans_as_usual(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    env = {**os.environ, "ENVMANIP_CACHE": str(blocker / "cache")}
    result = subprocess.run([sys.executable, "-m", "envmanip_tamp", "solve", str(DOMAIN), str(SMALL)],
                            capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    assert result.stdout.startswith("solved:")

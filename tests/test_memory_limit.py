"""Bounded planning memory (issue 13, item 1): the estimate is made from the floor and the grids
before anything is allocated, and ``--memory-limit GB`` bounds it. A floor that needs more is
exit 2 with one line saying how much it needs and which option changes it, nothing written; a
floor within the bound is planned, its peak resident memory within the bound too."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from envmanip_tamp import planner
from envmanip_tamp.cli import main
from envmanip_tamp.samplers import grid_labels, memory_budget, walking_cache, walking_lattice
from envmanip_tamp.samplers.memory_budget import GB, estimate_memory
from tests.conftest import DOMAIN, SCENES
from tests.measure import run_measured

SMALL = SCENES / "free_walk.yaml"
OFFICE = Path(__file__).resolve().parent / "fixtures" / "scenes" / "office_60x40.yaml"
"""A 60 x 40 m office floor, 300 objects: ``python tools/generate_scene.py --family walls
--objects 300 --floor 60 40 --seed 0 -o tests/fixtures/scenes/office_60x40.yaml``."""


def huge_floor(folder: Path, side: float = 2000.0) -> Path:
    """``free_walk`` on a ``side`` x ``side`` m floor."""
    data = yaml.safe_load(SMALL.read_text())
    data["name"] = "huge_floor"
    data["bounds"] = [[0.0, 0.0], [side, side]]
    scene = folder / "huge.yaml"
    scene.write_text(yaml.safe_dump(data, sort_keys=False))
    return scene


def no_planning(*args, **kwargs):
    raise AssertionError("the planning world was built before the floor was refused")


def test_the_estimate_uses_the_planners_own_grids_and_cache_bounds():
    assert memory_budget.LATTICE_RESOLUTION == walking_lattice.LATTICE_RESOLUTION
    assert memory_budget.LATTICE_HEADINGS == walking_lattice.LATTICE_HEADINGS
    assert memory_budget.LABEL_CHUNK == grid_labels.LABEL_CHUNK
    cache = walking_cache.WalkingCache()
    assert (memory_budget.MAX_FIELD_BYTES, memory_budget.MAX_GRID_BYTES) == (cache.max_field_bytes,
                                                                             cache.max_grid_bytes)


def test_the_estimate_grows_with_the_floors_area_and_says_so_in_one_phrase():
    small = estimate_memory(((0.0, 0.0), (10.0, 8.0)))
    office = estimate_memory(((0.0, 0.0), (60.0, 40.0)))
    huge = estimate_memory(((0.0, 0.0), (2000.0, 2000.0)))
    assert small.cells == 500 * 400 and office.cells == 3000 * 2000
    assert small.bytes < office.bytes < huge.bytes
    assert office.gb <= 4.0  # the target: a 60 x 40 m office within 4 GB
    assert huge.gb > 1000
    floor_parts = huge.bytes - dict(huge.parts)["baseline"]
    per_cell = sum(memory_budget.CELL_COSTS.values()) + 2 * memory_budget.FIELD_BYTES_PER_CELL  # two fields
    assert floor_parts == pytest.approx(per_cell * huge.cells, rel=0.01)
    assert huge.describe().startswith("planning this 2000 x 2000 m floor needs about ")
    assert huge.describe().endswith(" GB at the 0.02 m grid")


def test_the_default_limit_is_half_the_memory_available(monkeypatch):
    monkeypatch.setattr(memory_budget, "machine_memory", lambda: (32 * GB, 20 * GB))
    assert memory_budget.default_memory_limit_gb() == pytest.approx(10.0)


def test_the_machines_memory_is_read():
    total, available = memory_budget.machine_memory()
    assert 0 < available <= total


def test_a_huge_floor_is_refused_with_one_line_before_anything_is_built(monkeypatch, tmp_path, capsys):
    scene = huge_floor(tmp_path)
    monkeypatch.setattr(planner.PlanningContext, "build", no_planning)
    out = tmp_path / "plan.json"
    assert main(["solve", str(DOMAIN), str(scene), "--memory-limit", "12", "-o", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"error: {scene}: bounds: planning this 2000 x 2000 m floor needs about ")
    assert lines[0].endswith("(expected at most --memory-limit 12 GB; raise --memory-limit or split the floor)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["huge.yaml"]  # nothing written


def test_the_default_limit_refuses_the_huge_floor_too(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(planner.PlanningContext, "build", no_planning)
    assert main(["solve", str(DOMAIN), str(huge_floor(tmp_path))]) == 2
    assert "--memory-limit" in capsys.readouterr().err


def test_a_limit_below_a_normal_scenes_estimate_refuses_it(monkeypatch, capsys):
    monkeypatch.setattr(planner.PlanningContext, "build", no_planning)
    need = estimate_memory(((0.0, 0.0), (10.0, 8.0))).gb
    assert main(["solve", str(DOMAIN), str(SCENES / "paper_lab.yaml"), "--memory-limit", f"{need / 2:.3f}"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "planning this 10 x 8 m floor needs about" in line and "raise --memory-limit" in line


def test_the_library_refuses_the_floor_too(tmp_path):
    from envmanip_tamp.inputs import load_inputs
    from envmanip_tamp.samplers.memory_budget import MemoryLimitError

    inputs = load_inputs(DOMAIN, huge_floor(tmp_path))
    with pytest.raises(MemoryLimitError):
        planner.solve(inputs, strategy="task-graph", cost="distance", seed=0, time_limit_s=10.0, memory_limit_gb=8.0)


@pytest.mark.parametrize("value", ["0", "-1", "inf", "nan"])
def test_a_memory_limit_that_is_not_a_positive_number_is_bad_usage(value, capsys):
    assert main(["solve", str(DOMAIN), str(SMALL), "--memory-limit", value]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("error: --memory-limit: not a positive number of GB")


def test_a_limit_above_the_estimate_plans_the_scene(capsys):
    need = estimate_memory(yaml.safe_load(SMALL.read_text())["bounds"]).gb
    assert main(["solve", str(DOMAIN), str(SMALL), "--memory-limit", f"{need * 1.05:.3f}"]) == 0
    assert capsys.readouterr().out.startswith("solved")


def test_under_a_limit_the_walking_cache_keeps_no_more_than_the_estimate_leaves_room_for():
    estimate = estimate_memory(((0.0, 0.0), (60.0, 40.0)))
    assert memory_budget.cache_bounds(estimate.gb, estimate) == (0, 0)
    assert memory_budget.cache_bounds(estimate.gb + 0.25, estimate) == (int(0.125 * GB), int(0.125 * GB))
    assert memory_budget.cache_bounds(100.0, estimate) == (memory_budget.MAX_FIELD_BYTES,
                                                          memory_budget.MAX_GRID_BYTES)


# --- peak memory of whole runs (subprocesses) ---------------------------------------------------

def solve_measured(scene: Path, *options: str, timeout: float = 600) -> tuple[int, float, str]:
    """Exit status, peak resident memory (GB) and stderr of ``envmanip solve`` in a fresh process
    (`tests.measure.run_measured`)."""
    return run_measured(["solve", str(DOMAIN), str(scene), "-q", *options], timeout=timeout)


@pytest.mark.slow  # a subprocess run
def test_a_tight_limit_on_a_normal_scene_plans_within_it():
    bounds = yaml.safe_load((SCENES / "paper_lab.yaml").read_text())["bounds"]
    limit = math.ceil(estimate_memory(bounds).gb * 20) / 20  # the estimate, rounded up to 0.05 GB
    status, peak_gb, stderr = solve_measured(SCENES / "paper_lab.yaml", "--memory-limit", f"{limit:g}")
    assert status in (0, 1), stderr[-2000:]  # planned (solved, or a plan's own verdict), not refused
    assert peak_gb <= limit, (peak_gb, limit)


@pytest.mark.slow  # about a minute on two cores
def test_a_60_by_40_m_office_floor_with_300_objects_is_planned_within_4_gb():
    status, peak_gb, stderr = solve_measured(OFFICE, "--strategy", "task-graph", "--memory-limit", "4",
                                             "--time-limit", "60")
    assert status in (0, 1), stderr[-2000:]  # not refused: planned within the bound
    assert "Traceback" not in stderr
    assert peak_gb <= 4.0, peak_gb

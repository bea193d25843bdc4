"""``tools/generate_scene.py``: its checks prove what they claim (and fire on scenes that break
the claims), the file it writes reads back as the document, the same arguments give the same
bytes, bad arguments exit 2 with one line, and the shipped scaling scenes load and are written
again byte for byte by the command in their header."""

from __future__ import annotations

import runpy
import shlex
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import yaml

from envmanip_tamp.samplers.cspace_grid import GridSpec, build_grid
from envmanip_tamp.world.generate import GeneratorParams, draw_scene, load_models
from envmanip_tamp.world.inputs import load_inputs
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import BUILTIN_TYPES, DOMAIN, REPO

TOOL = REPO / "tools" / "generate_scene.py"
SCALING = REPO / "scenes" / "scaling"
SIZES = (10, 30, 100, 300)


@pytest.fixture(scope="module")
def tool() -> dict:
    return runpy.run_path(str(TOOL))


@pytest.fixture(scope="module")
def models():
    return load_models(DOMAIN, BUILTIN_TYPES)


@pytest.fixture(scope="module")
def small(tool, models):
    """A checked two-room scene with clutter (the grasp check included)."""
    return tool["generate_checked"](GeneratorParams(objects=8, rooms=2), models, np.random.default_rng(11))


def connected(scene, removed, mode: str) -> bool:
    """Start and goal joined in the walking C-space grid (conservative: a walk exists;
    optimistic: a walk is not ruled out), with the objects ``removed`` absent."""
    from envmanip_tamp.world.footprint import Footprint

    obstacles = [Footprint.of_shape(f.shape, f.pose) for f in scene.fixed]
    obstacles += [o.footprint() for o in scene.movable if o.name not in removed]
    grid = build_grid(obstacles, GridSpec(0.02, 64, *scene.bounds), scene.robot.footprint, mode=mode)
    return grid.connected(scene.start, [Pose2D(scene.goal.x, scene.goal.y, scene.goal.yaw)])


def names_of(checks) -> str:
    return " | ".join(c.name for c in checks)


def test_a_checked_scene_passed_every_kind_of_check(small):
    checks = small.checks
    assert all(c.passed for c in checks), [str(c) for c in checks if not c.passed]
    names = names_of(checks)
    for kind in ("loads as a scene", "shuts door_", "every movable object removed", "blocked as it stands",
                 "solvable by displacing", "can be grasped"):
        assert kind in names
    assert sum("can be grasped" in c.name for c in checks) == len(small.generated.blockers)


def test_the_connectivity_claims_hold_in_the_walking_configuration_space(tool, small, models):
    scene = tool["load_document"](small.generated.document, models.domain)
    everything = {o.name for o in scene.movable}
    blockers = set(small.generated.blockers)
    assert len(scene.movable) == 8 and blockers < everything
    assert connected(scene, everything, "optimistic")
    assert not connected(scene, set(), "optimistic")  # proven blocked as it stands
    assert connected(scene, blockers, "conservative")  # a real walk once the blockers are gone
    assert not connected(scene, everything - blockers, "optimistic")  # the blockers alone shut the way


def test_a_blocker_too_narrow_for_its_doorway_fails_the_door_check(tool, small, models):
    (name,) = small.generated.blockers
    doc = {**small.generated.document}
    doc["movable"] = [({"name": name, "type": "trash_box", "pose": m["pose"], "radius": 0.05} if m["name"] == name
                       else m) for m in doc["movable"]]
    checks = {c.name: c for c in tool["check_scene"](replace(small.generated, document=doc), models, grasps=False)}
    assert not checks[f"{name} shuts door_1"].passed
    assert not checks["blocked as it stands"].passed
    assert checks["a walk is possible with every movable object removed"].passed


def test_clutter_sealing_the_goal_room_fails_the_solvability_check(tool, models):
    generated = draw_scene(GeneratorParams(objects=1, rooms=2), models, np.random.default_rng(0))
    (_, y0), (_, y1) = generated.building.interior(1)
    door = generated.doors[0]
    wall = {"name": "long_table", "type": "table", "size": [0.1, round(y1 - y0 - 0.1, 3), 0.72],
            "pose": [round((door.centre[0] + generated.document["goal"][0]) / 2, 3), (y0 + y1) / 2, 0.0]}
    doc = {**generated.document, "movable": [*generated.document["movable"], wall]}
    checks = tool["check_scene"](replace(generated, document=doc), models, grasps=False)
    verdict = {c.name.split(" (")[0]: c.passed for c in checks}
    assert verdict["loads as a scene"] and verdict["a walk is possible with every movable object removed"]
    assert not verdict["solvable by displacing the 1 door blocker"]


def test_the_yaml_text_reads_back_as_the_document(tool, models):
    generated = draw_scene(GeneratorParams(objects=40, name="yaml_check"), models, np.random.default_rng(2))
    text = tool["scene_yaml"](generated.document, ["a header: with a colon", ""])
    assert text.startswith("# a header: with a colon\n#\nformat: envmanip-scene/1\n")
    assert yaml.safe_load(text) == generated.document
    assert len(text.splitlines()) == 2 + 8 + len(generated.document["fixed"]) + 40 + 2  # one object a line


def run(tool, capsys, *argv: str) -> tuple[int, str, str]:
    """``main(argv)`` with argparse's exits turned into exit statuses."""
    try:
        status = tool["main"](list(argv))
    except SystemExit as exc:
        status = exc.code
    out = capsys.readouterr()
    return status, out.out, out.err


def test_same_arguments_write_the_same_bytes_and_another_seed_does_not(tool, capsys, tmp_path):
    out = tmp_path / "gen.yaml"
    argv = ["--objects", "6", "--rooms", "2", "--no-grasp-check", "-o", str(out)]
    assert run(tool, capsys, "--seed", "3", *argv)[0] == 0
    first = out.read_bytes()
    status, printed, _ = run(tool, capsys, *argv, "--seed", "3")
    assert status == 0 and out.read_bytes() == first
    assert printed.startswith(f"wrote {out}: 1 x 2 rooms")
    run(tool, capsys, "--seed", "4", *argv)
    assert out.read_bytes() != first
    lines = first.decode().splitlines()
    assert lines[1] == f"#   python tools/generate_scene.py --objects 6 --seed 3 --rooms 2 --no-grasp-check -o {out}"
    assert yaml.safe_load(first)["name"] == "gen"
    assert not list(tmp_path.glob(".*tmp*"))  # written atomically: no temporary file left


@pytest.mark.parametrize("argv", [
    ["--objects", "0"], ["--objects", "5", "--rooms", "1"], ["--objects", "five"], [],
    ["--objects", "5", "--door-width", "1.6"], ["--objects", "5", "--name", "bad name"],
], ids=["no-objects", "one-room", "not-a-number", "missing-objects", "door-too-wide", "bad-name"])
def test_bad_arguments_exit_2_with_one_error_line_and_write_nothing(tool, capsys, tmp_path, argv):
    out = tmp_path / "gen.yaml"
    status, printed, err = run(tool, capsys, *argv, "-o", str(out))
    assert status == 2 and printed == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: "), err
    assert not out.exists()


@pytest.mark.parametrize("output", ["gen.txt", "missing/gen.yaml"])
def test_a_bad_output_path_exits_2(tool, capsys, tmp_path, output):
    status, _, err = run(tool, capsys, "--objects", "5", "-o", str(tmp_path / output))
    assert status == 2 and err.startswith("error: ") and "-o" in err


def test_the_script_exits_with_the_status_of_main(tmp_path):
    result = subprocess.run([sys.executable, str(TOOL), "--objects", "5", "--rooms", "1", "-o",
                             str(tmp_path / "x.yaml")], capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip() == "error: rooms must be a whole number >= 2, not 1"


@pytest.mark.parametrize("count", SIZES)
def test_shipped_scaling_scene_loads_with_its_object_count(count):
    scene = load_inputs(DOMAIN, SCALING / f"clutter_{count}.yaml").scene
    assert scene.name == f"clutter_{count}" and len(scene.movable) == count
    assert {o.type.name for o in scene.movable} == BUILTIN_TYPES
    assert sorted(p.name for p in SCALING.glob("*.yaml")) == sorted(f"clutter_{n}.yaml" for n in SIZES)


def reproduce(tool, monkeypatch, tmp_path, count: int) -> None:
    shipped = SCALING / f"clutter_{count}.yaml"
    command = shipped.read_text().splitlines()[1].removeprefix("#").strip()
    argv = shlex.split(command)
    assert argv[:2] == ["python", "tools/generate_scene.py"] and argv[-2:] == ["-o", f"scenes/scaling/{shipped.name}"]
    (tmp_path / "scenes" / "scaling").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    assert tool["main"](argv[2:]) == 0
    assert (tmp_path / "scenes" / "scaling" / shipped.name).read_bytes() == shipped.read_bytes()


@pytest.mark.parametrize("count", [10, 30])
def test_shipped_scaling_scene_is_written_again_byte_for_byte_by_its_header_command(tool, monkeypatch, tmp_path,
                                                                                     count):
    reproduce(tool, monkeypatch, tmp_path, count)


@pytest.mark.slow
@pytest.mark.parametrize("count", [100, 300])
def test_large_scaling_scene_is_written_again_byte_for_byte_by_its_header_command(tool, monkeypatch, tmp_path,
                                                                                   count):
    reproduce(tool, monkeypatch, tmp_path, count)


@pytest.mark.slow
@pytest.mark.parametrize("count", [10, 30])
def test_small_scaling_scene_is_solved_by_the_task_graph(count, tmp_path):
    plan = tmp_path / "plan.json"
    result = subprocess.run([sys.executable, "-m", "envmanip_tamp", "solve", str(DOMAIN),
                             str(SCALING / f"clutter_{count}.yaml"), "--time-limit", "120", "-o", str(plan)],
                            capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    displaced = yaml.safe_load(plan.read_text())["displaced"]
    assert displaced and all("_door_" in name for name in displaced)  # only door blockers are moved

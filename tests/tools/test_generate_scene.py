"""``tools/generate_scene.py`` and the checks behind it (`envmanip_tamp.world.generate_checks`):
the checks prove what they claim (and fire on scenes that break the claims), for both families;
the file it writes reads back as the document and loads with ``envmanip check``; the same
arguments give the same bytes; bad arguments exit 2 with one line; and the shipped scaling
scenes load and are written again byte for byte by the command in their header."""

from __future__ import annotations

import runpy
import shlex
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import yaml

from envmanip_tamp.cli import main as envmanip
from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.samplers.cspace_grid import build_grid
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.world.generate_checks import (
    check_scene,
    door_check,
    generate_checked,
    grasp_checks,
    load_document,
)
from envmanip_tamp.world.generate_parts import load_models, scene_yaml
from envmanip_tamp.world.generate_rooms import RoomsParams, draw_rooms
from envmanip_tamp.world.generate_walls import WallsParams, describe_walls, draw_walls
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import BUILTIN_TYPES, DOMAIN, REPO

TOOL = REPO / "tools" / "generate_scene.py"
SCALING = REPO / "scenes" / "scaling"
SIZES = (10, 30, 100, 300)
WALLS_SIZES = (100, 300)
SHIPPED = [f"clutter_{n}.yaml" for n in SIZES] + [f"walls_{n}.yaml" for n in WALLS_SIZES]


@pytest.fixture(scope="module")
def tool() -> dict:
    return runpy.run_path(str(TOOL))


@pytest.fixture(scope="module")
def models():
    return load_models(DOMAIN, BUILTIN_TYPES)


@pytest.fixture(scope="module")
def small(tool, models):
    """A checked two-room scene with clutter (the grasp check included)."""
    return generate_checked(draw_rooms, RoomsParams(objects=8, rooms=2), models, np.random.default_rng(11))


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


def test_the_connectivity_claims_hold_in_the_walking_configuration_space(small, models):
    scene = load_document(small.generated.document, models.domain)
    everything = {o.name for o in scene.movable}
    blockers = set(small.generated.blockers)
    assert len(scene.movable) == 8 and blockers < everything
    assert connected(scene, everything, "optimistic")
    assert not connected(scene, set(), "optimistic")  # proven blocked as it stands
    assert connected(scene, blockers, "conservative")  # a real walk once the blockers are gone
    assert not connected(scene, everything - blockers, "optimistic")  # the blockers alone shut the way


def test_a_blocker_too_narrow_for_its_doorway_fails_the_door_check(small, models):
    (name,) = small.generated.blockers
    doc = {**small.generated.document}
    doc["movable"] = [({"name": name, "type": "trash_box", "pose": m["pose"], "radius": 0.05} if m["name"] == name
                       else m) for m in doc["movable"]]
    checks = {c.name: c for c in check_scene(replace(small.generated, document=doc), models, grasps=False)}
    assert not checks[f"{name} shuts door_1"].passed
    assert not checks["blocked as it stands"].passed
    assert checks["a walk is possible with every movable object removed"].passed


def test_clutter_sealing_the_goal_room_fails_the_solvability_check(models):
    generated = draw_rooms(RoomsParams(objects=1, rooms=2), models, np.random.default_rng(0))
    (_, y0), (_, y1) = generated.layout.interior(1)
    door = generated.doors[0]
    wall = {"name": "long_table", "type": "table", "size": [0.1, round(y1 - y0 - 0.1, 3), 0.72],
            "pose": [round((door.centre[0] + generated.document["goal"][0]) / 2, 3), (y0 + y1) / 2, 0.0]}
    doc = {**generated.document, "movable": [*generated.document["movable"], wall]}
    checks = check_scene(replace(generated, document=doc), models, grasps=False)
    verdict = {c.name.split(" (")[0]: c.passed for c in checks}
    assert verdict["loads as a scene"] and verdict["a walk is possible with every movable object removed"]
    assert not verdict["solvable by displacing the 1 door blocker"]


def test_the_yaml_text_reads_back_as_the_document(models):
    generated = draw_rooms(RoomsParams(objects=40, name="yaml_check"), models, np.random.default_rng(2))
    text = scene_yaml(generated.document, ["a header: with a colon", ""])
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
    ["--family", "walls", "--objects", "5"], ["--family", "walls", "--objects", "30", "--floor", "10", "14"],
    ["--family", "walls", "--objects", "30", "--floor", "12", "10"], ["--family", "walls", "--objects", "30",
                                                                      "--floor", "14"],
    ["--objects", "30", "--floor", "14", "10"], ["--family", "walls", "--objects", "30", "--rooms", "3"],
    ["--family", "hall", "--objects", "30"],
], ids=["no-objects", "one-room", "not-a-number", "missing-objects", "door-too-wide", "bad-name",
        "walls-too-few-objects", "walls-floor-upright", "walls-floor-too-short", "walls-floor-one-number",
        "rooms-with-floor", "walls-with-rooms", "unknown-family"])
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


@pytest.mark.parametrize("file", SHIPPED)
def test_shipped_scaling_scene_loads_with_its_object_count(file):
    scene = load_inputs(DOMAIN, SCALING / file).scene
    count = int(file.removesuffix(".yaml").split("_")[1])
    assert scene.name == file.removesuffix(".yaml") and len(scene.movable) == count
    assert {o.type.name for o in scene.movable} == BUILTIN_TYPES
    assert sorted(p.name for p in SCALING.glob("*.yaml")) == sorted(SHIPPED)


def reproduce(tool, monkeypatch, tmp_path, file: str) -> None:
    shipped = SCALING / file
    command = shipped.read_text().splitlines()[1].removeprefix("#").strip()
    argv = shlex.split(command)
    assert argv[:2] == ["python", "tools/generate_scene.py"] and argv[-2:] == ["-o", f"scenes/scaling/{shipped.name}"]
    assert ("--family" in argv) == file.startswith("walls")
    (tmp_path / "scenes" / "scaling").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    assert tool["main"](argv[2:]) == 0
    assert (tmp_path / "scenes" / "scaling" / shipped.name).read_bytes() == shipped.read_bytes()


@pytest.mark.parametrize("file", ["clutter_10.yaml", "clutter_30.yaml"])
def test_shipped_scaling_scene_is_written_again_byte_for_byte_by_its_header_command(tool, monkeypatch, tmp_path,
                                                                                     file):
    reproduce(tool, monkeypatch, tmp_path, file)


@pytest.mark.slow
@pytest.mark.parametrize("file", ["clutter_100.yaml", "clutter_300.yaml", "walls_100.yaml", "walls_300.yaml"])
def test_large_scaling_scene_is_written_again_byte_for_byte_by_its_header_command(tool, monkeypatch, tmp_path,
                                                                                   file):
    reproduce(tool, monkeypatch, tmp_path, file)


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


# --- the walls family ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def walls(models):
    """A drawn walls scene (six door tables, one clutter object) and the scene it loads as."""
    generated = draw_walls(WallsParams(objects=7), models, np.random.default_rng(5))
    return generated, load_document(generated.document, models.domain)


def test_a_door_table_of_either_size_is_grasped_from_the_robots_side_and_pushed_clear_of_its_door(walls):
    generated, scene = walls
    by_size = {scene.movable_named(name).type.shape.size: name for name in sorted(generated.blockers)}
    assert set(by_size) == {(1.2, 0.6, 0.72), (0.5, 1.1, 0.72)}
    tables = {name: generated.blockers[name] for name in by_size.values()}  # one of each size (fewer IK calls)
    checks = grasp_checks(scene, replace(generated, blockers=tables))
    assert all(c.passed for c in checks), [str(c) for c in checks if not c.passed]
    assert [c.name for c in checks] == [
        text for name, door in sorted(tables.items())
        for text in (f"{name} can be grasped", f"{name} can be pushed clear of {door.name}")]
    assert all(f"from room {generated.approach[name]}" in c.detail for name, c in zip(sorted(tables), checks[::2]))


@pytest.mark.parametrize("move", [(-0.45, 0.0), (0.0, 0.9)], ids=["pulled-off-the-wall", "slid-along-the-wall"])
def test_a_door_table_that_leaves_its_doorway_open_fails_the_door_check(walls, models, move):
    generated, scene = walls
    name, door = min(generated.blockers.items())
    moved = [({**m, "pose": [round(m["pose"][0] + move[0], 4), round(m["pose"][1] + move[1], 4), m["pose"][2]]}
              if m["name"] == name else m) for m in generated.document["movable"]]
    assert door_check(scene, name, door).passed
    check = door_check(load_document({**generated.document, "movable": moved}, models.domain), name, door)
    assert not check.passed and "without" in check.detail


def test_walls_the_file_is_the_scene_its_arguments_draw_every_door_shut_and_envmanip_check_loads_it(tool, capsys,
                                                                                                   tmp_path, models):
    """(The file written twice, byte for byte, with the grasp checks: the slow reproduction
    of ``walls_100`` and ``walls_300`` from their headers.)"""
    out = tmp_path / "walls.yaml"
    status, printed, _ = run(tool, capsys, "--family", "walls", "--objects", "7", "--seed", "5", "--no-grasp-check",
                             "-o", str(out))
    assert status == 0 and printed.startswith(f"wrote {out}: 14 x 10 m floor, 3 rooms, 7 movable objects")
    text = out.read_text()
    lines = text.splitlines()
    assert lines[1] == f"#   python tools/generate_scene.py --family walls --objects 7 --seed 5 --no-grasp-check -o {out}"
    drawn = draw_walls(WallsParams(objects=7, name="walls"), models, np.random.default_rng(5))
    assert text.endswith(scene_yaml(drawn.document)) and yaml.safe_load(text) == drawn.document
    assert lines[3:3 + len(describe_walls(drawn))] == [f"# {line}".rstrip() for line in describe_walls(drawn)]
    checks = [line[4:] for line in lines if line.startswith(("#   ok: ", "#   FAILED: "))]
    assert all(c.startswith("ok: ") for c in checks) and len(checks) == 10
    assert sum(" shuts door_" in c for c in checks) == 6
    for kind in ("loads as a scene", "every movable object removed", "blocked as it stands",
                 "solvable by displacing the 6 door blockers"):
        assert any(kind in c for c in checks), kind
    assert envmanip(["check", str(DOMAIN), str(out)]) == 0
    assert capsys.readouterr().out.startswith("ok: ")

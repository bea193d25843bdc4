"""The reachable area (paper Fig. 6): a coarse map built for real, its cells re-solved by the
IK sampler, its cache (round trip, key, stale and broken files), the map shipped for the
built-in robot (used without building, key up to date, reproduced by the tool) and its
drawing."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.render.reach import draw_reachable_area
from envmanip_tamp.samplers import reach_map
from envmanip_tamp.samplers import reachable_area as ra
from envmanip_tamp.samplers.base import Budget
from envmanip_tamp.samplers.reach_build import build_reachable_area, mirror_joints
from envmanip_tamp.samplers.reach_map import ReachableArea, ReachGrid, cache_key, to_stance_frame
from envmanip_tamp.samplers.reachable_area import (
    cache_path,
    default_cache_dir,
    load_or_build,
    load_reachable_area,
    save_reachable_area,
    shipped_path,
)
from envmanip_tamp.samplers.whole_body_ik import (
    HandWorldTarget,
    seed_from_area,
    solve_grasp_posture,
)
from envmanip_tamp.world.robot import RobotDescription, load_robot_description
from envmanip_tamp.world.shapes import Pose2D

GEOMETRY = Path(__file__).resolve().parents[2] / "geometry"
# Coarse (0.1 m), from the body to well beyond arm's length ahead, at chest height.
GRID = ReachGrid(x=(0.0, 1.4), y=(-0.3, 0.3), z=(0.5, 1.1), step=0.1)


@pytest.fixture(scope="module")
def robot() -> PinocchioRobot:
    description = load_robot_description(GEOMETRY / "robots" / "hrp2.yaml",
                                         allowed_roots=[GEOMETRY])
    return PinocchioRobot(description)


def no_build(*args, **kwargs):
    raise AssertionError("the reachable area should have been loaded, not built")


def copied_robot(folder: Path, *, with_map: bool = True) -> Path:
    """hrp2's description and URDF (and its shipped map) copied to ``folder/robots``; the
    description file's path."""
    robots = folder / "robots"
    robots.mkdir(parents=True)
    for name in ("hrp2.yaml", "hrp2.urdf") + (("hrp2.reachable.npz",) if with_map else ()):
        shutil.copy(GEOMETRY / "robots" / name, robots / name)
    return robots / "hrp2.yaml"


def load_copied(path: Path) -> RobotDescription:
    return load_robot_description(path, allowed_roots=[path.parent.parent])


@pytest.fixture(scope="module")
def built(robot):
    calls: list[tuple[int, int]] = []
    area = build_reachable_area(robot, grid=GRID, progress=lambda d, t: calls.append((d, t)),
                                workers=1)
    return area, calls


@pytest.fixture(scope="module")
def area(built) -> ReachableArea:
    return built[0]


def test_map_layout(area, robot):
    assert area.grid.shape == (15, 7, 7)
    assert set(area.maps) == {"right", "left"}
    for hand, cells in area.maps.items():
        assert cells.dtype == bool and cells.shape == GRID.shape
        assert not cells.flags.writeable
        assert 0 < area.count(hand) < cells.size
    assert area.robot_hash == cache_key(robot.description, GRID)
    assert area.robot_name == "hrp2"


def test_progress_runs_to_the_total(built):
    _, calls = built
    totals = {total for _, total in calls}
    assert len(totals) == 1
    done = [d for d, _ in calls]
    assert done[0] == 0 and done == sorted(done) and done[-1] == totals.pop()


def test_hands_mirror_each_other(area, robot):
    """hrp2 is left-right symmetric, so the left map is the right one mirrored."""
    assert mirror_joints(robot) is not None
    assert np.array_equal(area.maps["left"], area.maps["right"][:, ::-1, :])
    assert area.contains("right", (0.3, -0.2, 0.9)) and area.contains("left", (0.3, 0.2, 0.9))


def test_points_clearly_out_of_reach_are_not_marked(area, robot):
    reach = {hand: area.points(hand)[:, 0].max() for hand in area.maps}
    for hand in area.maps:
        assert 0.6 <= reach[hand] <= 1.2  # the arm is 0.6 m long; the body leans ~0.4 m
        for x in (1.3, 1.4):
            for y in (-0.2, 0.0, 0.2):
                assert not area.contains(hand, (x, y, 0.8)), (hand, x, y)
        assert not area.contains(hand, (3.0, 0.0, 0.8))  # off the grid
        assert not area.contains(hand, (0.3, 0.0, 2.5))
    # And the IK indeed fails there.
    outcome = solve_grasp_posture(robot, Pose2D(0.0, 0.0, 0.0),
                                  [HandWorldTarget("right", (1.4, -0.2, 0.8))],
                                  rng=np.random.default_rng(0), budget=Budget(4, 1.0))
    assert not outcome.ok


def test_reachable_cells_are_reached_when_solved_again(area, robot):
    """A sample of marked cells, at a turned stance: the IK sampler reaches every one."""
    stance = Pose2D(2.0, 1.0, 2.5)
    rng = np.random.default_rng(11)
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    for hand in area.maps:
        cells = area.points(hand)
        for x, y, z in cells[rng.choice(len(cells), size=6, replace=False)]:
            point = (stance.x + c * x - s * y, stance.y + s * x + c * y, z)
            assert area.contains_world(hand, point, stance)
            outcome = solve_grasp_posture(robot, stance, [HandWorldTarget(hand, point)],
                                          rng=np.random.default_rng(0), budget=Budget(10, 2.0))
            assert outcome.ok, (hand, (x, y, z), outcome)
            q = outcome.value.configuration()
            assert np.linalg.norm(robot.hand_poses(q)[hand].translation - point) < 0.005
            assert robot.com_margin(q) >= 0.02


def test_grid_indexing():
    grid = ReachGrid(x=(0.0, 1.0), y=(-0.5, 0.5), z=(0.0, 0.2), step=0.1)
    assert grid.shape == (11, 11, 3)
    assert grid.index((0.0, -0.5, 0.0)) == (0, 0, 0)
    assert grid.index((0.96, 0.04, 0.14)) == (10, 5, 1)
    assert grid.index((1.06, 0.0, 0.0)) is None and grid.index((0.5, -0.56, 0.0)) is None
    assert grid.centre((10, 5, 1)) == pytest.approx([1.0, 0.0, 0.1])
    with pytest.raises(ValueError):
        ReachGrid(step=0.0)
    with pytest.raises(ValueError):
        ReachGrid(x=(1.0, 0.0))


def test_stance_frame():
    stance = Pose2D(1.0, 2.0, math.pi / 2)
    assert to_stance_frame((1.0, 3.0, 0.7), stance) == pytest.approx([1.0, 0.0, 0.7])
    assert to_stance_frame((0.0, 2.0, 0.0), stance) == pytest.approx([0.0, 1.0, 0.0])


# --- the cache -----------------------------------------------------------------------------

def test_cache_round_trip(area, tmp_path):
    path = tmp_path / "deep" / "map.npz"
    save_reachable_area(area, path)
    again = load_reachable_area(path, area.robot_hash)
    assert again == area
    assert again.grid == area.grid and again.robot_name == "hrp2"
    assert load_reachable_area(path, "another key") is None
    assert [p.name for p in path.parent.iterdir()] == ["map.npz"]  # no temporary left


def test_load_or_build_uses_the_cache(area, robot, tmp_path, monkeypatch):
    save_reachable_area(area, cache_path(robot.description, GRID, tmp_path))
    monkeypatch.setattr(ra, "build_reachable_area", no_build)
    assert load_or_build(robot, tmp_path, grid=GRID) == area


def test_load_or_build_builds_and_writes_once(robot, tmp_path, monkeypatch):
    grid = ReachGrid(x=(0.2, 0.4), y=(-0.3, -0.1), z=(0.8, 1.0), step=0.1)
    built = load_or_build(robot, tmp_path, grid=grid, workers=1)
    assert built.count("right") == 27  # every cell, and no mirror: the grid is one-sided
    assert cache_path(robot.description, grid, tmp_path).is_file()
    monkeypatch.setattr(ra, "build_reachable_area", None)  # a second build would fail
    assert load_or_build(robot, tmp_path, grid=grid) == built


def test_key_changes_with_what_the_map_depends_on_only(robot, tmp_path):
    folder = tmp_path / "robots"
    folder.mkdir()
    for name in ("hrp2.yaml", "hrp2.urdf"):
        shutil.copy(GEOMETRY / "robots" / name, folder / name)
    description_file = folder / "hrp2.yaml"

    def key() -> str:
        return cache_key(load_robot_description(description_file, allowed_roots=[tmp_path]), GRID)

    def edit(old: str, new: str) -> None:
        text = description_file.read_text(encoding="utf-8")
        assert old in text
        description_file.write_text(text.replace(old, new, 1), encoding="utf-8")

    original = key()
    assert original == cache_key(robot.description, GRID)  # the content counts, not the path
    # prose and the walking parameters play no part in the map: the shipped map stays valid
    with open(description_file, "a", encoding="utf-8") as handle:
        handle.write("# edited\n")
    edit("  swing_height: 0.05", "  swing_height: 0.06")
    assert key() == original
    edit("base_height: 0.648702", "base_height: 0.648703")
    edited_description = key()
    urdf = folder / "hrp2.urdf"
    urdf.write_text(urdf.read_text(encoding="utf-8").replace('<mass value="0.4"/>',
                                                             '<mass value="0.41"/>', 1),
                    encoding="utf-8")
    edited_urdf = key()
    assert len({original, edited_description, edited_urdf}) == 3
    assert cache_key(robot.description, ReachGrid(step=0.1)) != original
    # A map cached for the old files is not loaded for the new ones.
    description = load_robot_description(folder / "hrp2.yaml", allowed_roots=[tmp_path])
    assert cache_path(description, GRID, tmp_path) != cache_path(robot.description, GRID, tmp_path)


def test_broken_cache_files_are_ignored(tmp_path):
    path = tmp_path / "map.npz"
    assert load_reachable_area(path) is None
    path.write_bytes(b"not a zip file")
    assert load_reachable_area(path) is None
    np.savez(path, key=np.array("k"))  # missing fields
    assert load_reachable_area(path) is None


def corruptions(data: bytes) -> dict[str, bytes]:
    """Damaged copies of a map file: truncated at several points, a byte flipped inside the
    postures, the same length of zeros."""
    middle = bytearray(data)
    middle[len(data) // 2] ^= 0xFF
    return {"empty": b"", "header only": data[:30], "half": data[:len(data) // 2],
            "all but the last byte": data[:-1], "a flipped byte": bytes(middle),
            "zeros": bytes(len(data))}


def test_damaged_files_are_ignored(area, robot, tmp_path):
    path = tmp_path / "map.npz"
    save_reachable_area(area, path, mirror=mirror_joints(robot))
    for name, data in corruptions(path.read_bytes()).items():
        path.write_bytes(data)
        assert load_reachable_area(path, area.robot_hash) is None, name


def test_a_damaged_cache_file_falls_back_to_the_shipped_map(robot, tmp_path, monkeypatch):
    shipped = load_reachable_area(shipped_path(robot.description))
    cached = cache_path(robot.description, ReachGrid(), tmp_path)
    cached.parent.mkdir(parents=True, exist_ok=True)
    monkeypatch.setattr(ra, "build_reachable_area", no_build)
    for name, data in corruptions(shipped_path(robot.description).read_bytes()).items():
        cached.write_bytes(data)
        assert load_or_build(robot, tmp_path) == shipped, name
        assert cached.read_bytes() == data  # left alone


def test_the_file_format(area, robot, tmp_path):
    """The same map gives the same bytes; with the robot's mirror the left postures are
    stored as the right ones' image, and a left hand that is not the mirror image is stored
    in full; files of the earlier layout (plain float32 postures) still load."""
    mirror = mirror_joints(robot)
    save_reachable_area(area, tmp_path / "a.npz", mirror=mirror)
    save_reachable_area(load_reachable_area(tmp_path / "a.npz"), tmp_path / "b.npz", mirror=mirror)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    with np.load(tmp_path / "a.npz") as data:
        assert "mirror_left" in data and "postures_left_planes" not in data
    save_reachable_area(area, tmp_path / "plain.npz")
    assert load_reachable_area(tmp_path / "plain.npz") == area
    with np.load(tmp_path / "plain.npz") as data:
        assert "mirror_left" not in data and "postures_left_planes" in data

    postures = {hand: np.array(area.postures[hand]) for hand in area.maps}
    postures["left"][0, 7] += 0.25
    uneven = ReachableArea(area.grid, area.maps, area.robot_hash, area.robot_name, postures)
    save_reachable_area(uneven, tmp_path / "uneven.npz", mirror=mirror)
    assert load_reachable_area(tmp_path / "uneven.npz") == uneven != area

    grid = area.grid
    np.savez_compressed(
        tmp_path / "earlier.npz", key=np.array(area.robot_hash), robot=np.array("hrp2"),
        version=np.array(reach_map.ALGORITHM_VERSION), ranges=np.array([grid.x, grid.y, grid.z]),
        step=np.array(grid.step), hands=np.array(list(area.maps)),
        **{f"map_{hand}": np.packbits(area.maps[hand], axis=None) for hand in area.maps},
        **{f"postures_{hand}": area.postures[hand] for hand in area.maps})
    assert load_reachable_area(tmp_path / "earlier.npz", area.robot_hash) == area


def test_default_cache_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("ENVMANIP_CACHE", str(tmp_path / "a"))
    assert default_cache_dir() == tmp_path / "a"
    monkeypatch.delenv("ENVMANIP_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "envmanip-tamp"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert default_cache_dir() == tmp_path / ".cache" / "envmanip-tamp"


# --- the map shipped for the built-in robot ------------------------------------------------

BUILTIN_ROBOTS = sorted(path.stem for path in (GEOMETRY / "robots").glob("*.yaml"))


@pytest.mark.parametrize("name", BUILTIN_ROBOTS)
def test_the_shipped_map_is_for_the_current_robot_files(name):
    description = load_robot_description(GEOMETRY / "robots" / f"{name}.yaml",
                                         allowed_roots=[GEOMETRY])
    shipped = load_reachable_area(shipped_path(description))
    assert shipped is not None, f"{shipped_path(description)} is missing or unreadable"
    assert shipped.robot_hash == cache_key(description, ReachGrid()), (
        f"{name}'s files (or the map's algorithm) changed since its map was shipped: run "
        f"python tools/build_reachable_area.py {name} --ship")
    assert shipped.grid == ReachGrid() and shipped.postures is not None


def test_a_fresh_cache_loads_the_shipped_map_without_building(robot, tmp_path, monkeypatch):
    """A first run on a new machine: nothing is built, nothing written; the map is whole
    (both hands, the left mirrored from the right) and its postures reach their cells."""
    fresh = tmp_path / "fresh"
    monkeypatch.setenv("ENVMANIP_CACHE", str(fresh))
    monkeypatch.setattr(ra, "build_reachable_area", no_build)
    area = load_or_build(robot)
    assert not fresh.exists()
    assert area.robot_hash == cache_key(robot.description, ReachGrid()) and area.grid == ReachGrid()
    assert np.array_equal(area.maps["left"], area.maps["right"][:, ::-1, :])
    assert area.count("right") > 0.5 * area.maps["right"].size
    rng = np.random.default_rng(5)
    standing = robot.foot_sole_poses(robot.nominal_configuration())
    for hand in area.maps:
        cells = area.points(hand)
        assert area.postures[hand].shape == (len(cells), robot.nq)
        for centre in cells[rng.choice(len(cells), size=10, replace=False)]:
            q = area.posture(hand, centre)
            assert np.linalg.norm(robot.hand_poses(q)[hand].translation - centre) < 0.005
            for side, pose in robot.foot_sole_poses(q).items():
                assert np.linalg.norm(pose.translation - standing[side].translation) < 0.001
            assert robot.com_margin(q) >= 0.02 - 1e-6


def test_a_shipped_map_counts_by_content_not_by_place(tmp_path, monkeypatch):
    """The shipped map beside a copy of the robot is used; beside a copy whose posture is
    edited it is stale: the map is built (here: the builder is called)."""
    monkeypatch.setenv("ENVMANIP_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(ra, "build_reachable_area", no_build)
    copy = copied_robot(tmp_path / "same")
    assert load_or_build(PinocchioRobot(load_copied(copy))).count("right") > 0

    edited = copied_robot(tmp_path / "edited")
    text = edited.read_text(encoding="utf-8")
    assert "base_height: 0.648702" in text
    edited.write_text(text.replace("base_height: 0.648702", "base_height: 0.6488", 1), encoding="utf-8")
    with pytest.raises(AssertionError, match="not built"):
        load_or_build(PinocchioRobot(load_copied(edited)))


def test_the_tool_ships_the_map_byte_for_byte(tmp_path, capsys):
    """``--ship`` beside a copy of the robot, from a map in the cache, writes the very bytes
    that are shipped; a second run finds it; ``--step`` does not go with ``--ship``."""
    import runpy

    tool = runpy.run_path(str(Path(__file__).resolve().parents[2] / "tools"
                              / "build_reachable_area.py"))
    copy = copied_robot(tmp_path, with_map=False)
    cached = cache_path(load_copied(copy), ReachGrid(), tmp_path / "cache")
    cached.parent.mkdir()
    shutil.copy(GEOMETRY / "robots" / "hrp2.reachable.npz", cached)
    args = [str(copy), "--ship", "--cache-dir", str(tmp_path / "cache")]
    assert tool["main"](args) == 0
    assert "taken from the cache" in capsys.readouterr().out
    written = copy.with_name("hrp2.reachable.npz")
    assert written.read_bytes() == (GEOMETRY / "robots" / "hrp2.reachable.npz").read_bytes()
    assert tool["main"](args) == 0
    assert "already shipped" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_:
        tool["main"](args + ["--step", "0.1"])
    assert exit_.value.code == 2


@pytest.mark.slow
def test_a_rebuild_gives_the_shipped_map_bit_for_bit(robot):
    """The build is deterministic: rebuilding hrp2's map (about 40 s on two cores) gives the
    shipped cells and postures exactly, and so the shipped file's bytes."""
    shipped = load_reachable_area(shipped_path(robot.description))
    rebuilt = build_reachable_area(robot)
    for hand in rebuilt.maps:
        assert np.array_equal(rebuilt.maps[hand], shipped.maps[hand]), hand
        assert np.array_equal(rebuilt.postures[hand], shipped.postures[hand]), hand
    assert rebuilt == shipped


# --- drawing -------------------------------------------------------------------------------

def test_draw_top_view(area):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.colors as mcolors
    import matplotlib.pyplot as plt

    figure, ax = plt.subplots()
    try:
        band = (0.75, 0.85)
        right = draw_reachable_area(ax, area, "right", z_band=band)
        left = draw_reachable_area(ax, area, "left", z_band=band, stance=Pose2D(1.0, 0.0, 0.5))
        columns = area.maps["right"][:, :, 3].any()  # z = 0.8 is layer 3
        assert columns and len(right.get_paths()) == int(area.maps["right"][:, :, 3].sum())
        assert mcolors.to_hex(right.get_facecolor()[0]) == reach_map.HAND_COLOURS["right"]
        assert mcolors.to_hex(left.get_facecolor()[0]) == reach_map.HAND_COLOURS["left"]
        # Drawn at the stance: the squares are turned and moved with it.
        vertices = np.vstack([p.vertices for p in left.get_paths()])
        assert vertices[:, 0].min() > 0.7
        empty = draw_reachable_area(ax, area, "right", z_band=(5.0, 6.0))
        assert len(empty.get_paths()) == 0
    finally:
        plt.close(figure)


@pytest.mark.slow
def test_worker_processes_give_the_same_map(robot, area):
    assert build_reachable_area(robot, grid=GRID, workers=2) == area


# --- the postures kept as IK seeds ---------------------------------------------------------

def test_kept_postures_reach_their_cells(area, robot):
    """Each hand's kept posture (the left ones mirrored from the right) puts the hand on its
    cell's centre, balanced, soles at the stance, within the limits."""
    rng = np.random.default_rng(3)
    standing = robot.foot_sole_poses(robot.nominal_configuration())
    lower, upper = robot.joint_limits()
    for hand in area.maps:
        cells = area.points(hand)
        assert area.postures[hand].shape == (len(cells), robot.nq)
        for centre in cells[rng.choice(len(cells), size=8, replace=False)]:
            q = area.posture(hand, centre)
            assert np.linalg.norm(robot.hand_poses(q)[hand].translation - centre) < 0.005
            for side, pose in robot.foot_sole_poses(q).items():
                assert np.linalg.norm(pose.translation - standing[side].translation) < 0.001
            assert robot.com_margin(q) >= 0.02 - 1e-6  # float32 storage
            assert np.all(q[7:] >= lower - 1e-6) and np.all(q[7:] <= upper + 1e-6)
    assert area.posture("right", (1.4, 0.0, 0.8)) is None  # not reachable
    assert area.posture("right", (9.0, 0.0, 0.8)) is None  # off the grid


def test_seed_from_area_places_the_posture_at_the_stance(area, robot):
    stance = Pose2D(-1.0, 2.0, -2.0)
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    local = {"right": (0.42, -0.18, 0.79), "left": (0.38, 0.12, 0.83)}
    targets = [HandWorldTarget(hand, (stance.x + c * x - s * y, stance.y + s * x + c * y, z))
               for hand, (x, y, z) in local.items()]
    seed = seed_from_area(robot, area, stance, targets)
    standing = robot.foot_sole_poses(robot.nominal_configuration(stance.as_tuple()))
    for side, pose in robot.foot_sole_poses(seed).items():
        assert np.linalg.norm(pose.translation - standing[side].translation) < 0.001, side
    right = robot.hand_poses(seed)["right"].translation
    assert np.linalg.norm(right - targets[0].position) < 0.06  # within its cell (0.1 m)
    outcome = solve_grasp_posture(robot, stance, targets, rng=np.random.default_rng(0),
                                  budget=Budget(4, 1.0), seed_q=seed)
    assert outcome.ok
    assert seed_from_area(robot, area, stance,
                          [HandWorldTarget("right", (50.0, 0.0, 0.8))]) is None


def test_map_without_postures_round_trips(area, tmp_path):
    bare = ReachableArea(area.grid, area.maps, area.robot_hash, area.robot_name)
    assert bare != area and bare.posture("right", (0.3, -0.2, 0.9)) is None
    save_reachable_area(bare, tmp_path / "bare.npz")
    assert load_reachable_area(tmp_path / "bare.npz") == bare


# --- the tool --------------------------------------------------------------------------------

def test_build_tool_builds_then_finds_the_cache(tmp_path, capsys):
    import runpy

    tool = runpy.run_path(str(Path(__file__).resolve().parents[2] / "tools"
                              / "build_reachable_area.py"))
    args = ["hrp2", "--step", "0.3", "--cache-dir", str(tmp_path), "--workers", "1"]
    assert tool["main"](args) == 0
    out = capsys.readouterr()
    assert "reachable: right" in out.out and "100%" in out.err
    (written,) = tmp_path.glob("reachable-hrp2-*.npz")
    assert load_reachable_area(written) is not None
    assert tool["main"](args) == 0
    assert "already cached" in capsys.readouterr().out
    assert tool["main"]([str(tmp_path / "missing.yaml"), "--cache-dir", str(tmp_path)]) == 2
    assert "error:" in capsys.readouterr().err


# --- two first runs at once (issue 13, item 5) -----------------------------------------------

_FIRST_RUN = """
import sys, time
from pathlib import Path
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.samplers.reach_map import ReachGrid
from envmanip_tamp.samplers.reachable_area import load_or_build, save_reachable_area
from envmanip_tamp.world.robot import load_robot_description

geometry, ready, go, out = map(Path, sys.argv[1:5])
robot = PinocchioRobot(load_robot_description(geometry / "robots" / "hrp2.yaml", allowed_roots=[geometry]))
grid = ReachGrid(x=(0.2, 0.4), y=(-0.3, -0.1), z=(0.8, 1.0), step=0.1)
ready.touch()
while not go.exists():  # both processes start their first run together
    time.sleep(0.002)
built = []
area = load_or_build(robot, grid=grid, workers=1, progress=lambda done, total: built.append(done))
save_reachable_area(area, out)
print("built" if built else "loaded")
"""


@pytest.mark.slow  # two processes build a map: in .ci/run's second step
def test_two_first_runs_at_once_never_see_a_half_written_map(tmp_path):
    """Two processes miss the same empty ``ENVMANIP_CACHE`` at once: each builds (or loads
    what the other wrote) and both succeed; meanwhile every file that appears under the
    cache's name loads whole, and in the end the one cached file is the map each got."""
    grid = ReachGrid(x=(0.2, 0.4), y=(-0.3, -0.1), z=(0.8, 1.0), step=0.1)  # as _FIRST_RUN's
    description = load_robot_description(GEOMETRY / "robots" / "hrp2.yaml", allowed_roots=[GEOMETRY])
    cache = tmp_path / "cache"  # not there yet: the first writer creates it
    cached = cache_path(description, grid, cache)
    env = {**os.environ, "ENVMANIP_CACHE": str(cache)}
    go = tmp_path / "go"
    runs = [subprocess.Popen([sys.executable, "-c", _FIRST_RUN, str(GEOMETRY), str(tmp_path / f"ready-{i}"),
                              str(go), str(tmp_path / f"got-{i}.npz")],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
             for i in range(2)]
    try:
        deadline = time.monotonic() + 120
        while not all((tmp_path / f"ready-{i}").exists() for i in range(2)):
            assert time.monotonic() < deadline and all(run.poll() is None for run in runs), "a run did not start"
            time.sleep(0.002)
        go.touch()
        while any(run.poll() is None for run in runs):  # a reader's view while the runs write
            if cached.exists():
                assert load_reachable_area(cached, cache_key(description, grid)) is not None
            assert time.monotonic() < deadline, "the runs did not finish"
        outputs = [run.communicate(timeout=60) for run in runs]
    finally:
        for run in runs:
            if run.poll() is None:
                run.kill()
    for run, (out, err) in zip(runs, outputs, strict=True):
        assert run.returncode == 0, err
        assert "Traceback" not in err and out.strip() in ("built", "loaded")
    assert "built" in {out.strip() for out, _ in outputs}, outputs
    assert sorted(p.name for p in cache.iterdir()) == [cached.name]  # no temporary file left
    stored = load_reachable_area(cached, cache_key(description, grid))
    assert stored is not None and stored.count("right") == 27
    for i in range(2):
        assert load_reachable_area(tmp_path / f"got-{i}.npz") == stored

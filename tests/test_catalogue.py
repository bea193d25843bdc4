"""The scene catalogue: every shipped scene loads, is listed with its expected outcome,
and its stated connectivity holds in the walking configuration space (the planner's
results on it are tested with the strategies)."""

from __future__ import annotations

import math
from functools import cache

import pytest
import yaml

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.samplers.cspace_grid import build_grid
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import DOMAIN, REPO, SCENES

CATALOGUE = yaml.safe_load((REPO / "tests" / "catalogue.yaml").read_text())
ENTRIES = {entry["scene"]: entry for entry in CATALOGUE["scenes"]}
RESOLUTION, HEADINGS = 0.02, 64


@cache
def scene_of(name: str):
    return load_inputs(DOMAIN, SCENES / name).scene


def test_every_shipped_scene_is_in_the_catalogue_and_back():
    assert CATALOGUE["format"] == "envmanip-catalogue/1"
    assert sorted(p.name for p in SCENES.glob("*.yaml")) == sorted(ENTRIES)


def test_paper_lab_reconstructs_the_papers_experiment():
    scene = scene_of("paper_lab.yaml")
    names = {o.name: o.type.name for o in scene.movable}
    assert len(names) >= 7
    assert names["red_chair_2"] == names["red_chair_3"] == "chair"
    assert names["brown_box_5"] == "box" and names["blue_trash_box_7"] == "trash_box"
    expected = ENTRIES["paper_lab.yaml"]["expected"]
    assert set(expected["distance"]["displaced_set"]) == {"brown_box_5", "red_chair_2", "red_chair_3"}
    assert set(expected["workload"]["displaced_set"]) == {"blue_trash_box_7", "red_chair_3"}


@pytest.mark.parametrize("name", sorted(ENTRIES))
def test_catalogue_entry_is_consistent_with_its_scene(name):
    entry, scene = ENTRIES[name], scene_of(name)
    movable = {o.name for o in scene.movable}
    assert set(entry["strategies"]) == {"task-graph", "backtrack"}
    assert entry["solvable"] == ("solved" in entry["strategies"].values())
    for outcome in entry.get("expected", {}).values():
        assert set(outcome["displaced_set"]) <= movable
        assert set(outcome.get("displaced_order", outcome["displaced_set"])) == set(outcome["displaced_set"])
    for obj in entry.get("forbidden_final", {}):
        assert obj in movable


def connected(scene, removed: set[str], mode: str) -> bool:
    obstacles = [Footprint.of_shape(f.shape, f.pose) for f in scene.fixed]
    obstacles += [o.footprint() for o in scene.movable if o.name not in removed]
    spec = GridSpec(RESOLUTION, HEADINGS, *scene.bounds)
    grid = build_grid(obstacles, spec, scene.robot.footprint, mode=mode)
    goal = scene.goal
    headings = [goal.yaw] if goal.yaw is not None else [2 * math.pi * k / HEADINGS for k in range(HEADINGS)]
    return grid.connected(scene.start, [Pose2D(goal.x, goal.y, h) for h in headings])


SOLVABLE_SETS = sorted(
    {(name, tuple(sorted(o["displaced_set"]))) for name, e in ENTRIES.items() for o in e.get("expected", {}).values()}
)


@pytest.mark.parametrize("name,removed", SOLVABLE_SETS, ids=[f"{n}-{'+'.join(r) or 'none'}" for n, r in SOLVABLE_SETS])
def test_expected_displacements_open_a_walk(name, removed):
    # the conservative grid is sound: a connection there is a real collision-free walk
    assert connected(scene_of(name), set(removed), "conservative")


@pytest.mark.parametrize("name", sorted(n for n, e in ENTRIES.items() if e.get("expected")))
def test_scenes_needing_displacements_are_blocked_as_they_stand(name):
    needs = any(o["displaced_set"] for o in ENTRIES[name]["expected"].values())
    # the optimistic grid is complete: no connection there proves no walk exists
    assert connected(scene_of(name), set(), "optimistic") != needs


@pytest.mark.parametrize("name", sorted(n for n, e in ENTRIES.items() if not e["solvable"]))
def test_unsolvable_scenes_stay_disconnected_with_every_movable_removed(name):
    scene = scene_of(name)
    assert not connected(scene, {o.name for o in scene.movable}, "optimistic")

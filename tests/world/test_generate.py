"""The ``rooms`` family's drawing (`envmanip_tamp.world.generate_rooms`): reproducible from its seed,
exactly the objects asked for, of the built-in types with masses in range, clear of the walls
and of each other, door blockers standing in doorways they shut, every route from the first
room to the last cut by them, and a document the scene loader accepts; and the registry of the
families (`envmanip_tamp.world.generate`) with the command line that names a scene."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import yaml

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.world.footprint import Footprint, separation
from envmanip_tamp.world.generate import FAMILIES, command_line, family
from envmanip_tamp.world.generate_parts import MASS_RANGES, GenerationError, ParameterError, load_models
from envmanip_tamp.world.generate_rooms import RoomsParams, draw_rooms, grid_shape, route
from envmanip_tamp.world.shapes import Box, Pose2D
from envmanip_tamp.world.yamlio import NAME_PATTERN
from tests.conftest import BUILTIN_TYPES, DOMAIN


@pytest.fixture(scope="module")
def models():
    return load_models(DOMAIN, BUILTIN_TYPES)


def draw(models, seed: int = 0, **params):
    return draw_rooms(RoomsParams(**{"objects": 40, **params}), models, np.random.default_rng(seed))


def footprints(generated, models):
    doc = generated.document
    fixed = [Footprint.of_shape(Box(tuple(f["size"])), Pose2D(*f["pose"])) for f in doc["fixed"]]
    movable = [(m["name"], Footprint.of_shape(models.types[m["type"]].shape, Pose2D(*m["pose"])))
               for m in doc["movable"]]
    return fixed, movable


def test_same_seed_gives_the_same_document(models):
    assert draw(models, 7).document == draw(models, 7).document


def test_different_seeds_give_different_documents(models):
    a, b = draw(models, 1).document, draw(models, 2).document
    assert a["movable"] != b["movable"]


@pytest.mark.parametrize("count", [1, 7, 40, 300])
def test_object_count_is_exactly_the_number_asked_for(models, count):
    generated = draw(models, 0, objects=count)
    movable = generated.document["movable"]
    assert len(movable) == count
    assert 1 <= len(generated.blockers) <= count
    assert sum(generated.counts().values()) == count


def test_objects_are_builtin_types_with_unique_names_and_masses_in_range(models):
    movable = draw(models, 3, objects=120).document["movable"]
    names = [m["name"] for m in movable]
    assert len(set(names)) == len(names)
    assert all(NAME_PATTERN.match(n) for n in names)
    assert {m["type"] for m in movable} == BUILTIN_TYPES  # 120 objects: every type occurs
    for m in movable:
        lo, hi = MASS_RANGES[m["type"]]
        assert lo <= m["mass"] <= hi


@pytest.mark.parametrize("seed", [0, 1])
def test_no_object_overlaps_the_walls_or_another_object_or_leaves_the_bounds(models, seed):
    generated = draw(models, seed, objects=100)
    fixed, movable = footprints(generated, models)
    lower, upper = generated.document["bounds"]
    for name, fp in movable:
        assert fp.inside_rectangle(tuple(lower), tuple(upper), 0.0), name
        assert min(separation(fp, wall) for wall in fixed) >= 0.02, name
    for (a, fa), (b, fb) in itertools.combinations(movable, 2):
        assert separation(fa, fb) >= 0.02, (a, b)


def test_start_is_in_the_first_room_and_goal_in_the_last(models):
    generated = draw(models, 0, objects=50, rooms=6)
    b, doc = generated.layout, generated.document
    (x0, y0), (x1, y1) = b.interior(0)
    assert x0 < doc["robot"]["start"][0] < x1 and y0 < doc["robot"]["start"][1] < y1
    (x0, y0), (x1, y1) = b.interior(b.rooms - 1)
    assert x0 < doc["goal"][0] < x1 and y0 < doc["goal"][1] < y1
    assert (b.rows, b.cols) == (2, 3)


def test_the_blockers_cut_every_route_of_the_door_graph_and_only_they(models):
    for seed in range(5):
        generated = draw(models, seed, objects=100)
        pairs = [d.rooms for d in generated.doors]
        blocked = {d.index - 1 for d in generated.blockers.values()}
        rooms = generated.layout.rooms
        assert route(rooms, pairs, set(range(len(pairs))), 0, rooms - 1) is not None
        assert route(rooms, pairs, set(range(len(pairs))) - blocked, 0, rooms - 1) is None
        assert generated.expected_blocked


def test_each_blocker_stands_in_its_doorway_leaving_gaps_narrower_than_the_robot(models):
    generated = draw(models, 4, objects=100)
    movable = {m["name"]: m for m in generated.document["movable"]}
    narrow = min(models.robot_footprint)
    for name, door in generated.blockers.items():
        entry = movable[name]
        assert entry["pose"][:2] == list(door.centre)
        fp = Footprint.of_shape(models.types[entry["type"]].shape, Pose2D(*entry["pose"]))
        xmin, ymin, xmax, ymax = fp.bounds()
        across = (ymax - ymin) if door.normal == 0.0 else (xmax - xmin)
        assert 0.0 < (door.width - across) / 2.0 < narrow - 0.04, name


def test_walls_leave_each_doorway_open_and_nothing_else(models):
    generated = draw(models, 2, objects=100)
    fixed, _ = footprints(generated, models)
    for door in generated.doors:
        cx, cy = door.centre
        ux, uy = -math.sin(door.normal), math.cos(door.normal)  # along the wall
        assert not any(w.contains_point(cx, cy) for w in fixed), door.name
        for side in (-1, 1):
            edge = door.width / 2.0 + 0.02
            assert any(w.contains_point(cx + side * edge * ux, cy + side * edge * uy) for w in fixed), door.name


def test_rooms_and_floor_grow_with_the_number_of_objects(models):
    shapes = {n: draw(models, 0, objects=n).layout for n in (10, 30, 100, 300)}
    assert [(b.rows, b.cols) for b in shapes.values()] == [(1, 2), (1, 3), (3, 3), (5, 5)]
    floor = {n: b.rooms * b.side ** 2 for n, b in shapes.items()}
    assert floor[10] < floor[30] < floor[100] < floor[300]
    assert 2.0 <= floor[300] / 300 <= 4.0  # about the same floor per object at every size
    assert draw(models, 0, objects=40, rooms=2).layout.side > draw(models, 0, objects=10, rooms=2).layout.side


def test_grid_shape_is_the_squarest_factorisation():
    assert [grid_shape(n) for n in (2, 4, 6, 7, 9, 12, 25)] == [(1, 2), (2, 2), (2, 3), (1, 7), (3, 3), (3, 4), (5, 5)]


def test_the_document_loads_as_a_scene(models, tmp_path):
    generated = draw(models, 5, objects=60)
    path = tmp_path / "generated.yaml"
    path.write_text(yaml.safe_dump(generated.document, sort_keys=False))
    scene = load_inputs(DOMAIN, path).scene
    assert len(scene.movable) == 60 and scene.name == "clutter"
    assert len(scene.fixed) == len(generated.document["fixed"])


@pytest.mark.parametrize("bad", [{"objects": 0}, {"rooms": 1}, {"block_probability": 1.5},
                                 {"door_width": -0.9}, {"name": "has space"}, {"clutter_weights": ()}])
def test_bad_parameters_are_refused(bad):
    with pytest.raises(ParameterError):
        RoomsParams(**{"objects": 10, **bad})


def test_a_doorway_no_blocker_can_shut_is_refused(models):
    with pytest.raises(ParameterError, match="shuts"):
        draw(models, 0, door_width=1.6, min_room_side=4.0)


def test_rooms_too_full_for_the_clutter_fail_with_a_clear_error(models):
    with pytest.raises(GenerationError, match="too full"):
        draw(models, 0, objects=80, rooms=2, floor_per_object=0.1, reserved_floor=4.0, placement_tries=50)


def test_the_families_are_registered_by_name_and_an_unknown_one_lists_them():
    assert list(FAMILIES) == ["rooms", "walls"]
    assert family("walls").params is not family("rooms").params
    with pytest.raises(ParameterError, match=r"unknown scene family 'room' \(expected one of rooms, walls\)"):
        family("room")


def test_the_command_line_leaves_out_the_default_family_and_defaults():
    assert (command_line("rooms", 30, 0, "out.yaml", options={"rooms": None, "door_width": 0.9})
            == "python tools/generate_scene.py --objects 30 --seed 0 -o out.yaml")
    assert (command_line("rooms", 6, 3, "o.yaml", options={"door_width": 1.0, "rooms": 2}, grasps=False)
            == "python tools/generate_scene.py --objects 6 --seed 3 --rooms 2 --door-width 1.0 --no-grasp-check "
               "-o o.yaml")
    assert (command_line("walls", 60, 2, "w.yaml", options={"floor": (30, 20.5)}, name="big")
            == "python tools/generate_scene.py --family walls --objects 60 --seed 2 --floor 30 20.5 --name big "
               "-o w.yaml")

"""The ``walls`` family's drawing (`envmanip_tamp.world.generate_walls`): reproducible from its
seed, exactly the objects asked for, a floor sized from them, two walls with three doors each,
every door shut by a table flush against the wall on the robot's side, clutter clear of the
walls, of each other and of the floor kept clear, and a document the scene loader accepts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.world.footprint import Footprint, separation
from envmanip_tamp.world.generate_parts import (
    MASS_RANGES,
    GenerationError,
    ParameterError,
    load_models,
    scene_yaml,
)
from envmanip_tamp.world.generate_walls import WallsParams, draw_walls, floor_size, keep_clear
from envmanip_tamp.world.shapes import Box, Pose2D
from envmanip_tamp.world.yamlio import NAME_PATTERN
from tests.conftest import BUILTIN_TYPES, DOMAIN


@pytest.fixture(scope="module")
def models():
    return load_models(DOMAIN, BUILTIN_TYPES)


def draw(models, seed: int = 0, **params):
    return draw_walls(WallsParams(**{"objects": 40, **params}), models, np.random.default_rng(seed))


def shape_of(entry: dict, models) -> Box:
    return Box(tuple(entry["size"])) if "size" in entry else models.types[entry["type"]].shape


def footprint_of(entry: dict, models) -> Footprint:
    return Footprint.of_shape(shape_of(entry, models), Pose2D(*entry["pose"]))


def test_same_seed_gives_the_same_document_and_another_seed_another(models):
    assert draw(models, 7).document == draw(models, 7).document
    assert draw(models, 7).document["movable"] != draw(models, 8).document["movable"]


@pytest.mark.parametrize("count", [6, 30, 100])
def test_object_count_is_exactly_the_number_asked_for_with_a_table_at_every_door(models, count):
    generated = draw(models, 1, objects=count)
    assert len(generated.document["movable"]) == count
    assert sorted(generated.blockers) == sorted(f"table_door_{k}" for k in range(1, 7))
    assert {d.name for d in generated.blockers.values()} == {d.name for d in generated.doors}
    assert [d.rooms for d in generated.doors] == [(0, 1)] * 3 + [(1, 2)] * 3
    assert generated.expected_blocked and generated.push_checks
    assert dict(generated.approach) == {n: d.rooms[0] for n, d in generated.blockers.items()}


def test_the_floor_grows_from_14_x_10_to_30_x_20_with_the_objects():
    sizes = {n: floor_size(WallsParams(objects=n)) for n in (6, 36, 60, 100, 236, 300)}
    assert sizes[6] == sizes[36] == (14.0, 10.0)
    assert sizes[236] == sizes[300] == (30.0, 20.0)
    areas = [w * h for w, h in (sizes[36], sizes[60], sizes[100], sizes[236])]
    assert areas == sorted(areas) and len(set(areas)) == 4
    assert all(w >= h for w, h in sizes.values())
    assert floor_size(WallsParams(objects=100, floor=(25.0, 12.5))) == (25.0, 12.5)


def test_two_walls_cross_the_long_side_each_with_three_doors_apart_and_of_the_widths_asked(models):
    for seed in range(4):
        generated = draw(models, seed, objects=60)
        (w, h), layout = generated.document["bounds"][1], generated.layout
        assert w >= h and len(layout.walls_x) == 2
        widths = [layout.interior(r)[1][0] - layout.interior(r)[0][0] for r in range(3)]
        assert min(widths) >= 4.0 - 1e-9
        for wall, x in enumerate(layout.walls_x):
            doors = [d for d in generated.doors if d.rooms == (wall, wall + 1)]
            assert len(doors) == 3 and all(d.centre[0] == x and d.normal == 0.0 for d in doors)
            assert all(0.9 <= d.width <= 1.0 for d in doors)
            ys = [d.centre[1] for d in doors]
            assert all(b - a >= 2.8 - 1e-9 for a, b in itertools.pairwise(ys))
            assert ys[0] >= 0.1 + 1.3 - 1e-9 and ys[-1] <= h - 0.1 - 1.3 + 1e-9


def test_each_door_table_stands_flush_against_its_wall_on_the_robots_side_and_covers_the_door(models):
    sizes = set()
    for seed in range(6):
        generated = draw(models, seed, objects=10)
        movable = {m["name"]: m for m in generated.document["movable"]}
        for name, door in generated.blockers.items():
            entry = movable[name]
            sizes.add(tuple(entry.get("size", models.types["table"].shape.size))[:2])
            assert ("size" in entry) == (entry.get("size", [1.2])[0] != 1.2)  # an override only for 0.5 x 1.1
            xmin, ymin, xmax, ymax = footprint_of(entry, models).bounds()
            face = door.centre[0] - 0.05  # the wall's west face: the robot comes from the west
            assert 0.01 - 1e-4 <= face - xmax <= 0.02 + 1e-4, name  # yaw and pose rounded
            assert ymax - ymin >= xmax - xmin  # long side along the wall
            lo, hi = door.centre[1] - door.width / 2.0, door.centre[1] + door.width / 2.0
            assert ymin <= lo - 0.05 + 1e-6 and ymax >= hi + 0.05 - 1e-6, name
    assert sizes == {(1.2, 0.6), (0.5, 1.1)}


def test_no_object_overlaps_the_walls_or_another_object_or_leaves_the_bounds(models):
    generated = draw(models, 1, objects=100)
    doc = generated.document
    fixed = [Footprint.of_shape(Box(tuple(f["size"])), Pose2D(*f["pose"])) for f in doc["fixed"]]
    movable = [(m["name"], footprint_of(m, models)) for m in doc["movable"]]
    lower, upper = doc["bounds"]
    for name, fp in movable:
        assert fp.inside_rectangle(tuple(lower), tuple(upper), 0.0), name
        least = 0.01 - 1e-4 if name in generated.blockers else 0.02
        assert min(separation(fp, wall) for wall in fixed) >= least, name
    for (a, fa), (b, fb) in itertools.combinations(movable, 2):
        assert separation(fa, fb) >= 0.02, (a, b)


def test_clutter_keeps_off_the_lanes_aprons_start_and_goal(models):
    generated = draw(models, 3, objects=120)
    layout = generated.layout
    keep = keep_clear(layout, generated.doors, WallsParams(objects=120))
    for entry in generated.document["movable"]:
        if entry["name"] in generated.blockers:
            continue
        fp = footprint_of(entry, models)
        room = layout.room_at(entry["pose"][0])
        assert min(separation(fp, k) for k in keep[room]) >= 0.05 - 1e-9, entry["name"]


def test_objects_are_builtin_types_with_unique_names_and_masses_in_range(models):
    movable = draw(models, 3, objects=120).document["movable"]
    names = [m["name"] for m in movable]
    assert len(set(names)) == len(names) and all(NAME_PATTERN.match(n) for n in names)
    assert {m["type"] for m in movable} == BUILTIN_TYPES
    assert all(MASS_RANGES[m["type"]][0] <= m["mass"] <= MASS_RANGES[m["type"]][1] for m in movable)
    assert {tuple(m["size"]) for m in movable if "size" in m} == {(0.5, 1.1, 0.72)}


def test_start_is_in_the_first_room_and_goal_in_the_last(models):
    generated = draw(models, 2, objects=50)
    layout, doc = generated.layout, generated.document
    for room, (x, y, *_) in ((0, doc["robot"]["start"]), (2, doc["goal"])):
        (x0, y0), (x1, y1) = layout.interior(room)
        assert x0 + 1.5 - 1e-9 <= x <= x1 - 1.5 + 1e-9 and y0 + 1.5 - 1e-9 <= y <= y1 - 1.5 + 1e-9


def test_the_document_loads_as_a_scene_with_the_size_overrides(models, tmp_path):
    generated = draw(models, 5, objects=60)
    path = tmp_path / "walls.yaml"
    path.write_text(scene_yaml(generated.document))
    scene = load_inputs(DOMAIN, path).scene
    assert len(scene.movable) == 60 and scene.name == "walls"
    narrow = [m for m in generated.document["movable"] if "size" in m]
    assert narrow and all(scene.movable_named(m["name"]).type.shape.size == (0.5, 1.1, 0.72) for m in narrow)


@pytest.mark.parametrize("bad", [{"objects": 5}, {"floor": (10.0, 14.0)}, {"floor": (12.0, 10.0)},
                                 {"floor": (20.0, 8.0)}, {"floor": (20.0, float("nan"))},
                                 {"door_width": (0.9, 1.2)}, {"doors_per_wall": 0}, {"name": "has space"}])
def test_bad_parameters_are_refused(bad):
    with pytest.raises(ParameterError):
        WallsParams(**{"objects": 30, **bad})


def test_a_floor_too_full_for_the_clutter_fails_with_a_clear_error(models):
    with pytest.raises(GenerationError, match="too full"):
        draw(models, 0, objects=200, floor=(14.0, 10.0), placement_tries=50)

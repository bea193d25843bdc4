"""The shipped streams on a real world (``doorway_chair.yaml``: one door, a chair in it):
a walk keeps off the objects where the context puts them, or goes round the fixed geometry
only, and the footprint-collision test then says which objects it crosses."""

from __future__ import annotations

from envmanip_tamp.samplers.registry import BUILTIN
from envmanip_tamp.strategies.streams import (
    ConfValue,
    PathValue,
    PoseValue,
    StreamWorld,
    footprint_collision,
    walking_path,
)
from envmanip_tamp.world.shapes import Pose2D


def test_every_shipped_entry_names_a_stream_of_the_streams_module():
    for entry in BUILTIN.values():
        assert callable(entry.load()), entry.name


def test_a_walk_through_the_blocked_door_goes_round_fixed_geometry_and_crosses_the_chair(doorway):
    world = StreamWorld(doorway)
    chair = doorway.scene.movable_named("red_chair_1")
    context = {chair.name: chair.pose}
    start, goal = ConfValue(doorway.scene.start), ConfValue(Pose2D(7.0, 2.0, 0.0))
    out = walking_path(world, (start, goal), context, attempt=0)
    assert out.ok
    (path,) = out.value
    assert isinstance(path, PathValue) and path.length_m >= 6.0
    assert path.free_of == frozenset()  # made with the objects ignored: it promises nothing
    assert footprint_collision(world, path, chair.name, PoseValue(chair.name, chair.pose))


def test_a_walk_that_keeps_off_a_moved_chair_is_free_of_it(doorway):
    world = StreamWorld(doorway)
    moved = Pose2D(5.5, 3.4, 0.0)
    context = {"red_chair_1": moved}
    start, goal = ConfValue(doorway.scene.start), ConfValue(Pose2D(7.0, 2.0, 0.0))
    out = walking_path(world, (start, goal), context, attempt=0)
    assert out.ok
    (path,) = out.value
    assert ("red_chair_1", moved) in path.free_of
    assert not footprint_collision(world, path, "red_chair_1", PoseValue("red_chair_1", moved))

"""The shortest walk with every movable removed, checked against answers computed by hand."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np

from envmanip_tamp.bench.shortest_walk import shortest_walk
from envmanip_tamp.samplers.walking_world import FootprintWalkingWorld
from envmanip_tamp.world.inputs import load_inputs
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import DOMAIN, SCENES

ROUTE_SLACK = 1.03
"""A 16-neighbour grid route is at most 2.7 % longer than the segment it follows."""


def scene_of(tmp_path, fixed: str, start=(1.0, 1.0), goal=(1.0, 5.0), movable: str = ""):
    text = f"""format: envmanip-scene/1
name: hand
bounds: [[0.0, 0.0], [6.0, 6.0]]
robot: {{model: hrp2, start: [{start[0]}, {start[1]}, 0.0]}}
goal: [{goal[0]}, {goal[1]}]
fixed:
{fixed}
{movable}
"""
    path = tmp_path / "hand.yaml"
    path.write_text(text)
    return load_inputs(DOMAIN, path).scene


def test_open_floor_walk_is_the_straight_line(tmp_path):
    scene = scene_of(
        tmp_path,
        "  - {name: post, shape: cylinder, radius: 0.1, height: 1.0, pose: [5.5, 0.5, 0.0]}",
        start=(1.0, 2.0),
        goal=(5.0, 2.5),
    )
    straight = math.hypot(4.0, 0.5)
    walk = shortest_walk(scene)
    tolerance = scene.goal.position_tolerance
    assert straight - tolerance <= walk.distance_m <= ROUTE_SLACK * straight
    assert (walk.resolution_m, walk.headings) == (0.02, 64)


def test_movable_objects_are_removed(tmp_path):
    chair = "movable:\n  - {name: chair_1, type: chair, pose: [3.0, 2.0, 0.0]}"
    scene = scene_of(
        tmp_path,
        "  - {name: post, shape: cylinder, radius: 0.1, height: 1.0, pose: [5.5, 0.5, 0.0]}",
        start=(1.0, 2.0),
        goal=(5.0, 2.0),
        movable=chair,
    )
    assert shortest_walk(scene).distance_m <= ROUTE_SLACK * 4.0


WALL_WITH_GAP = "  - {name: wall, shape: box, size: [4.0, 0.1, 2.0], pose: [2.0, 3.0, 0.0]}"
"""A wall from x = 0 to x = 4 at y = 3 (0.1 m thick); the way round is past x = 4."""


def test_walk_round_a_wall_lies_between_hand_computed_bounds(tmp_path):
    scene = scene_of(tmp_path, WALL_WITH_GAP)
    walk = shortest_walk(scene).distance_m
    # Lower bound: the footprint's inscribed circle (radius 0.18 m) never holds a wall point,
    # less a cell (0.03 m) of grid optimism, so the centre passes x >= 4.15 at the wall's
    # faces y = 2.95 and 3.05; the goal may be met 0.05 m short.
    lower = 2 * math.hypot(4.15 - 1.0, 2.95 - 1.0) + 0.10 - 0.05
    # Upper bound: this polyline, walked facing +x, keeps 5 cm of clearance (checked below),
    # so the grid (complete for 3.2 cm) has a route along it at most ROUTE_SLACK longer.
    corners = [(1.0, 1.0), (4.25, 2.55), (4.25, 3.45), (1.0, 5.0)]
    world = FootprintWalkingWorld.from_scene(scene)
    for (x0, y0), (x1, y1) in pairwise(corners):
        for t in np.linspace(0.0, 1.0, 200):
            pose = Pose2D(x0 + t * (x1 - x0), y0 + t * (y1 - y0), 0.0)
            assert world.footprint_clearance(pose) >= 0.05, pose
    polyline = sum(math.hypot(x1 - x0, y1 - y0) for (x0, y0), (x1, y1) in pairwise(corners))
    assert lower <= walk <= ROUTE_SLACK * polyline + 0.05
    assert walk > 1.8 * 4.0  # far from the 4 m straight line through the wall


def test_no_walk_through_a_closed_wall(tmp_path):
    wall = "  - {name: wall, shape: box, size: [6.0, 0.1, 2.0], pose: [3.0, 3.0, 0.0]}"
    assert shortest_walk(scene_of(tmp_path, wall)).distance_m is None


def test_free_walk_goes_round_the_desk_row_across_the_straight_line():
    scene = load_inputs(DOMAIN, SCENES / "free_walk.yaml").scene
    straight = math.hypot(scene.goal.x - scene.start.x, scene.goal.y - scene.start.y)
    walk = shortest_walk(scene).distance_m
    assert walk is not None and walk > straight + 0.2

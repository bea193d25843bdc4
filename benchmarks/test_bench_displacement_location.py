"""Displacing obstacle location search speed (paper VII-A), on the objects the paper's
routes displace in paper_lab.

Run with ``pytest -p no:cacheprovider --benchmark-enable benchmarks/test_bench_displacement_location.py``.
Each case: the robot holds the object at a stance the standing location search found; the
corridor is the walk from the start to the goal with every object on the route removed
(paper Fig. 9, left); the search finds the closest pose in range off that corridor.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
import pytest

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.samplers.base import Budget
from envmanip_tamp.samplers.corridor import Corridor
from envmanip_tamp.samplers.displacement_location import search_displacement_location
from envmanip_tamp.samplers.standing_location import search_standing_location
from envmanip_tamp.samplers.walking_path import GoalRegion, sample_walking_path
from envmanip_tamp.samplers.walking_world import FclWalkingWorld
from tests.conftest import DOMAIN, SCENES

ROUTES = {"distance": ["brown_box_5", "red_chair_2", "red_chair_3"], "workload": ["blue_trash_box_7", "red_chair_3"]}


@pytest.fixture(scope="module")
def cases(hrp2, reachable_area):
    scene = load_inputs(DOMAIN, SCENES / "paper_lab.yaml").scene
    world = FclCollisionWorld(scene, hrp2)
    walking = FclWalkingWorld(world)
    out = []
    for route in ROUTES.values():
        path = sample_walking_path(walking, scene.start, GoalRegion.of_goal(scene.goal),
                                   rng=np.random.default_rng(0), ignore=route)
        assert path.ok, path
        corridor = Corridor.along(path.value, scene.robot.footprint)
        for name in route:
            obj = scene.movable_named(name)
            heading = math.atan2(scene.goal.y - obj.pose.y, scene.goal.x - obj.pose.x)
            stance = search_standing_location(
                hrp2, reachable_area, obj.type.grasps, obj.pose,
                footprint_free=lambda p: not world.footprint_collides(p),
                collides=lambda q, n=name: world.robot_collisions(q, ignore=(n,)),
                rng=np.random.default_rng(0), budget=Budget(10, 10.0), preferred_heading=heading)
            assert stance.ok, (name, stance)
            out.append((world, obj, stance.value.pose, corridor))
    return out


def search(case):
    world, obj, stance, corridor = case
    return search_displacement_location(
        obj.type.shape, obj.pose, stance, obj.range,
        object_free=lambda p: not world.object_footprint_collides(obj.name, p),
        robot_free=lambda p: not world.footprint_collides(p, ignore=(obj.name,)),
        corridors=[corridor], budget=Budget(attempts=200, time_s=10.0))


def test_bench_displacement_location(benchmark, cases):
    times, found, distances = [], 0, []
    for case in cases:
        start = time.perf_counter()
        out = search(case)
        times.append(time.perf_counter() - start)
        found += out.ok
        if out.ok:
            distances.append(out.value.distance)
            assert not case[3].overlaps(case[1].footprint(out.value.to_pose))
    benchmark.extra_info.update({"cases": len(cases), "success_rate": found / len(cases),
                                 "median_s": statistics.median(times), "max_s": max(times),
                                 "median_distance_m": statistics.median(distances)})
    benchmark(lambda: search(cases[0]))
    assert found == len(cases)

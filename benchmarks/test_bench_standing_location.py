"""Standing location search speed and success.

Run with ``pytest -p no:cacheprovider --benchmark-enable benchmarks/test_bench_standing_location.py``.
Cases: every movable object of the shipped scenes at its pose, with the walking direction
towards the scene's goal. A stance *exists* where a search with a large budget (200 IK
candidates) finds one; the target is success >= 90 % of those within 10 candidates.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.samplers.base import Budget
from envmanip_tamp.samplers.standing_location import search_standing_location
from tests.conftest import DOMAIN, SCENES


def cases(robot):
    out = []
    for path in sorted(SCENES.glob("*.yaml")):
        scene = load_inputs(DOMAIN, path).scene
        world = FclCollisionWorld(scene, robot)
        for obj in scene.movable:
            heading = math.atan2(scene.goal.y - obj.pose.y, scene.goal.x - obj.pose.x)
            out.append((scene.name, obj, world, heading))
    return out


def run(robot, area, case, attempts: int, seed: int = 0):
    _, obj, world, heading = case
    return search_standing_location(
        robot, area, obj.type.grasps, obj.pose,
        footprint_free=lambda pose: not world.footprint_collides(pose),
        collides=lambda q: world.robot_collisions(q, ignore=(obj.name,)),
        rng=np.random.default_rng(seed), budget=Budget(attempts=attempts, time_s=30.0),
        preferred_heading=heading)


def test_bench_standing_location(benchmark, hrp2, reachable_area):
    all_cases = cases(hrp2)
    exists = [c for c in all_cases if run(hrp2, reachable_area, c, 200).ok]
    times, found = [], 0
    for case in exists:
        start = time.perf_counter()
        found += run(hrp2, reachable_area, case, 10).ok
        times.append(time.perf_counter() - start)
    rate = found / len(exists)
    benchmark.extra_info.update({
        "cases": len(all_cases), "stance_exists": len(exists), "success_within_10": rate,
        "median_s": statistics.median(times),
    })
    case = exists[0]
    benchmark(lambda: run(hrp2, reachable_area, case, 10))
    assert rate >= 0.90

"""Walking-path query speed in the paper's laboratory (scenes/paper_lab.yaml, 10 m x 8 m).

Run with ``pytest benchmarks/test_bench_walking_path.py --benchmark-enable``. Target: a median
walking-path query of at most 50 ms. Each round is one query, cycling through a fixed, seeded
set; the `WalkingCache` is shared by all rounds as in a planning run (the first query of each
obstacle set builds its clearance field: ``extra_info["cold_s"]``). ``extra_info`` also holds
the success rate, the failures by reason and the median number of checks.
"""

from __future__ import annotations

import itertools
import math
import re
import time
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.ompl_planning import seed_ompl
from envmanip_tamp.samplers.cspace_grid import GridSpec, build_clearance_field, build_grid
from envmanip_tamp.samplers.walking_path import (
    FclWalkingWorld,
    GoalRegion,
    WalkingCache,
    path_exists_proof,
    sample_walking_path,
)
from envmanip_tamp.world.scene import load_scene
from envmanip_tamp.world.shapes import Pose2D

REPO = Path(__file__).resolve().parent.parent
SCENE = REPO / "scenes" / "paper_lab.yaml"
TYPES = frozenset({"chair", "trash_box", "box", "table"})
ROUTE_1 = ("brown_box_5", "red_chair_2", "red_chair_3")  # the minimum-distance displacements
ROUTE_2 = ("blue_trash_box_7", "red_chair_3")  # the minimum-workload displacements


@pytest.fixture(scope="module")
def lab():
    seed_ompl(0)
    scene = load_scene(SCENE, movable_types=TYPES, geometry_roots=((REPO / "geometry").resolve(),))
    return scene, FclWalkingWorld(FclCollisionWorld(scene))


def _free_pose(world, rng, ignore) -> Pose2D:
    (x0, y0), (x1, y1) = world.bounds
    while True:
        p = Pose2D(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)),
                   float(rng.uniform(-math.pi, math.pi)))
        if not world.footprint_collides(p, ignore=ignore):
            return p


@pytest.fixture(scope="module")
def queries(lab):
    """The paper's two routes, and walks between random free poses with the routes' objects
    (or none) removed, kept when the start and goal lie in one free component of the
    optimistic grid (the planner's business; the proofs are benchmarked apart)."""
    scene, world = lab
    rng = np.random.default_rng(0)
    goal = GoalRegion.of_goal(scene.goal)
    out = [(scene.start, goal, ROUTE_1), (scene.start, goal, ROUTE_2)]
    spec = GridSpec(0.02, 64, *scene.bounds)
    for ignore in ((), ROUTE_1, ROUTE_2):
        obstacles = world.obstacle_footprints(ignore=ignore)
        grid = build_grid(obstacles, spec, tuple(world.footprint), mode="optimistic")
        kept = 0
        while kept < 10:
            a, b = _free_pose(world, rng, ignore), _free_pose(world, rng, ignore)
            if a.distance_to(b) > 1.0 and grid.connected(a, b):
                out.append((a, b, ignore))
                kept += 1
    return out


def _checks(detail: str) -> int:
    m = re.search(r"\[(\d+) checks", detail)
    return int(m.group(1)) if m else 0


def test_bench_walking_path_query(benchmark, lab, queries):
    scene, world = lab
    cache = WalkingCache()
    rng = np.random.default_rng(1)
    cold = []
    for start, goal, ignore in queries:  # one warm-up pass: builds each obstacle set's field
        t = time.perf_counter()
        sample_walking_path(world, start, goal, rng=rng, ignore=ignore, cache=cache, prove=False)
        cold.append(time.perf_counter() - t)
    outcomes = []
    cycle = itertools.cycle(queries)

    def query():
        start, goal, ignore = next(cycle)
        outcomes.append(sample_walking_path(world, start, goal, rng=rng, ignore=ignore, cache=cache))

    benchmark.pedantic(query, rounds=4 * len(queries), iterations=1)
    failures: dict[str, int] = {}
    for o in outcomes:
        if not o.ok:
            failures[str(o.failure)] = failures.get(str(o.failure), 0) + 1
    benchmark.extra_info.update({
        "scene": scene.name, "queries": len(queries), "rounds": len(outcomes),
        "success_rate": sum(o.ok for o in outcomes) / len(outcomes), "failures": failures,
        "straight": sum(o.ok and "straight" in o.detail for o in outcomes),
        "median_checks": float(np.median([_checks(o.detail) for o in outcomes])),
        "cold_s_median": float(np.median(cold)),
    })
    assert sum(o.ok for o in outcomes) >= 0.9 * len(outcomes)


def test_bench_paper_routes(benchmark, lab):
    """The two routes of the paper only: through three narrow passages (gap_A 0.6 m sideways,
    door_B, door_3) or the long detour through gap_T."""
    scene, world = lab
    cache = WalkingCache()
    rng = np.random.default_rng(2)
    goal = GoalRegion.of_goal(scene.goal)
    routes = itertools.cycle([ROUTE_1, ROUTE_2])
    for ignore in (ROUTE_1, ROUTE_2):
        sample_walking_path(world, scene.start, goal, rng=rng, ignore=ignore, cache=cache)
    outcomes = []
    benchmark.pedantic(lambda: outcomes.append(sample_walking_path(
        world, scene.start, goal, rng=rng, ignore=next(routes), cache=cache)), rounds=40, iterations=1)
    benchmark.extra_info.update({
        "success_rate": sum(o.ok for o in outcomes) / len(outcomes),
        "median_length_m": float(np.median([o.value.length_m for o in outcomes if o.ok])),
        "median_checks": float(np.median([_checks(o.detail) for o in outcomes])),
    })


@pytest.mark.parametrize("mode", ["optimistic", "conservative"])
def test_bench_grid_build(benchmark, lab, mode):
    scene, world = lab
    spec = GridSpec(0.02, 64, *scene.bounds)
    obstacles = world.obstacle_footprints()
    grid = benchmark.pedantic(lambda: build_grid(obstacles, spec, tuple(world.footprint), mode=mode),
                              rounds=3, iterations=1)
    t = time.perf_counter()
    grid.components()
    benchmark.extra_info.update({"cells": int(grid.free.size), "free_fraction": float(grid.free.mean()),
                                 "clearance_m": grid.clearance, "label_s": time.perf_counter() - t})


def test_bench_proof_of_no_path(benchmark, lab):
    """The complete check with every object in place (the goal room is closed off): a grid
    build and labelling per call (no cache)."""
    scene, world = lab
    proof = benchmark.pedantic(lambda: path_exists_proof(world, scene.start, GoalRegion.of_goal(scene.goal)),
                               rounds=3, iterations=1)
    assert proof.no_path
    benchmark.extra_info.update({"clearance_m": proof.clearance_m, "detail": proof.detail})


def test_bench_clearance_field(benchmark, lab):
    scene, world = lab
    obstacles = world.obstacle_footprints()
    benchmark.pedantic(lambda: build_clearance_field(obstacles, scene.bounds), rounds=5, iterations=1)
    patches: dict = {}
    build_clearance_field(obstacles, scene.bounds, patches=patches)
    t = time.perf_counter()
    build_clearance_field(obstacles, scene.bounds, patches=patches)
    benchmark.extra_info["warm_s"] = time.perf_counter() - t

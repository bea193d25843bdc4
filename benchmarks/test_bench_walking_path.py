"""Walking-path query speed in the paper's laboratory (scenes/paper_lab.yaml, 10 m x 8 m).

Run with ``pytest benchmarks/test_bench_walking_path.py --benchmark-enable``. Target: a median
walking-path query of at most 50 ms. Each round is one query, cycling through a fixed, seeded
set; the `WalkingCache` is shared by all rounds as in a planning run (the first query of each
obstacle set builds its clearance field: ``extra_info["cold_s"]``). ``extra_info`` also holds
the success rate, the failures by reason and the median number of checks.

The ``compare`` benchmarks run the walking planners (`PLANNERS`: the lattice, the default, and
OMPL's RRT-Connect and RRT*) on the same queries with the default budget: the paper lab's
walks, long walks across ``scenes/scaling/clutter_100.yaml`` (18.4 m x 18.4 m, the door
blockers removed) and gaps the conservative lattice closes. Each records the success rate,
the failures, the median query time, and each walk's length and its ratio to the lower bound
of `envmanip_tamp.plan.walk_bound` (the shortest path of the disc inscribed in the footprint
between the walk's ends; >= 1, and 1 only for a shortest walk).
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
from envmanip_tamp.plan.walk_bound import (
    RADIUS_SLACK_M,
    disc_shortest_path,
    inflated_polygon,
    inscribed_radius,
)
from envmanip_tamp.samplers.clearance import build_clearance_field
from envmanip_tamp.samplers.cspace_grid import build_grid
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.walking_path import (
    FclWalkingWorld,
    FootprintWalkingWorld,
    GoalRegion,
    WalkingCache,
    path_exists_proof,
    sample_walking_path,
)
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.scene import load_scene
from envmanip_tamp.world.shapes import Box, Pose2D

REPO = Path(__file__).resolve().parent.parent
SCENE = REPO / "scenes" / "paper_lab.yaml"
CLUTTER = REPO / "scenes" / "scaling" / "clutter_100.yaml"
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


# --- the planners compared ------------------------------------------------------------------

PLANNERS = ("lattice", "rrtconnect", "rrtstar")
"""The walking planners compared: the default first."""


def _walk_bound(world, start: Pose2D, end: Pose2D, ignore) -> float:
    """The lower bound (m) on a walk from ``start`` to ``end``: the shortest path of the disc
    inscribed in the footprint (less `RADIUS_SLACK_M`) among the obstacles and the bounds
    (`envmanip_tamp.plan.walk_bound`); the straight line if it finds none."""
    disc = inscribed_radius(world.footprint) - RADIUS_SLACK_M
    polygons = [inflated_polygon(fp, disc) for fp in world.obstacle_footprints(ignore=ignore)]
    (x0, y0), (x1, y1) = world.bounds
    bound = disc_shortest_path(polygons, (start.x, start.y), (end.x, end.y),
                               limits=((x0 + disc, y0 + disc), (x1 - disc, y1 - disc)))
    return bound if bound is not None else start.distance_to(end)


def _compare(benchmark, queries, planner: str, *, repeats: int = 1, warm: bool = True) -> dict:
    """Run ``planner`` on every query (world, start, goal, ignore) ``repeats`` times, one query a
    round, and record what it found in ``benchmark.extra_info``. One `WalkingCache` per world,
    shared by all rounds as in a planning run; with ``warm``, one untimed pass first builds the
    caches (its times: ``cold_s_median``)."""
    rng = np.random.default_rng(3)
    caches: dict[int, WalkingCache] = {}

    def run(k: int):
        world, start, goal, ignore = queries[k]
        cache = caches.setdefault(id(world), WalkingCache())
        t = time.perf_counter()
        out = sample_walking_path(world, start, goal, rng=rng, ignore=ignore, cache=cache, planner=planner)
        return out, time.perf_counter() - t

    cold = [run(k)[1] for k in range(len(queries))] if warm else []
    order = itertools.cycle(range(len(queries)))
    records: list[tuple[int, object, float]] = []

    def query():
        k = next(order)
        out, seconds = run(k)
        records.append((k, out, seconds))

    benchmark.pedantic(query, rounds=repeats * len(queries), iterations=1)
    bounds: dict[tuple, float] = {}
    lengths: list[float | None] = [None] * len(queries)
    ratios: list[float | None] = [None] * len(queries)
    all_ratios = []
    failures: dict[str, int] = {}
    for k, out, _ in records:
        if not out.ok:
            failures[str(out.failure)] = failures.get(str(out.failure), 0) + 1
            continue
        world, start, _, ignore = queries[k]
        end = out.value.end
        key = (k, round(end.x, 6), round(end.y, 6))
        if key not in bounds:
            bounds[key] = _walk_bound(world, start, end, ignore)
        ratio = out.value.length_m / bounds[key] if bounds[key] > 0.05 else 1.0
        all_ratios.append(ratio)
        lengths[k], ratios[k] = round(out.value.length_m, 4), round(ratio, 4)
    ok = [out.ok for _, out, _ in records]
    found = [out.value.length_m for _, out, _ in records if out.ok]
    info = {
        "planner": planner, "queries": len(queries), "rounds": len(records),
        "success_rate": sum(ok) / len(ok), "failures": failures,
        "median_time_s": float(np.median([s for _, _, s in records])),
        "median_length_m": float(np.median(found)) if found else None,
        "median_ratio": float(np.median(all_ratios)) if all_ratios else None,
        "mean_ratio": float(np.mean(all_ratios)) if all_ratios else None,
        "max_ratio": float(np.max(all_ratios)) if all_ratios else None,
        "lengths_m": lengths, "ratios": ratios,
        "cold_s_median": float(np.median(cold)) if cold else None,
    }
    benchmark.extra_info.update(info)
    # the bound is a lower bound: no valid walk beats it (bar the validator's 1 mm of tolerance)
    assert all(r >= 1.0 - 1e-3 for r in all_ratios), ratios
    return info


@pytest.mark.parametrize("planner", PLANNERS)
def test_bench_compare_planners_paper_lab(benchmark, lab, queries, planner):
    """The paper lab's walks (the two routes and 30 random walks, `queries`) by each planner."""
    _scene, world = lab
    _compare(benchmark, [(world, start, goal, ignore) for start, goal, ignore in queries], planner)


@pytest.fixture(scope="module")
def clutter_walks():
    """Long walks across clutter_100's 3 x 3 rooms (6 m each) with the 5 door blockers removed:
    the scene's own start to its goal (room 0 to room 8), and between the centres (the free pose
    nearest) of rooms 2 and 6 (both ways), 1 and 7, 3 and 5."""
    scene = load_scene(CLUTTER, movable_types=TYPES, geometry_roots=((REPO / "geometry").resolve(),))
    world = FclWalkingWorld(FclCollisionWorld(scene))
    doors = tuple(sorted(obj.name for obj in scene.movable if "door" in obj.name))
    assert len(doors) == 5

    def free_near(x: float, y: float) -> Pose2D:
        for r in np.arange(0.0, 1.5, 0.05):
            for a in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False):
                for yaw in (0.0, math.pi / 2):
                    p = Pose2D(float(x + r * math.cos(a)), float(y + r * math.sin(a)), yaw)
                    if not world.footprint_collides(p, ignore=doors):
                        return p
        raise AssertionError(f"no free pose near ({x}, {y})")

    def centre(room: int) -> Pose2D:
        row, col = divmod(room, 3)
        return free_near(3.1 + 6.1 * col, 3.1 + 6.1 * row)

    walks = [(scene.start, GoalRegion.of_goal(scene.goal))]
    walks += [(centre(a), centre(b)) for a, b in ((2, 6), (6, 2), (1, 7), (3, 5))]
    return [(world, start, goal, doors) for start, goal in walks]


@pytest.mark.parametrize("planner", PLANNERS)
def test_bench_compare_planners_clutter_100(benchmark, lab, clutter_walks, planner):
    """Long walks (12-20 m, through 2-4 doors of 0.9 m) by each planner (``lab`` seeds OMPL)."""
    _compare(benchmark, clutter_walks, planner, repeats=2)


def _gap_world(gap: float) -> FootprintWalkingWorld:
    """A 4 m x 3 m floor split by a 0.1 m wall at x = 2 with one gap of ``gap`` m at y = 1.5."""
    lo, hi = 1.5 - gap / 2.0, 1.5 + gap / 2.0

    def wall(y0: float, y1: float) -> Footprint:
        return Footprint.of_shape(Box((0.1, y1 - y0, 1.0)), Pose2D(2.0, (y0 + y1) / 2.0, 0.0))

    return FootprintWalkingWorld(((0.0, 0.0), (4.0, 3.0)), (0.36, 0.62),
                                 {"south": wall(0.0, lo), "north": wall(hi, 3.0)})


NARROW_GAPS = (0.40, 0.42, 0.44, 0.47)
"""Gaps (m) wider than the robot's depth (0.36 m) that the conservative lattice closes."""


@pytest.mark.parametrize("planner", PLANNERS)
def test_bench_compare_planners_narrow_gaps(benchmark, lab, planner):
    """Walks through one narrow gap (`NARROW_GAPS`), sidestepping, by each planner, each on a
    cold cache (every world is new)."""
    walks = [(_gap_world(gap), Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0), ()) for gap in NARROW_GAPS]
    info = _compare(benchmark, walks, planner, warm=False)
    benchmark.extra_info["gaps_m"] = list(NARROW_GAPS)
    assert info["queries"] == len(NARROW_GAPS)

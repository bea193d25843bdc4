"""Whole-body IK and reachable-area speed.

Run with ``pytest -p no:cacheprovider --benchmark-enable benchmarks/test_bench_ik.py``
(add ``-m slow`` or ``-m "slow or not slow"`` for the full reachable-area build). Targets
"inside the reachable area" are random points whose nearest grid cell the map marks
reachable for that hand, at random stances. ``extra_info`` records the success rate, the
median solve time and the map's size.

Budget: IK median <= 5 ms with success >= 95 % on such targets; the reachable area builds in
<= 60 s and loads in <= 0.5 s.
"""

from __future__ import annotations

import itertools
import math
import statistics
import time
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.samplers.base import Budget
from envmanip_tamp.samplers.reach_build import build_reachable_area
from envmanip_tamp.samplers.reach_map import ReachGrid
from envmanip_tamp.samplers.reachable_area import load_or_build, load_reachable_area, save_reachable_area
from envmanip_tamp.samplers.whole_body_ik import (
    HandWorldTarget,
    seed_from_area,
    solve_grasp_posture,
)
from envmanip_tamp.world.robot import load_robot_description
from envmanip_tamp.world.shapes import Pose2D

GEOMETRY = Path(__file__).resolve().parent.parent / "geometry"
TARGETS = 100
BUDGET = Budget(attempts=10, time_s=0.5)


@pytest.fixture(scope="module")
def robot() -> PinocchioRobot:
    return PinocchioRobot(load_robot_description(GEOMETRY / "robots" / "hrp2.yaml",
                                                 allowed_roots=[GEOMETRY]))


@pytest.fixture(scope="module")
def area(robot):
    """The default map, from the user's cache (built there on the first run, ~20 s)."""
    return load_or_build(robot)


def stance_to_world(stance: Pose2D, point) -> tuple[float, float, float]:
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    x, y, z = point
    return (stance.x + c * x - s * y, stance.y + s * x + c * y, float(z))


@pytest.fixture(scope="module")
def reachable_targets(area):
    """(stance, [target]) pairs: one hand, a random point inside its reachable area."""
    rng = np.random.default_rng(0)
    out = []
    while len(out) < TARGETS:
        hand = ("right", "left")[int(rng.integers(2))]
        cells = area.points(hand)
        point = cells[rng.integers(len(cells))] + rng.uniform(-0.5, 0.5, 3) * area.grid.step
        if not area.contains(hand, point):
            continue
        stance = Pose2D(float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)),
                        float(rng.uniform(-math.pi, math.pi)))
        out.append((stance, [HandWorldTarget(hand, stance_to_world(stance, point))]))
    return out


@pytest.fixture(scope="module")
def grasp_targets(area):
    """Both hands squeezing a 0.3 m wide object ahead (the box's long-face grasp)."""
    rng = np.random.default_rng(1)
    out = []
    while len(out) < TARGETS:
        centre = np.array([rng.uniform(0.2, 0.6), rng.uniform(-0.15, 0.15), rng.uniform(0.3, 1.2)])
        right, left = centre + (0.0, -0.15, 0.0), centre + (0.0, 0.15, 0.0)
        if not (area.contains("right", right) and area.contains("left", left)):
            continue
        stance = Pose2D(float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)),
                        float(rng.uniform(-math.pi, math.pi)))
        c, s = math.cos(stance.yaw), math.sin(stance.yaw)
        inward = (-s, c, 0.0)  # the stance's +y in the world
        out.append((stance, [
            HandWorldTarget("right", stance_to_world(stance, right), inward),
            HandWorldTarget("left", stance_to_world(stance, left), tuple(-v for v in inward)),
        ]))
    return out


def run_ik_benchmark(benchmark, robot, cases, kind: str, area=None) -> float:
    """One solve per round over ``cases``; with ``area``, seeded from the map's postures
    (the seed look-up is part of the time)."""
    cycle = itertools.cycle(cases)
    outcomes, times = [], []

    def setup():
        return (next(cycle),), {}

    def solve(case):
        stance, targets = case
        start = time.perf_counter()
        seed = None if area is None else seed_from_area(robot, area, stance, targets)
        outcome = solve_grasp_posture(robot, stance, targets, rng=np.random.default_rng(0),
                                      budget=BUDGET, seed_q=seed)
        times.append(time.perf_counter() - start)
        outcomes.append(outcome)

    benchmark.pedantic(solve, setup=setup, rounds=len(cases), iterations=1, warmup_rounds=0)
    rate = sum(o.ok for o in outcomes) / len(outcomes)
    failures: dict[str, int] = {}
    for o in outcomes:
        if not o.ok:
            failures[str(o.failure)] = failures.get(str(o.failure), 0) + 1
    benchmark.extra_info.update({
        "targets": kind,
        "seed": "nominal posture" if area is None else "reachable-area posture",
        "n": len(outcomes),
        "success_rate": rate,
        "median_ms": 1000 * statistics.median(times),
        "failures": failures,
    })
    return rate


def test_bench_ik_single_hand_in_reachable_area(benchmark, robot, reachable_targets):
    """From the nominal posture (no map at hand)."""
    rate = run_ik_benchmark(benchmark, robot, reachable_targets, "one hand, position only")
    assert rate >= 0.95


def test_bench_ik_single_hand_seeded_from_map(benchmark, robot, area, reachable_targets):
    """As the planner calls it after the standing location search: seeded from the map."""
    rate = run_ik_benchmark(benchmark, robot, reachable_targets, "one hand, position only",
                            area)
    assert rate >= 0.95


def test_bench_ik_two_hand_grasp(benchmark, robot, grasp_targets):
    """Both hands with their approach directions; no success threshold (informative)."""
    run_ik_benchmark(benchmark, robot, grasp_targets, "two hands, approach inward")


def test_bench_ik_two_hand_grasp_seeded_from_map(benchmark, robot, area, grasp_targets):
    run_ik_benchmark(benchmark, robot, grasp_targets, "two hands, approach inward", area)


@pytest.mark.slow
def test_bench_reachable_area_build(benchmark, robot):
    grid = ReachGrid()
    area = benchmark.pedantic(build_reachable_area, args=(robot,), kwargs={"grid": grid},
                              rounds=1, iterations=1)
    benchmark.extra_info.update({
        "grid": list(grid.shape), "step_m": grid.step,
        "cells_per_hand": int(np.prod(grid.shape)),
        "reachable": {hand: area.count(hand) for hand in area.maps},
    })


def test_bench_reachable_area_load(benchmark, area, tmp_path):
    path = tmp_path / "map.npz"
    save_reachable_area(area, path)
    loaded = benchmark(load_reachable_area, path, area.robot_hash)
    assert loaded == area
    benchmark.extra_info.update({
        "file_bytes": path.stat().st_size,
        "cells_per_hand": int(np.prod(area.grid.shape)),
    })

"""Whole-body motion speed (paper VII-B).

Run with ``pytest -p no:cacheprovider --benchmark-enable benchmarks/test_bench_whole_body_motion.py``.
Cases are grasp postures found by the IK sampler (not timed) for random targets:

- free space: one hand or two hands on an object ahead, at random stances away from any
  object; the nominal posture to the grasp posture (the projected straight line suffices).
- over a desk: the desk of ``tests/fixtures/scenes/motion_desk.yaml`` 0.27 m ahead, its top
  0.75 m high, targets 0.07-0.30 m above it; the whole reach (nominal -> pre-grasp ->
  grasp), which needs RRT-Connect to lift the arms over the desk in most cases.

Collisions are FCL's (robot against the scene; no self-collision). ``extra_info`` records the
success rate, the median and 90th-percentile times, how each motion was found and the failures.
"""

from __future__ import annotations

import itertools
import math
import statistics
import time

import numpy as np
import pytest

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.ompl_planning import seed_ompl
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.samplers.base import Budget
from envmanip_tamp.samplers.motion_phases import reach_motion
from envmanip_tamp.samplers.whole_body_ik import HandWorldTarget, solve_grasp_posture
from envmanip_tamp.samplers.whole_body_motion import plan_whole_body_motion
from envmanip_tamp.world.scene import load_scene
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import BUILTIN_TYPES, GEOMETRY, REPO

CASES = 20
BUDGET = Budget(attempts=3, time_s=5.0)
DESK_STANCE = Pose2D(1.0, 1.0, 0.0)


@pytest.fixture(scope="module")
def setting():
    seed_ompl(0)
    scene = load_scene(REPO / "tests" / "fixtures" / "scenes" / "motion_desk.yaml",
                       movable_types=BUILTIN_TYPES, geometry_roots=(GEOMETRY.resolve(),))
    robot = PinocchioRobot(scene.robot)
    return robot, FclCollisionWorld(scene, robot)


def to_world(stance: Pose2D, point, approach):
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    x, y, z = point
    position = (stance.x + c * x - s * y, stance.y + s * x + c * y, float(z))
    if approach is not None:
        approach = (c * approach[0] - s * approach[1], s * approach[0] + c * approach[1], approach[2])
    return position, approach


def make_cases(robot, world, seed: int, draw):
    """(stance, targets, grasp posture) triples; ``draw(rng)`` gives (stance, spec)."""
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < CASES:
        stance, spec = draw(rng)
        targets = [HandWorldTarget(hand, *to_world(stance, point, approach))
                   for hand, point, approach in spec]
        grasp = solve_grasp_posture(robot, stance, targets, rng=rng, budget=Budget(10, 2.0),
                                    collides=world.robot_collisions)
        if grasp.ok:
            cases.append((stance, targets, grasp.value))
    return cases


def object_ahead(rng, centre):
    if rng.random() < 0.5:
        return [("right", tuple(centre + (0.0, -0.15, 0.0)), (0.0, 1.0, 0.0)),
                ("left", tuple(centre + (0.0, 0.15, 0.0)), (0.0, -1.0, 0.0))]
    return [("right", tuple(centre + (0.0, -0.15, 0.0)), (1.0, 0.0, 0.0))]


def free_draw(rng):
    stance = Pose2D(float(rng.uniform(-3, -1)), float(rng.uniform(-3, 3)),
                    float(rng.uniform(-math.pi, math.pi)))
    centre = np.array([rng.uniform(0.25, 0.5), rng.uniform(-0.1, 0.1), rng.uniform(0.35, 1.1)])
    return stance, object_ahead(rng, centre)


def desk_draw(rng):
    centre = np.array([rng.uniform(0.3, 0.5), rng.uniform(-0.15, 0.15), rng.uniform(0.82, 1.05)])
    return DESK_STANCE, object_ahead(rng, centre)


def run(benchmark, cases, motion, kind: str) -> float:
    cycle = itertools.cycle(cases)
    outcomes, times = [], []

    def setup():
        return (next(cycle),), {}

    def solve(case):
        start = time.perf_counter()
        outcomes.append(motion(*case))
        times.append(time.perf_counter() - start)

    benchmark.pedantic(solve, setup=setup, rounds=len(cases), iterations=1, warmup_rounds=0)
    methods: dict[str, int] = {}
    failures: dict[str, int] = {}
    for o in outcomes:
        if o.ok:
            methods[o.value.method] = methods.get(o.value.method, 0) + 1
        else:
            failures[str(o.failure)] = failures.get(str(o.failure), 0) + 1
    rate = sum(o.ok for o in outcomes) / len(outcomes)
    benchmark.extra_info.update({
        "motion": kind,
        "n": len(outcomes),
        "success_rate": rate,
        "median_ms": 1000 * statistics.median(times),
        "p90_ms": 1000 * float(np.percentile(times, 90)),
        "postures_median": statistics.median(len(o.value) for o in outcomes if o.ok) if rate else 0,
        "methods": methods,
        "failures": failures,
    })
    return rate


def test_bench_motion_straight_in_free_space(benchmark, setting):
    robot, world = setting
    cases = make_cases(robot, world, 0, free_draw)

    def motion(stance, targets, grasp):
        return plan_whole_body_motion(
            robot, stance, robot.nominal_configuration(stance.as_tuple()), grasp.configuration(),
            valid=lambda q: not world.robot_collisions(q), rng=np.random.default_rng(0),
            budget=BUDGET)

    assert run(benchmark, cases, motion, "nominal -> grasp, free space") >= 0.95


def test_bench_reach_over_a_desk(benchmark, setting):
    robot, world = setting
    cases = make_cases(robot, world, 1, desk_draw)

    def motion(stance, targets, grasp):
        return reach_motion(robot, stance, grasp, targets,
                            valid=lambda q: not world.robot_collisions(q),
                            rng=np.random.default_rng(0), budget=BUDGET)

    assert run(benchmark, cases, motion, "nominal -> pre-grasp -> grasp over a desk") >= 0.9

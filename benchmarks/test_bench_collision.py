"""Collision query speed in FCL and PyBullet on the backend test scene.

Run with ``pytest benchmarks/test_bench_collision.py --benchmark-enable``. Each benchmark
cycles through the same seeded poses (or configurations); ``extra_info`` records the engine,
the query, the scene size and the fraction of queries that collide.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.backends.pybullet_world import PyBulletWorld
from envmanip_tamp.world.scene import load_scene
from envmanip_tamp.world.shapes import Pose2D

REPO = Path(__file__).resolve().parent.parent
SCENE = REPO / "tests" / "fixtures" / "scenes" / "backend_clutter.yaml"
TYPES = frozenset({"chair", "trash_box", "box", "table"})


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENE, movable_types=TYPES, geometry_roots=((REPO / "geometry").resolve(),))


@pytest.fixture(scope="module")
def robot(scene):
    return PinocchioRobot(scene.robot)


@pytest.fixture(scope="module")
def poses(scene):
    rng = np.random.default_rng(0)
    (xmin, ymin), (xmax, ymax) = scene.bounds
    return [Pose2D(float(rng.uniform(xmin, xmax)), float(rng.uniform(ymin, ymax)),
                   float(rng.uniform(-math.pi, math.pi))) for _ in range(256)]


@pytest.fixture(scope="module")
def configurations(scene, robot):
    rng = np.random.default_rng(1)
    lower, upper = robot.joint_limits()
    out = []
    for _ in range(64):
        base = (float(rng.uniform(0.5, 5.5)), float(rng.uniform(0.5, 4.5)),
                float(rng.uniform(-math.pi, math.pi)))
        out.append((base, rng.uniform(lower, upper)))
    return out


def info(benchmark, scene, engine: str, query: str, hits: list[bool]) -> None:
    benchmark.extra_info.update({
        "engine": engine, "query": query, "scene": scene.name,
        "objects": len(scene.fixed) + len(scene.movable),
        "colliding_fraction": round(sum(hits) / len(hits), 3),
    })


def test_footprint_query_fcl(benchmark, scene, poses):
    world = FclCollisionWorld(scene)
    cycle = itertools.cycle(poses)
    benchmark(lambda: world.footprint_collides(next(cycle)))
    info(benchmark, scene, "fcl", "footprint_collides", [world.footprint_collides(p) for p in poses])


def test_footprint_query_pybullet(benchmark, scene, poses):
    with PyBulletWorld(scene) as world:
        cycle = itertools.cycle(poses)
        benchmark(lambda: world.footprint_collides(next(cycle)))
        info(benchmark, scene, "pybullet", "footprint_collides", [world.footprint_collides(p) for p in poses])


def test_robot_query_fcl(benchmark, scene, robot, configurations):
    world = FclCollisionWorld(scene, robot)
    qs = [robot.configuration(base, joints) for base, joints in configurations]
    cycle = itertools.cycle(qs)
    benchmark(lambda: world.robot_collisions(next(cycle)))
    info(benchmark, scene, "fcl", "robot_collisions", [bool(world.robot_collisions(q)) for q in qs])


def test_robot_query_pybullet(benchmark, scene, robot, configurations):
    with PyBulletWorld(scene) as world:
        names = robot.joint_names

        def query(base, joints):
            world.set_robot_base(Pose2D(*base))
            world.set_robot_joints(dict(zip(names, joints)))
            return world.robot_collisions()

        cycle = itertools.cycle(configurations)
        benchmark(lambda: query(*next(cycle)))
        info(benchmark, scene, "pybullet", "robot_collisions (with posing)",
             [bool(query(*c)) for c in configurations])

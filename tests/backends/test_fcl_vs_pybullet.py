"""FCL, PyBullet and the pure-Python footprints agree on a seeded corpus of random queries.

Each query is split into (query, object) pairs. A pair within `NEAR` (m) of contact, as FCL
measures it, is excluded: there the engines' tolerances legitimately differ. Every other pair
must get the same answer from every engine and from the sign of the FCL distance. The tallies
are asserted to be large enough for the comparison to mean something.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from envmanip_tamp.backends import BOUNDS, FLOOR
from envmanip_tamp.backends.fcl_collision import FLOOR_PENETRATION, FclCollisionWorld
from envmanip_tamp.backends.pybullet_world import PyBulletWorld
from envmanip_tamp.world.footprint import Footprint, overlaps
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.shapes import Pose2D

NEAR = 0.01
"""Pairs closer than this to contact (m) are not compared."""
SEED = 20040928
SELF_NEAR = 0.001
"""Self-collision pairs within this (m) of the tolerance, as PyBullet measures them, are not compared."""


@dataclass
class Tally:
    """Counts of compared and excluded pairs, and the disagreements found."""

    checked: int = 0
    excluded: int = 0
    colliding: int = 0
    queries_fully_checked: int = 0
    disagreements: list = field(default_factory=list)

    def add(self, query: object, distances: dict[str, float], answers: dict[str, set[str]]) -> None:
        """Compare every engine's answer for each object whose FCL distance is not near 0."""
        near = [name for name, d in distances.items() if abs(d) < NEAR]
        self.excluded += len(near)
        self.queries_fully_checked += not near
        for name, d in distances.items():
            if name in near:
                continue
            self.checked += 1
            self.colliding += d < 0
            votes = {engine: name in hits for engine, hits in answers.items()}
            if set(votes.values()) != {d < 0}:
                self.disagreements.append((query, name, d, votes))


class Footprints:
    """The pure-Python answer: footprints of every object where it stands now."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.shapes = {f.name: f.shape for f in scene.fixed} | {m.name: m.type.shape for m in scene.movable}
        self.poses = {f.name: f.pose for f in scene.fixed} | {m.name: m.pose for m in scene.movable}

    def hits(self, fp: Footprint, skip: str | None = None) -> set[str]:
        found = {name for name, shape in self.shapes.items()
                 if name != skip and overlaps(fp, Footprint.of_shape(shape, self.poses[name]))}
        if not fp.inside_rectangle(*self.scene.bounds):
            found.add(BOUNDS)
        return found


@pytest.fixture(scope="module")
def worlds(clutter_scene, pin_robot):
    with PyBulletWorld(clutter_scene) as bullet:
        yield FclCollisionWorld(clutter_scene, pin_robot), bullet


def random_pose(rng: np.random.Generator, scene: Scene, around: Footprints) -> Pose2D:
    """Half uniform over (a little more than) the bounds, half close to some object."""
    (xmin, ymin), (xmax, ymax) = scene.bounds
    if rng.random() < 0.5:
        x, y = rng.uniform(xmin - 0.3, xmax + 0.3), rng.uniform(ymin - 0.3, ymax + 0.3)
    else:
        centre = around.poses[str(rng.choice(sorted(around.poses)))]
        x, y = centre.x + rng.uniform(-0.9, 0.9), centre.y + rng.uniform(-0.9, 0.9)
    return Pose2D(float(x), float(y), float(rng.uniform(-math.pi, math.pi)))


def alone(name: str, names: list[str]) -> list[str]:
    """What to ignore to measure the distance to ``name`` only (`BOUNDS` included)."""
    return [n for n in [*names, BOUNDS] if n != name]


def test_robot_footprints_agree(worlds, clutter_scene):
    fcl_world, bullet = worlds
    rng = np.random.default_rng(SEED)
    truth = Footprints(clutter_scene)
    names = sorted(truth.shapes)
    tally = Tally()
    try:
        with bullet.saved():
            for i in range(500):
                if i % 125 == 60:  # every engine moves the movable objects somewhere else
                    for obj in clutter_scene.movable:
                        pose = random_pose(rng, clutter_scene, truth)
                        truth.poses[obj.name] = pose
                        fcl_world.set_object_pose(obj.name, pose)
                        bullet.set_object_pose(obj.name, pose)
                pose = random_pose(rng, clutter_scene, truth)
                distances = {name: fcl_world.footprint_clearance(pose, ignore=alone(name, names), signed=True)
                             for name in [*names, BOUNDS]}
                answers = {"fcl": set(fcl_world.footprint_collisions(pose)),
                           "pybullet": set(bullet.footprint_collisions(pose)),
                           "footprint.py": truth.hits(clutter_scene.robot_footprint(pose))}
                tally.add(pose, distances, answers)
                if all(abs(d) >= NEAR for d in distances.values()):
                    expected = bool(answers["footprint.py"])
                    assert fcl_world.footprint_collides(pose) == bullet.footprint_collides(pose) == expected
    finally:
        for obj in clutter_scene.movable:
            fcl_world.set_object_pose(obj.name, obj.pose)
    assert tally.disagreements == []
    assert tally.checked > 4000 and tally.colliding > 250 and tally.excluded > 5, tally


def test_object_footprints_agree(worlds, clutter_scene):
    fcl_world, bullet = worlds
    rng = np.random.default_rng(SEED + 1)
    truth = Footprints(clutter_scene)
    names = sorted(truth.shapes)
    movables = [m.name for m in clutter_scene.movable]
    tally = Tally()
    for _ in range(300):
        moved = str(rng.choice(movables))
        pose = random_pose(rng, clutter_scene, truth)
        others = [n for n in names if n != moved]
        distances = {name: fcl_world.object_footprint_clearance(moved, pose, ignore=alone(name, others),
                                                              signed=True)
                     for name in [*others, BOUNDS]}
        answers = {"fcl": set(fcl_world.object_footprint_collisions(moved, pose)),
                   "pybullet": set(bullet.object_collisions(moved, pose)),
                   "footprint.py": truth.hits(Footprint.of_shape(truth.shapes[moved], pose), skip=moved)}
        tally.add((moved, pose), distances, answers)
    assert tally.disagreements == []
    assert tally.checked > 2500 and tally.colliding > 150, tally


def random_configuration(rng: np.random.Generator, scene: Scene, robot) -> tuple[Pose2D, dict[str, float]]:
    """The robot near a random object, roughly facing it, joints uniform within their limits
    (legs left in the nominal posture half of the time)."""
    objects = [(f.shape, f.pose) for f in scene.fixed] + [(m.type.shape, m.pose) for m in scene.movable]
    shape, centre = objects[rng.integers(len(objects))]
    angle = rng.uniform(-math.pi, math.pi)
    reach = shape.footprint_radius() + rng.uniform(0.05, 0.7)
    base = Pose2D(centre.x + reach * math.cos(angle), centre.y + reach * math.sin(angle),
                  angle + math.pi + rng.uniform(-0.8, 0.8))
    lower, upper = robot.joint_limits()
    joints = dict(zip(robot.joint_names, (float(v) for v in rng.uniform(lower, upper))))
    if rng.random() < 0.5:
        joints |= {n: v for n, v in scene.robot.nominal_posture.items() if "LEG" in n}
    return base, joints


def posed(bullet: PyBulletWorld, rng: np.random.Generator, scene: Scene, robot, count: int):
    """``count`` random configurations (`random_configuration`) as (base, joints, pinocchio
    configuration), the PyBullet robot posed at each in turn."""
    for _ in range(count):
        base, joints = random_configuration(rng, scene, robot)
        bullet.set_robot_base(base)
        bullet.set_robot_joints(joints)
        yield base, joints, robot.configuration(base.as_tuple(), joints)


def test_robot_collisions_agree_in_3d(worlds, clutter_scene, pin_robot):
    fcl_world, bullet = worlds
    rng = np.random.default_rng(SEED + 2)
    names = [f.name for f in clutter_scene.fixed] + [m.name for m in clutter_scene.movable]
    tally = Tally()
    with bullet.saved():
        for base, joints, q in posed(bullet, rng, clutter_scene, pin_robot, 400):
            distances = {name: fcl_world.robot_object_distance(q, name) for name in names}
            distances[FLOOR] = fcl_world.robot_lowest_z(q) + FLOOR_PENETRATION
            answers = {"fcl": set(fcl_world.robot_collisions(q)),
                       "pybullet": {c.body_b for c in bullet.robot_collisions()}}
            tally.add((base, joints), distances, answers)
    assert tally.disagreements == []
    assert tally.checked > 3500 and tally.colliding > 150 and tally.excluded > 30, tally


def test_self_collisions_agree_and_both_find_deep_crossings(worlds, clutter_scene, pin_robot):
    """FCL's self-collision test (the planner's and the validator's) tests the pairs PyBullet's
    does and answers as PyBullet measures them: every pair deeper or shallower than the
    tolerance by more than `SELF_NEAR` (PyBullet's signed distance, asked within 5 cm) gets the
    same answer. Deep crossings count: asked for distance 0, PyBullet used to miss them."""
    fcl_world, bullet = worlds
    assert fcl_world.self_collision_pairs() == sorted(
        tuple(sorted((bullet._link_names[a], bullet._link_names[b]))) for a, b in bullet._self_pairs)
    index = {name: link for link, name in bullet._link_names.items()}
    rng = np.random.default_rng(SEED + 3)
    checked = deep = excluded = 0
    disagreements = []
    with bullet.saved():
        for _, _, q in posed(bullet, rng, clutter_scene, pin_robot, 300):
            found = set(fcl_world.robot_self_collisions(q))
            reported = {tuple(sorted((c.link_a, c.link_b))) for c in bullet.self_collisions()}
            for pair in fcl_world.self_collision_pairs():
                points = bullet._client.getClosestPoints(bullet._robot, bullet._robot, 0.05,
                                                         linkIndexA=index[pair[0]], linkIndexB=index[pair[1]])
                depth = min((p[8] for p in points), default=0.05)
                if abs(depth + bullet.tolerance) < SELF_NEAR:
                    excluded += 1
                    continue
                checked += 1
                deep += depth < -0.02
                expected = depth < -bullet.tolerance
                if (pair in found) != expected or (pair in reported) != expected:
                    disagreements.append((pair, depth, pair in found, pair in reported))
    assert disagreements == []
    assert checked > 30000 and deep > 100 and excluded < checked / 100, (checked, deep, excluded)

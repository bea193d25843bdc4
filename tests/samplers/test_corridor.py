"""The robot's swept corridor along a walking path: agreement with brute-force footprint
checks, containment of the swept floor, and the path-collides test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envmanip_tamp.samplers.corridor import Corridor, sample_path_collides, shape_overlaps
from envmanip_tamp.samplers.walking_path import (
    FootprintWalkingWorld,
    WalkingCache,
    WalkingPath,
    sample_walking_path,
)
from envmanip_tamp.world.footprint import Footprint, overlaps, separation
from envmanip_tamp.world.shapes import Box, Cylinder, Pose2D

FOOT = (0.36, 0.62)
PATH = np.array([[1.0, 1.0, 0.0], [3.0, 2.0, 1.0], [4.0, 4.0, -2.5], [2.0, 5.0, 3.0], [2.0, 5.0, -1.0]])


def random_footprint(rng) -> Footprint:
    x, y = rng.uniform(0.0, 5.0), rng.uniform(0.0, 6.0)
    if rng.random() < 0.4:
        return Footprint.disk(x, y, rng.uniform(0.02, 0.5))
    return Footprint.of_shape(Box((*rng.uniform(0.02, 1.0, 2), 1.0)), Pose2D(x, y, rng.uniform(-4, 4)))


@pytest.mark.parametrize("margin", [0.0, 0.1])
def test_overlap_agrees_with_brute_force_footprint_checks(margin):
    corridor = Corridor.along(PATH, FOOT, margin_m=margin, step_m=0.06)
    rects = corridor.footprints()
    assert len(rects) == len(corridor) > 100
    rng = np.random.default_rng(int(margin * 10))
    hits = 0
    for _ in range(300):
        fp = random_footprint(rng)
        exact = np.array([separation(fp, r) for r in rects])
        brute = np.flatnonzero(exact < -1e-3).tolist()
        assert bool(brute) == any(overlaps(fp, r) for r in rects)
        assert corridor.overlapping(fp).tolist() == brute
        assert corridor.overlaps(fp) == bool(brute)
        hits += bool(brute)
        seps = corridor.separations(fp)
        finite = np.isfinite(seps)
        assert np.allclose(seps[finite], exact[finite], atol=1e-9)
        assert np.all(exact[~finite] > 0)
    assert 40 < hits < 280


def test_the_corridor_contains_the_swept_floor_grown_by_its_margin():
    margin = 0.05
    corridor = Corridor.along(PATH, FOOT, margin_m=margin)
    rng = np.random.default_rng(1)
    half = np.array(FOOT) / 2.0
    for _ in range(2000):
        k = rng.integers(len(PATH) - 1)
        p, q = PATH[k], PATH[k + 1]
        t = rng.random()
        dyaw = (q[2] - p[2] + math.pi) % (2 * math.pi) - math.pi
        pose = Pose2D(p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * dyaw)
        local = rng.uniform(-half - margin, half + margin)
        point = pose.transform_points(local[None, :])[0]
        # a 2 mm disk at a point swept within the margin overlaps the corridor by more than 1 mm
        assert corridor.overlaps(Footprint.disk(point[0], point[1], 0.002))


def test_far_objects_do_not_touch_and_merging_corridors():
    a = Corridor.along(PATH[:2], FOOT)
    b = Corridor.along(PATH[3:], FOOT)
    merged = Corridor.merged([a, b])
    assert len(merged) == len(a) + len(b)
    on_b = Footprint.disk(2.0, 5.0, 0.1)
    assert not a.overlaps(on_b) and b.overlaps(on_b) and merged.overlaps(on_b)
    assert merged.bounds()[3] > 5.0
    with pytest.raises(ValueError):
        Corridor.merged([a, Corridor.along(PATH[:2], FOOT, margin_m=0.1)])
    outcome = sample_path_collides(a, Footprint.disk(9.0, 9.0, 0.2))
    assert outcome.ok and outcome.value is False
    assert sample_path_collides(merged, on_b).value is True


def test_touching_is_not_colliding():
    corridor = Corridor.along(np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), FOOT, step_m=0.02)
    edge = FOOT[1] / 2.0 + 0.01  # the corridor is grown by step / 2 = 1 cm
    assert not corridor.overlaps(Footprint.disk(1.0, edge + 0.2, 0.2))
    assert corridor.overlaps(Footprint.disk(1.0, edge + 0.2 - 0.01, 0.2))


def test_a_displaced_object_off_the_corridor_keeps_the_path_valid():
    # the paper's use (VII-A): a walking path found with a box ignored; places for the box
    # that miss the corridor leave the path collision-free, places on it do not
    world = FootprintWalkingWorld(((0, 0), (6, 3)), FOOT, {
        "wall_s": Footprint.of_shape(Box((0.1, 1.1, 1.0)), Pose2D(3.0, 0.55, 0.0)),
        "wall_n": Footprint.of_shape(Box((0.1, 1.1, 1.0)), Pose2D(3.0, 2.45, 0.0)),
        "box": Footprint.of_shape(Box((0.5, 0.5, 1.0)), Pose2D(3.0, 1.5, 0.0)),
    })
    out = sample_walking_path(world, Pose2D(1.0, 1.5, 0.0), Pose2D(5.0, 1.5, 0.0),
                              rng=np.random.default_rng(0), ignore=("box",), cache=WalkingCache())
    assert out.ok
    path: WalkingPath = out.value
    corridor = Corridor.along(path, FOOT)
    rng = np.random.default_rng(2)
    for _ in range(200):
        place = Pose2D(rng.uniform(0.3, 5.7), rng.uniform(0.3, 2.7), rng.uniform(-3, 3))
        fp = Footprint.of_shape(Box((0.5, 0.5, 1.0)), place)
        if corridor.overlaps(fp):
            continue
        moved = FootprintWalkingWorld(world.bounds, FOOT, {**world.obstacles, "box": fp})
        for p in Corridor.along(path, FOOT, step_m=0.01).poses:
            assert not moved.footprint_collides(Pose2D(*p))


@pytest.mark.parametrize("shape", [Box((0.45, 0.45, 0.9)), Box((0.4, 0.3, 0.3)), Cylinder(0.17, 0.4)],
                         ids=["chair", "box", "trash-box"])
def test_vectorised_overlaps_of_many_poses_agree_with_one_footprint_at_a_time(shape):
    corridor = Corridor.along(np.array([[0.0, 0.0, 0.0], [2.0, 1.0, 0.5], [3.0, 3.0, 1.5], [1.0, 4.0, 3.0]]),
                              (0.36, 0.62))
    rng = np.random.default_rng(3)
    poses = np.column_stack([rng.uniform(-1, 4, 3000), rng.uniform(-1, 5, 3000), rng.uniform(-3, 3, 3000)])
    fast = shape_overlaps(corridor, shape, poses)
    slow = [corridor.overlaps(Footprint.of_shape(shape, Pose2D(*p))) for p in poses]
    assert fast.tolist() == slow and 0 < fast.sum() < len(poses)

"""The walks' lower bounds: exact on hand-computed cases, never above a valid path, and the
plan's walk efficiency from them."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.plan.model import DisplaceStep, GraspStep, Plan, ReleaseStep, WalkStep
from envmanip_tamp.plan.walk_bound import (
    ARC_SAGITTA_M,
    MIN_BOUND_M,
    RADIUS_SLACK_M,
    WalkBound,
    WalkEfficiency,
    disc_shortest_path,
    inflated_polygon,
    inscribed_radius,
    walk_efficiency,
)
from envmanip_tamp.samplers.clearance import signed_distance
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import DOMAIN

R = 0.18
"""HRP-2's inscribed radius: half of its 0.36 m x 0.62 m walking footprint."""


def scene_of(tmp_path, fixed: str = "", movable: str = "", start=(1.0, 1.0), goal=(5.0, 5.0)):
    text = f"""format: envmanip-scene/1
name: hand
bounds: [[0.0, 0.0], [6.0, 6.0]]
robot: {{model: hrp2, start: [{start[0]}, {start[1]}, 0.0]}}
goal: [{goal[0]}, {goal[1]}]
fixed:
{fixed or "  - {name: post, shape: cylinder, radius: 0.1, height: 1.0, pose: [5.7, 0.3, 0.0]}"}
{movable}
"""
    path = tmp_path / "hand.yaml"
    path.write_text(text)
    return load_inputs(DOMAIN, path).scene


def plan_of(*steps, displaced=()) -> Plan:
    return Plan(status="solved", scene="hand", domain="envmanip", strategy="task-graph", cost="distance",
                seed=0, displaced=displaced, joint_names=("J0",), steps=steps)


def length(points) -> float:
    xy = np.asarray(points, dtype=float)[:, :2]
    return float(np.hypot(*np.diff(xy, axis=0).T).sum())


def test_the_disc_is_inscribed_in_the_robots_footprint(tmp_path):
    scene = scene_of(tmp_path)
    assert scene.robot.footprint == (0.36, 0.62)
    assert inscribed_radius(scene.robot.footprint) == pytest.approx(R)


@pytest.mark.parametrize("fp", [
    Footprint.rectangle(Pose2D(1.0, 2.0, 0.4), 1.2, 0.6),
    Footprint.rectangle(Pose2D(-1.0, 0.5, 0.0), 10.0, 0.1),
    Footprint.disk(0.3, -0.2, 0.17),
], ids=["table", "wall", "trash_box"])
def test_the_grown_polygon_is_inscribed_in_the_grown_obstacle(fp):
    poly = inflated_polygon(fp, R)
    assert np.allclose(signed_distance(fp, poly), R, atol=1e-9)  # every vertex on the grown boundary
    edges = np.roll(poly, -1, axis=0) - poly
    turns = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
    assert np.all(turns > 0)  # convex, counter-clockwise
    t = np.linspace(0.0, 1.0, 11)[1:-1]
    points = (poly[:, None, :] + t[None, :, None] * edges[:, None, :]).reshape(-1, 2)
    inside = signed_distance(fp, points)
    assert np.all(inside <= R + 1e-9) and np.all(inside >= R - ARC_SAGITTA_M - 1e-9)  # edges inside, close


def test_a_straight_free_walk_has_efficiency_one(tmp_path):
    scene = scene_of(tmp_path)
    walk = WalkStep("(walk q0 q1)", [(1.0, 1.0, 0.0), (3.0, 2.0, 0.5), (5.0, 3.0, 0.0)])
    result = walk_efficiency(plan_of(walk), scene)
    (one,) = result.walks
    assert one.bound_m == pytest.approx(math.hypot(4.0, 2.0))
    assert result.efficiency == pytest.approx(1.0, rel=0.01)
    assert result.worst == pytest.approx(1.0, rel=0.01)


WALL = "  - {name: wall, shape: box, size: [4.0, 0.1, 2.0], pose: [2.0, 3.0, 0.0]}"
"""A wall from x = 0 to x = 4 at y = 3 (0.1 m thick); the way round is past x = 4."""


def taut_round_the_wall_end(a, b, r: float) -> float:
    """The taut string from ``a`` (below the wall) to ``b`` (above it) round the wall's end
    grown by ``r``: tangent to the arc at the corner (4, 2.95), along x = 4 + r up to y = 3.05,
    round the arc at (4, 3.05), tangent to ``b``."""

    def half(p, corner, sign):
        rel = np.subtract(p, corner)
        dist = float(np.hypot(*rel))
        tangent = math.sqrt(dist * dist - r * r)
        # the tangent point's angle (seen from the corner) on the side of +x
        touch = math.atan2(rel[1], rel[0]) + sign * math.acos(r / dist)
        return tangent + r * abs(touch)  # then round the arc to the direction +x (angle 0)

    return half(a, (4.0, 2.95), 1.0) + 0.1 + half(b, (4.0, 3.05), -1.0)


def test_a_walk_round_a_wall_end_is_bounded_by_the_taut_string(tmp_path):
    scene = scene_of(tmp_path, fixed=WALL, goal=(1.0, 5.0))
    walked = [(1.0, 1.0, 0.0), (4.3, 2.5, 0.0), (4.3, 3.5, 0.0), (1.0, 5.0, 0.0)]
    result = walk_efficiency(plan_of(WalkStep("(walk q0 q1)", walked)), scene)
    (one,) = result.walks
    exact = taut_round_the_wall_end((1.0, 1.0), (1.0, 5.0), R)
    assert one.bound_m <= exact  # a lower bound
    assert one.bound_m == pytest.approx(exact, rel=0.02)
    assert one.bound_m == pytest.approx(taut_round_the_wall_end((1.0, 1.0), (1.0, 5.0), R - RADIUS_SLACK_M),
                                        abs=5e-3)  # within the inscribed polygons' chords
    assert one.walked_m == pytest.approx(length(walked))
    assert result.efficiency == pytest.approx(length(walked) / one.bound_m)


CHAIR = "movable:\n  - {name: chair_1, type: chair, pose: [3.0, 2.0, 0.0]}"


def test_the_carried_object_is_left_out_and_a_moved_one_stands_where_it_was_put(tmp_path):
    scene = scene_of(tmp_path, movable=CHAIR, start=(1.0, 2.0), goal=(1.0, 2.0))
    there = [(1.0, 2.0, 0.0), (1.0, 3.0, 0.0), (5.0, 3.0, 0.0), (5.0, 2.0, 0.0)]  # round the chair
    carry = [(5.0, 2.0, 0.0), (1.0, 2.0, 0.0)]  # straight through where the chair stands
    back = [(1.0, 2.0, 0.0), (1.0, 1.0, 0.0), (5.0, 1.0, 0.0), (5.0, 2.0, 0.0)]
    plan = plan_of(
        WalkStep("(walk q0 q1)", there),
        GraspStep("(grasp chair_1)", "chair_1", (5.0, 2.0, 0.0), [(0.0,)]),
        DisplaceStep("(displace chair_1)", "chair_1", (3.0, 2.0, 0.0), (3.5, 2.0, 0.0), carry,
                     [(3.0, 2.0, 0.0), (3.5, 2.0, 0.0)], [(0.0,)]),
        ReleaseStep("(release chair_1)", "chair_1", [(0.0,)]),
        WalkStep("(walk q1 q2)", back),
        displaced=("chair_1",),
    )
    first, carried, last = walk_efficiency(plan, scene).walks
    assert (first.step, carried.step, last.step) == (0, 2, 4)
    assert carried.bound_m == pytest.approx(4.0)  # the chair being displaced is no obstacle
    assert first.bound_m > 4.05 and last.bound_m > 4.05  # the chair blocks the line, before and after
    # after the displacement it stands at x = 3.5: the way round it is where it now is
    chair_then = Footprint.rectangle(Pose2D(3.5, 2.0), 0.45, 0.45)
    chair_before = Footprint.rectangle(Pose2D(3.0, 2.0), 0.45, 0.45)
    a, b = np.array([5.0, 2.0]), np.array([1.0, 2.0])
    then = [inflated_polygon(chair_then, R - RADIUS_SLACK_M)]
    before = [inflated_polygon(chair_before, R - RADIUS_SLACK_M)]
    assert last.bound_m == pytest.approx(disc_shortest_path(then, a, b), abs=1e-6)
    assert first.bound_m == pytest.approx(disc_shortest_path(before, b, a), abs=1e-6)


def test_the_worst_walk_leaves_out_walks_too_short_to_say_anything():
    walks = WalkEfficiency((WalkBound(0, 2.2, 2.0), WalkBound(2, 0.5, 0.01), WalkBound(4, 3.0, 2.0)))
    assert walks.efficiency == pytest.approx(5.7 / 4.01)
    assert walks.worst == pytest.approx(1.5)  # not 50, the turn on the spot
    assert WalkBound(1, 0.3, MIN_BOUND_M / 2).ratio is None
    assert WalkEfficiency((WalkBound(0, 0.0, 0.0),)).efficiency is None
    assert WalkEfficiency(()).worst is None


def random_obstacles(rng, count: int, keep_clear=None):
    """Random boxes and disks in a 5 m x 5 m room, those within ``R`` of the (N, 2) points
    ``keep_clear`` dropped."""
    out = []
    for _ in range(count):
        c = rng.uniform(0.3, 4.7, 2)
        if rng.random() < 0.4:
            fp = Footprint.disk(c[0], c[1], rng.uniform(0.05, 0.4))
        else:
            fp = Footprint.rectangle(Pose2D(c[0], c[1], rng.uniform(-3.0, 3.0)), rng.uniform(0.05, 1.5),
                                     rng.uniform(0.05, 0.8))
        if keep_clear is None or signed_distance(fp, keep_clear).min() >= R:
            out.append(fp)
    return out


def dense(points, step=0.005) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    pieces = [np.linspace(p, q, max(2, int(np.hypot(*(q - p)) / step) + 1))
              for p, q in itertools.pairwise(points)]
    return np.concatenate(pieces)


@pytest.mark.parametrize("seed", range(12))
def test_the_bound_is_never_above_a_valid_path_nor_below_the_straight_line(seed):
    rng = np.random.default_rng(seed)
    corners = rng.uniform(0.5, 4.5, (4, 2))  # a valid path: a polyline kept clear of every obstacle
    obstacles = random_obstacles(rng, 25, keep_clear=dense(corners))
    polygons = [inflated_polygon(fp, R) for fp in obstacles]
    bound = disc_shortest_path(polygons, corners[0], corners[-1])
    assert bound is not None
    straight = float(np.hypot(*(corners[-1] - corners[0])))
    assert straight - 1e-9 <= bound <= length(corners) + 1e-9
    segment = dense(corners[[0, -1]])
    if all(signed_distance(fp, segment).min() >= R for fp in obstacles):  # the straight walk is valid
        assert bound == pytest.approx(straight, abs=1e-9)
    else:
        assert bound > straight


def test_a_wall_without_a_way_round_has_no_path_and_a_point_walk_no_length():
    wall = Footprint.rectangle(Pose2D(3.0, 3.0), 6.0, 0.1)
    limits = ((R, R), (6.0 - R, 6.0 - R))
    assert disc_shortest_path([inflated_polygon(wall, R)], (1.0, 1.0), (1.0, 5.0), limits=limits) is None
    assert disc_shortest_path([inflated_polygon(wall, R)], (1.0, 1.0), (1.0, 1.0)) == 0.0
    assert disc_shortest_path([], (1.0, 1.0), (4.0, 5.0)) == pytest.approx(5.0)

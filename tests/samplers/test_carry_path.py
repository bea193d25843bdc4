"""Carrying walks: the configuration grid of the robot holding an object, and the carry planner.

Soundness against exact geometry (a free cell of the carrying body's conservative grid is
collision-free for the robot and the object anywhere inside it), agreement with the walking
rectangle's own grid, and paths that are valid, reach the end pose exactly and are short.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from envmanip_tamp.samplers.carry_path import (
    carry_lattice_path,
    carrying_body,
    path_length,
    plan_carry_path,
    segment_valid,
)
from envmanip_tamp.samplers.cspace_grid import build_grid
from envmanip_tamp.samplers.floor_raster import Body, GridSpec, footprint_kernel
from envmanip_tamp.world.footprint import Footprint, separation
from envmanip_tamp.world.shapes import Box, Cylinder, Pose2D
from tests.samplers.footprints import FOOT, box

BOUNDS = ((0.0, 0.0), (4.0, 3.0))
SPEC = GridSpec(0.04, 32, BOUNDS[0], BOUNDS[1])
GRIP = Pose2D(0.45, 0.0, 0.0)
"""Where the robot holds the object in its base frame (in front, as a grasp does)."""
CHAIR = Box((0.4, 0.4, 0.8))


def world_parts(body_parts, pose: Pose2D) -> list[Footprint]:
    out = []
    for fp in body_parts:
        centre = tuple(pose.transform_points(np.array([fp.centre]))[0])
        out.append(Footprint(centre, radius=fp.radius) if fp.vertices is None
                   else Footprint(centre, pose.transform_points(fp.vertices)))
    return out


def body_clearance(body: Body, obstacles, pose: Pose2D) -> float:
    (x0, y0), (x1, y1) = BOUNDS
    worst = math.inf
    for fp in world_parts(body.parts, pose):
        xmin, ymin, xmax, ymax = fp.bounds()
        worst = min(worst, xmin - x0, ymin - y0, x1 - xmax, y1 - ymax, *(separation(fp, o) for o in obstacles))
    return worst


def exact_validity(body: Body, obstacles):
    return lambda x, y, t: body_clearance(body, obstacles, Pose2D(x, y, t)) >= 0.0


def test_a_body_of_the_walking_rectangle_alone_rasterises_as_the_rectangle():
    body = Body((Footprint.rectangle(Pose2D(0.0, 0.0, 0.0), *FOOT),))
    assert body.radius == pytest.approx(math.hypot(*FOOT) / 2.0)
    for h in (0, 3, 11):
        exact = footprint_kernel(FOOT, SPEC, h, 0.0, False)
        assert np.array_equal(body.kernel(SPEC, h, 0.0, False), exact)
        # inflated and turned through the bin: mitred corners cover the rounded inflation
        rounded = footprint_kernel(FOOT, SPEC, h, 0.05, True)
        mitred = body.kernel(SPEC, h, 0.05, True)
        assert mitred.shape == rounded.shape and not (rounded & ~mitred).any()
        assert mitred.sum() <= rounded.sum() * 1.15


LEANING = Footprint((0.3, 0.0), np.array([[0.72, -0.1], [0.72, 0.1], [0.5, 0.45], [0.0, 0.5], [-0.2, 0.3],
                                          [-0.25, -0.2], [0.0, -0.5], [0.5, -0.45]]))
"""A holding posture's floor silhouette reaching 0.72 m ahead (the planner's octagon)."""


@pytest.mark.parametrize("shape, leaning", [(CHAIR, False), (Cylinder(0.2, 0.6), False), (CHAIR, True)],
                         ids=["box", "cylinder", "box-leaning"])
def test_free_cells_of_the_carrying_grid_are_free_everywhere_inside(shape, leaning):
    rng = np.random.default_rng(1)
    obstacles = [box(1.2, 1.0, 0.3, 0.8, 0.4), Footprint.disk(2.8, 2.0, 0.25), box(2.2, 0.5, 0.6, 0.2, -0.2)]
    body = carrying_body(FOOT, shape, GRIP)
    if leaning:  # the far-reaching part's turn through a bin is one polygon, grown by its arcs' sagitta
        body = Body((*body.parts, LEANING))
    grid = build_grid(obstacles, SPEC, FOOT, body=body)
    free = np.argwhere(grid.free)
    assert 1000 < len(free) < grid.free.size
    half = SPEC.resolution / 2.0
    for h, ix, iy in free[rng.choice(len(free), 400, replace=False)]:
        c = SPEC.pose_of(h, ix, iy)
        pose = Pose2D(c.x + rng.uniform(-half, half), c.y + rng.uniform(-half, half),
                      c.yaw + rng.uniform(-0.5, 0.5) * SPEC.heading_step)
        assert body_clearance(body, obstacles, pose) >= -1e-9, (h, ix, iy)


def test_the_carrying_body_needs_all_heading_bins():
    # the robot with an object in front is not the same turned by pi (the rectangle alone is)
    body = carrying_body(FOOT, CHAIR, GRIP)
    grid = build_grid([box(2.0, 1.5, 0.4, 0.4, 0.0)], SPEC, FOOT, body=body)
    assert not np.array_equal(grid.free[:16], grid.free[16:])


def corridor_world():
    """A corridor bend (1.1 m along x, 1.0 m down y): the robot holding a chair in front turns
    round the corner."""
    return [box(1.5, 2.2, 3.0, 0.2, 0.0), box(1.0, 0.9, 2.0, 0.2, 0.0), box(3.1, 1.3, 0.2, 2.6, 0.0)]


def test_a_carry_round_a_corner_is_valid_exact_at_both_ends_and_short():
    obstacles = corridor_world()
    body = carrying_body(FOOT, CHAIR, GRIP)
    valid = exact_validity(body, obstacles)
    a, b = Pose2D(0.6, 1.55, 0.0), Pose2D(2.5, 0.9, -math.pi / 2)
    assert valid(*a.as_tuple()) and valid(*b.as_tuple())
    path = carry_lattice_path(obstacles, BOUNDS, body, a, b, BOUNDS, valid)
    assert path is not None
    assert path[0] == a and path[-1] == b
    assert all(segment_valid(valid, p.as_tuple(), q.as_tuple(), body.radius) for p, q in itertools.pairwise(path))
    # the corner is cut: shorter than going to the corner's far end and back
    assert path_length(path) < a.distance_to(Pose2D(2.5, 1.55, 0.0)) + 0.65


@pytest.mark.slow  # OMPL's 14 000 exact checks in pure Python: a few seconds
def test_a_blocked_carry_falls_back_to_ompl_and_then_fails_cleanly():
    # the corridor closed by a wall: no lattice path, OMPL finds none within its checks either
    obstacles = [*corridor_world(), box(1.6, 1.55, 0.2, 0.9, 0.0)]
    body = carrying_body(FOOT, CHAIR, GRIP)
    valid = exact_validity(body, obstacles)
    a, b = Pose2D(0.6, 1.55, 0.0), Pose2D(2.5, 0.9, -math.pi / 2)
    assert carry_lattice_path(obstacles, BOUNDS, body, a, b, BOUNDS, valid) is None
    assert plan_carry_path(obstacles, BOUNDS, body, a, b, BOUNDS, valid) is None


def test_a_carry_asked_after_its_deadline_returns_none_at_once():
    body = carrying_body(FOOT, CHAIR, GRIP)
    valid = exact_validity(body, [])
    assert plan_carry_path([], BOUNDS, body, Pose2D(1, 1, 0), Pose2D(2, 1, 0), BOUNDS, valid, deadline=0.0) is None


def test_the_carry_planner_is_deterministic():
    obstacles = corridor_world()
    body = carrying_body(FOOT, CHAIR, GRIP)
    valid = exact_validity(body, obstacles)
    a, b = Pose2D(0.6, 1.55, 0.0), Pose2D(2.5, 0.9, -math.pi / 2)
    first = plan_carry_path(obstacles, BOUNDS, body, a, b, BOUNDS, valid)
    second = plan_carry_path(obstacles, BOUNDS, body, a, b, BOUNDS, valid)
    assert first is not None and first == second

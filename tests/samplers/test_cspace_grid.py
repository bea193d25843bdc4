"""The configuration grid of the walking footprint, and the clearance field.

Soundness is tested against exact geometry: a conservative free cell is collision-free
anywhere inside it and moves between free neighbours are too; every pose with the stated
clearance lies in an optimistic free cell; a conservative grid path exists only where the
planner finds a path, and an optimistic disconnection only where no path exists.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from scipy import ndimage

from envmanip_tamp.samplers.base import TimeLimitReached
from envmanip_tamp.samplers.clearance import FootprintFilter, build_clearance_field, signed_distance
from envmanip_tamp.samplers.cspace_grid import build_grid
from envmanip_tamp.samplers.floor_raster import GridSpec, rasterise
from envmanip_tamp.samplers.grid_labels import _label_pairs, _label_structure, _union_roots, label_wrapped
from envmanip_tamp.samplers.walking_path import (
    FootprintWalkingWorld,
    WalkingCache,
    densify,
    path_exists_proof,
    sample_walking_path,
)
from envmanip_tamp.world.footprint import Footprint, separation
from envmanip_tamp.world.shapes import Pose2D
from tests.samplers.footprints import FOOT, box

RADIUS = math.hypot(*FOOT) / 2.0




def clutter(seed: int, n: int = 8, size=(4.0, 3.0)) -> list[Footprint]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x, y = rng.uniform(0.3, size[0] - 0.3), rng.uniform(0.3, size[1] - 0.3)
        if rng.random() < 0.3:
            out.append(Footprint.disk(x, y, rng.uniform(0.05, 0.3)))
        else:
            out.append(box(x, y, rng.uniform(0.05, 0.9), rng.uniform(0.05, 0.9), rng.uniform(-3, 3)))
    return out


def clearance(obstacles, bounds, pose: Pose2D) -> float:
    fp = Footprint.rectangle(pose, *FOOT)
    (x0, y0), (x1, y1) = bounds
    xmin, ymin, xmax, ymax = fp.bounds()
    return min([xmin - x0, ymin - y0, x1 - xmax, y1 - ymax] + [separation(fp, o) for o in obstacles])


def random_pose_in_cell(spec: GridSpec, h: int, ix: int, iy: int, rng) -> Pose2D:
    c = spec.pose_of(h, ix, iy)
    half = spec.resolution / 2.0
    return Pose2D(c.x + rng.uniform(-half, half), c.y + rng.uniform(-half, half),
                  c.yaw + rng.uniform(-0.5, 0.5) * spec.heading_step)


BOUNDS = ((0.0, 0.0), (4.0, 3.0))
SPEC = GridSpec(0.04, 32, BOUNDS[0], BOUNDS[1])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_conservative_free_cells_are_free_everywhere_inside(seed):
    obstacles = clutter(seed)
    grid = build_grid(obstacles, SPEC, FOOT, mode="conservative")
    rng = np.random.default_rng(seed)
    free = np.argwhere(grid.free)
    assert len(free) > 1000
    for h, ix, iy in free[rng.choice(len(free), 400, replace=False)]:
        pose = random_pose_in_cell(SPEC, h, ix, iy, rng)
        assert clearance(obstacles, BOUNDS, pose) >= -1e-9, (h, ix, iy)


@pytest.mark.parametrize("seed", [0, 1])
def test_conservative_moves_between_free_neighbours_are_free(seed):
    obstacles = clutter(seed)
    grid = build_grid(obstacles, SPEC, FOOT, mode="conservative")
    rng = np.random.default_rng(seed)
    checked = 0
    free = np.argwhere(grid.free)
    for h, ix, iy in free[rng.choice(len(free), 700, replace=False)]:
        dh, dx, dy = [(0, 1, 0), (0, 1, 1), (0, 0, 1), (0, -1, 1), (1, 0, 0)][rng.integers(5)]
        h2, ix2, iy2 = (h + dh) % SPEC.headings, ix + dx, iy + dy
        if not (0 <= ix2 < SPEC.shape[0] and 0 <= iy2 < SPEC.shape[1]) or not grid.free[h2, ix2, iy2]:
            continue
        a, b = SPEC.pose_of(h, ix, iy), SPEC.pose_of(h2, ix2, iy2)
        for p in densify(np.array([a.as_tuple(), b.as_tuple()]), 0.008, RADIUS):
            assert clearance(obstacles, BOUNDS, Pose2D(*p)) >= -1e-9
        checked += 1
    assert checked > 100


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_optimistic_grid_contains_every_pose_with_the_stated_clearance(seed):
    obstacles = clutter(seed)
    grid = build_grid(obstacles, SPEC, FOOT, mode="optimistic")
    assert grid.clearance == pytest.approx(0.04 * math.sqrt(2) / 2 + RADIUS * math.pi / 32)
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(3000):
        pose = Pose2D(rng.uniform(0, 4), rng.uniform(0, 3), rng.uniform(-math.pi, math.pi))
        if clearance(obstacles, BOUNDS, pose) >= grid.clearance:
            hits += 1
            assert grid.is_free(pose), pose
    assert hits > 100


def test_bounds_that_are_not_a_multiple_of_the_cell_size():
    # the last column of cells straddles x = 2.01: its centres lie outside the floor
    spec = GridSpec(0.02, 8, (0.0, 0.0), (2.01, 1.0))
    raster = rasterise([], spec, 0.0, bounds=(spec.lower, spec.upper))
    xs, _ = spec.cell_centres()
    assert raster[xs > 2.01].all() and not raster[xs < 2.01].any()
    grid = build_grid([], spec, FOOT, mode="conservative")
    rng = np.random.default_rng(0)
    free = np.argwhere(grid.free)
    for h, ix, iy in free[rng.choice(len(free), 300, replace=False)]:
        pose = random_pose_in_cell(spec, h, ix, iy, rng)
        fp = Footprint.rectangle(pose, *FOOT)
        assert fp.inside_rectangle(spec.lower, spec.upper, 1e-9)


def test_heading_bins_half_a_turn_apart_are_equal_and_match_a_full_build():
    obstacles = clutter(4)
    even = build_grid(obstacles, SPEC, FOOT, mode="optimistic")
    assert np.array_equal(even.free[:16], even.free[16:])
    # with an odd number of bins every bin is computed; compare one bin of each
    odd_spec = GridSpec(0.04, 33, BOUNDS[0], BOUNDS[1])
    odd = build_grid(obstacles, odd_spec, FOOT, mode="optimistic")
    assert odd.free.shape == (33, *SPEC.shape)
    assert np.array_equal(odd.free[0], even.free[0])  # both at heading 0


def test_components_wrap_around_the_headings_and_split_at_walls():
    wall = [box(2.0, 1.5, 0.1, 3.0)]
    grid = build_grid(wall, SPEC, FOOT, mode="optimistic")
    west, east = Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0)
    assert grid.connected(west, Pose2D(1.0, 1.5, math.pi - 0.01))
    assert grid.connected(west, Pose2D(1.0, 1.5, -math.pi / 2))
    assert not grid.connected(west, east)
    labels = grid.components()
    assert len({int(v) for v in np.unique(labels) if v}) == 2
    near = grid.cells_near(1.0, 1.5, 0.1)
    assert near.sum() >= 9 and grid.labels_in(near) == {grid.label_of(west)}


def test_a_thin_heading_wrap_corridor():
    # a corridor passable only by turning through +-pi: walls leave headings near 0 blocked
    free = np.zeros((8, 5, 5), dtype=bool)
    free[7, 0, 0] = free[0, 0, 0] = True
    from envmanip_tamp.samplers.grid_labels import label_wrapped as _label_wrapped

    labels, roots = _label_wrapped(free)
    assert roots[labels[7, 0, 0]] == roots[labels[0, 0, 0]] != 0


# --- grid soundness against the planner ---------------------------------------------------


def gap_world(gap: float) -> FootprintWalkingWorld:
    lo, hi = 1.5 - gap / 2.0, 1.5 + gap / 2.0
    return FootprintWalkingWorld(BOUNDS, FOOT, {"s": box(2.0, lo / 2.0, 0.1, lo),
                                                "n": box(2.0, (hi + 3.0) / 2.0, 0.1, 3.0 - hi)})


@pytest.mark.parametrize("gap", [0.30, 0.50, 0.62, 0.80])
def test_conservative_connection_means_the_planner_finds_a_path(gap):
    world = gap_world(gap)
    start, goal = Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0)
    grid = build_grid(world.obstacle_footprints(), GridSpec(0.02, 64, BOUNDS[0], BOUNDS[1]), FOOT,
                      mode="conservative")
    out = sample_walking_path(world, start, goal, rng=np.random.default_rng(0), cache=WalkingCache())
    if grid.connected(start, goal):
        assert out.ok, out.detail
    proof = path_exists_proof(world, start, goal)
    if proof.no_path:
        assert not out.ok and not grid.connected(start, goal)
    assert grid.connected(start, goal) == (gap >= 0.50)  # the lead's measurement: 0.50 m sideways passes
    assert proof.no_path == (gap < 0.36)


# --- the clearance field and the footprint filter -----------------------------------------


@pytest.mark.parametrize("seed", [0, 1])
def test_clearance_field_bounds_the_exact_distance(seed):
    obstacles = clutter(seed)
    field = build_clearance_field(obstacles, BOUNDS, resolution=0.02)
    rng = np.random.default_rng(seed)
    pts = rng.uniform([-0.3, -0.3], [4.3, 3.3], (4000, 2))
    exact = np.min([signed_distance(o, pts) for o in obstacles], axis=0)
    inside = np.minimum(np.minimum(pts[:, 0] - 0.0, 4.0 - pts[:, 0]), np.minimum(pts[:, 1], 3.0 - pts[:, 1]))
    exact = np.minimum(exact, inside)
    lo, hi = field.clearance_bounds(pts)
    assert np.all(lo <= exact + 1e-9)
    capped = hi < 0.6 - 1e-9
    assert np.all(exact[capped] <= hi[capped] + 1e-9)


def test_signed_distance_of_rectangles_matches_the_general_polygon_formula():
    rng = np.random.default_rng(0)
    for _ in range(20):
        fp = box(*rng.uniform(-1, 1, 2), *rng.uniform(0.05, 2, 2), rng.uniform(-4, 4))
        v = fp.vertices
        five = Footprint(fp.centre, np.concatenate([v[:1], (v[:1] + v[1:2]) / 2, v[1:]]))
        pts = rng.uniform(-3, 3, (300, 2))
        assert np.allclose(signed_distance(fp, pts), signed_distance(five, pts), atol=1e-9)


def test_patch_cache_gives_the_same_field():
    obstacles = clutter(3)
    patches: dict = {}
    a = build_clearance_field(obstacles, BOUNDS, patches=patches)
    b = build_clearance_field(obstacles, BOUNDS, patches=patches)
    c = build_clearance_field(obstacles, BOUNDS)
    assert patches and np.array_equal(a.distance, b.distance) and np.array_equal(a.distance, c.distance)


@pytest.mark.parametrize("seed", [0, 1])
def test_footprint_filter_verdicts_are_certain(seed):
    obstacles = clutter(seed, 12)
    field = build_clearance_field(obstacles, BOUNDS)
    filt = FootprintFilter(field, *FOOT, tolerance=1e-3)
    world = FootprintWalkingWorld(BOUNDS, FOOT, {str(i): o for i, o in enumerate(obstacles)})
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-0.2, 4.2, 5000), rng.uniform(-0.2, 3.2, 5000),
                             rng.uniform(-math.pi, math.pi, 5000)])
    verdict = filt.classify(poses)
    assert (verdict == 1).sum() > 200 and (verdict == 0).sum() > 500
    for pose, v in zip(poses, verdict):
        if v != -1:
            assert world.footprint_collides(Pose2D(*pose)) == (v == 0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_labelling_half_the_headings_of_a_symmetric_grid_gives_the_same_components(seed):
    grid = build_grid(clutter(seed, 10), SPEC, FOOT, mode="optimistic")
    fast_labels, fast_roots = label_wrapped(grid.free)
    full, n = ndimage.label(grid.free, structure=_label_structure())
    slow = _union_roots(n, _label_pairs(full[0], full[-1]))[full]
    fast = fast_roots[fast_labels]
    assert np.array_equal(fast > 0, slow > 0)
    pairs = {(int(a), int(b)) for a, b in zip(fast[fast > 0], slow[slow > 0])}
    assert len(pairs) == len({a for a, _ in pairs}) == len({b for _, b in pairs})  # one-to-one


def test_building_a_grid_past_its_deadline_raises_time_limit_reached():
    with pytest.raises(TimeLimitReached):
        build_grid(clutter(0), SPEC, FOOT, deadline=time.perf_counter() - 1.0)
    with pytest.raises(TimeLimitReached):
        path_exists_proof(FootprintWalkingWorld(BOUNDS, FOOT, {}), Pose2D(0.5, 0.5), Pose2D(3.5, 2.5),
                          deadline=time.perf_counter() - 1.0)

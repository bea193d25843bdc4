"""The complete check on windows of the floor and with a coarse conservative witness, and the
byte-bounded grid cache: each shortcut must give exactly the whole-floor grid's verdict."""

from __future__ import annotations

import numpy as np
import pytest

from envmanip_tamp.samplers import walking_proof as wp
from envmanip_tamp.samplers.cspace_grid import build_grid, window_around
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.walking_path import (
    FootprintWalkingWorld,
    GoalRegion,
    WalkingCache,
    path_exists_proof,
)
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.scene import load_scene
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import REPO, SCENES
from tests.samplers.footprints import FOOT, box

BOUNDS = ((0.0, 0.0), (6.0, 4.0))




def clutter(seed: int, n: int = 10) -> list[Footprint]:
    rng = np.random.default_rng(seed)
    return [box(*rng.uniform([0.3, 0.3], [5.7, 3.7]), *rng.uniform(0.1, 0.6, 2), rng.uniform(-3, 3))
            for _ in range(n)]


@pytest.mark.parametrize("mode", ["optimistic", "conservative"])
@pytest.mark.parametrize("window", [(0, 120, 0, 90), (40, 200, 10, 150), (-5, 20, 180, 400), (100, 300, 0, 200)])
def test_a_window_grid_holds_exactly_the_whole_grids_cells(mode, window):
    spec = GridSpec(0.02, 16, *BOUNDS)
    obstacles = clutter(0)
    whole = build_grid(obstacles, spec, FOOT, mode=mode)
    part = build_grid(obstacles, spec, FOOT, mode=mode, window=window)
    nx, ny = spec.shape
    i0, i1, j0, j1 = max(window[0], 0), min(window[1], nx), max(window[2], 0), min(window[3], ny)
    assert part.free.shape == (16, i1 - i0, j1 - j0) and part.spec.shape == (i1 - i0, j1 - j0)
    assert np.array_equal(part.free, whole.free[:, i0:i1, j0:j1])
    assert part.open_sides == (i0 > 0, i1 < nx, j0 > 0, j1 < ny)
    x, y = part.spec.cell_centres()
    assert np.allclose(x, spec.cell_centres()[0][i0:i1]) and np.allclose(y, spec.cell_centres()[1][j0:j1])


def test_window_around_is_clamped_to_the_grid():
    spec = GridSpec(0.02, 16, *BOUNDS)
    assert window_around(spec, 0.5, 0.5, 1.0) == (0, 76, 0, 76)  # the cell holding x + 1 m too
    assert window_around(spec, 3.0, 2.0, 10.0) == (0, 300, 0, 200)


def _whole_floor_verdict(world, start, goal, ignore=()):
    spec = GridSpec(wp.PROOF_RESOLUTION, wp.PROOF_HEADINGS, *world.bounds)
    grid = build_grid(world.obstacle_footprints(ignore=frozenset(ignore)), spec, world.footprint, mode="optimistic")
    return wp._verdict(grid, start, goal if isinstance(goal, GoalRegion) else wp._as_region(goal),
                       wp.PROOF_END_RADIUS, 0.0)


def _ends(scene, n: int, seed: int):
    rng = np.random.default_rng(seed)
    (x0, y0), (x1, y1) = scene.bounds
    yield scene.start, GoalRegion.of_goal(scene.goal)
    for _ in range(n):
        yield (Pose2D(rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-3.0, 3.0)),
               GoalRegion(rng.uniform(x0, x1), rng.uniform(y0, y1), 0.05, None))


def _scene(name):
    return load_scene(SCENES / name, movable_types={"chair", "trash_box", "box", "table"},
                      geometry_roots=((REPO / "geometry").resolve(),))


@pytest.mark.parametrize("name", ["paper_lab.yaml", "unsolvable.yaml",
                                  *(pytest.param(n, marks=pytest.mark.slow)
                                    for n in ("doorway_chair.yaml", "two_routes.yaml", "future_blocking.yaml",
                                              "non_monotone.yaml", "scaling/clutter_30.yaml"))])
def test_the_windowed_proof_agrees_with_the_whole_floor_proof(name):
    scene = _scene(name)
    world = FootprintWalkingWorld.from_scene(scene)
    everything = tuple(obj.name for obj in scene.movable)
    verdicts = []
    for ignore in ((), everything):
        cache = WalkingCache()
        for start, goal in _ends(scene, 3, len(name)):
            fast = path_exists_proof(world, start, goal, ignore=ignore, cache=cache)
            slow = _whole_floor_verdict(world, start, goal, ignore)
            assert fast.no_path == slow.no_path, (start, goal, ignore, fast.detail, slow.detail)
            assert fast.clearance_m == pytest.approx(slow.clearance_m)
            # and again from the cache
            again = wp._cached_proof(world, start, goal, frozenset(ignore), cache)
            assert again is None or again.no_path == slow.no_path
            verdicts.append(fast.no_path)
    if name == "paper_lab.yaml":
        assert True in verdicts and False in verdicts  # both kinds of verdict were exercised


def test_a_start_shut_in_a_room_is_decided_on_a_window():
    walls = {"w": box(1.0, 5.0, 0.1, 4.2), "e": box(5.0, 5.0, 0.1, 4.2),
             "s": box(3.0, 3.0, 4.1, 0.1), "n": box(3.0, 7.0, 4.1, 0.1)}
    world = FootprintWalkingWorld(((0.0, 0.0), (30.0, 30.0)), FOOT, walls)
    proof = path_exists_proof(world, Pose2D(3.0, 5.0, 0.0), GoalRegion(25.0, 25.0, 0.05, None))
    assert proof.no_path and "window" in proof.detail


def test_a_coarse_conservative_walk_witnesses_a_connection():
    world = FootprintWalkingWorld(((0.0, 0.0), (30.0, 30.0)), FOOT, {"pillar": box(15.0, 15.0, 1.0, 1.0)})
    cache = WalkingCache()
    proof = path_exists_proof(world, Pose2D(2.0, 2.0, 0.0), GoalRegion(28.0, 28.0, 0.05, None), cache=cache)
    assert not proof.no_path and "conservative grid" in proof.detail
    floor = GridSpec(wp.PROOF_RESOLUTION, wp.PROOF_HEADINGS, *world.bounds)
    assert cache.cached_grid(world.obstacle_footprints(), floor, FOOT, "optimistic") is None  # never built


def test_the_grid_cache_is_bounded_by_bytes_least_recently_used_first():
    spec = GridSpec(0.02, 16, *BOUNDS)
    one = build_grid([], spec, FOOT, mode="optimistic").nbytes
    cache = WalkingCache(max_grid_bytes=int(2.5 * one))
    sets = [clutter(seed, 3) for seed in range(4)]
    grids = [cache.grid(s, spec, FOOT, "optimistic") for s in sets[:2]]
    assert cache.grid(sets[0], spec, FOOT, "optimistic") is grids[0]  # a hit: now the most recent
    cache.grid(sets[2], spec, FOOT, "optimistic")
    assert cache.cached_grid(sets[1], spec, FOOT, "optimistic") is None  # the least recently used went
    assert cache.cached_grid(sets[0], spec, FOOT, "optimistic") is grids[0]
    assert cache.nbytes() <= 2.5 * one
    # labels count: a labelled grid holds more, and pushes the others out
    cache.grid(sets[0], spec, FOOT, "optimistic").label()
    cache.grid(sets[3], spec, FOOT, "optimistic")
    assert cache.nbytes() <= 2.5 * one or len(cache.cached_grids(sets[3], spec, FOOT, "optimistic")) == 1
    # a single value over the bound is kept (the one just made)
    tiny = WalkingCache(max_grid_bytes=1)
    grid = tiny.grid(sets[0], spec, FOOT, "optimistic")
    assert tiny.cached_grid(sets[0], spec, FOOT, "optimistic") is grid

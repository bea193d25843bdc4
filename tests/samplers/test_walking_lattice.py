"""The walking lattice: its incremental grid, its search, and the sampler's default planner.

What is proven here, on the exact pure-Python footprint world (`FootprintWalkingWorld`):

* `IncrementalGrid.grid` is `build_grid`'s conservative grid of the same arrangement, cell for
  cell (objects present, absent, moved, turned, added; windows; random clutter; a coarse spec
  with an odd number of heading bins), and its counts are exact integers;
* `lattice_walk` is complete at the lattice's resolution (a path wherever the conservative grid
  joins the ends, none where it does not), its paths are lattice paths through free cells whose
  reported cost is their real cost, within `EPSILON` of the lattice's shortest (an exact
  Dijkstra on a coarse lattice);
* `sample_walking_path` (default planner) walks every pair the grid connects, every path it
  returns is certified and dense-validated against the world's own collision query, and it
  starts at the start and ends at the goal;
* shortness (straight line in an empty room, taut strings round a wall end), sidestepping,
  narrow passages, proofs of no path, stances touching objects, determinism and budgets.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from envmanip_tamp.samplers.base import Budget, Failure, TimeLimitReached
from envmanip_tamp.samplers.cspace_grid import build_grid
from envmanip_tamp.samplers.floor_raster import GridSpec
from envmanip_tamp.samplers.walking_lattice import (
    ATTACH_TRIES,
    EPSILON,
    LATTICE_HEADINGS,
    LATTICE_RESOLUTION,
    TURN_WEIGHT,
    lattice_walk,
    merge_runs,
)
from envmanip_tamp.samplers.walking_lattice_grid import IncrementalGrid
from envmanip_tamp.samplers.walking_path import (
    FootprintWalkingWorld,
    GoalRegion,
    WalkingCache,
    WalkingPath,
    WalkingValidity,
    check_path,
    densify,
    pulled_taut,
    sample_walking_path,
    walk_planners,
)
from envmanip_tamp.world.footprint import Footprint
from envmanip_tamp.world.shapes import Pose2D, wrap_angle
from tests.samplers.footprints import FOOT, box

RADIUS = math.hypot(*FOOT) / 2.0
FLOOR = ((0.0, 0.0), (6.0, 4.0))
SPEC = GridSpec(LATTICE_RESOLUTION, LATTICE_HEADINGS, *FLOOR)
"""The sampler's own lattice on the 6 m x 4 m floor: 2 cm x 64 headings."""
GENEROUS = Budget(attempts=8, time_s=30.0)
"""Searches stop on counts; the wall clock is only a safety net, kept loose so that a loaded
machine does not change an outcome."""




def random_object(rng: np.random.Generator, lower=(0.4, 0.3), upper=(5.6, 3.7)) -> Footprint:
    x, y = rng.uniform(lower[0], upper[0]), rng.uniform(lower[1], upper[1])
    if rng.random() < 0.3:
        return Footprint.disk(x, y, rng.uniform(0.1, 0.35))
    return box(x, y, rng.uniform(0.1, 1.2), rng.uniform(0.1, 1.2), rng.uniform(-3.0, 3.0))


def clutter_world(seed: int, n: int = 14) -> FootprintWalkingWorld:
    """``n`` random boxes and disks (they may overlap) on the 6 m x 4 m floor."""
    rng = np.random.default_rng(seed)
    return FootprintWalkingWorld(FLOOR, FOOT, {f"o{i}": random_object(rng, (0.8, 0.3), (5.2, 3.7))
                                               for i in range(n)})


def gap_world(gap: float) -> FootprintWalkingWorld:
    """A 4 m x 3 m floor split by a 0.1 m wall at x = 2 with one gap of ``gap`` m centred at y = 1.5."""
    lo, hi = 1.5 - gap / 2.0, 1.5 + gap / 2.0
    return FootprintWalkingWorld(((0.0, 0.0), (4.0, 3.0)), FOOT, {
        "wall_south": box(2.0, lo / 2.0, 0.1, lo),
        "wall_north": box(2.0, (hi + 3.0) / 2.0, 0.1, 3.0 - hi),
    })


def wall_world(tip_y: float) -> FootprintWalkingWorld:
    """The 6 m x 4 m floor with a 0.1 m thick wall at x = 3 from the south edge up to ``tip_y``."""
    return FootprintWalkingWorld(FLOOR, FOOT, {"wall": box(3.0, tip_y / 2.0, 0.1, tip_y)})


def exact_valid(world, ignore=()):
    """The world's own collision query, without the sampler's clearance filter."""
    return lambda x, y, yaw: not world.footprint_collides(Pose2D(x, y, yaw), ignore=ignore)


def assert_ends(path: WalkingPath, start: Pose2D, goal: Pose2D | None) -> None:
    """The path starts at ``start`` and ends at ``goal`` (yaw wrapped, to rounding)."""
    for got, want in ((path.waypoints[0], start), (path.waypoints[-1], goal)):
        if want is not None:
            assert got[:2] == pytest.approx((want.x, want.y), abs=1e-12)
            assert abs(wrap_angle(got[2] - want.yaw)) < 1e-12


def assert_dense_valid(world, path) -> None:
    """Every pose of ``path`` 1 cm apart is collision-free by the world's own query."""
    assert check_path(path, exact_valid(world), step_m=0.01, radius_m=RADIUS) is None


def assert_walk(world, path: WalkingPath, start: Pose2D, goal: Pose2D | None) -> None:
    """A returned walk: certified collision-free, dense-validated, from ``start`` to ``goal``."""
    assert WalkingValidity(world).path_certified(path.as_array())
    assert_dense_valid(world, path)
    assert_ends(path, start, goal)


def sample(world, start, goal, seed=0, **kw):
    kw.setdefault("cache", WalkingCache())
    kw.setdefault("budget", GENEROUS)
    return sample_walking_path(world, start, goal, rng=np.random.default_rng(seed), **kw)


def conservative_grid(world, spec: GridSpec | None = None):
    """`build_grid`'s conservative grid of the world as it stands (the sampler's lattice spec)."""
    spec = spec or GridSpec(LATTICE_RESOLUTION, LATTICE_HEADINGS, *world.bounds)
    return build_grid(world.obstacle_footprints(), spec, world.footprint, mode="conservative")


def lattice_of(world, spec: GridSpec = SPEC) -> IncrementalGrid:
    return IncrementalGrid(spec, world.footprint, world.fixed_footprints(), world.movable_footprints())


def certified_joins(validity: WalkingValidity):
    return lambda a, b: validity.motion_certified(a.as_tuple(), b.as_tuple())


def assert_same_grid(got, want) -> None:
    assert got.spec == want.spec and got.mode == want.mode == "conservative"
    assert got.open_sides == want.open_sides and got.clearance == want.clearance
    assert got.free.shape == want.free.shape
    diff = np.argwhere(got.free != want.free)
    assert diff.size == 0, f"{len(diff)} cells differ, first (h, ix, iy) {diff[:3].tolist()}"


# --- IncrementalGrid ----------------------------------------------------------------------

FIXED = [box(3.0, 0.05, 6.0, 0.1), box(0.05, 2.0, 0.1, 4.0), Footprint.disk(1.2, 3.2, 0.15),
         box(4.6, 3.4, 0.9, 0.3, 0.2)]
"""Fixed geometry: two walls along the floor's edges, a pillar, a turned desk."""


@pytest.fixture(scope="module")
def mixed():
    """Fixed geometry and 12 movable objects (one straddling the east edge, two overlapping),
    and their incremental grid on the sampler's 2 cm x 64 lattice."""
    rng = np.random.default_rng(11)
    movable = {f"m{i}": random_object(rng) for i in range(10)}
    movable["edge"] = box(5.95, 1.0, 0.5, 0.4, 0.3)  # partly beyond the floor
    movable["twin"] = box(movable["m0"].centre[0] + 0.05, movable["m0"].centre[1], 0.4, 0.4)  # overlaps m0
    return movable, IncrementalGrid(SPEC, FOOT, FIXED, movable)


def test_incremental_grid_with_every_object_present_equals_build_grid(mixed):
    movable, lattice = mixed
    want = build_grid(FIXED + list(movable.values()), SPEC, FOOT, mode="conservative")
    assert_same_grid(lattice.grid(movable), want)
    assert 0.05 < want.free.mean() < 0.9  # a grid with both kinds of cells


def test_incremental_grid_with_objects_absent_equals_build_grid(mixed):
    movable, lattice = mixed
    for gone in (("m0",), ("m0", "twin"), ("edge", "m3", "m7"), tuple(movable)):
        present = {k: v for k, v in movable.items() if k not in gone}
        want = build_grid(FIXED + list(present.values()), SPEC, FOOT, mode="conservative")
        assert_same_grid(lattice.grid(present), want)


def shifted(fp: Footprint, dx: float, dy: float) -> Footprint:
    """``fp`` moved by ``(dx, dy)`` (m), not turned."""
    centre = (fp.centre[0] + dx, fp.centre[1] + dy)
    return Footprint(centre, None if fp.vertices is None else fp.vertices + (dx, dy), fp.radius)


def test_incremental_grid_with_objects_moved_turned_and_added_equals_build_grid(mixed):
    movable, lattice = mixed
    present = dict(movable)
    present["m1"] = shifted(movable["m1"], 0.7, -0.4)
    present["m2"] = box(2.0, 2.0, 0.8, 0.3, 1.1)  # moved and turned
    present["edge"] = box(0.1, 3.9, 0.5, 0.4, -0.7)  # moved into the opposite corner, still off the floor
    present["new"] = box(3.3, 1.7, 0.3, 0.3, 0.4)  # an object the base never saw
    present["twin"] = box(*movable["m0"].centre, 0.4, 0.4, math.pi / 4)  # turned on the spot
    want = build_grid(FIXED + list(present.values()), SPEC, FOOT, mode="conservative")
    assert_same_grid(lattice.grid(present), want)


@pytest.mark.parametrize("window", [
    (80, 200, 40, 150),      # inside the floor: every side open
    (0, 90, 0, 70),          # the south-west corner
    (0, 300, 60, 120),       # a strip across the whole floor
    (250, 400, 150, 260),    # reaching beyond the north-east corner (clamped)
])
def test_incremental_grid_window_equals_build_grid_window(mixed, window):
    movable, lattice = mixed
    present = {k: v for k, v in movable.items() if k not in ("m4",)}
    present["m5"] = box(4.0, 2.0, 0.6, 0.6, 0.5)
    want = build_grid(FIXED + list(present.values()), SPEC, FOOT, mode="conservative", window=window)
    assert_same_grid(lattice.grid(present, window), want)


def test_incremental_grid_counts_subtract_exactly_an_objects_contribution(mixed):
    movable, lattice = mixed
    without = {k: v for k, v in movable.items() if k not in ("m0", "edge")}
    fresh = IncrementalGrid(SPEC, FOOT, FIXED, without)
    derived = lattice.counts(without)
    assert derived.dtype == np.int16 and derived.min() >= 0
    assert np.array_equal(derived, fresh.counts(without))
    assert np.array_equal(derived, fresh.base)


def random_arrangement(rng: np.random.Generator, base: dict[str, Footprint]) -> dict[str, Footprint]:
    """Some of ``base`` removed, some moved and turned, some new objects added."""
    present = {}
    for name, fp in base.items():
        roll = rng.random()
        if roll < 0.25:
            continue
        present[name] = random_object(rng) if roll < 0.5 else fp
    for k in range(int(rng.integers(0, 3))):
        present[f"new{k}"] = random_object(rng)
    return present


@pytest.mark.parametrize("seed,spec", [
    (0, SPEC), (1, SPEC), (2, SPEC),
    (3, GridSpec(0.05, 15, (0.0, 0.0), (6.0, 4.0))),  # coarse, an odd number of bins (no pi-fold)
])
def test_incremental_grid_on_random_arrangements_equals_build_grid(seed, spec):
    world = clutter_world(seed)
    base = world.movable_footprints()
    lattice = lattice_of(world, spec)
    rng = np.random.default_rng(100 + seed)
    nx, ny = spec.shape
    for _ in range(3):
        present = random_arrangement(rng, base)
        want = build_grid(list(present.values()), spec, FOOT, mode="conservative")
        assert_same_grid(lattice.grid(present), want)
        i0, j0 = int(rng.integers(0, nx // 2)), int(rng.integers(0, ny // 2))
        window = (i0, i0 + int(rng.integers(5, nx // 2)), j0, j0 + int(rng.integers(5, ny // 2)))
        want = build_grid(list(present.values()), spec, FOOT, mode="conservative", window=window)
        assert_same_grid(lattice.grid(present, window), want)


def test_incremental_grid_building_past_its_deadline_raises():
    with pytest.raises(TimeLimitReached, match="walking lattice"):
        IncrementalGrid(SPEC, FOOT, FIXED, {}, deadline=time.perf_counter() - 1.0)


# --- lattice_walk: completeness, soundness, cost ------------------------------------------


@pytest.fixture(scope="module", params=[0, 1, 2], ids=lambda s: f"clutter{s}")
def clutter(request):
    """A clutter world, its lattice and its labelled conservative grid (`build_grid`'s)."""
    world = clutter_world(request.param)
    lattice = lattice_of(world)
    grid = conservative_grid(world)
    grid.label()
    return request.param, world, lattice, grid


def jittered(spec: GridSpec, cell, rng: np.random.Generator) -> Pose2D:
    """A pose anywhere in ``cell`` (h, ix, iy) and its heading bin (not its centre)."""
    c = spec.pose_of(*cell)
    return Pose2D(c.x + 0.98 * spec.resolution * (rng.random() - 0.5),
                  c.y + 0.98 * spec.resolution * (rng.random() - 0.5),
                  wrap_angle(c.yaw + 0.98 * spec.heading_step * (rng.random() - 0.5)))


def cell_pairs(grid, rng: np.random.Generator, count: int, *, connected: bool = True, min_gap: float = 0.5):
    """``count`` (start, goal) poses in free cells of one component (``connected``) or of two;
    the component is drawn uniformly among the grid's components (small ones too)."""
    labels = grid.components()
    names = [int(v) for v in np.unique(labels) if v]
    cells = {v: np.argwhere(labels == v) for v in names}
    out = []
    while len(out) < count:
        la = names[int(rng.integers(len(names)))]
        lb = la if connected else names[int(rng.integers(len(names)))]
        if not connected and lb == la:
            continue
        a = cells[la][int(rng.integers(len(cells[la])))]
        b = cells[lb][int(rng.integers(len(cells[lb])))]
        pa, pb = jittered(grid.spec, a, rng), jittered(grid.spec, b, rng)
        if pa.distance_to(pb) < min_gap and connected and len(cells[la]) > 1000:
            continue
        assert grid.connected(pa, pb) == connected
        out.append((pa, pb))
    return out


def lattice_cost(spec: GridSpec, poses: np.ndarray) -> float:
    """The lattice cost of the cell-centre poses ``poses`` (each next a lattice neighbour: a
    planar move at one heading or a turn to the next bin); fails on any other step."""
    cells = [spec.index_of(Pose2D(*p)) for p in poses]
    cost = 0.0
    for (h0, x0, y0), (h1, x1, y1) in itertools.pairwise(cells):
        dh = (h1 - h0) % spec.headings
        if (x0, y0) == (x1, y1) and dh in (1, spec.headings - 1):
            cost += TURN_WEIGHT * spec.heading_step
        else:
            assert h0 == h1 and max(abs(x1 - x0), abs(y1 - y0)) == 1, ((h0, x0, y0), (h1, x1, y1))
            cost += spec.resolution * math.hypot(x1 - x0, y1 - y0)
    return cost


def test_lattice_walk_joins_every_pair_the_conservative_grid_connects(clutter):
    seed, world, lattice, grid = clutter
    validity = WalkingValidity(world)
    for start, goal in cell_pairs(grid, np.random.default_rng(seed), 8):
        found = lattice_walk(lattice, world.movable_footprints(), start, [goal],
                             joins=certified_joins(validity))
        assert found.path is not None and not found.stopped, (start, goal, found.scope)
        path = found.path
        assert tuple(path[0]) == start.as_tuple() and tuple(path[-1]) == goal.as_tuple()
        inner = path[1:-1]
        # a lattice path: free cell centres, each next a lattice neighbour, costing what it reports
        assert all(grid.is_free(Pose2D(*p)) for p in inner)
        assert np.allclose(inner, [SPEC.pose_of(*SPEC.index_of(Pose2D(*p))).as_tuple() for p in inner])
        assert found.cost == pytest.approx(lattice_cost(SPEC, inner), abs=1e-9)
        # ... never cheaper than the straight line between its end cells
        first, last = Pose2D(*inner[0]), Pose2D(*inner[-1])
        assert found.cost >= first.distance_to(last) - 1e-9
        # the conservative grid's guarantee, ends (anywhere in their cells) included
        assert_dense_valid(world, path)


def test_lattice_walk_finds_no_path_between_components_of_the_conservative_grid(clutter):
    seed, world, lattice, grid = clutter
    validity = WalkingValidity(world)
    for start, goal in cell_pairs(grid, np.random.default_rng(10 + seed), 3, connected=False):
        found = lattice_walk(lattice, world.movable_footprints(), start, [goal],
                             joins=certified_joins(validity))
        assert found.path is None and not found.stopped
        assert found.scope == "the whole floor"


def test_the_default_planner_walks_every_pair_the_conservative_grid_connects(clutter):
    seed, world, _lattice, grid = clutter
    assert walk_planners()[0] == "lattice"
    cache = WalkingCache()
    for start, goal in cell_pairs(grid, np.random.default_rng(20 + seed), 4, min_gap=1.0):
        out = sample(world, start, goal, cache=cache)
        assert out.ok, out.detail
        # from the conservative lattice itself: no fallback where the grid connects the ends
        assert out.detail.startswith(("straight walk", "shortest lattice path")), out.detail
        assert "narrow passages" not in out.detail
        assert_walk(world, out.value, start, goal)


def test_a_walk_to_a_goal_region_ends_in_it():
    world = clutter_world(0)
    region = GoalRegion(5.6, 0.5, 0.15, None)
    start = Pose2D(0.4, 2.0, 0.0)
    out = sample(world, start, region)
    assert out.ok and out.detail.startswith("shortest lattice path"), out.detail
    assert_walk(world, out.value, start, None)
    assert region.contains(out.value.end)


COARSE = GridSpec(0.05, 16, *FLOOR)
"""A coarse lattice on which the exact shortest path is cheap to compute."""


def lattice_distances(grid, source: tuple[int, int, int]) -> np.ndarray:
    """Exact lattice costs from ``source`` (h, ix, iy) to every cell: Dijkstra on the free cells,
    8 planar moves per heading and turns to the neighbouring bins."""
    free = grid.free
    _H, nx, ny = free.shape
    idx = np.arange(free.size).reshape(free.shape)
    rows, cols, weights = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        j0, j1 = max(0, -dj), ny - max(0, dj)
        a, b = idx[:, :nx - di, j0:j1], idx[:, di:, j0 + dj:j1 + dj]
        ok = free[:, :nx - di, j0:j1] & free[:, di:, j0 + dj:j1 + dj]
        rows.append(a[ok])
        cols.append(b[ok])
        weights.append(np.full(int(ok.sum()), grid.spec.resolution * math.hypot(di, dj)))
    ok = free & np.roll(free, -1, axis=0)
    rows.append(idx[ok])
    cols.append(np.roll(idx, -1, axis=0)[ok])
    weights.append(np.full(int(ok.sum()), TURN_WEIGHT * grid.spec.heading_step))
    graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(free.size, free.size)).tocsr()
    source_index = int(np.ravel_multi_index(source, free.shape))
    return dijkstra(graph, directed=False, indices=source_index).reshape(free.shape)


def shortest_queries(count_per_world: int = 5):
    """(world, lattice, start, goal, exact lattice cost) on the coarse lattice of clutter worlds."""
    out = []
    for seed in range(3):
        world = clutter_world(seed)
        lattice = lattice_of(world, COARSE)
        grid = conservative_grid(world, COARSE)
        rng = np.random.default_rng(seed)
        free = np.argwhere(grid.free)
        for _ in range(count_per_world):
            a = tuple(free[int(rng.integers(len(free)))])
            dist = lattice_distances(grid, a)
            reach = np.argwhere(np.isfinite(dist) & grid.free)
            b = tuple(reach[int(rng.integers(len(reach)))])
            out.append((world, lattice, COARSE.pose_of(*a), COARSE.pose_of(*b), float(dist[b])))
    return out


@pytest.fixture(scope="module")
def coarse_queries():
    return shortest_queries()


def test_the_lattice_cost_is_within_epsilon_of_the_lattice_shortest_path(coarse_queries):
    never = lambda a, b: False
    ratios = []
    for world, lattice, start, goal, shortest in coarse_queries:
        found = lattice_walk(lattice, world.movable_footprints(), start, [goal], joins=never)
        assert found.path is not None
        assert shortest - 1e-9 <= found.cost <= EPSILON * shortest + 1e-9
        assert found.cost == pytest.approx(lattice_cost(COARSE, found.path[1:-1]), abs=1e-9)
        ratios.append(found.cost / shortest if shortest > 0 else 1.0)
    assert np.mean(ratios) <= 1.05  # "in practice within a few per cent" (`EPSILON`)


def test_plain_astar_returns_the_lattice_shortest_path(coarse_queries):
    never = lambda a, b: False
    worst = 1.0
    for world, lattice, start, goal, shortest in coarse_queries:
        found = lattice_walk(lattice, world.movable_footprints(), start, [goal], joins=never, epsilon=1.0)
        worst = max(worst, found.cost / shortest if shortest > 0 else 1.0)
    assert worst == pytest.approx(1.0, abs=1e-9)


# --- shortness ----------------------------------------------------------------------------


def smoothed_lattice_walk(world, start: Pose2D, goal: Pose2D, **kw):
    """The lattice path merged and pulled taut (`pulled_taut`, the first step of the sampler's
    smoothing), and the raw search result."""
    validity = WalkingValidity(world)
    found = lattice_walk(lattice_of(world), world.movable_footprints(), start, [goal],
                         joins=certified_joins(validity), **kw)
    assert found.path is not None
    path = pulled_taut(validity, merge_runs(found.path))
    assert validity.path_certified(path)
    return WalkingPath.from_array(path), found


def test_in_an_empty_room_the_walk_is_the_straight_line():
    world = FootprintWalkingWorld(FLOOR, FOOT, {})
    start, goal = Pose2D(0.7, 0.6, 0.3), Pose2D(5.2, 3.1, -2.0)
    straight = start.distance_to(goal)
    walk, found = smoothed_lattice_walk(world, start, goal)
    assert walk.length_m == pytest.approx(straight, rel=0.01)
    assert found.cost >= straight - SPEC.resolution * math.sqrt(2.0)  # its ends are cell centres
    out = sample(world, start, goal)
    assert out.ok and out.value.length_m == pytest.approx(straight, rel=1e-12)


def centre_round_the_wall_end(tip_y: float, start: Pose2D, clearance: float) -> float:
    """The taut string of the robot's centre from ``start`` round the end of `wall_world`'s wall
    (x 2.95 to 3.05, up to ``tip_y``) to ``start`` mirrored about x = 3, keeping ``clearance``
    (m) from the wall: tangent to the circle round the west corner, across the top, tangent
    from the circle round the east corner."""
    dx, dy = 2.95 - start.x, tip_y - start.y
    d = math.hypot(dx, dy)
    arc = math.atan2(dy, dx) + math.asin(clearance / d)  # turned round each corner (rad)
    return 2.0 * (math.sqrt(d * d - clearance * clearance) + clearance * arc) + 0.1


def centre_round_the_grown_wall(tip_y: float, start: Pose2D) -> float:
    """The taut string of the robot's centre at heading 0 (never turning): round the wall grown
    by the footprint's half extents (0.18 m along x, 0.31 m along y), a rectangle."""
    corner = (2.95 - FOOT[0] / 2.0, tip_y + FOOT[1] / 2.0)
    return 2.0 * math.hypot(corner[0] - start.x, corner[1] - start.y) + 0.1 + FOOT[0]


@pytest.mark.parametrize("tip_y", [2.5, 3.0])
def test_round_a_wall_end_the_walk_is_within_3_percent_of_the_taut_string_at_its_heading(tip_y):
    """Start and goal face +x. Turning costs `TURN_WEIGHT` m/rad on the lattice, and hugging the
    wall end at the footprint's half depth takes about 4.3 rad of turning (0.43 m) to save about
    0.25 m: the lattice's shortest walk keeps (about) its heading, so its reference is the taut
    string round the wall grown by the footprint at heading 0 (the walk is about 6 % longer than
    the centre's shortest path with free turning, a lower bound it can never beat)."""
    world = wall_world(tip_y)
    start, goal = Pose2D(1.0, 0.8, 0.0), Pose2D(5.0, 0.8, 0.0)
    out = sample(world, start, goal)
    assert out.ok and out.detail.startswith("shortest lattice path"), out.detail
    assert_walk(world, out.value, start, goal)
    length = out.value.length_m
    assert length <= 1.03 * centre_round_the_grown_wall(tip_y, start)
    assert length >= centre_round_the_wall_end(tip_y, start, FOOT[0] / 2.0 - world.tolerance)


@pytest.mark.parametrize("tip_y", [2.5, 3.0])
def test_with_free_turning_the_lattice_walk_round_a_wall_end_is_within_3_percent_of_the_shortest(tip_y):
    """With turning free (``heading_weight=0``) the lattice's shortest walk faces the wall end
    while it sidesteps round it, and comes within 3 % of the centre's shortest path keeping the
    footprint's half depth (0.18 m) from the wall."""
    world = wall_world(tip_y)
    start, goal = Pose2D(1.0, 0.8, 0.0), Pose2D(5.0, 0.8, 0.0)
    walk, found = smoothed_lattice_walk(world, start, goal, heading_weight=0.0)
    shortest = centre_round_the_wall_end(tip_y, start, FOOT[0] / 2.0)
    assert walk.length_m <= 1.03 * shortest
    assert walk.length_m >= centre_round_the_wall_end(tip_y, start, FOOT[0] / 2.0 - world.tolerance)
    assert found.cost >= start.distance_to(goal)
    assert_dense_valid(world, walk)


# --- gaps, proofs, stances ----------------------------------------------------------------


def conservative_connects(world, start: Pose2D, goal: Pose2D) -> bool:
    return conservative_grid(world).connected(start, goal)


def test_a_gap_narrower_than_the_robot_is_sidestepped_on_the_conservative_lattice():
    world = gap_world(0.50)  # < 0.62 m wide, > 0.36 m deep + the grid's inflation (2 x 4.5 cm)
    start, goal = Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0)
    assert conservative_connects(world, start, goal)
    out = sample(world, start, goal)
    assert out.ok and out.detail.startswith("shortest lattice path"), out.detail
    assert "narrow passages" not in out.detail
    assert_walk(world, out.value, start, goal)
    dense = densify(out.value, 0.01, RADIUS)
    in_gap = dense[np.abs(dense[:, 0] - 2.0) < 0.05]
    assert len(in_gap) and np.all(np.abs(np.cos(in_gap[:, 2])) < 0.35)  # turned sideways in the gap


def test_a_gap_the_conservative_grid_closes_is_passed_with_its_passage_checked_exactly():
    world = gap_world(0.42)  # 6 cm more than the robot's depth: closed on the conservative grid
    start, goal = Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0)
    assert not conservative_connects(world, start, goal)
    out = sample(world, start, goal)
    assert out.ok, out.detail
    assert "narrow passages checked exactly" in out.detail or out.detail.startswith("planned"), out.detail
    assert_walk(world, out.value, start, goal)


@pytest.mark.parametrize("gap", [0.30, 0.34])
def test_a_gap_narrower_than_the_robots_depth_is_proven_closed(gap):
    out = sample(gap_world(gap), Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0))
    assert out.failure is Failure.PROVEN_NO_PATH, out.detail
    assert out.detail.startswith("no walking path"), out.detail


def test_a_walk_from_and_to_stances_touching_boxes_is_found():
    world = FootprintWalkingWorld(FLOOR, FOOT, {
        "crate": box(1.5, 2.0, 0.6, 0.6), "cart": box(4.5, 1.0, 0.4, 0.8, 0.3),
        "wall": box(3.0, 3.0, 0.1, 2.0)})
    grid = conservative_grid(world)
    c, s = math.cos(0.3), math.sin(0.3)
    for gap in (0.0, 0.0005):  # the front face on the box's face, or half a millimetre off it
        start = Pose2D(1.2 - FOOT[0] / 2.0 - gap, 2.0, 0.0)
        reach = 0.2 + FOOT[0] / 2.0 + gap
        goal = Pose2D(4.5 - reach * c, 1.0 - reach * s, 0.3)
        assert world.footprint_clearance(start) == pytest.approx(gap, abs=1e-9)
        assert world.footprint_clearance(goal) == pytest.approx(gap, abs=1e-9)
        assert not grid.is_free(start) and not grid.is_free(goal)  # both cells blocked on the lattice
        out = sample(world, start, goal)
        assert out.ok and out.detail.startswith("shortest lattice path"), out.detail
        assert_walk(world, out.value, start, goal)


def test_a_stance_deep_in_an_alcove_is_reached_through_the_exact_lattice():
    """A pocket 0.42 m wide and 0.8 m deep, open to the west; the stance stands sideways in it,
    1 cm from its back: no free lattice cell within reach, the exact lattice joins it."""
    world = FootprintWalkingWorld(FLOOR, FOOT, {
        "back": box(3.25, 2.0, 0.1, 0.62), "north": box(2.8, 2.26, 0.8, 0.1),
        "south": box(2.8, 1.74, 0.8, 0.1)})
    start, goal = Pose2D(1.0, 2.0, 0.0), Pose2D(2.88, 2.0, math.pi / 2)
    assert world.footprint_clearance(goal) == pytest.approx(0.01, abs=1e-9)
    out = sample(world, start, goal)
    assert out.ok and "narrow passages checked exactly" in out.detail, out.detail
    assert_walk(world, out.value, start, goal)


# --- determinism and budgets --------------------------------------------------------------


def test_the_same_walk_gives_the_same_waypoints_whatever_the_seed_or_the_cache():
    world = clutter_world(0)
    start, goal = Pose2D(0.4, 2.0, 0.0), Pose2D(5.6, 0.5, 0.0)
    shared = WalkingCache()
    elsewhere = WalkingCache()  # its lattice was built on another world's objects
    assert sample(wall_world(2.5), Pose2D(1.0, 0.8, 0.0), Pose2D(5.0, 0.8, 0.0), cache=elsewhere).ok
    calls = ((0, WalkingCache()), (0, shared), (0, shared), (1, WalkingCache()), (7, shared), (0, elsewhere))
    paths = [sample(world, start, goal, seed=seed, cache=cache).value.waypoints for seed, cache in calls]
    assert len(paths[0]) > 2  # not the straight walk
    assert all(p == paths[0] for p in paths)


def test_a_zero_time_budget_stops_the_lattice_with_no_path():
    world = wall_world(2.5)  # a walk of about 4000 expansions: the clock is looked at after 2048
    out = sample(world, Pose2D(1.0, 0.8, 0.0), Pose2D(5.0, 0.8, 0.0), budget=Budget(attempts=1, time_s=0.0))
    assert out.failure is Failure.NO_PATH, out.detail
    assert "ran out of its budget" in out.detail


def test_a_passed_hard_deadline_gives_budget_exhausted():
    world = wall_world(2.5)
    start, goal = Pose2D(1.0, 0.8, 0.0), Pose2D(5.0, 0.8, 0.0)
    past = sample(world, start, goal, budget=GENEROUS.until(time.perf_counter() - 1.0))
    assert past.failure is Failure.BUDGET and "time limit" in past.detail
    # a deadline passing while the lattice is built (a fresh cache: it is built in this call)
    soon = sample(world, start, goal, budget=GENEROUS.until(time.perf_counter() + 1e-4))
    assert soon.failure is Failure.BUDGET and "time limit" in soon.detail


def test_a_lattice_walk_past_its_deadline_stops_without_a_verdict():
    world = wall_world(2.5)
    validity = WalkingValidity(world)
    found = lattice_walk(lattice_of(world), world.movable_footprints(), Pose2D(1.0, 0.8, 0.0),
                         [Pose2D(5.0, 0.8, 0.0)], joins=certified_joins(validity),
                         deadline=time.perf_counter() - 1.0)
    assert found.stopped and found.path is None


def test_an_exact_lattice_walk_past_its_deadline_stops_within_a_few_checks():
    """Each expansion of the exact search may check ten moves exactly (a millisecond each on the
    footprint world, more on FCL): it must look at the clock every few dozen expansions, not
    every couple of thousand, or it overruns a run's hard deadline by seconds."""
    world = gap_world(0.40)
    validity = WalkingValidity(world)
    checks = []

    def joins(a: Pose2D, b: Pose2D) -> bool:
        checks.append(time.perf_counter())
        return validity.motion_valid(a.as_tuple(), b.as_tuple())

    deadline = time.perf_counter() - 1.0
    found = lattice_walk(lattice_of(world, GridSpec(LATTICE_RESOLUTION, LATTICE_HEADINGS, *world.bounds)),
                         world.movable_footprints(), Pose2D(1.0, 1.5, 0.0), [Pose2D(3.0, 1.5, 0.0)],
                         joins=joins, deadline=deadline, field=validity.filter.field,
                         radius=min(FOOT) / 2.0 - world.tolerance)
    assert found.stopped and found.path is None
    # joining the two ends may take up to ATTACH_TRIES checks each; the search, 64 expansions of
    # at most 10 checked moves (2048 expansions made ~2400 checks)
    assert len(checks) <= 2 * ATTACH_TRIES + 10 * 64


# --- merge_runs ---------------------------------------------------------------------------


def test_merge_runs_drops_only_waypoints_inside_runs_of_equal_moves():
    step = SPEC.heading_step
    path = np.array([
        [1.00, 1.00, 0.0], [1.02, 1.00, 0.0], [1.04, 1.00, 0.0],           # a run east
        [1.06, 1.02, 0.0], [1.08, 1.04, 0.0],                               # a run north-east
        [1.08, 1.04, step], [1.08, 1.04, 2 * step],                         # turning on the spot
        [1.08, 1.04, math.pi - step / 2], [1.08, 1.04, -math.pi + step / 2],  # ... across +-pi
        [1.08, 1.04, -math.pi + 3 * step / 2],
    ])
    merged = merge_runs(path)
    kept = [0, 2, 4, 6, 7, 9]
    assert merged.tolist() == path[kept].tolist()
    # the same motion: each waypoint left out lies on the straight move between the kept ones
    # around it (the heading turning the short way)
    for a, b in itertools.pairwise(kept):
        move = path[b] - path[a]
        move[2] = wrap_angle(move[2])
        for k in range(a + 1, b):
            on = path[a] + (k - a) / (b - a) * move
            assert np.allclose(on[:2], path[k, :2]) and abs(wrap_angle(on[2] - path[k, 2])) < 1e-9

"""Walking paths: OMPL planning, dense validation, the complete check, determinism.

Most tests run on the exact pure-Python footprint world (`FootprintWalkingWorld`); the FCL
tests run the same sampler on the FCL backend in the paper's laboratory scene. Every path a
test gets is re-checked densely against the world's own collision query, not the sampler's
filtered one.
"""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from envmanip_tamp.backends.ompl_planning import (
    SE2_PLANNERS,
    SIMPLIFIERS,
    ompl_seed,
    plan_se2,
    planner_info,
    seed_ompl,
)
from envmanip_tamp.samplers.base import Budget, Failure
from envmanip_tamp.samplers.walking_path import (
    CHECK_STEP,
    FootprintWalkingWorld,
    GoalRegion,
    WalkingCache,
    WalkingPath,
    WalkingValidity,
    check_path,
    densify,
    path_exists_proof,
    sample_walking_path,
)
from envmanip_tamp.samplers.walking_world import disk_reachability
from envmanip_tamp.world.footprint import Footprint, separation
from envmanip_tamp.world.se2 import interpolate_se2
from envmanip_tamp.world.shapes import Box, Pose2D, wrap_angle
from tests.samplers.footprints import FOOT, box

REPO = Path(__file__).resolve().parents[2]
RADIUS = math.hypot(*FOOT) / 2.0




def gap_world(gap: float, thickness: float = 0.1) -> FootprintWalkingWorld:
    """A 4 m x 3 m floor split by a wall at x = 2 with one gap of ``gap`` m centred at y = 1.5."""
    lo, hi = 1.5 - gap / 2.0, 1.5 + gap / 2.0
    return FootprintWalkingWorld(((0.0, 0.0), (4.0, 3.0)), FOOT, {
        "wall_south": box(2.0, lo / 2.0, thickness, lo),
        "wall_north": box(2.0, (hi + 3.0) / 2.0, thickness, 3.0 - hi),
    })


def room_world() -> FootprintWalkingWorld:
    """A 5 m x 4 m floor with a closed 1.5 m x 1.5 m room around (4, 3) and some clutter."""
    return FootprintWalkingWorld(((0.0, 0.0), (5.0, 4.0)), FOOT, {
        "room_w": box(3.2, 3.0, 0.1, 1.7), "room_e": box(4.8, 3.0, 0.1, 1.7),
        "room_s": box(4.0, 2.2, 1.7, 0.1), "room_n": box(4.0, 3.8, 1.7, 0.1),
        "crate": box(1.5, 1.0, 0.6, 0.6, 0.4), "drum": Footprint.disk(2.5, 2.5, 0.3),
    })


def clutter_world(seed: int, n: int = 10) -> FootprintWalkingWorld:
    rng = np.random.default_rng(seed)
    obstacles = {}
    for i in range(n):
        x, y = rng.uniform(0.8, 5.2), rng.uniform(0.3, 3.7)
        if rng.random() < 0.3:
            obstacles[f"o{i}"] = Footprint.disk(x, y, rng.uniform(0.1, 0.35))
        else:
            obstacles[f"o{i}"] = box(x, y, rng.uniform(0.1, 1.2), rng.uniform(0.1, 1.2), rng.uniform(-3, 3))
    return FootprintWalkingWorld(((0.0, 0.0), (6.0, 4.0)), FOOT, obstacles)


def exact_valid(world, ignore=()):
    """The world's own collision query, without the sampler's clearance filter."""
    return lambda x, y, yaw: not world.footprint_collides(Pose2D(x, y, yaw), ignore=ignore)


def clearance(world: FootprintWalkingWorld, pose: Pose2D) -> float:
    """Exact-enough clearance (m) of the robot at ``pose``: SAT gap to obstacles and bounds."""
    fp = Footprint.rectangle(pose, *FOOT)
    (x0, y0), (x1, y1) = world.bounds
    xmin, ymin, xmax, ymax = fp.bounds()
    gaps = [xmin - x0, ymin - y0, x1 - xmax, y1 - ymax]
    gaps += [separation(fp, o) for o in world.obstacles.values()]
    return min(gaps)


def sample(world, start, goal, seed=0, **kw):
    kw.setdefault("cache", WalkingCache())
    # planner runs stop on a count of checks; the wall-clock limit is only a safety net,
    # kept loose here so that a loaded machine does not change the outcome
    kw.setdefault("budget", Budget(attempts=8, time_s=30.0))
    return sample_walking_path(world, start, goal, rng=np.random.default_rng(seed), **kw)


def assert_dense_valid(world, path: WalkingPath, ignore=()):
    assert check_path(path, exact_valid(world, ignore), step_m=0.01, radius_m=RADIUS) is None


# --- densify and check_path ---------------------------------------------------------------


def test_densify_bounds_footprint_motion_and_turns_the_short_way():
    path = np.array([[0.0, 0.0, 3.0], [1.0, 0.5, -3.0], [1.0, 0.5, 1.0], [0.2, 2.0, 1.0]])
    dense = densify(path, 0.02, RADIUS)
    corners = Box((FOOT[0], FOOT[1], 1.0)).footprint_corners()
    for p, q in itertools.pairwise(dense):
        a = Pose2D(*p).transform_points(corners)
        b = Pose2D(*q).transform_points(corners)
        assert np.linalg.norm(a - b, axis=1).max() <= 0.02 + 1e-9
    # from 3.0 to -3.0 the heading passes through pi, not through 0
    first_leg = dense[: np.flatnonzero(np.isclose(dense[:, 0], 1.0))[0] + 1]
    assert np.all(np.abs(first_leg[:, 2]) >= 3.0 - 1e-9)
    for w in path:  # the waypoints are among the poses
        assert np.any(np.all(np.isclose(dense, [w[0], w[1], wrap_angle(w[2])]), axis=1))
    assert np.all((dense[:, 2] >= -math.pi) & (dense[:, 2] < math.pi))


def test_check_path_reports_the_first_invalid_pose():
    world = gap_world(0.30)
    path = np.array([[1.0, 1.5, 0.0], [3.0, 1.5, 0.0]])
    i = check_path(path, exact_valid(world))
    assert i is not None
    dense = densify(path, CHECK_STEP)
    assert world.footprint_collides(Pose2D(*dense[i]))
    assert not any(world.footprint_collides(Pose2D(*p)) for p in dense[:i])
    assert check_path(np.array([[1.0, 1.0, 0.0], [1.0, 2.0, 1.0]]), exact_valid(world)) is None


def test_walking_path_lengths():
    p = WalkingPath.from_array(np.array([[0, 0, 3.0], [3, 4, -3.0], [3, 4, 0.0]]))
    assert p.length_m == pytest.approx(5.0)
    assert p.turning_rad == pytest.approx((2 * math.pi - 6.0) + 3.0)
    assert p.weighted_length(0.5) == pytest.approx(5.0 + 0.5 * p.turning_rad)
    assert p.start == Pose2D(0, 0, 3.0) and p.end == Pose2D(3, 4, 0.0)


# --- the validity filter ------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1])
def test_filtered_validity_agrees_with_the_world(seed):
    world = clutter_world(seed)
    validity = WalkingValidity(world, ignore=("o0",))
    exact = exact_valid(world, ("o0",))
    rng = np.random.default_rng(seed)
    for _ in range(3000):
        x, y, yaw = rng.uniform(-0.2, 6.2), rng.uniform(-0.2, 4.2), rng.uniform(-math.pi, math.pi)
        assert validity(x, y, yaw) == exact(x, y, yaw), (x, y, yaw)
    assert validity.exact < validity.checks  # the filter decided some


def motion_pairs(exact, rng: np.random.Generator, count: int, reach: float):
    """``count`` random motions (a, b) in the clutter world's floor: ``a`` valid, ``b`` within
    ``reach`` (m) of it on each axis, any heading."""
    made = 0
    while made < count:
        a = (rng.uniform(0.4, 5.6), rng.uniform(0.4, 3.6), rng.uniform(-math.pi, math.pi))
        if not exact(*a):
            continue
        made += 1
        yield a, (a[0] + rng.uniform(-reach, reach), a[1] + rng.uniform(-reach, reach),
                  rng.uniform(-math.pi, math.pi))


def test_certified_motions_are_collision_free_everywhere():
    world = clutter_world(4, 14)
    validity = WalkingValidity(world)
    exact = exact_valid(world)
    certified = 0
    for a, b in motion_pairs(exact, np.random.default_rng(4), 200, 1.5):
        if validity.motion_certified(a, b):
            certified += 1
            assert all(exact(*p) for p in interpolate_se2(a, b, 0.002, RADIUS))
        else:
            assert not validity.motion_valid(a, b, 0.001)
    assert 20 < certified < 200


def test_motion_check_agrees_with_a_dense_brute_force_check():
    world = clutter_world(3)
    validity = WalkingValidity(world)
    exact = exact_valid(world)
    disagree = 0
    for a, b in motion_pairs(exact, np.random.default_rng(3), 300, 1.0):
        brute = all(exact(*p) for p in interpolate_se2(a, b, 0.005, RADIUS))
        disagree += validity.motion_valid(a, b, 0.02) != brute
    assert disagree <= 3  # only collisions thinner than the 2 cm step may be missed


def test_motion_check_gives_the_same_verdict_in_both_directions():
    # OMPL checks tree edges and shortcuts in either direction; the path it returns must then
    # pass the check along its own direction (a direction-dependent sampling once failed that)
    world = clutter_world(5, 14)
    validity = WalkingValidity(world)
    exact = exact_valid(world)
    verdicts = []
    for a, b in motion_pairs(exact, np.random.default_rng(5), 300, 1.5):
        forward = validity.motion_valid(a, b, 0.02)
        assert validity.motion_valid(b, a, 0.02) == forward
        verdicts.append(forward)
    assert 0 < sum(verdicts) < len(verdicts)


# --- plan_se2 -----------------------------------------------------------------------------


def test_planner_registry_and_unknown_names():
    assert {"rrtconnect", "rrtstar", "bitstar"} <= set(SE2_PLANNERS)
    with pytest.raises(ValueError, match="known: .*rrtconnect"):
        planner_info("rrt-connect")
    world = gap_world(0.8)
    with pytest.raises(ValueError, match="known: "):
        plan_se2(exact_valid(world), (1, 1.5, 0), [(3, 1.5, 0)], world.bounds, planner="nope")
    with pytest.raises(ValueError, match="known: none, shortcut, full"):
        plan_se2(exact_valid(world), (1, 1.5, 0), [(3, 1.5, 0)], world.bounds, simplify="max")
    assert set(SIMPLIFIERS) == {"none", "shortcut", "full"}


@pytest.mark.parametrize("planner", sorted(SE2_PLANNERS))
def test_every_planner_finds_an_exact_valid_path(planner):
    world = gap_world(0.8)
    validity = WalkingValidity(world)
    plan = plan_se2(validity, (1.0, 0.8, 0.0), [(3.0, 2.2, 1.0)], world.bounds, planner=planner,
                    time_limit_s=0.15 if SE2_PLANNERS[planner].optimizing else 2.0,
                    heading_weight_m=RADIUS, motion_valid=validity.motion_valid)
    assert plan.exact and plan.goal_index == 0
    assert np.allclose(plan.path[0], (1.0, 0.8, 0.0))
    assert np.allclose(plan.path[-1], (3.0, 2.2, 1.0))
    # the planner's guarantee: its motions pass the motion check it was given
    assert validity.path_valid(plan.path, 0.02)


def test_plan_statuses_are_exact_or_nothing():
    world = room_world()
    valid = exact_valid(world)
    # a goal inside the closed room: OMPL may have an approximate solution, which is no path
    plan = plan_se2(valid, (1.0, 3.0, 0.0), [(4.0, 3.0, 0.0)], world.bounds, time_limit_s=0.2)
    assert plan.status == "no path" and plan.path is None and not plan.exact
    assert plan_se2(valid, (1.5, 1.0, 0.0), [(4.0, 1.0, 0.0)], world.bounds).status == "invalid start"
    assert plan_se2(valid, (1.0, 3.0, 0.0), [(1.5, 1.0, 0.0)], world.bounds).status == "invalid goal"


def test_max_checks_stops_the_planner():
    world = room_world()
    plan = plan_se2(exact_valid(world), (1.0, 3.0, 0.0), [(4.0, 3.0, 0.0)], world.bounds,
                    time_limit_s=30.0, max_checks=500)
    assert plan.status == "no path" and plan.checks < 1500 and plan.plan_time_s < 5.0


def test_shortcutting_shortens():
    world = gap_world(0.8)
    validity = WalkingValidity(world)
    for name in ("shortcut", "full"):
        plan = plan_se2(validity, (1.0, 0.4, 0.0), [(3.0, 0.4, 2.0)], world.bounds, simplify=name,
                        heading_weight_m=RADIUS, motion_valid=validity.motion_valid, range_m=0.3)
        assert plan.exact
        raw, short = WalkingPath.from_array(plan.raw_path), WalkingPath.from_array(plan.path)
        assert len(plan.raw_path) > 2
        assert short.weighted_length(RADIUS) < raw.weighted_length(RADIUS) - 1e-6
        assert validity.path_valid(plan.path, 0.02)


def test_seed_ompl_is_idempotent_and_keeps_the_first_seed(caplog):
    seed = seed_ompl(123)
    assert ompl_seed() == seed
    assert seed_ompl(seed) == seed
    with caplog.at_level("WARNING"):
        assert seed_ompl(seed + 1) == seed
    assert "ignored" in caplog.text
    with pytest.raises(ValueError, match="known: none"):
        seed_ompl(seed, log_level="loud")


DETERMINISM_SCRIPT = textwrap.dedent("""
    import json, math, sys
    import numpy as np
    sys.path.insert(0, {repo!r})
    from envmanip_tamp.backends.ompl_planning import seed_ompl
    from envmanip_tamp.samplers.walking_path import (FootprintWalkingWorld, GoalRegion, WalkingCache,
        sample_walking_path)
    from envmanip_tamp.world.footprint import Footprint
    from envmanip_tamp.world.shapes import Box, Pose2D
    seed_ompl(int(sys.argv[1]))
    planner = sys.argv[2]
    def box(x, y, sx, sy, yaw=0.0):
        return Footprint.of_shape(Box((sx, sy, 1.0)), Pose2D(x, y, yaw))
    world = FootprintWalkingWorld(((0, 0), (6, 4)), (0.36, 0.62), {{
        "a": box(2.0, 1.2, 0.1, 2.4), "b": box(4.0, 2.8, 0.1, 2.4), "c": Footprint.disk(3.0, 2.0, 0.3)}})
    cache, out = WalkingCache(), []
    for k, goal in enumerate([Pose2D(5.3, 0.6, 0.0), GoalRegion(5.3, 3.4, 0.1, None), Pose2D(1.0, 3.5, 2.0)]):
        o = sample_walking_path(world, Pose2D(0.6, 0.6, 0.0), goal, rng=np.random.default_rng(k), cache=cache,
                                planner=planner)
        out.append(o.value.waypoints if o.ok else str(o.failure))
    print(json.dumps(out))
""")


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
@pytest.mark.parametrize("planner", ["lattice", "rrtconnect"])
def test_same_seed_same_paths_across_processes(tmp_path, planner):
    script = tmp_path / "plan.py"
    script.write_text(DETERMINISM_SCRIPT.format(repo=str(REPO)))

    def run(seed: int) -> list:
        done = subprocess.run([sys.executable, str(script), str(seed), planner], capture_output=True, text=True,
                              timeout=120, check=True)
        return json.loads(done.stdout.strip().splitlines()[-1])

    first, second = run(7), run(7)
    assert first == second
    assert all(isinstance(p, list) and len(p) >= 2 for p in first)
    if planner == "rrtconnect":
        assert first != run(8)  # the seed matters (three nontrivial plans all equal would be a fluke)
    else:
        assert first == run(8)  # the lattice search draws nothing at random


# --- the sampler --------------------------------------------------------------------------


def test_straight_walk_when_free():
    world = gap_world(0.8)
    out = sample(world, Pose2D(0.5, 0.5, 0.0), Pose2D(1.5, 2.5, 0.5))
    assert out.ok and "straight" in out.detail
    assert out.value.waypoints == ((0.5, 0.5, 0.0), (1.5, 2.5, 0.5))


def test_sidestepping_through_a_gap_narrower_than_the_robot():
    world = gap_world(0.45)  # the robot is 0.62 m wide and 0.36 m deep
    out = sample(world, Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0))
    assert out.ok, out.detail
    assert_dense_valid(world, out.value)
    dense = densify(out.value, 0.01, RADIUS)
    in_gap = dense[np.abs(dense[:, 0] - 2.0) < 0.05]
    assert len(in_gap) and np.all(np.abs(np.cos(in_gap[:, 2])) < 0.35)  # turned sideways in the gap


def test_a_gap_too_narrow_is_proven_impossible():
    world = gap_world(0.30)
    out = sample(world, Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0))
    assert out.failure is Failure.PROVEN_NO_PATH, out.detail
    # the proof says which: the inscribed disc cannot pass, or the optimistic grid is disconnected
    assert "disc inscribed in the robot's footprint" in out.detail or "clearance >= 0.032 m" in out.detail


def test_a_walled_off_goal_is_proven_impossible_and_the_proof_is_reused():
    world = room_world()
    cache = WalkingCache()
    out = sample(world, Pose2D(1.0, 3.0, 0.0), GoalRegion(4.0, 3.0, 0.05, None), cache=cache)
    assert out.failure is Failure.PROVEN_NO_PATH
    again = sample(world, Pose2D(0.8, 0.6, 1.0), GoalRegion(4.2, 2.9, 0.05, None), cache=cache)
    assert again.failure is Failure.PROVEN_NO_PATH
    assert again.detail.startswith("no walking path") and "0 checks" not in again.detail
    # with the room's west wall ignored, the goal is reachable
    ok = sample(world, Pose2D(1.0, 3.0, 0.0), GoalRegion(4.0, 3.0, 0.05, None), ignore=("room_w",))
    assert ok.ok
    assert_dense_valid(world, ok.value, ("room_w",))


def test_goal_regions_and_start_collisions():
    world = room_world()
    region = GoalRegion(2.5, 0.8, 0.1, 1.0, 0.2)
    out = sample(world, Pose2D(0.5, 3.5, -1.0), region)
    assert out.ok and region.contains(out.value.end)
    assert out.value.start == Pose2D(0.5, 3.5, -1.0)
    assert sample(world, Pose2D(1.5, 1.0, 0.0), region).failure is Failure.COLLISION


def test_running_out_of_budget_is_no_path():
    world = FootprintWalkingWorld(((0, 0), (6, 4)), FOOT, {
        f"w{i}": box(1.0 + i, 2.0 + (1.2 if i % 2 else -1.2), 0.1, 3.6) for i in range(5)})
    out = sample(world, Pose2D(0.5, 0.5, 0.0), Pose2D(5.5, 3.5, 0.0), budget=Budget(attempts=1, time_s=0.0),
                 prove=False)
    assert out.failure is Failure.NO_PATH


@pytest.mark.parametrize("seed", [0, *(pytest.param(s, marks=pytest.mark.slow) for s in (1, 2, 3, 4, 5))])
def test_paths_in_clutter_are_valid_and_reach_the_goal(seed):
    world = clutter_world(seed)
    rng = np.random.default_rng(100 + seed)
    cache = WalkingCache()
    found = 0
    for _ in range(4):
        poses = []
        while len(poses) < 2:
            p = Pose2D(rng.uniform(0.3, 5.7), rng.uniform(0.3, 3.7), rng.uniform(-math.pi, math.pi))
            if not world.footprint_collides(p):
                poses.append(p)
        out = sample(world, poses[0], poses[1], seed=seed, cache=cache)
        # random clutter has passages only a few mm wider than the robot: the planner may run
        # out of budget there (then the complete check must not have claimed a proof)
        assert out.failure in (None, Failure.PROVEN_NO_PATH, Failure.NO_PATH), out.detail
        if out.failure is Failure.NO_PATH:
            assert "connects start and goal" in out.detail
        if out.ok:
            found += 1
            assert out.value.start == poses[0] and out.value.end == poses[1]
            assert_dense_valid(world, out.value)
    assert found


# --- soundness of the complete check ------------------------------------------------------


@pytest.mark.parametrize("gap", [0.30, 0.45, 0.70, *(pytest.param(g, marks=pytest.mark.slow)
                                                    for g in (0.37, 0.38, 0.40, 0.42, 0.50, 0.55))])
def test_the_proof_only_rules_out_paths_of_small_clearance(gap):
    world = gap_world(gap)
    start, goal = Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0)
    proof = path_exists_proof(world, start, goal)
    seconds = 3.0 if gap >= 0.45 else 1.0 if gap > 0.36 else 0.3
    out = sample(world, start, goal, prove=False, budget=Budget(attempts=8, time_s=seconds))
    if out.ok:
        assert_dense_valid(world, out.value)
        tightest = min(clearance(world, Pose2D(*p)) for p in densify(out.value, 0.01, RADIUS)
                       if min(math.hypot(p[0] - e.x, p[1] - e.y) for e in (start, goal)) > proof.end_radius_m)
        if proof.no_path:
            assert tightest < proof.clearance_m
    if gap < 0.36:
        assert proof.no_path and not out.ok
    if gap >= 0.36 + 2 * proof.clearance_m + 0.02:
        assert not proof.no_path and out.ok


def test_the_proof_is_not_claimed_for_ends_too_close():
    proof = path_exists_proof(gap_world(0.30), Pose2D(1.0, 1.5, 0.0), Pose2D(1.15, 1.5, 0.0))
    assert not proof.no_path and "too close" in proof.detail


# --- the FCL world ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def lab():
    from envmanip_tamp.backends.fcl_collision import FclCollisionWorld
    from envmanip_tamp.samplers.walking_path import FclWalkingWorld
    from envmanip_tamp.world.scene import load_scene

    path = REPO / "scenes" / "paper_lab.yaml"
    if not path.exists():
        pytest.skip("scenes/paper_lab.yaml is not there yet")
    scene = load_scene(path, movable_types={"chair", "trash_box", "box", "table"},
                       geometry_roots=((REPO / "geometry").resolve(),))
    return scene, FclWalkingWorld(FclCollisionWorld(scene))


def test_fcl_adapter_agrees_with_the_footprint_world(lab):
    scene, world = lab
    pure = FootprintWalkingWorld.from_scene(scene)
    assert len(world.obstacle_footprints(ignore=("table_8",))) == len(pure.obstacles) - 1
    rng = np.random.default_rng(0)
    for _ in range(500):
        p = Pose2D(rng.uniform(0, 10), rng.uniform(0, 8), rng.uniform(-math.pi, math.pi))
        gap = clearance(pure, p)
        if abs(gap) > 2e-3:  # away from the touching tolerance
            assert world.footprint_collides(p) == pure.footprint_collides(p)
        lower = pure.footprint_clearance(p)  # a lower bound on the distance FCL measures
        assert lower <= gap + 1e-9
        if lower > 1e-3:
            assert world.footprint_clearance(p) >= lower - 1e-6
        elif gap < -2e-3:
            assert world.footprint_clearance(p) <= 0.0


@pytest.mark.parametrize("ignore", [("brown_box_5", "red_chair_2", "red_chair_3"),
                                    ("blue_trash_box_7", "red_chair_3")])
def test_lab_walks_around_the_displaced_objects(lab, ignore):
    scene, world = lab
    goal = GoalRegion.of_goal(scene.goal)
    out = sample(world, scene.start, goal, ignore=ignore)
    assert out.ok, out.detail
    assert goal.contains(out.value.end)
    assert_dense_valid(world, out.value, ignore)


def test_lab_goal_is_proven_unreachable_with_every_object_in_place(lab):
    scene, world = lab
    out = sample(world, scene.start, GoalRegion.of_goal(scene.goal))
    assert out.failure is Failure.PROVEN_NO_PATH, out.detail


def test_a_walk_asked_after_its_deadline_fails_with_budget_exhausted_at_once():
    out = sample(gap_world(1.0), Pose2D(1.0, 1.5), Pose2D(3.0, 1.5),
                 budget=Budget(attempts=8, time_s=30.0).until(time.perf_counter() - 1.0))
    assert out.failure == Failure.BUDGET and "time limit" in out.detail


def test_disk_reachability_rules_out_only_poses_no_walk_reaches():
    closed = gap_world(0.2)  # narrower than the robot's shorter side: no way through
    maybe = disk_reachability(closed, Pose2D(1.0, 1.5), cache=WalkingCache())
    assert maybe(Pose2D(1.0, 0.5, 1.0)) and not maybe(Pose2D(3.0, 1.5))
    open_ = gap_world(0.5)  # the robot sidesteps through it
    assert disk_reachability(open_, Pose2D(1.0, 1.5))(Pose2D(3.0, 1.5))
    assert sample(open_, Pose2D(1.0, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0)).ok

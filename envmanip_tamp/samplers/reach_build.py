"""Building the reachable area of each hand (`envmanip_tamp.samplers.reach_map`).

Building: each of :data:`SLABS` slabs of the grid (along z) is flood-filled from its cell
nearest to the hand's nominal position, each cell's IK warm-started from a solved neighbour (a
cell that fails gets a second try from another neighbour); cells a fill never reaches are
unreachable. When the robot is left-right symmetric (:func:`mirror_joints`, checked on the
model) only the right hand is computed and the left map is its mirror image. The slabs run in
worker processes when two cores are available; the result does not depend on it. The
posture that reached each cell is kept, so that the IK sampler can start next to its answer
(:meth:`ReachableArea.posture`, :func:`~envmanip_tamp.samplers.whole_body_ik.seed_from_area`).

Only the hand's *position* is tasked (the other arm keeps its nominal posture): the
approach direction is a property of a grasp, not of a point, and the standing location
search of the paper asks only whether a grasp point lies in the area. The IK sampler then
checks the grasp's approach direction, collisions and the exact posture. Self-collision is
not part of the map (a grasp point inside the robot's own body cannot be an object's).
"""

from __future__ import annotations

import concurrent.futures
import itertools
import multiprocessing
import os
import queue as queue_module
import threading
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.backends.whole_body_ik import (
    HandTask,
    IkProblem,
    IkSettings,
    solve_ik,
    standing_problem,
)
from envmanip_tamp.samplers.reach_map import MAP_SETTINGS, Progress, ReachableArea, ReachGrid, cache_key
from envmanip_tamp.world.robot import SIDES, RobotDescription, load_robot_description

_NEIGHBOURS = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
_TRIES = 2  # IK attempts per cell, each from a different solved neighbour
_START_TRIES = 10  # cells nearest to the hanging hand tried as a fill's start
PostureTable = dict[tuple[int, int, int], np.ndarray]
SLABS = 2
"""The grid is filled in this many slabs along z, independently (and in parallel)."""

Region = tuple[tuple[int, int], tuple[int, int], tuple[int, int]]
"""Index ranges ``((i0, i1), (j0, j1), (k0, k1))`` (ends exclusive) of a box of cells."""


def build_hand_map(robot: PinocchioRobot, hand: str, grid: ReachGrid,
                   settings: IkSettings = MAP_SETTINGS,
                   progress: Callable[[int], None] | None = None,
                   region: Region | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The boolean map (``grid.shape``) of one hand over ``region`` (default: the whole grid;
    cells outside it stay ``False``) and the postures found, float32 (grid.shape + (nq,)),
    NaN where nothing was found. See the module docstring for the flood fill.

    progress(n) is called now and then with the number of newly settled cells.
    """
    shape = grid.shape
    region = region or ((0, shape[0]), (0, shape[1]), (0, shape[2]))
    frame = robot.tool_frame(hand)
    base = standing_problem(robot, (0.0, 0.0, 0.0), (HandTask(frame, (0.0, 0.0, 0.0)),))
    reached = np.zeros(shape, dtype=bool)
    postures = np.full(shape + (robot.nq,), np.nan, dtype=np.float32)
    tries = np.zeros(shape, dtype=np.int8)
    reported = pending = 0

    def solve(index: tuple[int, int, int], seed: np.ndarray):
        nonlocal pending
        problem = IkProblem((HandTask(frame, tuple(grid.centre(index))),), base.soles,
                            base.polygon, base.nominal, base.variables, base.legs,
                            base.structure)
        pending += tries[index] == 0
        tries[index] += 1
        return solve_ik(robot, problem, seed, settings)

    nominal = base.nominal
    queue: deque[tuple[tuple[int, int, int], np.ndarray]] = deque()
    # Start from the region's cell nearest to where the hand hangs (the next if it fails).
    home = robot.hand_poses(nominal)[hand].translation
    cells = np.stack(np.meshgrid(*(np.arange(lo, hi) for lo, hi in region), indexing="ij"),
                     axis=-1).reshape(-1, 3)
    order = np.argsort(np.linalg.norm(grid.lower + grid.step * cells - home, axis=1),
                       kind="stable")
    for flat in order[:_START_TRIES]:
        start = (int(cells[flat][0]), int(cells[flat][1]), int(cells[flat][2]))
        result = solve(start, nominal)
        if result.success:
            reached[start] = True
            postures[start] = result.q
            queue.append((start, result.q))
            break
    while queue:
        index, q = queue.popleft()
        for step in _NEIGHBOURS:
            neighbour = (index[0] + step[0], index[1] + step[1], index[2] + step[2])
            if not all(region[a][0] <= neighbour[a] < region[a][1] for a in range(3)):
                continue
            if reached[neighbour] or tries[neighbour] >= _TRIES:
                continue
            result = solve(neighbour, q)
            if result.success:
                reached[neighbour] = True
                postures[neighbour] = result.q
                queue.append((neighbour, result.q))
        if progress is not None and pending >= 200:
            reported += pending
            progress(int(pending))
            pending = 0
    if progress is not None:
        size = int(np.prod([hi - lo for lo, hi in region]))
        progress(size - reported)  # the cells the fill never reached are settled too
    return reached, postures


def build_reachable_area(robot: PinocchioRobot, *, step: float = 0.05,
                         grid: ReachGrid | None = None, progress: Progress | None = None,
                         workers: int | None = None) -> ReachableArea:
    """Compute the reachable area of both hands of ``robot``.

    grid: the cells (default :class:`ReachGrid` with ``step``, m). progress(done, total):
    cells settled so far and in all. workers: processes to use (default: 2 if the machine
    has two cores, else 1; 1 computes in this process; the result is the same).

    When the robot is mirror-symmetric (:func:`mirror_joints`) and the grid symmetric about
    the stance's x-z plane, only the right hand is computed and the left map (and postures)
    are its mirror. The grid is split into :data:`SLABS` slabs along z, filled
    independently. The posture found for each reachable cell is kept in the result.
    """
    grid = grid if grid is not None else ReachGrid(step=step)
    symmetric = abs(grid.y[0] + grid.y[1]) < 1e-9 and mirror_joints(robot) is not None
    hands = ("right",) if symmetric else SIDES
    tasks = [(hand, region) for hand in hands for region in _slabs(grid, SLABS)]
    total = int(np.prod(grid.shape)) * len(hands)
    done = 0

    def advance(n: int) -> None:
        nonlocal done
        done = min(total, done + n)
        if progress is not None:
            progress(done, total)

    if progress is not None:
        progress(0, total)
    if workers is None:
        workers = min(2, os.cpu_count() or 1)
    if workers <= 1:
        parts = [(hand, *build_hand_map(robot, hand, grid, MAP_SETTINGS, advance, region))
                 for hand, region in tasks]
    else:
        parts = _build_in_processes(robot.description, grid, tasks, workers, advance)
    maps = {hand: np.zeros(grid.shape, dtype=bool) for hand in hands}
    postures = {hand: np.full(grid.shape + (robot.nq,), np.nan, np.float32) for hand in hands}
    for hand, part, found in parts:
        maps[hand] |= part
        postures[hand][part] = found[part]
    if symmetric:
        partner, sign = mirror_joints(robot)
        maps["left"] = maps["right"][:, ::-1, :].copy()
        postures["left"] = mirror_configurations(postures["right"][:, ::-1, :], partner, sign)
    return ReachableArea(grid, {hand: maps[hand] for hand in SIDES},
                         cache_key(robot.description, grid), robot.description.name,
                         {hand: postures[hand][maps[hand]] for hand in SIDES})


def mirror_configurations(q: np.ndarray, partner: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """The mirror images (in the x-z plane) of configurations ``q`` (..., nq), given the
    joint pairing of :func:`mirror_joints`: base y and the quaternion's x and z change sign,
    joint ``k`` takes ``sign[k]`` times its partner's value."""
    image = np.array(q, copy=True)
    image[..., 1] = -q[..., 1]
    image[..., 3] = -q[..., 3]
    image[..., 5] = -q[..., 5]
    image[..., 7:] = sign * q[..., 7:][..., partner]
    return image


def _slabs(grid: ReachGrid, count: int) -> list[Region]:
    nx, ny, nz = grid.shape
    bounds = np.linspace(0, nz, min(count, nz) + 1).round().astype(int)
    return [((0, nx), (0, ny), (int(lo), int(hi))) for lo, hi in itertools.pairwise(bounds)]


def mirror_joints(robot: PinocchioRobot, trials: int = 4,
                  tolerance: float = 1e-9) -> tuple[np.ndarray, np.ndarray] | None:
    """The robot's left-right mirror symmetry, if it has one: ``(partner, sign)``.

    ``partner[k]`` is the joint (index into ``joint_names``) that mirrors joint ``k`` in the
    stance's x-z plane and ``sign[k]`` (+1 or -1) how its angle maps: the configuration with
    joints ``sign * q[partner]`` is the mirror image of ``q``. Joints are paired by where
    they sit and turn in the nominal posture; the pairing is accepted only if the limits and
    the nominal posture mirror, and if, for a few random configurations, the mirrored
    configuration puts the left hand, the soles and the centre of mass at the mirror images
    (within ``tolerance``, m) of the right hand, the soles and the CoM. ``None`` otherwise.
    """
    mirror = np.diag([1.0, -1.0, 1.0])
    q0 = robot.nominal_configuration()
    names = robot.joint_names
    # Each joint's origin and world axis (its column of any frame Jacobian below it).
    places = [robot.frame_placement(q0, name).translation for name in names]
    axes = [robot.frame_jacobian(q0, name)[3:, 6 + k] for k, name in enumerate(names)]
    partner = np.full(len(names), -1)
    sign = np.zeros(len(names))
    for k in range(len(names)):
        image, turned = mirror @ places[k], -(mirror @ axes[k])  # a mirrored rotation's axis
        for m in range(len(names)):
            if np.linalg.norm(places[m] - image) > 1e-9:
                continue
            if np.linalg.norm(axes[m] - turned) < 1e-9:
                partner[k], sign[k] = m, 1.0
            elif np.linalg.norm(axes[m] + turned) < 1e-9:
                partner[k], sign[k] = m, -1.0
        if partner[k] < 0:
            return None
    lower, upper = robot.joint_limits()
    image_lower = np.where(sign > 0, lower[partner], -upper[partner])
    image_upper = np.where(sign > 0, upper[partner], -lower[partner])
    nominal = q0[7:]
    if (not np.allclose(image_lower, lower, atol=tolerance)
            or not np.allclose(image_upper, upper, atol=tolerance)
            or not np.allclose(sign * nominal[partner], nominal, atol=tolerance)):
        return None
    feet = robot.description.feet
    if feet["right"].size != feet["left"].size:
        return None
    rng = np.random.default_rng(0)
    for _ in range(trials):
        q = robot.configuration((0.0, 0.0, 0.0), rng.uniform(lower, upper))
        image = q.copy()
        image[7:] = sign * q[7:][partner]
        for a, b in (("right_tool", "left_tool"), ("right_sole", "left_sole")):
            if np.linalg.norm(robot.frame_placement(image, b).translation
                              - mirror @ robot.frame_placement(q, a).translation) > tolerance:
                return None
        if np.linalg.norm(robot.com(image) - mirror @ robot.com(q)) > tolerance:
            return None
    return partner, sign


def _build_in_processes(description: RobotDescription, grid: ReachGrid,
                        tasks: Sequence[tuple[str, Region]], workers: int,
                        advance: Callable[[int], None]
                        ) -> list[tuple[str, np.ndarray, np.ndarray]]:
    # fork where it is safe (one thread): spawn re-runs an unguarded main script per worker.
    fork = "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1
    context = multiprocessing.get_context("fork" if fork else "spawn")
    queue = context.Queue()
    parts: list[tuple[str, np.ndarray, np.ndarray]] = []
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                                initializer=_worker_init,
                                                initargs=(queue,)) as pool:
        futures = {pool.submit(_worker_build, str(description.source),
                               str(description.urdf_path.parent), hand, grid, region): hand
                   for hand, region in tasks}
        remaining = set(futures)
        while remaining:
            finished, remaining = concurrent.futures.wait(remaining, timeout=0.2)
            _drain(queue, advance)
            for future in finished:
                parts.append((futures[future], *future.result()))
        _drain(queue, advance)
    return parts


def _drain(queue: Any, advance: Callable[[int], None]) -> None:
    while True:
        try:
            advance(queue.get_nowait())
        except queue_module.Empty:  # nothing more for now
            return


_WORKER_QUEUE: Any = None


def _worker_init(queue: Any) -> None:
    global _WORKER_QUEUE
    _WORKER_QUEUE = queue


def _worker_build(source: str, root: str, hand: str, grid: ReachGrid, region: Region
                  ) -> tuple[np.ndarray, np.ndarray]:
    description = load_robot_description(Path(source), allowed_roots=[Path(root)])
    robot = PinocchioRobot(description)
    queue = _WORKER_QUEUE
    return build_hand_map(robot, hand, grid, MAP_SETTINGS,
                          None if queue is None else queue.put, region)


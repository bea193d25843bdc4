"""The reachable area of each hand (paper VI-A and Fig. 6), computed once and cached.

A hand's reachable area is the set of points, relative to the stance, that the hand's grasp
centre reaches by whole-body IK with both soles fixed at the stance, the centre of mass at
least 2 cm inside the support polygon and every joint within its limits. It is sampled on a
grid in the **stance frame**: the base's floor pose (x, y, yaw) of
:meth:`~envmanip_tamp.backends.pinocchio_robot.PinocchioRobot.configuration`, origin on the
floor below the base, x forward (the heading), y to the left, z up. (For hrp2 the soles'
midpoint lies 2.4 cm ahead of that origin.)

Only the hand's *position* is tasked (the other arm keeps its nominal posture): the
approach direction is a property of a grasp, not of a point, and the standing location
search of the paper asks only whether a grasp point lies in the area. The IK sampler then
checks the grasp's approach direction, collisions and the exact posture. Self-collision is
not part of the map (a grasp point inside the robot's own body cannot be an object's).

Building: each of :data:`SLABS` slabs of the grid (along z) is flood-filled from its cell
nearest to the hand's nominal position, each cell's IK warm-started from a solved neighbour (a
cell that fails gets a second try from another neighbour); cells a fill never reaches are
unreachable. When the robot is left-right symmetric (:func:`mirror_joints`, checked on the
model) only the right hand is computed and the left map is its mirror image. The slabs run in
worker processes when two cores are available; the result does not depend on it. The
posture that reached each cell is kept, so that the IK sampler can start next to its answer
(:meth:`ReachableArea.posture`, :func:`~envmanip_tamp.samplers.whole_body_ik.seed_from_area`).

A map is keyed by a sha256 of the robot description file, the URDF, the grid, the map's IK
settings and :data:`ALGORITHM_VERSION` (:func:`cache_key`). :func:`load_or_build` takes it
from the cache (``.npz`` under :func:`default_cache_dir`), else from the file shipped beside
the robot's description (:func:`shipped_path`; the built-in hrp2 has one, written by
``tools/build_reachable_area.py --ship``), else builds it and caches it (written
atomically). A file whose key is not the robot's is never used; loading takes milliseconds.
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import io
import math
import multiprocessing
import os
import threading
import zipfile
import zlib
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from envmanip_tamp.atomic import write_atomic
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.backends.whole_body_ik import (
    HandTask,
    IkProblem,
    IkSettings,
    solve_ik,
    standing_problem,
)
from envmanip_tamp.world.robot import SIDES, RobotDescription, load_robot_description
from envmanip_tamp.world.shapes import Pose2D

ALGORITHM_VERSION = 4
"""Bumped whenever the way the map is computed changes: it invalidates cached maps."""

MAP_SETTINGS = IkSettings(max_iterations=20, stall_iterations=3)
"""IK settings of the map: the sampler's tolerances, a shorter iteration budget."""

HAND_COLOURS: Mapping[str, str] = MappingProxyType({"right": "#2ca02c", "left": "#e8c21a"})
"""Paper Fig. 6: green for the right arm, yellow for the left."""

Progress = Callable[[int, int], None]
"""``progress(done, total)``: cells settled so far and in all, over both hands."""


@dataclass(frozen=True, slots=True)
class GridSpec:
    """A regular grid of cell centres in the stance frame (m).

    Centres run from each range's low end to its high end (inclusive) in steps of ``step``.
    """

    x: tuple[float, float] = (-0.3, 1.1)
    y: tuple[float, float] = (-0.9, 0.9)
    z: tuple[float, float] = (0.0, 1.6)
    step: float = 0.05

    def __post_init__(self) -> None:
        if not self.step > 0.0:
            raise ValueError(f"grid step must be positive, got {self.step}")
        for name in ("x", "y", "z"):
            lo, hi = getattr(self, name)
            if not hi >= lo:
                raise ValueError(f"grid range {name} = ({lo}, {hi}) is empty")
            object.__setattr__(self, name, (float(lo), float(hi)))
        object.__setattr__(self, "step", float(self.step))

    @property
    def lower(self) -> np.ndarray:
        """The first cell centre (3,), m."""
        return np.array([self.x[0], self.y[0], self.z[0]])

    @property
    def shape(self) -> tuple[int, int, int]:
        """Cells along x, y and z."""
        return tuple(int(math.floor((hi - lo) / self.step + 1e-9)) + 1
                     for lo, hi in (self.x, self.y, self.z))  # type: ignore[return-value]

    def centre(self, index: Sequence[int]) -> np.ndarray:
        """Centre (3,) of the cell at ``index`` = (i, j, k), m."""
        return self.lower + self.step * np.asarray(index, dtype=float)

    def index(self, point: Sequence[float]) -> tuple[int, int, int] | None:
        """Index of the cell nearest to ``point`` (stance frame, m), ``None`` off the grid
        (more than half a step beyond its outer centres)."""
        cell = []
        for value, (lo, _), size in zip(point, (self.x, self.y, self.z), self.shape):
            i = math.floor((float(value) - lo) / self.step + 0.5)
            if not 0 <= i < size:
                return None
            cell.append(i)
        return cell[0], cell[1], cell[2]

    def key(self) -> str:
        """A canonical text form, part of the cache key."""
        return f"x={self.x!r};y={self.y!r};z={self.z!r};step={self.step!r}"


@dataclass(frozen=True, eq=False)
class ReachableArea:
    """Per hand, which cells of ``grid`` the hand reaches with balance, and how.

    maps: hand -> read-only boolean array of ``grid.shape``. postures: hand -> read-only
    float32 array (reachable cells, nq) of the configuration that reached each reachable
    cell, in the order of ``np.argwhere(maps[hand])``, with the stance at the origin
    (:meth:`posture`); or ``None``. robot_hash: the cache key the map was built under (robot
    files, grid, algorithm version). robot_name: for display.
    """

    grid: GridSpec
    maps: Mapping[str, np.ndarray] = field(repr=False)
    robot_hash: str = ""
    robot_name: str = ""
    postures: Mapping[str, np.ndarray] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        maps, ranks, postures = {}, {}, {}
        for hand, cells in self.maps.items():
            array = np.array(cells, dtype=bool)
            if array.shape != self.grid.shape:
                raise ValueError(f"map of the {hand} hand has shape {array.shape}, "
                                 f"the grid {self.grid.shape}")
            array.flags.writeable = False
            maps[hand] = array
            rank = np.cumsum(array.ravel(), dtype=np.int64).reshape(array.shape) - 1
            rank.flags.writeable = False
            ranks[hand] = rank
            if self.postures is not None:
                table = np.array(self.postures[hand], dtype=np.float32)
                if table.ndim != 2 or len(table) != int(array.sum()):
                    raise ValueError(f"postures of the {hand} hand: expected one row per "
                                     f"reachable cell ({int(array.sum())}), got {table.shape}")
                table.flags.writeable = False
                postures[hand] = table
        object.__setattr__(self, "maps", MappingProxyType(maps))
        object.__setattr__(self, "_ranks", MappingProxyType(ranks))
        if self.postures is not None:
            object.__setattr__(self, "postures", MappingProxyType(postures))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ReachableArea):
            return NotImplemented
        if (self.postures is None) != (other.postures is None):
            return False
        return (self.grid == other.grid and self.robot_hash == other.robot_hash
                and set(self.maps) == set(other.maps)
                and all(np.array_equal(self.maps[h], other.maps[h]) for h in self.maps)
                and (self.postures is None
                     or all(np.array_equal(self.postures[h], other.postures[h])
                            for h in self.maps)))

    def posture(self, hand: str, point_in_stance_frame: Sequence[float]) -> np.ndarray | None:
        """The configuration (nq,) that put ``hand`` on the centre of the cell nearest to the
        point (stance frame, m), with the stance at the floor origin: a seed for the IK.
        ``None`` if that cell is not reachable or no postures were kept."""
        index = self.grid.index(point_in_stance_frame)
        if self.postures is None or index is None or not self.maps[hand][index]:
            return None
        return self.postures[hand][self._ranks[hand][index]].astype(float)

    __hash__ = None  # type: ignore[assignment]

    def contains(self, hand: str, point_in_stance_frame: Sequence[float]) -> bool:
        """Whether the cell nearest to the point (stance frame, m) is reachable by ``hand``."""
        index = self.grid.index(point_in_stance_frame)
        return index is not None and bool(self.maps[hand][index])

    def contains_world(self, hand: str, point: Sequence[float], stance: Pose2D) -> bool:
        """:meth:`contains` for a world point (m) and the stance's floor pose."""
        return self.contains(hand, to_stance_frame(point, stance))

    def contains_world_many(self, hand: str, point: Sequence[float], stances: Sequence[Pose2D]) -> np.ndarray:
        """:meth:`contains_world` of one world point (m) for many stances at once, a
        boolean array (same arithmetic, vectorised over the stances)."""
        x, y, z = (float(v) for v in point)
        cos = np.array([math.cos(st.yaw) for st in stances])
        sin = np.array([math.sin(st.yaw) for st in stances])
        dx = x - np.array([st.x for st in stances])
        dy = y - np.array([st.y for st in stances])
        local = (cos * dx + sin * dy, -sin * dx + cos * dy, np.full(len(stances), z))
        grid, inside = self.grid, np.ones(len(stances), dtype=bool)
        cells = []
        for values, (lo, _), size in zip(local, (grid.x, grid.y, grid.z), grid.shape):
            i = np.floor((values - lo) / grid.step + 0.5).astype(np.int64)
            inside &= (i >= 0) & (i < size)
            cells.append(np.clip(i, 0, size - 1))
        return inside & self.maps[hand][cells[0], cells[1], cells[2]].astype(bool)

    def points(self, hand: str) -> np.ndarray:
        """Centres (N, 3) of the cells ``hand`` reaches, stance frame, m."""
        return self.grid.lower + self.grid.step * np.argwhere(self.maps[hand]).astype(float)

    def count(self, hand: str) -> int:
        """Number of reachable cells of ``hand``."""
        return int(self.maps[hand].sum())


def to_stance_frame(point: Sequence[float], stance: Pose2D) -> np.ndarray:
    """A world point (m) in the stance frame of floor pose ``stance``."""
    x, y, z = (float(v) for v in point)
    c, s = math.cos(stance.yaw), math.sin(stance.yaw)
    dx, dy = x - stance.x, y - stance.y
    return np.array([c * dx + s * dy, -s * dx + c * dy, z])


# --- building ------------------------------------------------------------------------------

_NEIGHBOURS = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
_TRIES = 2  # IK attempts per cell, each from a different solved neighbour
_START_TRIES = 10  # cells nearest to the hanging hand tried as a fill's start
PostureTable = dict[tuple[int, int, int], np.ndarray]
SLABS = 2
"""The grid is filled in this many slabs along z, independently (and in parallel)."""

Region = tuple[tuple[int, int], tuple[int, int], tuple[int, int]]
"""Index ranges ``((i0, i1), (j0, j1), (k0, k1))`` (ends exclusive) of a box of cells."""


def build_hand_map(robot: PinocchioRobot, hand: str, grid: GridSpec,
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
                         grid: GridSpec | None = None, progress: Progress | None = None,
                         workers: int | None = None) -> ReachableArea:
    """Compute the reachable area of both hands of ``robot``.

    grid: the cells (default :class:`GridSpec` with ``step``, m). progress(done, total):
    cells settled so far and in all. workers: processes to use (default: 2 if the machine
    has two cores, else 1; 1 computes in this process; the result is the same).

    When the robot is mirror-symmetric (:func:`mirror_joints`) and the grid symmetric about
    the stance's x-z plane, only the right hand is computed and the left map (and postures)
    are its mirror. The grid is split into :data:`SLABS` slabs along z, filled
    independently. The posture found for each reachable cell is kept in the result.
    """
    grid = grid if grid is not None else GridSpec(step=step)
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


def _slabs(grid: GridSpec, count: int) -> list[Region]:
    nx, ny, nz = grid.shape
    bounds = np.linspace(0, nz, min(count, nz) + 1).round().astype(int)
    return [((0, nx), (0, ny), (int(lo), int(hi))) for lo, hi in zip(bounds[:-1], bounds[1:])]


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


def _build_in_processes(description: RobotDescription, grid: GridSpec,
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
        except Exception:  # queue.Empty: nothing more for now
            return


_WORKER_QUEUE: Any = None


def _worker_init(queue: Any) -> None:
    global _WORKER_QUEUE
    _WORKER_QUEUE = queue


def _worker_build(source: str, root: str, hand: str, grid: GridSpec, region: Region
                  ) -> tuple[np.ndarray, np.ndarray]:
    description = load_robot_description(Path(source), allowed_roots=[Path(root)])
    robot = PinocchioRobot(description)
    queue = _WORKER_QUEUE
    return build_hand_map(robot, hand, grid, MAP_SETTINGS,
                          None if queue is None else queue.put, region)


# --- the cache and the shipped map ---------------------------------------------------------

def cache_key(description: RobotDescription, grid: GridSpec) -> str:
    """sha256 (hex) of the description file, the URDF, the grid, the map's IK settings and
    :data:`ALGORITHM_VERSION`."""
    digest = hashlib.sha256()
    digest.update(f"envmanip-reachable-area/{ALGORITHM_VERSION}\n".encode())
    for path in (description.source, description.urdf_path):
        data = Path(path).read_bytes()
        digest.update(f"{len(data)}\n".encode())
        digest.update(data)
    digest.update(grid.key().encode())
    digest.update(repr(MAP_SETTINGS).encode())
    return digest.hexdigest()


def default_cache_dir() -> Path:
    """``$ENVMANIP_CACHE``, else ``$XDG_CACHE_HOME/envmanip-tamp``, else
    ``~/.cache/envmanip-tamp``."""
    if os.environ.get("ENVMANIP_CACHE"):
        return Path(os.environ["ENVMANIP_CACHE"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "envmanip-tamp"
    return Path.home() / ".cache" / "envmanip-tamp"


def cache_path(description: RobotDescription, grid: GridSpec,
               cache_dir: Path | None = None) -> Path:
    """Where the map of ``description`` on ``grid`` is cached."""
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return folder / f"reachable-{description.name}-{cache_key(description, grid)[:20]}.npz"


def shipped_path(description: RobotDescription) -> Path:
    """Where a robot's map ships: beside its description file (``hrp2.yaml`` ->
    ``hrp2.reachable.npz``), written by ``tools/build_reachable_area.py --ship``. It is used
    only while its key matches the robot's files (:func:`cache_key`)."""
    source = Path(description.source)
    return source.with_name(f"{source.stem}.reachable.npz")


Mirror = tuple[np.ndarray, np.ndarray]
"""``(partner, sign)`` of :func:`mirror_joints`."""


def save_reachable_area(area: ReachableArea, path: Path, *, mirror: Mirror | None = None) -> None:
    """Write ``area`` to ``path`` (.npz) atomically, creating the folder.

    The file is a function of the map alone (fixed member order and timestamps): the same
    map gives the same bytes. Each hand's cells are packed bits; its postures are stored
    losslessly, column by column, as byte planes of the float32 bits' differences from the
    previous cell's. With ``mirror`` (the robot's :func:`mirror_joints`), a left hand whose
    map and postures are exactly the mirror image of the right one's is stored as such.
    """
    grid = area.grid
    members: dict[str, np.ndarray] = {
        "key": np.array(area.robot_hash),
        "robot": np.array(area.robot_name),
        "version": np.array(ALGORITHM_VERSION),
        "ranges": np.array([grid.x, grid.y, grid.z], dtype=float),
        "step": np.array(grid.step),
        "hands": np.array(list(area.maps)),
    }
    for hand, cells in area.maps.items():
        members[f"map_{hand}"] = np.packbits(cells, axis=None)
    if area.postures is not None:
        mirrored = (mirror is not None and set(area.maps) == set(SIDES)
                    and np.array_equal(area.maps["left"], area.maps["right"][:, ::-1, :])
                    and np.array_equal(_mirror_postures(area.maps, area.postures["right"], *mirror),
                                       area.postures["left"], equal_nan=True))
        for hand, table in area.postures.items():
            if mirrored and hand == "left":
                members["mirror_left"] = np.array("right")
                members["mirror_partner"] = np.asarray(mirror[0], dtype=np.int64)
                members["mirror_sign"] = np.asarray(mirror[1], dtype=np.float64)
            else:
                members[f"postures_{hand}_planes"] = _encode_postures(table)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, _npz_bytes(members))


def load_reachable_area(path: Path, expected_key: str | None = None) -> ReachableArea | None:
    """The map stored at ``path``; ``None`` if there is none, it cannot be read (truncated,
    corrupt, another format), or its key differs from ``expected_key``."""
    try:
        with np.load(Path(path), allow_pickle=False) as data:
            key = str(data["key"])
            if expected_key is not None and key != expected_key:
                return None
            if int(data["version"]) != ALGORITHM_VERSION:
                return None
            ranges = data["ranges"]
            grid = GridSpec(tuple(ranges[0]), tuple(ranges[1]), tuple(ranges[2]),
                            float(data["step"]))
            size = int(np.prod(grid.shape))
            hands = [str(hand) for hand in data["hands"]]
            maps = {hand: np.unpackbits(data[f"map_{hand}"], count=size).astype(bool)
                    .reshape(grid.shape) for hand in hands}
            postures: dict[str, np.ndarray] = {}
            for hand in hands:
                if f"postures_{hand}_planes" in data:
                    postures[hand] = _decode_postures(data[f"postures_{hand}_planes"])
                elif f"postures_{hand}" in data:  # the plain float32 table of earlier files
                    postures[hand] = data[f"postures_{hand}"]
            if "mirror_left" in data and "right" in postures:
                if not np.array_equal(maps["left"], maps["right"][:, ::-1, :]):
                    return None
                postures["left"] = _mirror_postures(maps, postures["right"],
                                                    data["mirror_partner"], data["mirror_sign"])
            return ReachableArea(grid, maps, key, str(data["robot"]),
                                 postures if set(postures) == set(hands) else None)
    except (OSError, EOFError, KeyError, IndexError, TypeError, ValueError,
            zipfile.BadZipFile, zlib.error):
        return None


def load_or_build(robot: PinocchioRobot, cache_dir: Path | None = None,
                  progress: Progress | None = None, *, grid: GridSpec | None = None,
                  workers: int | None = None) -> ReachableArea:
    """The reachable area of ``robot``: the one in the cache if there is one, else the one
    shipped beside the robot's description (:func:`shipped_path`), else built and cached.

    Either file is used only if its key is the robot's (:func:`cache_key`); one that is
    unreadable is passed over. cache_dir: default :func:`default_cache_dir`. progress: see
    :func:`build_reachable_area`, called only when building.
    """
    grid = grid if grid is not None else GridSpec()
    key = cache_key(robot.description, grid)
    path = cache_path(robot.description, grid, cache_dir)
    for source in (path, shipped_path(robot.description)):
        area = load_reachable_area(source, key)
        if area is not None:
            return area
    area = build_reachable_area(robot, grid=grid, progress=progress, workers=workers)
    save_reachable_area(area, path, mirror=mirror_joints(robot))
    return area


def _encode_postures(table: np.ndarray) -> np.ndarray:
    """(cells, nq) float32 -> uint8 (4, nq, cells): per joint, the bits' differences (mod
    2**32) from the previous cell's, as little-endian byte planes (which deflate well)."""
    bits = np.ascontiguousarray(np.asarray(table, dtype=np.float32).T).view(np.uint32)
    delta = bits.copy()
    delta[:, 1:] -= bits[:, :-1]
    planes = delta.astype("<u4").view(np.uint8).reshape(delta.shape + (4,))
    return np.ascontiguousarray(planes.transpose(2, 0, 1))


def _decode_postures(planes: np.ndarray) -> np.ndarray:
    """The inverse of :func:`_encode_postures`."""
    if planes.dtype != np.uint8 or planes.ndim != 3 or planes.shape[0] != 4:
        raise ValueError(f"posture planes: expected uint8 (4, nq, cells), got {planes.shape}")
    delta = planes[0].astype(np.uint32)
    for byte in (1, 2, 3):
        delta |= planes[byte].astype(np.uint32) << np.uint32(8 * byte)
    bits = np.cumsum(delta, axis=1, dtype=np.uint32)
    return np.ascontiguousarray(bits.view(np.float32).T)


def _mirror_postures(maps: Mapping[str, np.ndarray], right: np.ndarray, partner: np.ndarray,
                     sign: np.ndarray) -> np.ndarray:
    """The left hand's posture table mirrored from the right one's, as the build makes it:
    the left cell (i, j, k) takes the image of the right cell (i, ny - 1 - j, k)'s posture."""
    rank = np.cumsum(maps["right"].ravel(), dtype=np.int64).reshape(maps["right"].shape) - 1
    return mirror_configurations(right[rank[:, ::-1, :][maps["left"]]], partner, sign)


def _npz_bytes(members: Mapping[str, np.ndarray]) -> bytes:
    """An .npz archive (deflated) of ``members``, byte for byte the same for the same arrays."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, value in members.items():
            array = io.BytesIO()
            np.lib.format.write_array(array, np.asanyarray(value), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = 0o644 << 16
            archive.writestr(info, array.getvalue(), compresslevel=9)
    return buffer.getvalue()


# --- drawing -------------------------------------------------------------------------------

def draw_reachable_area(ax: Any, area: ReachableArea, hand: str, *,
                        z_band: tuple[float, float] | None = None,
                        stance: Pose2D | None = None, color: str | None = None,
                        alpha: float = 0.45, label: str | None = None) -> Any:
    """Draw ``hand``'s reachable area seen from above on a matplotlib ``Axes`` (paper Fig. 6).

    A grid column is drawn when a reachable cell lies in ``z_band`` = (low, high) (m; the
    whole height when ``None``). stance: the floor pose to draw it at (world frame; default
    the stance frame itself). color: default green for the right hand, yellow for the left.
    Returns the matplotlib ``PolyCollection``.
    """
    from matplotlib.collections import PolyCollection

    grid = area.grid
    cells = area.maps[hand]
    zs = grid.z[0] + grid.step * np.arange(grid.shape[2])
    if z_band is not None:
        cells = cells[:, :, (zs >= z_band[0] - 1e-9) & (zs <= z_band[1] + 1e-9)]
    columns = np.argwhere(cells.any(axis=2)) if cells.shape[2] else np.zeros((0, 2), int)
    half = grid.step / 2.0
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    centres = grid.lower[:2] + grid.step * columns.astype(float)
    squares = centres[:, None, :] + corners[None, :, :]
    if stance is not None:
        squares = stance.transform_points(squares.reshape(-1, 2)).reshape(-1, 4, 2)
    collection = PolyCollection(list(squares), facecolors=color or HAND_COLOURS.get(hand, "grey"),
                                edgecolors="none", alpha=alpha,
                                label=label if label is not None else f"{hand} hand")
    ax.add_collection(collection)
    ax.autoscale_view()
    return collection

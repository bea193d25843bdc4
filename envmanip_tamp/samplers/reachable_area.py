"""The reachable area of each hand (paper VI-A and Fig. 6), computed once and cached.

A hand's reachable area is the set of points, relative to the stance, that the hand's grasp
centre reaches by whole-body IK with both soles fixed at the stance, the centre of mass at
least 2 cm inside the support polygon and every joint within its limits. It is sampled on a
grid in the **stance frame**: the base's floor pose (x, y, yaw) of
:meth:`~envmanip_tamp.backends.pinocchio_robot.PinocchioRobot.configuration`, origin on the
floor below the base, x forward (the heading), y to the left, z up. (For hrp2 the soles'
midpoint lies 2.4 cm ahead of that origin.)

Only the hand's *position* is tasked, the other hand is left to the posture regulariser:
the approach direction is a property of a grasp, not of a point, and the standing location
search of the paper asks only whether a grasp point lies in the area. The IK sampler then
checks the grasp's approach direction, collisions and the exact posture. Self-collision is
not part of the map (a grasp point inside the robot's own body cannot be an object's).

Building: the grid is flood-filled from the cell of the hand's nominal position, each cell's
IK warm-started from a solved neighbour (a cell that fails gets a second try from another
neighbour); cells the fill never reaches are unreachable. One worker process per hand when
two cores are available. The result is cached as ``.npz`` under the cache folder, keyed by a
sha256 of the robot description file, the URDF, the grid and :data:`ALGORITHM_VERSION`.
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import io
import math
import multiprocessing
import os
import zipfile
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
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

ALGORITHM_VERSION = 1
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

    x: tuple[float, float] = (-0.1, 0.8)
    y: tuple[float, float] = (-0.7, 0.7)
    z: tuple[float, float] = (0.0, 1.5)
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
        cell = np.rint((np.asarray(point, dtype=float) - self.lower) / self.step).astype(int)
        if np.any(cell < 0) or np.any(cell >= np.array(self.shape)):
            return None
        return int(cell[0]), int(cell[1]), int(cell[2])

    def key(self) -> str:
        """A canonical text form, part of the cache key."""
        return f"x={self.x!r};y={self.y!r};z={self.z!r};step={self.step!r}"


@dataclass(frozen=True, eq=False)
class ReachableArea:
    """Per hand, which cells of ``grid`` the hand reaches with balance.

    maps: hand -> read-only boolean array of ``grid.shape``. robot_hash: the cache key the
    map was built under (robot files, grid, algorithm version). robot_name: for display.
    """

    grid: GridSpec
    maps: Mapping[str, np.ndarray]
    robot_hash: str
    robot_name: str = ""

    def __post_init__(self) -> None:
        maps = {}
        for hand, cells in self.maps.items():
            array = np.array(cells, dtype=bool)
            if array.shape != self.grid.shape:
                raise ValueError(f"map of the {hand} hand has shape {array.shape}, "
                                 f"the grid {self.grid.shape}")
            array.flags.writeable = False
            maps[hand] = array
        object.__setattr__(self, "maps", MappingProxyType(maps))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ReachableArea):
            return NotImplemented
        return (self.grid == other.grid and self.robot_hash == other.robot_hash
                and set(self.maps) == set(other.maps)
                and all(np.array_equal(self.maps[h], other.maps[h]) for h in self.maps))

    __hash__ = None  # type: ignore[assignment]

    def contains(self, hand: str, point_in_stance_frame: Sequence[float]) -> bool:
        """Whether the cell nearest to the point (stance frame, m) is reachable by ``hand``."""
        index = self.grid.index(point_in_stance_frame)
        return index is not None and bool(self.maps[hand][index])

    def contains_world(self, hand: str, point: Sequence[float], stance: Pose2D) -> bool:
        """:meth:`contains` for a world point (m) and the stance's floor pose."""
        return self.contains(hand, to_stance_frame(point, stance))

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


def build_hand_map(robot: PinocchioRobot, hand: str, grid: GridSpec,
                   settings: IkSettings = MAP_SETTINGS,
                   progress: Callable[[int], None] | None = None) -> np.ndarray:
    """The boolean map of one hand (see the module docstring for the flood fill).

    progress(n) is called with the number of newly settled cells now and then.
    """
    frame = robot.tool_frame(hand)
    base = standing_problem(robot, (0.0, 0.0, 0.0), (HandTask(frame, (0.0, 0.0, 0.0)),))
    reached = np.zeros(grid.shape, dtype=bool)
    tries = np.zeros(grid.shape, dtype=np.int8)
    reported = pending = 0

    def solve(index: tuple[int, int, int], seed: np.ndarray):
        nonlocal pending
        problem = IkProblem((HandTask(frame, tuple(grid.centre(index))),), base.soles,
                            base.polygon, base.nominal, base.variables)
        pending += tries[index] == 0
        tries[index] += 1
        return solve_ik(robot, problem, seed, settings)

    nominal = base.nominal
    start = grid.index(robot.hand_poses(nominal)[hand].translation)
    queue: deque[tuple[tuple[int, int, int], np.ndarray]] = deque()
    if start is not None:
        result = solve(start, nominal)
        if result.success:
            reached[start] = True
            queue.append((start, result.q))
    shape = grid.shape
    while queue:
        index, q = queue.popleft()
        for step in _NEIGHBOURS:
            neighbour = (index[0] + step[0], index[1] + step[1], index[2] + step[2])
            if not all(0 <= neighbour[a] < shape[a] for a in range(3)):
                continue
            if reached[neighbour] or tries[neighbour] >= _TRIES:
                continue
            result = solve(neighbour, q)
            if result.success:
                reached[neighbour] = True
                queue.append((neighbour, result.q))
        if progress is not None and pending >= 200:
            reported += pending
            progress(int(pending))
            pending = 0
    if progress is not None:
        progress(int(np.prod(shape)) - reported)  # the cells the fill never reached too
    return reached


def build_reachable_area(robot: PinocchioRobot, *, step: float = 0.05,
                         grid: GridSpec | None = None, progress: Progress | None = None,
                         workers: int | None = None) -> ReachableArea:
    """Compute the reachable area of both hands of ``robot``.

    grid: the cells (default :class:`GridSpec` with ``step``, m). progress(done, total):
    cells settled over both hands. workers: processes to use (default: 2 if the machine has
    two cores, else 1; 1 computes in this process).
    """
    grid = grid if grid is not None else GridSpec(step=step)
    total = int(np.prod(grid.shape)) * len(SIDES)
    done = 0

    def advance(n: int) -> None:
        nonlocal done
        done = min(total, done + n)
        if progress is not None:
            progress(done, total)

    if progress is not None:
        progress(0, total)
    if workers is None:
        workers = min(len(SIDES), os.cpu_count() or 1)
    if workers <= 1:
        maps = {hand: build_hand_map(robot, hand, grid, MAP_SETTINGS, advance) for hand in SIDES}
    else:
        maps = _build_in_processes(robot.description, grid, workers, advance)
    return ReachableArea(grid, maps, cache_key(robot.description, grid), robot.description.name)


def _build_in_processes(description: RobotDescription, grid: GridSpec, workers: int,
                        advance: Callable[[int], None]) -> dict[str, np.ndarray]:
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    maps: dict[str, np.ndarray] = {}
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                                initializer=_worker_init,
                                                initargs=(queue,)) as pool:
        futures = {pool.submit(_worker_build, str(description.source),
                               str(description.urdf_path.parent), hand, grid): hand
                   for hand in SIDES}
        remaining = set(futures)
        while remaining:
            finished, remaining = concurrent.futures.wait(remaining, timeout=0.2)
            _drain(queue, advance)
            for future in finished:
                maps[futures[future]] = future.result()
        _drain(queue, advance)
    return maps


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


def _worker_build(source: str, root: str, hand: str, grid: GridSpec) -> np.ndarray:
    description = load_robot_description(Path(source), allowed_roots=[Path(root)])
    robot = PinocchioRobot(description)
    queue = _WORKER_QUEUE
    return build_hand_map(robot, hand, grid, MAP_SETTINGS,
                          None if queue is None else queue.put)


# --- the cache -----------------------------------------------------------------------------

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


def save_reachable_area(area: ReachableArea, path: Path) -> None:
    """Write ``area`` to ``path`` (.npz) atomically, creating the folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    grid = area.grid
    np.savez_compressed(
        buffer,
        key=np.array(area.robot_hash),
        robot=np.array(area.robot_name),
        version=np.array(ALGORITHM_VERSION),
        ranges=np.array([grid.x, grid.y, grid.z], dtype=float),
        step=np.array(grid.step),
        hands=np.array(list(area.maps)),
        **{f"map_{hand}": np.packbits(cells, axis=None) for hand, cells in area.maps.items()},
    )
    write_atomic(path, buffer.getvalue())


def load_reachable_area(path: Path, expected_key: str | None = None) -> ReachableArea | None:
    """The map stored at ``path``; ``None`` if there is none, it cannot be read, or its key
    differs from ``expected_key``."""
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
            maps = {str(hand): np.unpackbits(data[f"map_{hand}"], count=size).astype(bool)
                    .reshape(grid.shape) for hand in data["hands"]}
            return ReachableArea(grid, maps, key, str(data["robot"]))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError):
        return None


def load_or_build(robot: PinocchioRobot, cache_dir: Path | None = None,
                  progress: Progress | None = None, *, grid: GridSpec | None = None,
                  workers: int | None = None) -> ReachableArea:
    """The cached reachable area of ``robot``, built (and cached) on first use.

    cache_dir: default :func:`default_cache_dir`. progress: see
    :func:`build_reachable_area`, called only when building.
    """
    grid = grid if grid is not None else GridSpec()
    key = cache_key(robot.description, grid)
    path = cache_path(robot.description, grid, cache_dir)
    area = load_reachable_area(path, key)
    if area is not None:
        return area
    area = build_reachable_area(robot, grid=grid, progress=progress, workers=workers)
    save_reachable_area(area, path)
    return area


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

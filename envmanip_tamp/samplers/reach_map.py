"""The reachable area of each hand (paper VI-A and Fig. 6): the map and its key.

A hand's reachable area is the set of points, relative to the stance, that the hand's grasp
centre reaches by whole-body IK with both soles fixed at the stance, the centre of mass at
least 2 cm inside the support polygon and every joint within its limits. It is sampled on a
grid in the **stance frame**: the base's floor pose (x, y, yaw) of
:meth:`~envmanip_tamp.backends.pinocchio_robot.PinocchioRobot.configuration`, origin on the
floor below the base, x forward (the heading), y to the left, z up. (For hrp2 the soles'
midpoint lies 2.4 cm ahead of that origin.)

`ReachableArea` holds each hand's map on a `ReachGrid` (and the posture that reached each
cell); `cache_key` names what a map depends on. It is built by
`envmanip_tamp.samplers.reach_build` and cached by `envmanip_tamp.samplers.reachable_area`.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from envmanip_tamp.backends.whole_body_ik import IkSettings
from envmanip_tamp.world.robot import RobotDescription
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
class ReachGrid:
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
        return tuple(math.floor((hi - lo) / self.step + 1e-9) + 1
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

    grid: ReachGrid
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


def cache_key(description: RobotDescription, grid: ReachGrid) -> str:
    """sha256 (hex) of what the map depends on: the URDF, the description's fields that the
    whole-body IK reads (root link, feet, hands, nominal posture, base height, joints; not its
    walking parameters, footprint or prose), the grid, the map's IK settings and
    :data:`ALGORITHM_VERSION`."""
    digest = hashlib.sha256()
    digest.update(f"envmanip-reachable-area/{ALGORITHM_VERSION}\n".encode())
    data = Path(description.urdf_path).read_bytes()
    digest.update(f"{len(data)}\n".encode())
    digest.update(data)
    reach = (description.name, description.root_link, sorted(description.feet.items()),
             sorted(description.hands.items()), list(description.nominal_posture.items()),
             description.base_height, description.joints)
    digest.update(repr(reach).encode())
    digest.update(grid.key().encode())
    digest.update(repr(MAP_SETTINGS).encode())
    return digest.hexdigest()


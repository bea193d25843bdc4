"""The world as the walking-path sampler sees it, and fast validity checks of the robot in it.

`WalkingWorld` is the small protocol the sampler needs; `FclWalkingWorld` adapts the FCL
backend (`envmanip_tamp.backends.fcl_collision.FclCollisionWorld`) and `FootprintWalkingWorld`
is an exact pure-Python world (separating axis tests of `envmanip_tamp.world.footprint`) for
tests. `WalkingValidity` answers "may the robot stand here / walk straight from here to
there?" for one set of ignored objects: a clearance field (`envmanip_tamp.samplers.clearance`)
decides most poses in a fraction of a microsecond, the world the rest. `WalkingCache` keeps
clearance fields and configuration grids by obstacle geometry across queries
(`envmanip_tamp.samplers.walking_cache`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Protocol

import numpy as np

from envmanip_tamp.samplers.clearance import FootprintFilter, build_clearance_field
from envmanip_tamp.samplers.walking_cache import Bounds, WalkingCache
from envmanip_tamp.world.footprint import Footprint, overlaps, separation
from envmanip_tamp.world.se2 import CHECK_STEP, Pose2D, wrap_angle

CERTIFY_STEP = 0.0005
"""Where the footprint touches an obstacle, certification advances by this much (m)."""
CERTIFY_MAX_STEPS = 20_000
"""Certification of one straight move gives up after this many poses."""


class WalkingWorld(Protocol):
    """What the walking-path sampler needs of a world.

    ``bounds`` is the floor rectangle ``((xmin, ymin), (xmax, ymax))`` (m), ``footprint`` the
    robot's walking rectangle ``(length, width)`` (m), ``tolerance`` the penetration (m) a
    collision query allows. ``footprint_clearance`` is a lower bound (m) on the distance from
    the footprint to the obstacles and the bounds, <= 0 when they touch or overlap.
    ``ignore`` names objects treated as absent for one query.
    """

    @property
    def bounds(self) -> Bounds: ...

    @property
    def footprint(self) -> tuple[float, float]: ...

    @property
    def tolerance(self) -> float: ...

    def footprint_collides(self, pose: Pose2D, *, ignore: Collection[str] = ()) -> bool: ...

    def footprint_clearance(self, pose: Pose2D, *, ignore: Collection[str] = ()) -> float: ...

    def obstacle_footprints(self, *, ignore: Collection[str] = ()) -> list[Footprint]: ...

    def fixed_footprints(self) -> list[Footprint]: ...

    def movable_footprints(self, *, ignore: Collection[str] = ()) -> dict[str, Footprint]: ...


class FclWalkingWorld:
    """`WalkingWorld` over an `envmanip_tamp.backends.fcl_collision.FclCollisionWorld`: its
    footprint queries, and the footprints of its fixed and (present) movable objects where
    they stand now."""

    def __init__(self, world) -> None:  # world: FclCollisionWorld (duck-typed: no fcl import here)
        self.world = world
        scene = world.scene
        self._fixed = [Footprint.of_shape(f.shape, f.pose) for f in scene.fixed]
        self._movable = {obj.name: obj.type.shape for obj in scene.movable}

    @property
    def bounds(self) -> Bounds:
        return self.world.scene.bounds

    @property
    def footprint(self) -> tuple[float, float]:
        return tuple(self.world.scene.robot.footprint)

    @property
    def tolerance(self) -> float:
        return float(self.world.tolerance)

    def footprint_collides(self, pose: Pose2D, *, ignore: Collection[str] = ()) -> bool:
        return self.world.footprint_collides(pose, ignore=ignore)

    def footprint_clearance(self, pose: Pose2D, *, ignore: Collection[str] = ()) -> float:
        return self.world.footprint_clearance(pose, ignore=ignore)

    def fixed_footprints(self) -> list[Footprint]:
        """The footprints of the fixed geometry (they never move)."""
        return list(self._fixed)

    def movable_footprints(self, *, ignore: Collection[str] = ()) -> dict[str, Footprint]:
        """The footprints of the movable objects present (not absent, not ignored) where they
        stand now, by name."""
        skip = set(ignore) | set(self.world.absent)
        return {name: Footprint.of_shape(shape, self.world.object_pose(name))
                for name, shape in self._movable.items() if name not in skip}

    def obstacle_footprints(self, *, ignore: Collection[str] = ()) -> list[Footprint]:
        skip = set(ignore) | set(self.world.absent)
        fixed = [fp for fp, f in zip(self._fixed, self.world.scene.fixed) if f.name not in skip]
        return fixed + [Footprint.of_shape(shape, self.world.object_pose(name))
                        for name, shape in self._movable.items() if name not in skip]


class FootprintWalkingWorld:
    """An exact pure-Python `WalkingWorld`: named obstacle footprints, overlap by the
    separating axis theorem (`envmanip_tamp.world.footprint.overlaps`)."""

    def __init__(self, bounds: Bounds, footprint: tuple[float, float], obstacles: Mapping[str, Footprint],
                 *, tolerance: float = 1e-3) -> None:
        self._bounds = (tuple(bounds[0]), tuple(bounds[1]))
        self._footprint = (float(footprint[0]), float(footprint[1]))
        self.obstacles = dict(obstacles)
        self._tolerance = float(tolerance)
        self._boxes = {name: fp.bounds() for name, fp in self.obstacles.items()}

    @classmethod
    def from_scene(cls, scene) -> FootprintWalkingWorld:
        """The fixed and movable footprints of a `envmanip_tamp.world.scene.Scene`."""
        obstacles = {f.name: Footprint.of_shape(f.shape, f.pose) for f in scene.fixed}
        obstacles.update({obj.name: obj.footprint() for obj in scene.movable})
        return cls(scene.bounds, scene.robot.footprint, obstacles)

    @property
    def bounds(self) -> Bounds:
        return self._bounds

    @property
    def footprint(self) -> tuple[float, float]:
        return self._footprint

    @property
    def tolerance(self) -> float:
        return self._tolerance

    def footprint_collides(self, pose: Pose2D, *, ignore: Collection[str] = ()) -> bool:
        robot = Footprint.rectangle(pose, *self._footprint)
        if not robot.inside_rectangle(self._bounds[0], self._bounds[1], self._tolerance):
            return True
        x0, y0, x1, y1 = robot.bounds()
        for name, fp in self.obstacles.items():
            if name in ignore:
                continue
            bx0, by0, bx1, by1 = self._boxes[name]
            if bx0 > x1 or bx1 < x0 or by0 > y1 or by1 < y0:
                continue
            if overlaps(robot, fp, self._tolerance):
                return True
        return False

    def footprint_clearance(self, pose: Pose2D, *, ignore: Collection[str] = ()) -> float:
        """The separating-axis gap (a lower bound on the distance, m) to the nearest obstacle
        or bound; negative when overlapping."""
        robot = Footprint.rectangle(pose, *self._footprint)
        (bx0, by0), (bx1, by1) = self._bounds
        x0, y0, x1, y1 = robot.bounds()
        best = min(x0 - bx0, y0 - by0, bx1 - x1, by1 - y1)
        for name, fp in self.obstacles.items():
            if name in ignore:
                continue
            ox0, oy0, ox1, oy1 = self._boxes[name]
            if max(ox0 - x1, x0 - ox1, oy0 - y1, y0 - oy1) >= best:
                continue  # the bounding boxes are already farther apart than the best gap
            best = min(best, separation(robot, fp))
        return best

    def fixed_footprints(self) -> list[Footprint]:
        """None: every obstacle of this world counts as movable."""
        return []

    def movable_footprints(self, *, ignore: Collection[str] = ()) -> dict[str, Footprint]:
        return {name: fp for name, fp in self.obstacles.items() if name not in ignore}

    def obstacle_footprints(self, *, ignore: Collection[str] = ()) -> list[Footprint]:
        return [fp for name, fp in self.obstacles.items() if name not in ignore]


def disk_reachability(world: WalkingWorld, start: Pose2D, *, ignore: Collection[str] = (),
                      cache: WalkingCache | None = None) -> Callable[[Pose2D], bool]:
    """A cheap screen of where the robot standing at ``start`` might walk with ``ignore``
    absent: ``maybe(pose)`` is False only where no walk can lead (a proof, never a guess).

    Any collision-free footprint contains the disk inscribed in it (radius half its shorter
    side), so along any walk that disk keeps clear of the obstacles (less the world's contact
    tolerance). On the clearance field's raster a cell is kept if its centre is that far
    from the obstacles, less the field's slack (half a cell diagonal); a walk then passes
    through kept cells only, each next to the one before. Poses whose cell is not in the
    8-connected component of the start's are unreachable. Costs one component labelling of
    the floor raster (a few ms; the field is shared through ``cache``).
    """
    from scipy import ndimage

    obstacles = world.obstacle_footprints(ignore=frozenset(ignore))
    field = (cache.field(obstacles, world.bounds) if cache is not None
             else build_clearance_field(obstacles, world.bounds))
    radius = min(world.footprint) / 2.0
    kept = field.distance >= radius - world.tolerance - field.slack - 1e-9
    labels, _ = ndimage.label(kept, structure=np.ones((3, 3), dtype=bool))
    nx, ny = labels.shape

    def cell(pose: Pose2D) -> int:
        ix = min(max(int((pose.x - field.lower[0]) / field.resolution), 0), nx - 1)
        iy = min(max(int((pose.y - field.lower[1]) / field.resolution), 0), ny - 1)
        return int(labels[ix, iy])

    home = cell(start)

    def maybe(pose: Pose2D) -> bool:
        """False only if no walk from the start reaches ``pose``."""
        return home == 0 or cell(pose) == home

    return maybe


class WalkingValidity:
    """Validity of the robot's poses in a world with some objects ignored: a `FootprintFilter`
    decides what it can, the world's ``footprint_collides`` the rest.

    Calling it, ``validity(x, y, yaw)`` (m, m, rad), is True where the robot may stand.
    Counters: ``checks`` poses asked, ``exact`` of them sent to the world.

    With ``strict`` set, poses the filter cannot decide count as colliding (no collision
    query at all: planning is several times cheaper, and paths keep a few cm of clearance)
    except within ``exempt_radius`` (m) of one of the ``exempt`` points (the ends of a walk,
    which may stand close to objects).
    """

    def __init__(self, world: WalkingWorld, ignore: Collection[str] = (), *,
                 cache: WalkingCache | None = None) -> None:
        self.world = world
        self.ignore = frozenset(ignore)
        obstacles = world.obstacle_footprints(ignore=self.ignore)
        field = (cache.field(obstacles, world.bounds) if cache is not None
                 else build_clearance_field(obstacles, world.bounds))
        length, width = world.footprint
        self.filter = FootprintFilter(field, length, width, world.tolerance)
        self.radius = math.hypot(length, width) / 2.0
        self.resolution = CHECK_STEP
        self.checks = 0
        self.exact = 0
        self.strict = False
        self.exempt: tuple[tuple[float, float], ...] = ()
        self.exempt_radius = 0.3
        f = self.filter
        self._flat = field.as_list()
        self._x0, self._y0 = field.lower
        self._inv = 1.0 / field.resolution
        nx, self._ny = field.distance.shape
        reach = max(abs(o) for o in [*f.cover.tolist(), *f.inner.tolist()]) + 2.0 * field.resolution
        self._safe = (field.lower[0] + reach, field.lower[1] + reach,
                      field.lower[0] + nx * field.resolution - reach,
                      field.lower[1] + self._ny * field.resolution - reach)
        self._free_at = f._free_at
        self._blocked_at = f._blocked_at
        self._cover = f.cover.tolist()
        self._inner = f.inner.tolist()
        self._along_heading = length >= width

    def _exact(self, x: float, y: float, yaw: float) -> bool:
        self.exact += 1
        return not self.world.footprint_collides(Pose2D(x, y, yaw), ignore=self.ignore)

    def _undecided(self, x: float, y: float, yaw: float) -> bool:
        """Validity of a pose the filter could not decide."""
        if self.strict:
            r2 = self.exempt_radius ** 2
            if not any((x - ex) ** 2 + (y - ey) ** 2 <= r2 for ex, ey in self.exempt):
                return False
        return self._exact(x, y, yaw)

    def _inside(self, x: float, y: float) -> bool:
        x0, y0, x1, y1 = self._safe
        return x0 <= x <= x1 and y0 <= y <= y1

    def _probe(self, x: float, y: float, yaw: float) -> float:
        """The field's verdict on a pose (its centre inside the field): a positive margin (m,
        SE(2) distance) the pose may move and stay certainly free; -1 certainly colliding; 0
        undecided."""
        c, s = math.cos(yaw), math.sin(yaw)
        ux, uy = (c, s) if self._along_heading else (-s, c)
        inv, ny, flat = self._inv, self._ny, self._flat
        bx, by = (x - self._x0) * inv, (y - self._y0) * inv
        ux, uy = ux * inv, uy * inv
        m = math.inf
        for o in self._cover:
            v = flat[int(bx + o * ux) * ny + int(by + o * uy)]
            m = min(m, v)
        margin = m - self._free_at
        if margin > 0.0:
            return margin
        blocked = self._blocked_at
        for o in self._inner:
            if flat[int(bx + o * ux) * ny + int(by + o * uy)] < blocked:
                return -1.0
        return 0.0

    def __call__(self, x: float, y: float, yaw: float) -> bool:
        self.checks += 1
        if self._inside(x, y):
            verdict = self._probe(x, y, yaw)
            if verdict != 0.0:
                return verdict > 0.0
            return self._undecided(x, y, yaw)
        return self._exact(x, y, yaw)

    def _segment(self, a: Sequence[float], b: Sequence[float]) -> tuple[float, ...]:
        """The straight motion from ``a`` to ``b``: its start, its increments (heading the
        short way), its SE(2) length ``|dxy| + radius |dyaw|`` (m), and whether the clearance
        field covers both ends."""
        ax, ay, at = float(a[0]), float(a[1]), float(a[2])
        bx, by = float(b[0]), float(b[1])
        dx, dy = bx - ax, by - ay
        dt = wrap_angle(float(b[2]) - at)
        total = math.hypot(dx, dy) + self.radius * abs(dt)
        return ax, ay, at, dx, dy, dt, total, self._inside(ax, ay) and self._inside(bx, by)

    def motion_valid(self, a: Sequence[float], b: Sequence[float], step: float | None = None) -> bool:
        """Whether the straight motion from pose ``a`` to pose ``b`` (heading turning the short
        way; ``a`` is assumed valid) is valid, checked at most ``step`` (m, default
        ``resolution``) apart in the SE(2) distance ``|dxy| + radius |dyaw|`` (which bounds how
        far any footprint point moves). Stretches the clearance field certifies free are
        skipped whole (conservative advancement); the rest is checked pose by pose.

        Symmetric: the motion is always sampled from the lexicographically smaller end, so
        ``motion_valid(a, b) == motion_valid(b, a)`` exactly. Planners check motions in either
        direction (OMPL's trees and simplifier do), and a path they accept then passes this
        check along its own direction too."""
        step = self.resolution if step is None else step
        if tuple(map(float, b)) < tuple(map(float, a)):
            a, b = b, a
        ax, ay, at, dx, dy, dt, total, use_field = self._segment(a, b)
        if total <= 1e-12:
            return True
        s = 0.0
        while True:
            u = s / total if s < total else 1.0
            x, y, t = ax + u * dx, ay + u * dy, at + u * dt
            self.checks += 1
            verdict = self._probe(x, y, t) if use_field else 0.0
            if verdict < 0.0:
                return False
            if verdict == 0.0:
                yaw = wrap_angle(t)
                if not (self._undecided(x, y, yaw) if use_field else self._exact(x, y, yaw)):
                    return False
            if u >= 1.0:
                return True
            s += max(step, verdict)

    def motion_certified(self, a: Sequence[float], b: Sequence[float]) -> bool:
        """Whether the straight motion from ``a`` to ``b`` is valid, certified rather than
        sampled: from each checked pose the next one is as far (SE(2) distance) as the pose's
        clearance allows, from the clearance field or else the world's
        ``footprint_clearance``, so that no footprint point can reach an obstacle in between.
        Where the footprint touches (clearance <= 0 but no collision) it advances by
        `CERTIFY_STEP`. Gives up (False) after `CERTIFY_MAX_STEPS` poses."""
        ax, ay, at, dx, dy, dt, total, use_field = self._segment(a, b)
        s = 0.0
        for _ in range(CERTIFY_MAX_STEPS):
            u = s / total if s < total else 1.0
            x, y, t = ax + u * dx, ay + u * dy, at + u * dt
            self.checks += 1
            advance = self._probe(x, y, t) if use_field else 0.0
            if advance < 0.0:
                return False
            if advance == 0.0:
                pose = Pose2D(x, y, wrap_angle(t))
                self.exact += 1
                advance = self.world.footprint_clearance(pose, ignore=self.ignore)
                if advance <= CERTIFY_STEP:
                    if not self._exact(pose.x, pose.y, pose.yaw):
                        return False
                    advance = CERTIFY_STEP
            if u >= 1.0:
                return True
            s += advance
        return False

    def path_certified(self, path: np.ndarray) -> bool:
        """`motion_certified` for every straight move of the (N, 3) waypoints ``path``, the
        first waypoint checked too."""
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        if not self(*map(float, path[0])):
            return False
        return all(self.motion_certified(p, q) for p, q in itertools.pairwise(path))

    def path_valid(self, path: np.ndarray, step: float | None = None) -> bool:
        """Whether every straight move of the (N, 3) waypoints ``path`` is valid (`motion_valid`),
        the first waypoint included."""
        path = np.asarray(path, dtype=float).reshape(-1, 3)
        if not self(*map(float, path[0])):
            return False
        return all(self.motion_valid(p, q, step) for p, q in itertools.pairwise(path))

"""Fast collision queries with FCL: footprints on the floor (2-D) and the robot in 3-D.

`FclCollisionWorld` keeps two broadphase managers (``DynamicAABBTreeCollisionManager``):

- **2-D layer**: every fixed and movable object as a prism of its footprint (box or cylinder),
  all `PRISM_HEIGHT` high, plus walls just outside ``scene.bounds``. The robot's walking
  footprint (and an object's footprint at a trial pose) is a prism of the same height, so a 3-D
  overlap of prisms is exactly a 2-D overlap of footprints. A footprint leaving the bounds
  collides with `BOUNDS`.
- **3-D layer**: every scene object's collision parts. With a `PinocchioRobot`, the robot's
  links are the URDF's ``<collision>`` primitives (box, cylinder, sphere; see
  `envmanip_tamp.backends.urdf_collision`) placed by pinocchio's forward kinematics. The floor
  is not an obstacle; a robot link reaching below z = -`FLOOR_PENETRATION` collides with
  `FLOOR` instead, so feet standing on the floor are fine.
- **Self collision** (`FclCollisionWorld.robot_self_collisions`): the link pairs not adjacent
  and apart in the nominal posture (`FclCollisionWorld.self_collision_pairs`), screened by
  their primitives' boxes; a box that a robot package's planning copy made of a mesh is
  tested as that mesh's convex hull (`envmanip_tamp.world.robot_packages.hull_file`), as a
  box bounding a curved link overlaps its neighbours where the link does not.

A pair is in collision when it penetrates by more than ``tolerance`` (m): the probing shape
(the robot's footprint or links, an object's footprint at a trial pose) is shrunk by
``tolerance`` on every side, so that touching, as scene validation allows, is not a collision.
Clearances and distances use the exact shapes. Names in answers are scene object names,
`BOUNDS` and `FLOOR`; ``ignore`` arguments treat the named objects as absent for one query.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Collection, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import fcl
import numpy as np
import pinocchio as pin

from envmanip_tamp.backends import BOUNDS, FLOOR
from envmanip_tamp.backends.urdf_collision import LinkGeometry, read_urdf_collisions
from envmanip_tamp.errors import InputError
from envmanip_tamp.world.robot_packages import hull_file, read_hulls
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.shapes import Box, Pose2D, Primitive, Shape

if TYPE_CHECKING:
    from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot

TOLERANCE = 1e-3
"""Default penetration (m) a pair may have without being a collision."""
FLOOR_PENETRATION = 0.005
"""How far (m) a robot link may reach below the floor without being a collision."""
PRISM_HEIGHT = 1.0
"""Height (m) of the footprint prisms of the 2-D layer."""
WALL_THICKNESS = 1.0
"""Thickness (m) of the 2-D walls outside ``scene.bounds``."""
_MIN_SIZE = 1e-4  # m: the smallest extent a shrunk probe keeps


def _yaw_matrix(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _quaternion_matrix(q: Sequence[float]) -> np.ndarray:
    """Rotation of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _link_geometry(part: LinkGeometry, shrink: float = 0.0) -> fcl.CollisionGeometry:
    """A new FCL geometry of a URDF primitive, every surface moved ``shrink`` (m) inwards."""
    if part.kind == "box":
        return fcl.Box(*(max(s - 2 * shrink, _MIN_SIZE) for s in part.size))
    if part.kind == "cylinder":
        return fcl.Cylinder(max(part.size[0] - shrink, _MIN_SIZE), max(part.size[1] - 2 * shrink, _MIN_SIZE))
    return fcl.Sphere(max(part.size[0] - shrink, _MIN_SIZE))


def _hull_geometries(urdf: Path) -> dict[tuple[str, int], fcl.CollisionGeometry]:
    """The convex hulls of a planning copy's collision meshes (`read_hulls`) as FCL geometries,
    made once per process for each version of the file (a TALOS world took 0.1 s to make them;
    every world of a run, each validation's among them, shares them)."""
    try:
        version = Path(hull_file(urdf)).stat().st_mtime_ns
    except OSError:
        return {}
    return _hull_geometries_of(Path(urdf), version)


@functools.lru_cache(maxsize=8)
def _hull_geometries_of(urdf: Path, version: int) -> dict[tuple[str, int], fcl.CollisionGeometry]:
    return {key: _convex_geometry(vertices) for key, vertices in read_hulls(urdf).items()}


def _convex_geometry(vertices: np.ndarray) -> fcl.CollisionGeometry:
    """The FCL convex polyhedron of the convex hull of ``vertices`` (M, 3; m)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(vertices)
    faces = np.column_stack([np.full(len(hull.simplices), 3), hull.simplices]).ravel()
    return fcl.Convex(np.ascontiguousarray(vertices, dtype=float), len(hull.simplices), faces)


def _prism_geometry(shape: Shape, shrink: float = 0.0) -> fcl.CollisionGeometry:
    if isinstance(shape, Box):
        return fcl.Box(max(shape.size[0] - 2 * shrink, _MIN_SIZE), max(shape.size[1] - 2 * shrink, _MIN_SIZE),
                       PRISM_HEIGHT)
    return fcl.Cylinder(max(shape.radius - shrink, _MIN_SIZE), PRISM_HEIGHT)


def _solid_geometry(shape: Shape) -> fcl.CollisionGeometry:
    if isinstance(shape, Box):
        return fcl.Box(*shape.size)
    return fcl.Cylinder(shape.radius, shape.height)


def _floor_transform(pose: Pose2D) -> fcl.Transform:
    return fcl.Transform(_yaw_matrix(pose.yaw), np.array([pose.x, pose.y, PRISM_HEIGHT / 2.0]))


def _primitive_frame(part: Primitive) -> tuple[np.ndarray, np.ndarray]:
    return _yaw_matrix(part.yaw), np.asarray(part.position, dtype=float)


class FclCollisionWorld:
    """A scene's collision geometry in FCL (see the module docstring).

    Args:
        scene: the validated scene; movable objects start where it says.
        robot: the robot model for the 3-D robot queries (`robot_collisions`,
            `robot_object_distance`); without it only footprint and object queries work.
        tolerance: penetration (m) a pair may have without being a collision.
    """

    def __init__(self, scene: Scene, robot: PinocchioRobot | None = None, *,
                 tolerance: float = TOLERANCE):
        self.scene = scene
        self.tolerance = float(tolerance)
        self._collide_request = fcl.CollisionRequest()
        # unsigned: FCL's signed distance runs libccd's EPA on overlapping shapes, which can throw a
        # C++ exception that aborts the whole process (seen on a cylinder touching a box); the
        # unsigned query reports any overlap as -1 instead of a depth
        self._distance_request = fcl.DistanceRequest(enable_signed_distance=False)
        self._signed_request = fcl.DistanceRequest(enable_signed_distance=True)
        self._names: dict[int, str] = {}  # id(geometry) -> object name, both layers
        self._flat: dict[str, fcl.CollisionObject] = {}
        self._solid: dict[str, list[fcl.CollisionObject]] = {}
        self._parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}  # movable parts, object frame
        self._poses: dict[str, Pose2D] = {}
        self._frames: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # movable object frames, 3-D
        self._movables = frozenset(obj.name for obj in scene.movable)
        self._absent: set[str] = set()
        self._solid_rows: dict[str, np.ndarray] = {}  # object -> its rows of the parts' table
        self._carried = {obj.name: [fcl.CollisionObject(_shrunk_solid(p.shape, self.tolerance))
                                    for p in obj.type.parts] for obj in scene.movable}
        walls = self._walls()
        for f in scene.fixed:
            self._flat[f.name] = self._register(f.name, _prism_geometry(f.shape), _floor_transform(f.pose))
            p = f.primitive()
            self._solid[f.name] = [self._register(f.name, _solid_geometry(p.shape), fcl.Transform(
                _yaw_matrix(p.yaw), np.asarray(p.position, dtype=float)))]
        for obj in scene.movable:
            self._flat[obj.name] = self._register(obj.name, _prism_geometry(obj.type.shape),
                                                  _floor_transform(obj.pose))
            self._parts[obj.name] = [_primitive_frame(p) for p in obj.type.parts]
            self._solid[obj.name] = [self._register(obj.name, _solid_geometry(p.shape))
                                     for p in obj.type.parts]
            self._poses[obj.name] = obj.pose
            self._frames[obj.name] = (_yaw_matrix(obj.pose.yaw), np.array([obj.pose.x, obj.pose.y, 0.0]))
            self._place_solid(obj.name, *self._frames[obj.name])
        self._flat_manager = fcl.DynamicAABBTreeCollisionManager()
        self._flat_manager.registerObjects([*walls, *self._flat.values()])
        self._flat_manager.setup()
        self._solid_manager = fcl.DynamicAABBTreeCollisionManager()
        self._solid_manager.registerObjects([o for objs in self._solid.values() for o in objs])
        self._solid_manager.setup()
        self._build_solid_boxes()
        length, width = scene.robot.footprint
        footprint = Box((length, width, PRISM_HEIGHT))
        self._robot_probe = fcl.CollisionObject(_prism_geometry(footprint, self.tolerance))
        self._robot_probe_exact = fcl.CollisionObject(_prism_geometry(footprint))
        self._object_probes = {obj.name: fcl.CollisionObject(_prism_geometry(obj.type.shape, self.tolerance))
                               for obj in scene.movable}
        self._object_probes_exact = {obj.name: fcl.CollisionObject(_prism_geometry(obj.type.shape))
                                     for obj in scene.movable}
        self._robot = robot
        if robot is not None:
            self._build_robot(robot)

    # --- construction ----------------------------------------------------------------------

    def _build_solid_boxes(self) -> None:
        """The table of the 3-D layer's parts (one row each, every object's in order) that the
        robot's links are screened against: the parts' objects and names, their shapes' half
        extents (a box's; a cylinder's radius, radius and half height), their world boxes
        (`_box_solid`), and whether each is present (`remove_object`)."""
        shapes = {f.name: [f.primitive().shape] for f in self.scene.fixed}
        shapes |= {obj.name: [p.shape for p in obj.type.parts] for obj in self.scene.movable}
        rows: dict[str, np.ndarray] = {}
        objects, names, half, cylinder = [], [], [], []
        for name, parts in self._solid.items():
            rows[name] = np.arange(len(objects), len(objects) + len(parts))
            for obj, shape in zip(parts, shapes[name], strict=True):
                objects.append(obj)
                names.append(name)
                is_box = isinstance(shape, Box)
                half.append(np.asarray(shape.size, dtype=float) / 2.0 if is_box
                            else np.array([shape.radius, shape.radius, shape.height / 2.0]))
                cylinder.append(not is_box)
        self._solid_objects, self._solid_names = objects, np.array(names, dtype=object)
        self._solid_half, self._solid_cylinder = np.array(half), np.array(cylinder, dtype=bool)
        self._solid_lo, self._solid_hi = np.empty((len(objects), 3)), np.empty((len(objects), 3))
        self._solid_present = np.ones(len(objects), dtype=bool)
        self._solid_rows = rows
        for name in self._solid:
            self._box_solid(name)

    def _box_solid(self, name: str) -> None:
        """Refresh the world boxes (m) of object ``name``'s parts in the table from their FCL
        transforms."""
        for row in self._solid_rows[name]:
            transform = self._solid_objects[row].getTransform()
            rotation, centre = np.asarray(transform.getRotation()), np.asarray(transform.getTranslation())
            half = self._solid_half[row]
            if self._solid_cylinder[row]:
                axis = np.abs(rotation[:, 2])
                reach = axis * half[2] + half[0] * np.sqrt(np.clip(1.0 - axis * axis, 0.0, None))
            else:
                reach = np.abs(rotation) @ half
            self._solid_lo[row], self._solid_hi[row] = centre - reach, centre + reach

    def _register(self, name: str, geometry: fcl.CollisionGeometry,
                  transform: fcl.Transform | None = None) -> fcl.CollisionObject:
        self._names[id(geometry)] = name
        return fcl.CollisionObject(geometry, transform or fcl.Transform())

    def _walls(self) -> list[fcl.CollisionObject]:
        (xmin, ymin), (xmax, ymax) = self.scene.bounds
        cx, cy, lx, ly, t = (xmin + xmax) / 2, (ymin + ymax) / 2, xmax - xmin, ymax - ymin, WALL_THICKNESS
        walls = (
            (Box((t, ly + 2 * t, 1.0)), Pose2D(xmin - t / 2, cy)),
            (Box((t, ly + 2 * t, 1.0)), Pose2D(xmax + t / 2, cy)),
            (Box((lx + 2 * t, t, 1.0)), Pose2D(cx, ymin - t / 2)),
            (Box((lx + 2 * t, t, 1.0)), Pose2D(cx, ymax + t / 2)),
        )
        return [self._register(BOUNDS, _prism_geometry(shape), _floor_transform(pose))
                for shape, pose in walls]

    def _build_robot(self, robot: PinocchioRobot) -> None:
        model = robot.model
        parts = read_urdf_collisions(robot.description.urdf_path)
        if not parts:
            raise InputError.at(robot.description.urdf_path, "no link has collision geometry",
                                expected="<collision> elements for the 3-D robot queries")
        joints, locals_ = [], []
        for part in parts:
            if not model.existFrame(part.link, pin.BODY):
                raise InputError.at(robot.description.urdf_path,
                                    f"pinocchio has no frame for link {part.link!r}")
            frame = model.frames[model.getFrameId(part.link, pin.BODY)]
            joints.append(frame.parentJoint)
            locals_.append(frame.placement.homogeneous @ _homogeneous(part.rotation(), np.asarray(part.xyz)))
        self._link_parts = parts
        self._part_joints = joints
        self._joints = sorted(set(joints))
        self._part_rows = np.array([self._joints.index(j) for j in joints], dtype=int)
        local = np.array(locals_)
        self._local_rotation, self._local_translation = local[:, :3, :3], local[:, :3, 3]
        kind = np.array([p.kind for p in parts])
        self._box_half = np.array([np.asarray(p.size) / 2 if p.kind == "box" else np.zeros(3) for p in parts])
        self._radius = np.array([p.size[0] if p.kind != "box" else 0.0 for p in parts])
        self._half_length = np.array([p.size[1] / 2 if p.kind == "cylinder" else 0.0 for p in parts])
        self._is_cylinder, self._is_sphere = kind == "cylinder", kind == "sphere"
        half = np.where(self._is_cylinder[:, None],
                        np.column_stack([self._radius, self._radius, self._half_length]),
                        np.where(self._is_sphere[:, None], np.repeat(self._radius[:, None], 3, axis=1),
                                 self._box_half))
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        self._corner_offsets = signs[:, None, :] * half[None, :, :]  # (8, N, 3), in each part's frame
        self._robot_parts = [fcl.CollisionObject(_link_geometry(part, self.tolerance)) for part in parts]
        self._robot_parts_exact = [fcl.CollisionObject(_link_geometry(part)) for part in parts]
        # self collision: each of two links penetrating by more than ``tolerance`` in all is
        # shrunk by half of it, or, for a mesh of the URDF's planning copy, its convex hull (the
        # box bounds it: `envmanip_tamp.world.robot_packages.hull_file`); the pairs tested are
        # made at the first query (`_self_rows`)
        hulls = _hull_geometries(robot.description.urdf_path)
        counts: dict[str, int] = {}
        self._robot_parts_self, self._robot_parts_self_exact = [], []
        for part in parts:
            k = counts[part.link] = counts.get(part.link, -1) + 1
            hull = hulls.get((part.link, k))
            if hull is None:
                self._robot_parts_self.append(fcl.CollisionObject(_link_geometry(part, self.tolerance / 2.0)))
                self._robot_parts_self_exact.append(fcl.CollisionObject(_link_geometry(part)))
            else:
                convex = fcl.CollisionObject(hull)
                self._robot_parts_self.append(convex)
                self._robot_parts_self_exact.append(convex)
        self._self_pairs: tuple[np.ndarray, np.ndarray] | None = None

    # --- the movable objects ----------------------------------------------------------------

    def _movable(self, name: str) -> None:
        if name not in self._movables:
            raise KeyError(f"no movable object {name!r} in scene {self.scene.name!r}")

    def _place_solid(self, name: str, rotation: np.ndarray, translation: np.ndarray) -> None:
        for obj, (r, t) in zip(self._solid[name], self._parts[name]):
            obj.setTransform(fcl.Transform(rotation @ r, rotation @ t + translation))
        if name in self._solid_rows:  # the table is made once every object stands (`_build_solid_boxes`)
            self._box_solid(name)

    def set_object_pose(self, name: str, pose: Pose2D) -> None:
        """Stand the movable object ``name`` on the floor at ``pose`` (m, rad), in both layers."""
        self._movable(name)
        self._place(name, pose, _yaw_matrix(pose.yaw), np.array([pose.x, pose.y, 0.0]))

    def set_object_transform(self, name: str, position: Sequence[float], quaternion: Sequence[float]) -> None:
        """Place the object frame of ``name`` anywhere (a lifted object): position (m) and unit
        quaternion (x, y, z, w). Its footprint follows the projection on the floor."""
        self._movable(name)
        rotation = _quaternion_matrix(quaternion)
        pose = Pose2D(float(position[0]), float(position[1]), math.atan2(rotation[1, 0], rotation[0, 0]))
        self._place(name, pose, rotation, np.asarray(position, dtype=float))

    def _place(self, name: str, pose: Pose2D, rotation: np.ndarray, translation: np.ndarray) -> None:
        self._poses[name] = pose
        self._frames[name] = (rotation, translation)
        self._flat[name].setTransform(_floor_transform(pose))
        self._place_solid(name, rotation, translation)
        if name not in self._absent:
            self._flat_manager.update(self._flat[name])
            self._solid_manager.update(self._solid[name])

    def object_pose(self, name: str) -> Pose2D:
        """Where (m, rad) the movable ``name`` stands, or the floor projection of a lifted one."""
        self._movable(name)
        return self._poses[name]

    def remove_object(self, name: str) -> None:
        """Take a fixed or movable object out of every query until `restore_object`."""
        if name not in self._flat:
            raise KeyError(f"no object {name!r} in scene {self.scene.name!r}")
        if name in self._absent:
            return
        self._absent.add(name)
        self._solid_present[self._solid_rows[name]] = False
        self._flat_manager.unregisterObject(self._flat[name])
        for obj in self._solid[name]:
            self._solid_manager.unregisterObject(obj)

    def restore_object(self, name: str) -> None:
        """Put an object taken out by `remove_object` back where it now stands."""
        if name not in self._absent:
            return
        self._absent.discard(name)
        self._solid_present[self._solid_rows[name]] = True
        self._flat_manager.registerObject(self._flat[name])
        self._flat_manager.setup()
        self._solid_manager.registerObjects(self._solid[name])
        self._solid_manager.setup()

    @contextlib.contextmanager
    def without(self, names: Collection[str]) -> Iterator[FclCollisionWorld]:
        """Treat the objects ``names`` as absent inside the block."""
        removed = [n for n in names if n not in self._absent]
        for name in removed:
            self.remove_object(name)
        try:
            yield self
        finally:
            for name in removed:
                self.restore_object(name)

    @contextlib.contextmanager
    def saved(self) -> Iterator[FclCollisionWorld]:
        """Where every movable object is, and which objects are absent, are restored when the
        block ends (to try a displacement and roll it back)."""
        poses, frames, absent = dict(self._poses), dict(self._frames), set(self._absent)
        try:
            yield self
        finally:
            for name in self._absent - absent:
                self.restore_object(name)
            for name in absent - self._absent:
                self.remove_object(name)
            for name, pose in poses.items():
                if pose != self._poses[name] or frames[name] is not self._frames[name]:
                    self._place(name, pose, *frames[name])

    @property
    def absent(self) -> frozenset[str]:
        """Objects currently taken out by `remove_object`."""
        return frozenset(self._absent)

    # --- 2-D queries ------------------------------------------------------------------------

    def _hits(self, manager: fcl.DynamicAABBTreeCollisionManager, probe: fcl.CollisionObject,
              skip: Collection[str], first: bool) -> set[str]:
        names, request, hits = self._names, self._collide_request, set()

        def callback(o1: fcl.CollisionObject, o2: fcl.CollisionObject, _: object) -> bool:
            result = fcl.CollisionResult()
            if not fcl.collide(o1, o2, request, result):
                return False
            contact = result.contacts[0]
            name = names.get(id(contact.o1)) or names.get(id(contact.o2))
            if name is None or name in skip:
                return False
            hits.add(name)
            return first

        manager.collide(probe, None, callback)
        return hits

    def _clearance(self, probe: fcl.CollisionObject, skip: Collection[str], signed: bool = False) -> float:
        names, request = self._names, (self._signed_request if signed else self._distance_request)
        best = [math.inf]

        def callback(o1: fcl.CollisionObject, o2: fcl.CollisionObject, _: object) -> tuple[bool, float]:
            result = fcl.DistanceResult()
            d = fcl.distance(o1, o2, request, result)
            name = names.get(id(result.o1)) or names.get(id(result.o2))
            if name is not None and name not in skip and d < best[0]:
                best[0] = d
            return False, best[0]

        self._flat_manager.distance(probe, None, callback)
        return best[0]

    def footprint_collisions(self, pose: Pose2D, *, ignore: Collection[str] = ()) -> list[str]:
        """Sorted names of the footprints the robot's walking footprint at ``pose`` overlaps,
        with `BOUNDS` when it leaves the bounds."""
        self._robot_probe.setTransform(_floor_transform(pose))
        return sorted(self._hits(self._flat_manager, self._robot_probe, ignore, first=False))

    def footprint_collides(self, pose: Pose2D, *, ignore: Collection[str] = ()) -> bool:
        """Whether the robot's walking footprint at ``pose`` (m, rad) overlaps a fixed or
        movable object's footprint (by more than ``tolerance``) or leaves the bounds."""
        self._robot_probe.setTransform(_floor_transform(pose))
        return bool(self._hits(self._flat_manager, self._robot_probe, ignore, first=True))

    def footprint_clearance(self, pose: Pose2D, *, ignore: Collection[str] = (), signed: bool = False) -> float:
        """Distance (m) from the robot's walking footprint at ``pose`` to the nearest footprint
        or bound; negative (-1: no depth is computed) or 0 when they overlap. ``signed``: the
        penetration depth instead of -1, by FCL's signed distance, whose libccd EPA can abort
        the process on some touching cylinder-box pairs (the planner never asks for it; the
        engine comparison tests do)."""
        self._robot_probe_exact.setTransform(_floor_transform(pose))
        return self._clearance(self._robot_probe_exact, ignore, signed)

    def object_footprint_collisions(self, name: str, pose: Pose2D, *,
                                    ignore: Collection[str] = ()) -> list[str]:
        """Sorted names of what the movable ``name`` would overlap standing at ``pose`` (the
        object is not moved; it never collides with itself)."""
        self._movable(name)
        probe = self._object_probes[name]
        probe.setTransform(_floor_transform(pose))
        return sorted(self._hits(self._flat_manager, probe, {*ignore, name}, first=False))

    def object_footprint_collides(self, name: str, pose: Pose2D, *, ignore: Collection[str] = ()) -> bool:
        """Whether the movable ``name`` standing at ``pose`` (m, rad) would overlap a fixed or
        other movable footprint or leave the bounds (the object is not moved)."""
        self._movable(name)
        probe = self._object_probes[name]
        probe.setTransform(_floor_transform(pose))
        return bool(self._hits(self._flat_manager, probe, {*ignore, name}, first=True))

    def object_footprint_clearance(self, name: str, pose: Pose2D, *, ignore: Collection[str] = (),
                                   signed: bool = False) -> float:
        """Distance (m) from the footprint of movable ``name`` at ``pose`` to the nearest other
        footprint or bound; negative (-1) or 0 when overlapping (``signed``: see
        `footprint_clearance`)."""
        self._movable(name)
        probe = self._object_probes_exact[name]
        probe.setTransform(_floor_transform(pose))
        return self._clearance(probe, {*ignore, name}, signed)

    # --- 3-D queries ------------------------------------------------------------------------

    def _require_robot(self) -> PinocchioRobot:
        if self._robot is None:
            raise ValueError("this FclCollisionWorld was built without a robot model")
        return self._robot

    def _part_transforms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (N, 3, 3) and translations (N, 3) of the robot's collision
        primitives at configuration ``q``."""
        robot = self._require_robot()
        pin.forwardKinematics(robot.model, robot.data, np.asarray(q, dtype=float))
        placements = robot.data.oMi
        frames = np.array([placements[j].homogeneous for j in self._joints])[self._part_rows]
        rotation = frames[:, :3, :3] @ self._local_rotation
        translation = np.einsum("nij,nj->ni", frames[:, :3, :3], self._local_translation) + frames[:, :3, 3]
        return rotation, translation

    def _lowest_z(self, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
        """The lowest world z (m) of each robot primitive (see `LinkGeometry.lowest_z`)."""
        vertical = np.abs(rotation[:, 2, :])
        cz = vertical[:, 2]
        cylinder = cz * self._half_length + self._radius * np.sqrt(np.clip(1.0 - cz * cz, 0.0, None))
        return (translation[:, 2] - np.sum(vertical * self._box_half, axis=1)
                - np.where(self._is_cylinder, cylinder, 0.0) - np.where(self._is_sphere, self._radius, 0.0))

    def robot_silhouette(self, q: np.ndarray) -> np.ndarray:
        """Floor points (M, 2; m, world xy) whose convex hull contains the floor projection of
        every collision primitive of the robot at configuration ``q``: the corners of each
        primitive's bounding box (a cylinder's or sphere's by its radius and half length)."""
        return self._part_corners(*self._part_transforms(q))[:, :, :2].reshape(-1, 2)

    def robot_link_collisions(self, q: np.ndarray, *, ignore: Collection[str] = ()) -> list[tuple[str, str]]:
        """Sorted (robot link, object name) pairs in collision at configuration ``q`` (pinocchio
        layout: base position, quaternion x y z w, joints), with (link, `FLOOR`) for links
        below z = -`FLOOR_PENETRATION`."""
        return self._link_collisions(*self._part_transforms(q), ignore)

    def _link_collisions(self, rotation: np.ndarray, translation: np.ndarray,
                         ignore: Collection[str], corners: np.ndarray | None = None) -> list[tuple[str, str]]:
        """`robot_link_collisions` with the robot's primitives at world ``rotation`` (N, 3, 3)
        and ``translation`` (N, 3) (``corners``: their `_part_corners`, if made already)."""
        pairs: set[tuple[str, str]] = set()
        if FLOOR not in ignore:
            low = np.flatnonzero(self._lowest_z(rotation, translation) < -FLOOR_PENETRATION)
            pairs.update((self._link_parts[i].link, FLOOR) for i in low)
        # the parts' boxes against the scene parts' (one box around every link first: a robot
        # clear of the scene, most postures, costs a few array operations), then FCL on the
        # pairs whose boxes meet
        if corners is None:
            corners = self._part_corners(rotation, translation)
        lo, hi = corners.min(axis=1), corners.max(axis=1)
        near = self._solid_present & np.all(self._solid_lo <= hi.max(axis=0), axis=1) \
            & np.all(self._solid_hi >= lo.min(axis=0), axis=1)
        if ignore:
            near &= ~np.isin(self._solid_names, list(ignore))
        rows = np.flatnonzero(near)
        if not len(rows):
            return sorted(pairs)
        meet = np.all(lo[:, None, :] <= self._solid_hi[rows][None, :, :], axis=2) \
            & np.all(hi[:, None, :] >= self._solid_lo[rows][None, :, :], axis=2)
        request, placed = self._collide_request, set()
        for i, k in zip(*np.nonzero(meet), strict=True):
            link, name = self._link_parts[i].link, self._solid_names[rows[k]]
            if (link, name) in pairs:
                continue
            part = self._robot_parts[i]
            if i not in placed:
                part.setTransform(fcl.Transform(rotation[i], translation[i]))
                placed.add(i)
            if fcl.collide(part, self._solid_objects[rows[k]], request, fcl.CollisionResult()):
                pairs.add((link, name))
        return sorted(pairs)

    def self_collision_pairs(self) -> list[tuple[str, str]]:
        """The link pairs `robot_self_collisions` tests, sorted: links with collision geometry
        moved by different joints, not adjacent (a link and the nearest link with geometry up
        its chain; links without geometry are skipped over, so two links joined through them,
        a hip's three joints, are adjacent), and not within ``tolerance`` of each other in the
        nominal posture (a pair touching there by design, never tested)."""
        a, b = self._self_rows()
        return sorted({tuple(sorted((self._link_parts[i].link, self._link_parts[j].link)))
                       for i, j in zip(a, b, strict=True)})

    def _self_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The primitive pairs (rows of the robot's parts) of `self_collision_pairs`."""
        if self._self_pairs is not None:
            return self._self_pairs
        robot = self._require_robot()
        model, parts = robot.model, self._link_parts
        solid = set(self._part_joints)

        def solid_parent(joint: int) -> int | None:
            parent = model.parents[joint]
            while parent > 0 and parent not in solid:
                parent = model.parents[parent]
            return parent if parent in solid else None

        adjacent = {frozenset((j, solid_parent(j))) for j in solid if solid_parent(j) is not None}
        rotation, translation = self._part_transforms(robot.nominal_configuration((0.0, 0.0, 0.0)))
        exact = self._robot_parts_self_exact
        for obj, r, t in zip(exact, rotation, translation, strict=True):
            obj.setTransform(fcl.Transform(r, t))
        candidates: dict[tuple[str, str], list[tuple[int, int]]] = {}
        apart: dict[tuple[str, str], bool] = {}
        for i in range(len(parts)):
            for j in range(i + 1, len(parts)):
                ji, jj = self._part_joints[i], self._part_joints[j]
                if ji == jj or frozenset((ji, jj)) in adjacent or parts[i].link == parts[j].link:
                    continue
                key = tuple(sorted((parts[i].link, parts[j].link)))
                candidates.setdefault(key, []).append((i, j))
                d = fcl.distance(exact[i], exact[j], self._distance_request, fcl.DistanceResult())
                apart[key] = apart.get(key, True) and d >= self.tolerance
        rows = [pair for key, pairs in sorted(candidates.items()) if apart[key] for pair in pairs]
        self._self_pairs = (np.array([i for i, _ in rows], dtype=int), np.array([j for _, j in rows], dtype=int))
        self._self_flat = self._self_pairs[0] * len(parts) + self._self_pairs[1]
        return self._self_pairs

    def robot_self_collisions(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Sorted link pairs of `self_collision_pairs` penetrating by more than ``tolerance``
        at configuration ``q`` (pinocchio layout); a pair tested on a mesh's convex hull
        collides as soon as it touches (the hull is not shrunk)."""
        rotation, translation = self._part_transforms(q)
        return self._self_collisions(rotation, translation, self._part_corners(rotation, translation))

    def robot_contacts(self, q: np.ndarray, *, ignore: Collection[str] = ()
                       ) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
        """`robot_link_collisions` and `robot_self_collisions` at configuration ``q``, with one
        forward kinematics (a whole-body motion's every sample)."""
        rotation, translation = self._part_transforms(q)
        corners = self._part_corners(rotation, translation)
        return (self._link_collisions(rotation, translation, ignore, corners),
                self._self_collisions(rotation, translation, corners))

    def posture_collisions(self, q: np.ndarray, *, ignore: Collection[str] = ()) -> list[str]:
        """What the robot at configuration ``q`` collides with: the sorted names of scene
        objects (as `robot_collisions`), else its self-collision pairs as ``link/link``; [] if
        nothing (a whole-body posture's one test, with one forward kinematics)."""
        hits, pairs = self.robot_contacts(q, ignore=ignore)
        return sorted({name for _, name in hits}) or [f"{a}/{b}" for a, b in pairs]

    def _self_collisions(self, rotation: np.ndarray, translation: np.ndarray,
                         corners: np.ndarray) -> list[tuple[str, str]]:
        a, b = self._self_rows()
        lo, hi = corners.min(axis=1), corners.max(axis=1)
        # every two parts' boxes at once (N x N), read at the pairs' flat indices
        meet = (lo[:, None, 0] <= hi[None, :, 0]) & (lo[:, None, 1] <= hi[None, :, 1]) \
            & (lo[:, None, 2] <= hi[None, :, 2])
        meet &= meet.T
        near = np.flatnonzero(meet.ravel()[self._self_flat])
        if not len(near):
            return []
        objects, request, pairs = self._robot_parts_self, self._collide_request, set()
        placed: set[int] = set()
        for k in near:
            i, j = int(a[k]), int(b[k])
            link_i, link_j = sorted((self._link_parts[i].link, self._link_parts[j].link))
            if (link_i, link_j) in pairs:  # found through another of the two links' primitives
                continue
            for n in (i, j):
                if n not in placed:
                    objects[n].setTransform(fcl.Transform(rotation[n], translation[n]))
                    placed.add(n)
            if fcl.collide(objects[i], objects[j], request, fcl.CollisionResult()):
                pairs.add((link_i, link_j))
        return sorted(pairs)

    def moved_posture(self, q: np.ndarray, source: Pose2D) -> MovedPosture:
        """The robot frozen in configuration ``q`` (its base standing at floor pose ``source``),
        to be moved rigidly over the floor and checked at other poses (`MovedPosture`)."""
        return MovedPosture(self, q, source)

    def _part_corners(self, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
        """The corners (N, 8, 3; m) of the bounding box of each robot primitive placed at world
        ``rotation`` (N, 3, 3), ``translation`` (N, 3) (a cylinder's or sphere's by its radius
        and half length)."""
        return np.einsum("nij,knj->nki", rotation, self._corner_offsets) + translation[:, None, :]

    def robot_lowest_z(self, q: np.ndarray) -> float:
        """Height (m) of the robot's lowest point at configuration ``q`` (0 for soles on the floor)."""
        return float(np.min(self._lowest_z(*self._part_transforms(q))))

    def robot_collisions(self, q: np.ndarray, *, ignore: Collection[str] = ()) -> list[str]:
        """Sorted names of the scene objects the robot at configuration ``q`` collides with,
        and `FLOOR` when a link reaches below z = -`FLOOR_PENETRATION`."""
        return sorted({name for _, name in self.robot_link_collisions(q, ignore=ignore)})

    def robot_object_distance(self, q: np.ndarray, name: str) -> float:
        """Smallest distance (m) between the robot at ``q`` and the object ``name`` (fixed or
        movable, exact shapes); negative (the deepest penetration found) when they overlap.
        FCL's signed distance: see `footprint_clearance` (the planner never asks for it)."""
        if name not in self._solid:
            raise KeyError(f"no object {name!r} in scene {self.scene.name!r}")
        request = self._signed_request
        best = math.inf
        for obj, r, t in zip(self._robot_parts_exact, *self._part_transforms(q)):
            obj.setTransform(fcl.Transform(r, t))
            for part in self._solid[name]:
                best = min(best, fcl.distance(obj, part, request, fcl.DistanceResult()))
        return best

    def carried_collisions(self, name: str, rotation: np.ndarray, translation: np.ndarray, *,
                           q: np.ndarray | None = None, ignore_links: Collection[str] = ()) -> list[str]:
        """Sorted names of what the 3-D parts of movable ``name`` touch with its object frame at
        ``rotation`` (3x3), ``translation`` (m): other objects' parts (absent ones left out)
        and, with the robot at ``q``, its links as ``robot link <LINK>`` but ``ignore_links``
        (the hands holding it). The object is not moved; the floor is no obstacle."""
        self._movable(name)
        probes, hits = self._carried[name], set()
        for probe, (r, t) in zip(probes, self._parts[name]):
            probe.setTransform(fcl.Transform(rotation @ r, rotation @ t + np.asarray(translation, dtype=float)))
            hits |= self._hits(self._solid_manager, probe, {name}, first=False)
        links = [] if q is None else zip(self._link_parts, self._robot_parts, *self._part_transforms(q))
        for part, obj, r, t in links:
            obj.setTransform(fcl.Transform(r, t))
            if part.link not in ignore_links and any(
                    fcl.collide(obj, probe, self._collide_request, fcl.CollisionResult()) for probe in probes):
                hits.add(f"robot link {part.link}")
        return sorted(hits)


class MovedPosture:
    """The robot frozen in one configuration ``q`` whose base stands at floor pose ``source``,
    moved rigidly over the floor (as `envmanip_tamp.backends.pinocchio_robot.move_configuration`
    moves it: a robot holding an object along a carry): `collisions` at another floor pose
    gives exactly `FclCollisionWorld.robot_collisions` of the moved configuration.

    Forward kinematics runs once; a pose is first tested with one box bounding every link
    (in the base's heading; from the lowest to the highest point of the robot), and the links
    one by one only where that box touches something. A floor contact (a link below the
    floor) does not change with the pose."""

    def __init__(self, world: FclCollisionWorld, q: np.ndarray, source: Pose2D) -> None:
        self._world = world
        rotation, translation = world._part_transforms(q)
        self._floor = bool(np.any(world._lowest_z(rotation, translation) < -FLOOR_PENETRATION))
        back = _yaw_matrix(-source.yaw)
        self._rotation = back @ rotation  # the primitives in the base's floor frame
        self._translation = (translation - (source.x, source.y, 0.0)) @ back.T
        corners = world._part_corners(self._rotation, self._translation).reshape(-1, 3)
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        self._centre = (lo + hi) / 2.0
        self._bound = fcl.CollisionObject(fcl.Box(*np.maximum(hi - lo, _MIN_SIZE)))

    def collisions(self, pose: Pose2D, *, ignore: Collection[str] = ()) -> list[str]:
        """Sorted names of the scene objects the robot touches with its base moved to floor
        pose ``pose`` (`FLOOR` as in `FclCollisionWorld.robot_collisions`)."""
        world, turn = self._world, _yaw_matrix(pose.yaw)
        offset = np.array([pose.x, pose.y, 0.0])
        floor = self._floor and FLOOR not in ignore
        if not floor:
            self._bound.setTransform(fcl.Transform(turn, turn @ self._centre + offset))
            if not world._hits(world._solid_manager, self._bound, ignore, first=True):
                return []
        pairs = world._link_collisions(turn @ self._rotation, self._translation @ turn.T + offset, ignore)
        return sorted({name for _, name in pairs})


def _shrunk_solid(shape: Shape, shrink: float) -> fcl.CollisionGeometry:
    """A movable part's FCL geometry, every surface moved ``shrink`` (m) inwards."""
    if isinstance(shape, Box):
        return fcl.Box(*(max(s - 2 * shrink, _MIN_SIZE) for s in shape.size))
    return fcl.Cylinder(max(shape.radius - shrink, _MIN_SIZE), max(shape.height - 2 * shrink, _MIN_SIZE))


def _homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = translation
    return m

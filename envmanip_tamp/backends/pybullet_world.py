"""A scene in PyBullet: the robot, the floor, fixed geometry and movable objects.

One `PyBulletWorld` owns one ``BulletClient`` (never the global pybullet client), so several
worlds live side by side. Nothing is simulated unless a caller steps the client: the world is
posed explicitly and queried for collisions, and renders pictures.

Two collision layers share the client:

- **3-D**: the floor (a slab whose top is z = 0), every fixed object, every movable object as a
  body made of its type's parts, and the robot from its URDF. `PyBulletWorld.robot_collisions`
  and `PyBulletWorld.self_collisions` query it.
- **2-D** (floor footprints): every fixed and movable object as a prism of its footprint, all of
  the same height, walls just outside ``scene.bounds``, and a thin box of the robot's walking
  footprint. `PyBulletWorld.footprint_collides` and `PyBulletWorld.object_collides` query it.
  Its bodies are invisible and never collide with the 3-D layer.

Queries use ``getClosestPoints`` on the pairs a broadphase (``getOverlappingObjects``) proposes,
so static pairs (mass 0) are not skipped as ``performCollisionDetection`` would. A pair is in
collision when it penetrates by more than ``tolerance`` (m); robot links may sink up to
`FLOOR_PENETRATION` into the floor, so feet standing on it are not a collision. Every query
asks for the points within `QUERY_DISTANCE` and keeps the deep ones: asked for distance 0,
``getClosestPoints`` returns nothing for many penetrating pairs of one body's links (legs
crossed 6 cm deep went unreported).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Self

import numpy as np

from envmanip_tamp.backends import BOUNDS, FLOOR, ROBOT
from envmanip_tamp.backends.bullet_client import BulletClient, connect, pybullet, quiet, shape_arrays
from envmanip_tamp.backends.bullet_queries import camera_image, self_collision_pairs
from envmanip_tamp.errors import EnvmanipError
from envmanip_tamp.world.scene import Scene
from envmanip_tamp.world.shapes import Box, Cylinder, Pose2D, Primitive, Shape

TOLERANCE = 1e-3
"""Default penetration (m) a pair may have without being a collision."""
QUERY_DISTANCE = 0.01
"""How near (m) the points every ``getClosestPoints`` query asks for are (see the module docstring)."""
FLOOR_PENETRATION = 0.005
"""How far (m) a robot link may sink into the floor without being a collision."""
PRISM_HEIGHT = 1.0
"""Height (m) of the footprint prisms of the 2-D layer."""
FOOTPRINT_THICKNESS = 0.02
"""Thickness (m) of the robot's walking-footprint box, at mid-height of the prisms."""
WALL_THICKNESS = 1.0
"""Thickness (m) of the 2-D walls outside ``scene.bounds``."""
FLOOR_MARGIN = 2.0
"""How far (m) the floor slab reaches beyond ``scene.bounds``."""
FLOOR_THICKNESS = 1.0
"""Thickness (m) of the floor slab under z = 0 (thick, so that penetrations are measured)."""

_GROUP_3D, _GROUP_2D = 1, 2
_INVISIBLE = (0.0, 0.0, 0.0, 0.0)
_FIXED_COLOUR = (0.55, 0.55, 0.6, 1.0)
_FLOOR_COLOUR = (0.93, 0.93, 0.9, 1.0)


@dataclass(frozen=True, slots=True)
class Contact:
    """A pair in collision: body names (`ROBOT` for the robot, `FLOOR` for the floor), link
    names (URDF link names for the robot, None for other bodies) and the signed distance (m,
    negative: penetration depth)."""

    body_a: str
    body_b: str
    link_a: str | None
    link_b: str | None
    distance: float


def _yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def _quaternion_yaw(q: Sequence[float]) -> float:
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _prism(shape: Shape) -> Primitive:
    """The footprint prism of ``shape``: `PRISM_HEIGHT` high, standing on the floor."""
    prism: Shape = (Box((shape.size[0], shape.size[1], PRISM_HEIGHT)) if isinstance(shape, Box)
                    else Cylinder(shape.radius, PRISM_HEIGHT))
    return Primitive(prism, (0.0, 0.0, PRISM_HEIGHT / 2.0))


class PyBulletWorld:
    """The scene in its own PyBullet client (see the module docstring).

    Args:
        scene: the validated scene; objects stand where it says, the robot at its start in
            its nominal posture, root link at ``scene.robot.base_height`` (m).
        gui: open a GUI window instead of a headless (DIRECT) client.
        tolerance: penetration (m) a pair may have without being a collision.

    Use as a context manager, or call `close`.
    """

    def __init__(self, scene: Scene, *, gui: bool = False, tolerance: float = TOLERANCE):
        self.scene = scene
        self.tolerance = float(tolerance)
        self._client = connect(gui=gui)
        self._closed = False
        self._names: dict[int, str] = {}  # 3-D body id -> name
        self._bodies: dict[str, int] = {}  # 3-D object name -> body id
        self._prism_names: dict[int, str] = {}  # 2-D body id -> name
        self._prisms: dict[str, int] = {}  # 2-D object name -> body id
        self._movables = frozenset(obj.name for obj in scene.movable)
        self._poses: dict[str, Pose2D] = {}  # where each movable's prism stands
        try:
            self._build_scene()
            self._build_robot()
        except BaseException:
            self.close()
            raise

    # --- construction ----------------------------------------------------------------------

    def _body(self, parts: Sequence[Primitive], pose: Pose2D, *, mass: float,
              colour: tuple[float, ...] | None, group: int) -> int:
        c = self._client
        arrays = shape_arrays(parts)
        positions = [list(p.position) for p in parts]
        orientations = [list(_yaw_quaternion(p.yaw)) for p in parts]
        collision = c.createCollisionShapeArray(
            **arrays, collisionFramePositions=positions, collisionFrameOrientations=orientations)
        visual = -1
        if colour is not None:
            visual = c.createVisualShapeArray(
                **arrays, visualFramePositions=positions, visualFrameOrientations=orientations,
                rgbaColors=[list(colour)] * len(parts))
        body = c.createMultiBody(baseMass=mass, baseCollisionShapeIndex=collision,
                                 baseVisualShapeIndex=visual, basePosition=[pose.x, pose.y, 0.0],
                                 baseOrientation=_yaw_quaternion(pose.yaw))
        if colour is None:
            c.changeVisualShape(body, -1, rgbaColor=_INVISIBLE)
        c.setCollisionFilterGroupMask(body, -1, group, group)
        return body

    def _add_prism(self, name: str, shape: Shape, pose: Pose2D) -> int:
        body = self._body([_prism(shape)], pose, mass=0.0, colour=None, group=_GROUP_2D)
        self._prism_names[body] = name
        return body

    def _build_scene(self) -> None:
        (xmin, ymin), (xmax, ymax) = self.scene.bounds
        cx, cy, lx, ly = (xmin + xmax) / 2, (ymin + ymax) / 2, xmax - xmin, ymax - ymin
        slab = Box((lx + 2 * FLOOR_MARGIN, ly + 2 * FLOOR_MARGIN, FLOOR_THICKNESS))
        floor = self._body([Primitive(slab, (0.0, 0.0, -FLOOR_THICKNESS / 2))], Pose2D(cx, cy), mass=0.0,
                           colour=_FLOOR_COLOUR, group=_GROUP_3D)
        self._names[floor] = FLOOR
        self._floor = floor
        for f in self.scene.fixed:
            part = Primitive(f.shape, (0.0, 0.0, f.shape.height / 2.0))
            body = self._body([part], f.pose, mass=0.0, colour=_FIXED_COLOUR, group=_GROUP_3D)
            self._names[body] = f.name
            self._bodies[f.name] = body
            self._prisms[f.name] = self._add_prism(f.name, f.shape, f.pose)
        for obj in self.scene.movable:
            colour = (*(int(obj.type.colour[k:k + 2], 16) / 255.0 for k in (1, 3, 5)), 1.0)
            body = self._body(obj.type.parts, obj.pose, mass=obj.mass, colour=colour, group=_GROUP_3D)
            self._names[body] = obj.name
            self._bodies[obj.name] = body
            self._prisms[obj.name] = self._add_prism(obj.name, obj.type.shape, obj.pose)
            self._poses[obj.name] = obj.pose
        t = WALL_THICKNESS
        walls = (
            (Box((t, ly + 2 * t, 1.0)), Pose2D(xmin - t / 2, cy)),
            (Box((t, ly + 2 * t, 1.0)), Pose2D(xmax + t / 2, cy)),
            (Box((lx + 2 * t, t, 1.0)), Pose2D(cx, ymin - t / 2)),
            (Box((lx + 2 * t, t, 1.0)), Pose2D(cx, ymax + t / 2)),
        )
        for shape, pose in walls:
            self._add_prism(BOUNDS, shape, pose)
        length, width = self.scene.robot.footprint
        part = Primitive(Box((length, width, FOOTPRINT_THICKNESS)), (0.0, 0.0, PRISM_HEIGHT / 2.0))
        self._footprint = self._body([part], self.scene.start, mass=0.0, colour=None, group=_GROUP_2D)

    def _build_robot(self) -> None:
        c = self._client
        desc = self.scene.robot
        with quiet():
            robot = c.loadURDF(str(desc.urdf_path), useFixedBase=False,
                               flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        self._robot = robot
        self._names[robot] = ROBOT
        info = c.getDynamicsInfo(robot, -1)
        self._inertial = (info[3], info[4])
        self._link_names = {-1: c.getBodyInfo(robot)[0].decode()}
        self._joint_index: dict[str, int] = {}
        parents: dict[int, int] = {}
        for i in range(c.getNumJoints(robot)):
            joint = c.getJointInfo(robot, i)
            self._link_names[i] = joint[12].decode()
            parents[i] = joint[16]
            if joint[2] in (pybullet.JOINT_REVOLUTE, pybullet.JOINT_PRISMATIC):
                self._joint_index[joint[1].decode()] = i
        missing = [n for n in desc.joint_names if n not in self._joint_index]
        if missing:
            raise EnvmanipError(f"{desc.urdf_path}: PyBullet finds no joints {', '.join(missing)}")
        self._ordered_joints = [self._joint_index[n] for n in desc.joint_names]
        self._orders: dict[tuple[str, ...], list[int]] = {}  # permutations of other joint orders
        for link in self._link_names:
            c.setCollisionFilterGroupMask(robot, link, _GROUP_3D, _GROUP_3D)
        self._collision_links = [i for i in self._link_names if c.getCollisionShapeData(robot, i)]
        self.set_robot_joints(desc.nominal_posture)
        self.set_robot_base(Pose2D(0.0, 0.0))
        self._self_pairs = self_collision_pairs(c, robot, self._collision_links, parents, self.tolerance)
        row = {link: k for k, link in enumerate(self._collision_links)}
        self._self_rows = (np.array([row[a] for a, _ in self._self_pairs], dtype=int),
                           np.array([row[b] for _, b in self._self_pairs], dtype=int))
        self.set_robot_base(self.scene.start)

    # --- lifetime ---------------------------------------------------------------------------

    @property
    def client(self) -> BulletClient:
        """The world's own client, for callers that step, draw or inspect it directly."""
        return self._client

    def close(self) -> None:
        """Disconnect the client; the world is unusable afterwards. Safe to call twice."""
        if not self._closed:
            self._closed = True
            with contextlib.suppress(pybullet.error):
                self._client.disconnect()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextlib.contextmanager
    def saved(self) -> Iterator[PyBulletWorld]:
        """Save every pose and joint value; restore them when the block ends."""
        state = self._client.saveState()
        poses = dict(self._poses)
        try:
            yield self
        finally:
            self._client.restoreState(stateId=state)
            self._client.removeState(state)
            for name, pose in poses.items():
                self._place_prism(name, pose)
            self._poses = poses
            # restoreState leaves the broadphase's bounding boxes where the bodies were.
            self._client.performCollisionDetection()

    # --- robot ------------------------------------------------------------------------------

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The robot's actuated joints, in description (URDF file) order."""
        return self.scene.robot.joint_names

    def set_robot_base(self, pose: Pose2D) -> None:
        """Stand the robot's root link at ``pose`` (m, rad), ``base_height`` above the floor."""
        self.set_robot_base_transform((pose.x, pose.y, self.scene.robot.base_height),
                                      _yaw_quaternion(pose.yaw))

    def set_robot_base_transform(self, position: Sequence[float], quaternion: Sequence[float]) -> None:
        """Place the robot's root link frame anywhere: position (m), quaternion (x, y, z, w),
        as in a pinocchio configuration's first seven entries."""
        c = self._client
        com, orientation = c.multiplyTransforms(list(position), list(quaternion), *self._inertial)
        c.resetBasePositionAndOrientation(self._robot, com, orientation)

    def robot_base(self) -> Pose2D:
        """The floor pose (m, rad) under the robot's root link."""
        position, orientation = self.robot_base_transform()
        return Pose2D(position[0], position[1], _quaternion_yaw(orientation))

    def robot_base_transform(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The root link frame: position (m) and quaternion (x, y, z, w)."""
        c = self._client
        position, orientation = c.getBasePositionAndOrientation(self._robot)
        return c.multiplyTransforms(position, orientation, *c.invertTransform(*self._inertial))

    def set_robot_joints(self, values: Mapping[str, float] | Sequence[float],
                         names: Sequence[str] | None = None) -> None:
        """Set joint positions (rad; m for prismatic joints).

        ``values`` maps joint names to positions (other joints keep theirs), or lists every
        joint in ``names`` order (default `joint_names`, the URDF's; the planner's vectors
        are in pinocchio's order, `PinocchioRobot.joint_names`, which a URDF may list
        differently).
        """
        if not isinstance(values, Mapping):
            values = list(values)
            if len(values) != len(self.joint_names):
                raise ValueError(f"{len(values)} joint values for {len(self.joint_names)} joints")
            if names is not None and tuple(names) != tuple(self.joint_names):
                order = self._orders.get(tuple(names))
                if order is None:
                    position = {name: k for k, name in enumerate(names)}
                    order = self._orders[tuple(names)] = [position[name] for name in self.joint_names]
                values = [values[k] for k in order]
            # one call for the whole robot (the planner sets every joint of many postures)
            self._client.resetJointStatesMultiDof(self._robot, self._ordered_joints,
                                                  [[float(v)] for v in values])
            return
        for name, value in values.items():
            try:
                index = self._joint_index[name]
            except KeyError:
                raise KeyError(f"the robot has no joint {name!r}") from None
            self._client.resetJointState(self._robot, index, float(value))

    def robot_joints(self) -> dict[str, float]:
        """Joint positions (rad or m) by name, in `joint_names` order."""
        return {name: self._client.getJointState(self._robot, self._joint_index[name])[0]
                for name in self.joint_names}

    # --- objects ----------------------------------------------------------------------------

    def _movable(self, name: str) -> int:
        if name not in self._movables:
            raise KeyError(f"no movable object {name!r} in scene {self.scene.name!r}")
        return self._bodies[name]

    def _place_prism(self, name: str, pose: Pose2D) -> None:
        self._client.resetBasePositionAndOrientation(
            self._prisms[name], [pose.x, pose.y, 0.0], _yaw_quaternion(pose.yaw))

    def set_object_pose(self, name: str, pose: Pose2D) -> None:
        """Stand the movable object ``name`` on the floor at ``pose`` (m, rad)."""
        body = self._movable(name)
        self._client.resetBasePositionAndOrientation(body, [pose.x, pose.y, 0.0], _yaw_quaternion(pose.yaw))
        self._place_prism(name, pose)
        self._poses[name] = pose

    def set_object_transform(self, name: str, position: Sequence[float], quaternion: Sequence[float]) -> None:
        """Place the object frame of ``name`` anywhere (a lifted object): position (m) and
        quaternion (x, y, z, w). Its footprint prism follows the projection on the floor."""
        body = self._movable(name)
        self._client.resetBasePositionAndOrientation(body, list(position), list(quaternion))
        pose = Pose2D(float(position[0]), float(position[1]), _quaternion_yaw(quaternion))
        self._place_prism(name, pose)
        self._poses[name] = pose

    def object_pose(self, name: str) -> Pose2D:
        """The floor pose (m, rad) under the object frame of the movable ``name``."""
        position, orientation = self._client.getBasePositionAndOrientation(self._movable(name))
        return Pose2D(position[0], position[1], _quaternion_yaw(orientation))

    def object_transform(self, name: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The object frame of the movable ``name``: position (m), quaternion (x, y, z, w)."""
        return self._client.getBasePositionAndOrientation(self._movable(name))

    # --- 3-D queries ------------------------------------------------------------------------

    def _link_aabbs(self) -> np.ndarray:
        """(N, 2, 3) AABBs of the robot's links with collision geometry, `_collision_links` order."""
        return np.array([self._client.getAABB(self._robot, link) for link in self._collision_links])

    def robot_collisions(self, ignore: Collection[str] = ()) -> list[Contact]:
        """Robot links in collision with the floor, fixed and movable objects.

        One contact per (link, body) pair, the deepest; ``ignore`` names bodies to skip (a
        grasped object, or `FLOOR`). Sorted by body, then link.
        """
        c = self._client
        boxes = self._link_aabbs()
        candidates = c.getOverlappingObjects(boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)) or ()
        contacts = []
        for body in sorted({b for b, _ in candidates}):
            name = self._names.get(body)
            if name is None or body == self._robot or name in ignore:
                continue
            limit = -FLOOR_PENETRATION if body == self._floor else -self.tolerance
            deepest: dict[int, float] = {}
            for point in c.getClosestPoints(self._robot, body, QUERY_DISTANCE):
                if point[8] < limit:
                    deepest[point[3]] = min(point[8], deepest.get(point[3], 0.0))
            contacts += [Contact(ROBOT, name, self._link_names[link], None, d)
                         for link, d in deepest.items()]
        return sorted(contacts, key=lambda k: (k.body_b, k.link_a or ""))

    def self_collisions(self) -> list[Contact]:
        """Pairs of robot links in collision, apart from adjacent links and pairs that touch
        in the nominal posture (see `envmanip_tamp.backends.bullet_queries.self_collision_pairs`)."""
        c = self._client
        boxes = self._link_aabbs()
        rows_a, rows_b = self._self_rows
        overlap = np.all((boxes[rows_a, 0] <= boxes[rows_b, 1]) & (boxes[rows_b, 0] <= boxes[rows_a, 1]),
                         axis=1)
        contacts = []
        for k in np.flatnonzero(overlap):
            a, b = self._self_pairs[k]
            points = c.getClosestPoints(self._robot, self._robot, QUERY_DISTANCE, linkIndexA=a, linkIndexB=b)
            depth = min((p[8] for p in points), default=0.0)
            if depth < -self.tolerance:
                contacts.append(Contact(ROBOT, ROBOT, self._link_names[a], self._link_names[b], depth))
        return contacts

    def object_contacts(self, name: str, ignore: Collection[str] = ()) -> list[Contact]:
        """The 3-D movable ``name``, where it is now, in collision with other objects and the
        robot (a carried object hitting a shelf); the floor is left out. ``ignore`` names
        bodies to skip, `ROBOT` among them."""
        c = self._client
        body = self._movable(name)
        lo, hi = c.getAABB(body)
        contacts = []
        for other in sorted({b for b, _ in c.getOverlappingObjects(lo, hi) or ()}):
            other_name = self._names.get(other)
            if other_name is None or other in (body, self._floor) or other_name in ignore:
                continue
            depth: dict[int, float] = {}
            for point in c.getClosestPoints(body, other, QUERY_DISTANCE):
                if point[8] < -self.tolerance:
                    depth[point[4]] = min(point[8], depth.get(point[4], 0.0))
            link = (lambda i: self._link_names[i]) if other == self._robot else (lambda i: None)
            contacts += [Contact(name, other_name, None, link(i), d) for i, d in depth.items()]
        return contacts

    # --- 2-D queries ------------------------------------------------------------------------

    def _prism_hits(self, query: int, skip: Collection[str], first: bool) -> list[str]:
        c = self._client
        lo, hi = c.getAABB(query)
        hits: set[str] = set()
        for body in sorted({b for b, _ in c.getOverlappingObjects(lo, hi) or ()}):
            name = self._prism_names.get(body)
            if name is None or body == query or name in skip or name in hits:
                continue
            if any(p[8] < -self.tolerance for p in c.getClosestPoints(query, body, QUERY_DISTANCE)):
                hits.add(name)
                if first:
                    break
        return sorted(hits)

    def _footprint_probe(self, pose: Pose2D) -> int:
        self._client.resetBasePositionAndOrientation(
            self._footprint, [pose.x, pose.y, 0.0], _yaw_quaternion(pose.yaw))
        return self._footprint

    @contextlib.contextmanager
    def _object_probe(self, name: str, pose: Pose2D) -> Iterator[int]:
        self._movable(name)
        self._place_prism(name, pose)
        try:
            yield self._prisms[name]
        finally:
            self._place_prism(name, self._poses[name])

    def footprint_collisions(self, pose: Pose2D, ignore: Collection[str] = ()) -> list[str]:
        """Sorted names of the footprints the robot's walking footprint at ``pose`` overlaps
        (by more than ``tolerance``), with `BOUNDS` if it leaves the bounds."""
        return self._prism_hits(self._footprint_probe(pose), ignore, first=False)

    def footprint_collides(self, pose: Pose2D, ignore: Collection[str] = ()) -> bool:
        """Whether the robot's walking footprint at ``pose`` (m, rad) overlaps a fixed or
        movable object's footprint, or leaves the bounds; ``ignore`` names objects to treat
        as absent."""
        return bool(self._prism_hits(self._footprint_probe(pose), ignore, first=True))

    def object_collisions(self, name: str, pose: Pose2D, ignore: Collection[str] = ()) -> list[str]:
        """Sorted names of what the footprint of movable ``name`` standing at ``pose`` would
        overlap (fixed and other movable footprints, `BOUNDS`); the object is not moved."""
        with self._object_probe(name, pose) as probe:
            return self._prism_hits(probe, ignore, first=False)

    def object_collides(self, name: str, pose: Pose2D, ignore: Collection[str] = ()) -> bool:
        """Whether the footprint of movable ``name`` at ``pose`` overlaps fixed or other
        movable footprints or leaves the bounds (the object is not moved)."""
        with self._object_probe(name, pose) as probe:
            return bool(self._prism_hits(probe, ignore, first=True))

    # --- pictures ---------------------------------------------------------------------------

    def camera_image(self, width: int = 640, height: int = 480, *,
                     target: Sequence[float] | None = None, distance: float | None = None,
                     yaw: float = -0.5, pitch: float = -0.9, fov: float = 0.8) -> np.ndarray:
        """Render the world with the CPU renderer; an (height, width, 3) uint8 RGB image.

        Args:
            width, height: image size (pixels).
            target: the point looked at (m); default the centre of the bounds, 0.3 m up.
            distance: camera distance from ``target`` (m); default: the whole bounds fit.
            yaw: camera heading about +z (rad), pitch: elevation (rad, negative looks down).
            fov: vertical field of view (rad).
        """
        return camera_image(self._client, self.scene.bounds, width, height, target=target,
                            distance=distance, yaw=yaw, pitch=pitch, fov=fov)

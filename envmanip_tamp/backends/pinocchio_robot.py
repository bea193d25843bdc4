"""The robot's kinematic and inertial model in pinocchio, with a free-flyer root.

:class:`PinocchioRobot` builds the pinocchio model of a
:class:`~envmanip_tamp.world.robot.RobotDescription` and answers the kinematic questions the
samplers ask: where the soles and hands are, where the centre of mass is, what the support
polygon is. It is the only place that knows pinocchio's configuration layout.

Configuration ``q`` (length ``nq = 7 + n``): base position x, y, z (m, world frame), base
orientation as a unit quaternion (qx, qy, qz, qw), then the ``n`` actuated joint positions
(rad; m for prismatic joints) in :attr:`PinocchioRobot.joint_names` order. Velocities and
Jacobian columns (``nv = 6 + n``) are the base's linear then angular velocity (m/s, rad/s,
in the base frame, pinocchio's convention) and then the joint velocities. World frame: z up,
the floor at z = 0. A floor pose of the base is ``(x, y, yaw)`` in m, m, rad.

One instance owns one ``pinocchio.Data`` and is not thread-safe; make one per thread.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from envmanip_tamp.errors import InputError
from envmanip_tamp.world.footprint import convex_hull
from envmanip_tamp.world.robot import SIDES, RobotDescription

BasePose = tuple[float, float, float]
"""A base pose on the floor: x (m), y (m), yaw (rad)."""


class PinocchioRobot:
    """The pinocchio model and data of a described robot, with kinematic helpers.

    Adds one operational frame per sole centre (``right_sole``, ``left_sole``) and per grasp
    centre (``right_tool``, ``left_tool``), placed as the description says.
    """

    def __init__(self, description: RobotDescription):
        model = pin.buildModelFromUrdf(str(description.urdf_path), pin.JointModelFreeFlyer())
        names = tuple(model.names[2:])  # after "universe" and the free flyer "root_joint"
        if model.nq != 7 + len(names) or model.nv != 6 + len(names):
            raise InputError.at(description.urdf_path, "every actuated joint must have one "
                                "degree of freedom", expected="revolute or prismatic joints")
        if set(names) != set(description.joint_names):
            raise InputError.at(description.urdf_path, "pinocchio and the URDF reader disagree "
                                "on the actuated joints", expected=", ".join(description.joint_names))
        root_frame = model.frames[model.getFrameId(description.root_link, pin.BODY)]
        if root_frame.parentJoint != 1:
            raise InputError.at(description.source, f"{description.root_link!r} is not the "
                                "free-flyer body", field="root_link")
        self._frame_names: dict[str, str] = {}
        for side in SIDES:
            foot, hand = description.feet[side], description.hands[side]
            self._add_frame(model, description, f"{side}_sole", foot.link, foot.sole)
            self._add_frame(model, description, f"{side}_tool", hand.link, hand.tool)

        self._description = description
        self._model = model
        self._data = model.createData()
        self._joint_names = names
        self._index = {name: i for i, name in enumerate(names)}
        self._q_index = np.array([model.idx_qs[model.getJointId(n)] for n in names])
        self._lower = model.lowerPositionLimit[self._q_index].copy()
        self._upper = model.upperPositionLimit[self._q_index].copy()
        self._nominal = np.array([description.nominal_posture[n] for n in names])

    @staticmethod
    def _add_frame(model: pin.Model, description: RobotDescription, name: str, link: str,
                   offset: Sequence[float]) -> None:
        if model.existFrame(name):
            raise InputError.at(description.urdf_path, f"the URDF already has a frame {name!r}",
                                expected="no link or joint of that name")
        link_id = model.getFrameId(link, pin.BODY)
        body = model.frames[link_id]
        placement = body.placement * pin.SE3(np.eye(3), np.asarray(offset, dtype=float))
        model.addFrame(pin.Frame(name, body.parentJoint, link_id, placement,
                                 pin.FrameType.OP_FRAME))

    # --- the model --------------------------------------------------------------------------

    @property
    def description(self) -> RobotDescription:
        """The description the model was built from."""
        return self._description

    @property
    def model(self) -> pin.Model:
        """The pinocchio model (free-flyer root plus the URDF's joints and extra frames)."""
        return self._model

    @property
    def data(self) -> pin.Data:
        """The pinocchio data this object computes into (overwritten by every call)."""
        return self._data

    @property
    def nq(self) -> int:
        """Length of a configuration vector: 7 + number of actuated joints."""
        return self._model.nq

    @property
    def nv(self) -> int:
        """Length of a velocity vector: 6 + number of actuated joints."""
        return self._model.nv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Actuated joints in the order of ``q[7:]`` (and of velocity entries ``6:``).

        For hrp2 this is also the URDF file order (``description.joint_names``); for other
        URDFs it may not be: convert by name.
        """
        return self._joint_names

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper position limits (rad; m) in :attr:`joint_names` order (copies)."""
        return self._lower.copy(), self._upper.copy()

    def total_mass(self) -> float:
        """Total mass of the robot, kg."""
        return float(pin.computeTotalMass(self._model))

    @staticmethod
    def sole_frame(side: str) -> str:
        """Name of the sole-centre frame of ``side`` (``right`` or ``left``)."""
        return f"{_side(side)}_sole"

    @staticmethod
    def tool_frame(side: str) -> str:
        """Name of the grasp-centre frame of ``side`` (``right`` or ``left``)."""
        return f"{_side(side)}_tool"

    def frame_id(self, frame_name: str) -> int:
        """Index of a frame (a link, a joint or an added frame); ``ValueError`` if unknown."""
        if not self._model.existFrame(frame_name):
            raise ValueError(f"robot {self._description.name!r} has no frame {frame_name!r}")
        return self._model.getFrameId(frame_name)

    # --- configurations ---------------------------------------------------------------------

    def neutral_configuration(self) -> np.ndarray:
        """pinocchio's neutral configuration: base at the origin, upright, every joint at 0."""
        return pin.neutral(self._model)

    def configuration(self, base_pose: Sequence[float],
                      joints: Mapping[str, float] | Sequence[float] | np.ndarray | None = None
                      ) -> np.ndarray:
        """A configuration with the base at floor pose ``base_pose`` = (x, y, yaw) (m, m, rad).

        The base origin is put at ``description.base_height`` (m) above the floor, upright,
        turned by yaw about z. ``joints`` is a mapping ``name -> position`` (joints it leaves
        out take their nominal position), or a vector in :attr:`joint_names` order, or
        ``None`` for the nominal posture. Positions are rad (m for prismatic joints); they
        are not clamped to the limits.
        """
        x, y, yaw = (float(v) for v in base_pose)
        q = np.empty(self.nq)
        q[0:3] = (x, y, self._description.base_height)
        q[3:7] = (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))
        q[7:] = self._joint_vector(joints)
        return q

    def nominal_configuration(self, base_pose: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """The nominal standing configuration at floor pose (x, y, yaw): soles on the floor."""
        return self.configuration(base_pose, None)

    def joint_positions(self, q: np.ndarray) -> dict[str, float]:
        """The actuated joint positions of ``q`` by name (rad; m)."""
        return dict(zip(self._joint_names, (float(v) for v in q[7:])))

    def _joint_vector(self, joints: Mapping[str, float] | Sequence[float] | np.ndarray | None
                      ) -> np.ndarray:
        if joints is None:
            return self._nominal.copy()
        if isinstance(joints, Mapping):
            vector = self._nominal.copy()
            for name, value in joints.items():
                if name not in self._index:
                    raise ValueError(f"unknown joint {name!r}; known: {', '.join(self._joint_names)}")
                vector[self._index[name]] = float(value)
            return vector
        vector = np.asarray(joints, dtype=float)
        if vector.shape != (len(self._joint_names),):
            raise ValueError(f"expected {len(self._joint_names)} joint positions, "
                             f"got shape {vector.shape}")
        return vector.copy()

    # --- kinematics -------------------------------------------------------------------------

    def com(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass of the whole robot in the world frame (m), shape (3,)."""
        return pin.centerOfMass(self._model, self._data, q, False).copy()

    def frame_placement(self, q: np.ndarray, frame_name: str) -> pin.SE3:
        """Pose of a frame in the world frame (translation in m) at configuration ``q``."""
        frame = self.frame_id(frame_name)
        pin.forwardKinematics(self._model, self._data, q)
        return pin.updateFramePlacement(self._model, self._data, frame).copy()

    def frame_jacobian(self, q: np.ndarray, frame_name: str) -> np.ndarray:
        """Jacobian (6, nv) of a frame's linear (m/s) and angular (rad/s) velocity.

        Expressed at the frame's origin in world-aligned axes (``LOCAL_WORLD_ALIGNED``).
        """
        frame = self.frame_id(frame_name)
        return pin.computeFrameJacobian(self._model, self._data, q, frame,
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).copy()

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian (3, nv) of the centre of mass velocity (m/s) in the world frame."""
        return pin.jacobianCenterOfMass(self._model, self._data, q, False).copy()

    def foot_sole_poses(self, q: np.ndarray) -> dict[str, pin.SE3]:
        """World poses of the sole centres, ``side -> SE3``; z is the sole's upward normal."""
        return self._poses(q, "sole")

    def hand_poses(self, q: np.ndarray) -> dict[str, pin.SE3]:
        """World poses of the grasp centres (tool frames), ``side -> SE3``."""
        return self._poses(q, "tool")

    def _poses(self, q: np.ndarray, kind: str) -> dict[str, pin.SE3]:
        pin.framesForwardKinematics(self._model, self._data, q)
        return {side: self._data.oMf[self._model.getFrameId(f"{side}_{kind}")].copy()
                for side in SIDES}

    def sole_corners(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World positions (m) of each sole's four corners, ``side -> array (4, 3)``."""
        corners = {}
        for side, pose in self.foot_sole_poses(q).items():
            length, width = self._description.feet[side].size
            local = np.array([[sx * length / 2, sy * width / 2, 0.0]
                              for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])
            corners[side] = local @ pose.rotation.T + pose.translation
        return corners

    def support_polygon(self, q: np.ndarray) -> np.ndarray:
        """Convex hull (N, 2) of both soles' corners projected on the floor, m.

        Vertices run counter-clockwise, without repeating the first.
        """
        points = np.vstack([c[:, :2] for c in self.sole_corners(q).values()])
        return convex_hull(points)

    def com_margin(self, q: np.ndarray) -> float:
        """Signed distance (m) from the floor projection of the CoM to the support polygon's
        boundary: positive inside, negative outside."""
        return polygon_margin(self.support_polygon(q), self.com(q)[:2])


def _side(side: str) -> str:
    if side not in SIDES:
        raise ValueError(f"unknown side {side!r}; expected one of {', '.join(SIDES)}")
    return side


def polygon_margin(polygon: np.ndarray, point: np.ndarray) -> float:
    """Signed distance (m) from ``point`` (2,) to the boundary of a counter-clockwise convex
    ``polygon`` (N, 2): positive inside, negative outside."""
    polygon = np.asarray(polygon, dtype=float)
    point = np.asarray(point, dtype=float)
    edges = np.roll(polygon, -1, axis=0) - polygon
    rel = point - polygon
    lengths = np.linalg.norm(edges, axis=1)
    # Distance to each edge's line, positive on the inner (left) side.
    inside = (edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]) / lengths
    if np.all(inside >= 0.0):
        return float(inside.min())
    t = np.clip(np.einsum("ij,ij->i", rel, edges) / lengths**2, 0.0, 1.0)
    nearest = polygon + t[:, None] * edges
    return -float(np.linalg.norm(nearest - point, axis=1).min())


def move_configuration(q: np.ndarray, source, target) -> np.ndarray:
    """A configuration whose base stood at floor pose ``source``, carried rigidly (on the
    floor) to ``target``: the same joints, the free-flyer moved by the same transform."""
    dyaw = target.yaw - source.yaw
    c, s = math.cos(dyaw), math.sin(dyaw)
    out = np.array(q, dtype=float)
    dx, dy = q[0] - source.x, q[1] - source.y
    out[0] = target.x + c * dx - s * dy
    out[1] = target.y + s * dx + c * dy
    hz, hw = math.sin(dyaw / 2.0), math.cos(dyaw / 2.0)
    x, y, z, w = q[3:7]
    out[3:7] = (hw * x - hz * y, hw * y + hz * x, hw * z + hz * w, hw * w - hz * z)
    return out

"""The linearisations of the whole-body IK's tasks and constraints, at one configuration.

Each function returns a task's error and Jacobian (or the pieces of them) as the QP of
:mod:`envmanip_tamp.backends.whole_body_ik` uses them; the tests check every one against
finite differences of the robot's forward kinematics. Jacobians are ``(rows, nv)`` over
pinocchio's tangent space (free-flyer then joints), expressed in world-aligned axes at the
frame's origin (``LOCAL_WORLD_ALIGNED``). Units: m, rad.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(slots=True)
class Kinematics:
    """Forward kinematics and Jacobians of one configuration (scratch, not frozen)."""

    q: np.ndarray
    placements: dict[str, pin.SE3]
    jacobians: dict[str, np.ndarray]   # frame -> (6, nv), world-aligned, at the frame origin
    com: np.ndarray                    # (3,), m
    com_jacobian: np.ndarray           # (3, nv)
    sole_errors: dict[str, np.ndarray] = field(default_factory=dict)  # frame -> (6,)


def kinematics(robot: PinocchioRobot, q: np.ndarray, frames: Sequence[str],
               soles: Mapping[str, pin.SE3] | None = None) -> Kinematics:
    """Placements and world-aligned Jacobians of ``frames`` and the CoM at ``q``; with
    ``soles`` (frame -> target pose, frames among ``frames``), their :func:`sole_error`."""
    model, data = robot.model, robot.data
    pin.computeJointJacobians(model, data, q)                             # also runs FK
    com_jacobian = pin.jacobianCenterOfMass(model, data, False).copy()    # and the CoM
    com = data.com[0].copy()
    placements, jacobians = {}, {}
    for name in frames:
        fid = model.getFrameId(name)
        if fid >= model.nframes:
            raise ValueError(f"robot {robot.description.name!r} has no frame {name!r}")
        placements[name] = pin.updateFramePlacement(model, data, fid).copy()
        jacobians[name] = pin.getFrameJacobian(model, data, fid, _WORLD)
    errors = {} if soles is None else {frame: sole_error(placements[frame], target)
                                       for frame, target in soles.items()}
    return Kinematics(q, placements, jacobians, com, com_jacobian, errors)


def approach_axis(placement: pin.SE3, axis: Sequence[float]) -> np.ndarray:
    """The tool's approach axis in world coordinates (unit)."""
    return placement.rotation @ np.asarray(axis, dtype=float)


def approach_axis_jacobian(placement: pin.SE3, jacobian: np.ndarray,
                           axis: Sequence[float]) -> np.ndarray:
    """d(approach axis)/d(dq), (3, nv): ``a' = w x a``, so ``-[a]_x J_w``."""
    a = approach_axis(placement, axis)
    return -_skew(a) @ jacobian[3:]


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.array([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                     u[0] * v[1] - u[1] * v[0]])


def approach_rows(placement: pin.SE3, jacobian: np.ndarray, axis: Sequence[float],
                  target: Sequence[float], max_angle: float = math.pi
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """The 2 approach rows ``(J_r (2, nv), r (2,), angle)`` (see :mod:`whole_body_ik`).

    ``J_r dq = r`` asks for the minimal rotation (clipped to ``max_angle``, rad) that turns
    the approach axis onto ``target``; rotation about the axis is free. angle: the current
    angle between them, rad.
    """
    a = approach_axis(placement, axis)
    t = np.asarray(target, dtype=float)
    basis = _orthonormal_complement(a)                       # (3, 2), columns orthogonal to a
    cross = _cross(a, t)
    sine, cosine = math.sqrt(float(cross @ cross)), float(a @ t)
    angle = math.atan2(sine, cosine)
    direction = cross / sine if sine > 1e-9 else basis[:, 0]  # antipodal: any orthogonal turn
    rows = basis.T @ jacobian[3:]
    return rows, min(angle, max_angle) * (basis.T @ direction), angle


def sole_error(placement: pin.SE3, target: pin.SE3) -> np.ndarray:
    """Sole error (6,): position (m) and world rotation vector ``log3(R R*^T)`` (rad)."""
    rotation = pin.log3(placement.rotation @ target.rotation.T)
    return np.concatenate([placement.translation - target.translation, rotation])


def polygon_halfplanes(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inward unit normals (N, 2) and offsets (N,) of a counter-clockwise polygon's edges:
    a point ``p`` is inside iff ``normals @ p >= offsets``."""
    polygon = np.asarray(polygon, dtype=float)
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum("ij,ij->i", normals, polygon)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _orthonormal_complement(a: np.ndarray) -> np.ndarray:
    """Two unit columns orthogonal to unit ``a`` and to each other, (3, 2)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = _cross(a, helper)
    u /= math.sqrt(float(u @ u))
    return np.stack([u, _cross(a, u)], axis=1)


# --- walking tasks: the centre of mass on a target, the base upright -------------------------

@dataclass(frozen=True, slots=True)
class ComTask:
    """The centre of mass on a target (a cost of the IK, as a hand task is).

    position: target, world, m: (x, y) leaves the height free, (x, y, z) sets it too.
    weight: cost per m^2. tolerance: distance (m) accepted. Used by the walking motion
    (:mod:`envmanip_tamp.walking.motion`), which follows the walking pattern's CoM.
    """

    position: tuple[float, ...]
    weight: float = 1.0
    tolerance: float = 0.002

    def __post_init__(self) -> None:
        if len(self.position) not in (2, 3):
            raise ValueError(f"a CoM target has 2 or 3 coordinates, got {self.position}")


@dataclass(frozen=True, slots=True, eq=False)
class BaseOrientationTask:
    """The free-flyer body's orientation pulled towards ``rotation`` (3, 3), world: a soft
    cost of ``weight`` per rad^2, neither a tolerance nor part of the merit (it resolves the
    redundancy of feet plus CoM, e.g. keeping the waist upright while walking)."""

    rotation: np.ndarray
    weight: float = 0.01


def com_rows(kin: Kinematics, task: ComTask, variables: np.ndarray,
             max_error: float = math.inf) -> tuple[np.ndarray, np.ndarray, float]:
    """The CoM task's rows ``(J (k, n), e (k,), distance)`` over ``variables``: the cost is
    ``|J dq + e|^2`` with ``e`` the CoM minus its target (m), clipped to ``max_error`` in
    length; distance: the unclipped error's length, m."""
    k = len(task.position)
    error = kin.com[:k] - np.asarray(task.position, dtype=float)
    distance = math.sqrt(float(error @ error))
    if distance > max_error:
        error = error * (max_error / distance)
    return kin.com_jacobian[:k][:, variables], error, distance


def base_orientation_rows(q: np.ndarray, task: BaseOrientationTask,
                          variables: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The base orientation rows ``(J (3, n), e (3,))`` over ``variables`` (whose first six
    are the free flyer's): cost ``|J dq + e|^2``, ``e = log3(R R*^T)`` the base rotation
    error (world rotation vector, rad). The base's angular velocity entries are in its own
    frame, so the world rows are ``R`` on them."""
    x, y, z, w = (float(v) for v in q[3:7])
    rotation = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
    jacobian = np.zeros((3, len(variables)))
    jacobian[:, 3:6] = rotation
    return jacobian, pin.log3(rotation @ np.asarray(task.rotation).T)


def level_pose(position: Sequence[float], yaw: float) -> pin.SE3:
    """A level frame (z axis up) at ``position`` (world, m) turned by ``yaw`` (rad) about z:
    the pose of a flat sole, for :class:`~envmanip_tamp.backends.ik_problem.IkProblem`."""
    c, s = math.cos(yaw), math.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(rotation, np.asarray(position, dtype=float))

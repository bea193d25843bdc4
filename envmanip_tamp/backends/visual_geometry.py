"""The robot's visual geometry from its URDF, posed by forward kinematics (pinocchio).

`RobotGeometry` reads the URDF's ``<visual>`` elements through pinocchio's geometry model,
so every URDF geometry works the same way: boxes, cylinders, spheres (capsules drawn as
cylinders) and meshes (STL, DAE, OBJ files, ``package://`` paths resolved against the
folders above the URDF and ``ROS_PACKAGE_PATH``). `RobotGeometry.placements` gives each
visual's pose in the robot's base frame for a joint vector, the way a viewer animates it:
the base node moves over the floor, each visual node moves relative to the base.

Units: m, rad. Poses are 4x4 homogeneous matrices (numpy arrays).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.world.robot import RobotDescription

log = logging.getLogger(__name__)

MESH_SUFFIXES = (".stl", ".dae", ".obj")
"""Mesh files a viewer can load (``.stl`` binary or ASCII, Collada, Wavefront)."""
PACKAGE_DEPTH = 4
"""How many folders above the URDF are searched for ``package://`` names."""
DEFAULT_COLOUR = (0.75, 0.75, 0.78, 1.0)
"""RGBA of a visual whose URDF gives no material colour."""


@dataclass(frozen=True, slots=True)
class Visual:
    """One drawable piece of the robot or scene.

    Attributes:
        name: unique among its body's visuals.
        kind: ``box``, ``cylinder``, ``sphere`` or ``mesh``.
        size: box full extent (sx, sy, sz); cylinder (radius, length along its z);
            sphere (radius,); mesh scale (kx, ky, kz). Metres.
        colour: RGBA in 0..1.
        mesh: the mesh file (``kind == "mesh"``), else None.
    """

    name: str
    kind: str
    size: tuple[float, ...]
    colour: tuple[float, float, float, float]
    mesh: Path | None = None


def _package_dirs(urdf: Path) -> list[str]:
    return [str(p) for p in [urdf.parent, *urdf.parents][:PACKAGE_DEPTH + 1]]


def _visual(obj: pin.GeometryObject) -> Visual | None:
    """The `Visual` of one pinocchio geometry object, or None for a geometry no viewer draws."""
    geometry = obj.geometry
    kind = type(geometry).__name__
    colour = tuple(float(c) for c in obj.meshColor) if obj.meshColor is not None else DEFAULT_COLOUR
    if len(colour) != 4 or not any(colour[:3]) and colour[3] == 0.0:
        colour = DEFAULT_COLOUR
    if kind == "Box":
        return Visual(obj.name, "box", tuple(float(2.0 * h) for h in geometry.halfSide), colour)  # type: ignore[arg-type]
    if kind in ("Cylinder", "Capsule", "Cone"):
        length = 2.0 * float(geometry.halfLength)
        return Visual(obj.name, "cylinder", (float(geometry.radius), length), colour)  # type: ignore[arg-type]
    if kind == "Sphere":
        return Visual(obj.name, "sphere", (float(geometry.radius),), colour)  # type: ignore[arg-type]
    path = Path(obj.meshPath) if obj.meshPath else None
    if path is not None and path.suffix.lower() in MESH_SUFFIXES and path.is_file():
        return Visual(obj.name, "mesh", tuple(float(k) for k in obj.meshScale), colour, path)  # type: ignore[arg-type]
    log.warning("robot visual %s (%s, %s) is not drawn: no box, cylinder, sphere or mesh file",
                obj.name, kind, obj.meshPath or "no file")
    return None


class RobotGeometry:
    """The robot's visuals and their poses relative to its base for any joint vector.

    Args:
        description: the robot; its URDF's ``<visual>`` elements are drawn.
    """

    def __init__(self, description: RobotDescription):
        self.robot = PinocchioRobot(description)
        model = self.robot.model
        urdf = Path(description.urdf_path)
        self._geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.VISUAL, package_dirs=_package_dirs(urdf))
        self._data = model.createData()
        self._geometry_data = pin.GeometryData(self._geometry)
        kept = [(k, _visual(obj)) for k, obj in enumerate(self._geometry.geometryObjects)]
        self._index = [k for k, v in kept if v is not None]
        self.visuals: tuple[Visual, ...] = tuple(v for _, v in kept if v is not None)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The robot's actuated joints, in the order of `placements`' vectors."""
        return self.robot.joint_names

    def joint_vector(self, names: Sequence[str], values: Sequence[float]) -> np.ndarray:
        """A vector in `joint_names` order from ``values`` in ``names`` order (a plan's
        ``joint_names``); joints ``names`` leaves out take their nominal position (rad)."""
        q = self.robot.configuration((0.0, 0.0, 0.0), dict(zip(names, values)))
        return q[7:].copy()

    def nominal(self) -> np.ndarray:
        """The nominal posture in `joint_names` order (rad)."""
        return self.robot.nominal_configuration()[7:].copy()

    def placements(self, joints: np.ndarray | Mapping[str, float]) -> np.ndarray:
        """The (V, 4, 4) poses of `visuals` in the base frame (base at the origin, upright)."""
        q = self.robot.configuration((0.0, 0.0, 0.0), joints)
        q[2] = 0.0
        pin.forwardKinematics(self.robot.model, self._data, q)
        pin.updateGeometryPlacements(self.robot.model, self._data, self._geometry, self._geometry_data)
        return np.array([self._geometry_data.oMg[k].homogeneous for k in self._index])

    def hand_height(self, joints: np.ndarray) -> float:
        """Mean height (m) of the grasp centres above the base origin."""
        q = self.robot.configuration((0.0, 0.0, 0.0), joints)
        q[2] = 0.0
        return float(np.mean([p.translation[2] for p in self.robot.hand_poses(q).values()]))

    def com_in_base(self, joints: np.ndarray) -> np.ndarray:
        """The centre of mass (x, y, z; m) in the base frame."""
        q = self.robot.configuration((0.0, 0.0, 0.0), joints)
        q[2] = 0.0
        return np.asarray(self.robot.com(q), dtype=float)

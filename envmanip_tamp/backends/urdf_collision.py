"""The collision primitives of a URDF, read without a simulator.

`read_urdf_collisions` returns every ``<collision>`` element of every link as a
`LinkGeometry`: a box, cylinder or sphere and its frame in the link frame. The FCL backend
places them with pinocchio's forward kinematics; PyBullet reads the same elements itself, so
both engines see the same robot. Lengths in m, angles in rad.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from envmanip_tamp.errors import InputError

KINDS = ("box", "cylinder", "sphere")
"""The collision geometries supported."""


@dataclass(frozen=True, slots=True)
class LinkGeometry:
    """One ``<collision>`` primitive of a URDF link.

    kind: ``box`` (size: full extents x, y, z), ``cylinder`` (size: radius, length along z)
    or ``sphere`` (size: radius); m. xyz (m) and rpy (rad, URDF fixed-axis roll-pitch-yaw):
    the primitive's frame in the link frame.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def rotation(self) -> np.ndarray:
        """The 3x3 rotation of the primitive's frame in the link frame."""
        return _rpy_matrix(*self.rpy)

    def lowest_z(self, rotation: np.ndarray, translation: np.ndarray) -> float:
        """The lowest world z (m) of the primitive placed by ``rotation`` and ``translation``."""
        if self.kind == "box":
            return float(translation[2] - 0.5 * np.abs(rotation[2]) @ np.asarray(self.size))
        if self.kind == "cylinder":
            cz = abs(float(rotation[2, 2]))
            radial = self.size[0] * math.sqrt(max(0.0, 1.0 - cz * cz))
            return float(translation[2] - cz * self.size[1] / 2 - radial)
        return float(translation[2] - self.size[0])


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """The rotation of URDF roll-pitch-yaw angles (rad): Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def _floats(text: str | None, count: int, default: float = 0.0) -> tuple[float, ...]:
    if text is None:
        return (default,) * count
    values = tuple(float(v) for v in text.split())
    if len(values) != count:
        raise ValueError(f"expected {count} numbers, found {text!r}")
    return values


def read_urdf_collisions(path: Path) -> tuple[LinkGeometry, ...]:
    """The ``<collision>`` primitives of every link of the URDF at ``path``, in file order.

    Raises:
        InputError: unreadable XML, or a collision geometry other than box, cylinder, sphere.
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InputError.at(path, f"cannot read the URDF: {exc}") from exc
    parts = []
    for link in root.findall("link"):
        name = link.get("name", "")
        for collision in link.findall("collision"):
            origin = collision.find("origin")
            geometry = collision.find("geometry")
            shape = geometry[0] if geometry is not None and len(geometry) else None
            try:
                xyz = _floats(None if origin is None else origin.get("xyz"), 3)
                rpy = _floats(None if origin is None else origin.get("rpy"), 3)
                if shape is not None and shape.tag == "box":
                    size = _floats(shape.get("size"), 3)
                elif shape is not None and shape.tag == "cylinder":
                    size = (float(shape.get("radius", "nan")), float(shape.get("length", "nan")))
                elif shape is not None and shape.tag == "sphere":
                    size = (float(shape.get("radius", "nan")),)
                else:
                    what = "no geometry" if shape is None else f"<{shape.tag}>"
                    raise InputError.at(path, f"link {name!r}: unsupported collision geometry {what}",
                                        expected=f"one of {', '.join(KINDS)}")
            except ValueError as exc:
                raise InputError.at(path, f"link {name!r}: bad collision element: {exc}") from exc
            if not all(math.isfinite(v) and v > 0 for v in size):
                raise InputError.at(path, f"link {name!r}: bad <{shape.tag}> dimensions {size}",
                                    expected="positive numbers")
            parts.append(LinkGeometry(name, shape.tag, size, xyz, rpy))  # type: ignore[arg-type]
    return tuple(parts)

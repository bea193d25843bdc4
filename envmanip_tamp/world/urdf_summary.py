"""What a robot description needs of its URDF (`envmanip_tamp.world.robot`): the link names,
the root link and the actuated joints with their limits (`JointInfo`), read by `read_urdf`.

Every problem is reported as an :class:`~envmanip_tamp.errors.InputError` naming the file and
the line where the XML parser gives one."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from envmanip_tamp.errors import InputError

_ACTUATED_TYPES = ("revolute", "prismatic")
_UNSUPPORTED_TYPES = ("continuous", "floating", "planar")


@dataclass(frozen=True, slots=True)
class JointInfo:
    """An actuated joint of the URDF and its limits.

    lower, upper: position range (rad; m for a prismatic joint).
    velocity: speed limit (rad/s; m/s). effort: torque limit (N m; N for a prismatic joint).
    kind: the URDF joint type, ``revolute`` or ``prismatic``.
    """

    name: str
    lower: float
    upper: float
    velocity: float
    effort: float
    kind: str = "revolute"

    def contains(self, value: float, tolerance: float = 0.0) -> bool:
        """Whether ``value`` (rad or m) lies within the limits, widened by ``tolerance``."""
        return self.lower - tolerance <= value <= self.upper + tolerance


# --- URDF ------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class UrdfSummary:
    root_link: str
    links: tuple[str, ...]
    joints: tuple[JointInfo, ...]


def read_urdf(path: Path) -> UrdfSummary:
    """The link names, root link and actuated joints (file order) of the URDF at ``path``."""
    root = _robot_element(path)
    links = tuple(element.get("name", "") for element in root.findall("link"))
    if not links or not all(links):
        raise InputError.at(path, "every <link> needs a name, and there must be one")
    if len(set(links)) != len(links):
        raise InputError.at(path, "duplicate link names")

    children: set[str] = set()
    joints: list[JointInfo] = []
    for element in root.findall("joint"):
        child, joint = _read_joint(path, element, links)
        children.add(child)
        if joint is not None:
            joints.append(joint)
    if len({joint.name for joint in joints}) != len(joints):
        raise InputError.at(path, "duplicate joint names")
    roots = [link for link in links if link not in children]
    if len(roots) != 1:
        raise InputError.at(path, f"the links form {len(roots)} trees",
                            expected="a single tree of links")
    return UrdfSummary(root_link=roots[0], links=links, joints=tuple(joints))


def _robot_element(path: Path) -> ET.Element:
    """The URDF's ``<robot>`` element."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputError.at(path, f"invalid XML: {exc}", line=exc.position[0]) from exc
    except OSError as exc:
        raise InputError.at(path, f"cannot read the URDF: {exc}") from exc
    if root.tag != "robot":
        raise InputError.at(path, f"the root element is <{root.tag}>", expected="<robot>")
    return root


def _read_joint(path: Path, element: ET.Element, links: tuple[str, ...]) -> tuple[str, JointInfo | None]:
    """A ``<joint>``: its child link, and its `JointInfo` if it is actuated (None if fixed)."""
    name, kind = element.get("name"), element.get("type")
    where = f"joint {name!r}"
    parent, child = element.find("parent"), element.find("child")
    if not name or parent is None or child is None:
        raise InputError.at(path, f"{where} needs a name, a <parent> and a <child>")
    for tag, link in (("parent", parent.get("link")), ("child", child.get("link"))):
        if link not in links:
            raise InputError.at(path, f"{where}: {tag} link {link!r} is not defined")
    if kind in _UNSUPPORTED_TYPES:
        raise InputError.at(path, f"{where} has the unsupported type {kind!r}",
                            expected="revolute, prismatic or fixed joints")
    if kind in _ACTUATED_TYPES:
        return child.get("link", ""), _joint_info(path, element, name, kind)
    if kind != "fixed":
        raise InputError.at(path, f"{where} has the unknown type {kind!r}",
                            expected="revolute, prismatic or fixed")
    return child.get("link", ""), None


def _joint_info(path: Path, element: ET.Element, name: str, kind: str) -> JointInfo:
    limit = element.find("limit")
    if limit is None:
        raise InputError.at(path, f"joint {name!r} has no <limit>",
                            expected="<limit lower= upper= effort= velocity=>")
    values: dict[str, float] = {}
    for attribute in ("lower", "upper", "effort", "velocity"):
        try:
            values[attribute] = float(limit.get(attribute, "nan"))
        except ValueError:
            values[attribute] = math.nan
        if not math.isfinite(values[attribute]):
            raise InputError.at(path, f"joint {name!r}: bad or missing limit {attribute!r}",
                                expected="a finite number")
    if values["lower"] > values["upper"]:
        raise InputError.at(path, f"joint {name!r}: lower limit above upper limit",
                            expected="lower <= upper")
    return JointInfo(name, values["lower"], values["upper"], values["velocity"],
                     values["effort"], kind)

"""Generate ``geometry/robots/hrp2.urdf`` from a table of HRP-2 parameters.

Usage::

    python tools/make_hrp2_urdf.py            # rewrite geometry/robots/hrp2.urdf
    python tools/make_hrp2_urdf.py --check    # exit 1 if the file is out of date
    python tools/make_hrp2_urdf.py -o OUT.urdf

The model is an HRP-2-class humanoid ("HRP-2 Promet": Kaneko et al., ICRA 2004; Hirukawa
et al., Humanoids 2003) with 30 revolute joints: legs 6+6, chest 2, neck 2, arms 6+6 and
one-finger grippers 1+1. The real robot's 7th arm joint (``RARM_JOINT6``, the hand) is named
``RHAND_JOINT0`` here.

Conventions (as on HRP-2):

* every link frame coincides with its joint frame and, at the zero configuration, is
  parallel to the ``WAIST`` frame: x forward, y left, z up;
* joint axes are x (roll), y (pitch) or z (yaw), all positive about the same world axis on
  both sides, so the left side's roll and yaw limits are the right side's mirrored
  (``[lo, hi] -> [-hi, -lo]``) and pitch limits are equal;
* ``WAIST`` (the root, a free flyer) has its origin at the height of the hip joints; with the
  legs straight the soles are 0.705 m below it.

Link lengths follow HRP-2's published kinematics (hip offset 0.06 m, thigh 0.30 m, shank
0.30 m, ankle to sole 0.105 m, waist to chest joint 0.3507 m, shoulder offset 0.25 m, upper
arm and forearm 0.25 m); with HRP-2's "half sitting" legs (hip -26, knee 50, ankle -24 deg)
the waist stands 0.6487 m above the floor, as on the real robot. Joint ranges are HRP-2's
published movable ranges. The split of the 58 kg over the links, the primitive shapes and
the effort and velocity limits are approximations for an HRP-2-class robot, not published
values. Each link's inertia is that of a solid box of the link's mass (its "inertial box",
the envelope of the link's body). Collision and visual shapes are the same primitives;
small joint housings (hip yaw and roll, ankle pitch, chest yaw, shoulder pitch and roll,
wrist yaw links) carry mass but no shape.

The joints are written in pinocchio's order (see :func:`robot_tables`), so the URDF,
PyBullet and pinocchio's configuration vector list them identically.

The script is the source of truth: edit the tables below, then regenerate the URDF.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path

DEFAULT_OUTPUT = Path(__file__).resolve().parent.parent / "geometry" / "robots" / "hrp2.urdf"

COLOURS: dict[str, tuple[float, float, float, float]] = {
    "silver": (0.80, 0.82, 0.86, 1.0),
    "blue": (0.20, 0.36, 0.72, 1.0),
    "dark": (0.22, 0.22, 0.25, 1.0),
}
"""RGBA colours of the visual materials."""

Y_CYLINDER = (math.pi / 2, 0.0, 0.0)
"""Roll-pitch-yaw (rad) that turns a URDF cylinder (axis z) onto the y axis."""


@dataclass(frozen=True, slots=True)
class Shape:
    """A primitive collision-and-visual shape of a link.

    kind: ``box`` (size = full extents x, y, z in m), ``cylinder`` (size = radius, length
    in m; axis z before ``rpy``) or ``sphere`` (size = radius in m).
    xyz: centre in the link frame (m); rpy: orientation (rad); colour: key of COLOURS.
    """

    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float]
    colour: str
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class Link:
    """A link: mass (kg) spread as a solid box ``box`` (m) centred at ``com`` (m, link frame)."""

    name: str
    mass: float
    box: tuple[float, float, float]
    com: tuple[float, float, float]
    shapes: tuple[Shape, ...] = ()


@dataclass(frozen=True, slots=True)
class Joint:
    """A revolute joint from ``parent`` to ``child`` at ``xyz`` (m, parent frame).

    axis: ``x``, ``y`` or ``z``; lower/upper: range in degrees; effort: N m; velocity: rad/s.
    """

    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: str
    lower: float
    upper: float
    effort: float
    velocity: float


def box(size, xyz, colour) -> Shape:
    """A box shape of full extents ``size`` (m) centred at ``xyz`` (m)."""
    return Shape("box", tuple(size), tuple(xyz), colour)


def y_cylinder(radius, length, xyz, colour) -> Shape:
    """A cylinder (m) along the link's y axis, centred at ``xyz`` (m)."""
    return Shape("cylinder", (radius, length), tuple(xyz), colour, Y_CYLINDER)


def sphere(radius, xyz, colour) -> Shape:
    """A sphere of ``radius`` (m) centred at ``xyz`` (m)."""
    return Shape("sphere", (radius,), tuple(xyz), colour)


# --- the table -------------------------------------------------------------------------------
# Right-side chains are written out; the left side is their mirror image in the x-z plane.

WAIST = Link(
    "WAIST", 8.4, (0.20, 0.26, 0.35), (0.0, 0.0, 0.155),
    (
        box((0.20, 0.26, 0.18), (0.0, 0.0, 0.07), "silver"),      # pelvis, hip actuators
        box((0.14, 0.20, 0.17), (0.01, 0.0, 0.245), "dark"),      # waist column
    ),
)

RIGHT_LEG: tuple[tuple[Joint, Link], ...] = (
    (Joint("RLEG_JOINT0", "WAIST", "RLEG_LINK0", (0.0, -0.06, 0.0), "z", -45, 30, 100, 3.5),
     Link("RLEG_LINK0", 1.0, (0.08, 0.08, 0.08), (0.0, 0.0, 0.0))),
    (Joint("RLEG_JOINT1", "RLEG_LINK0", "RLEG_LINK1", (0.0, 0.0, 0.0), "x", -35, 20, 200, 3.5),
     Link("RLEG_LINK1", 1.5, (0.10, 0.10, 0.10), (0.0, 0.0, 0.0))),
    (Joint("RLEG_JOINT2", "RLEG_LINK1", "RLEG_LINK2", (0.0, 0.0, 0.0), "y", -125, 42, 300, 4.0),
     Link("RLEG_LINK2", 5.0, (0.12, 0.10, 0.30), (0.0, 0.0, -0.15), (
         box((0.12, 0.10, 0.17), (0.0, 0.0, -0.165), "blue"),      # thigh
     ))),
    (Joint("RLEG_JOINT3", "RLEG_LINK2", "RLEG_LINK3", (0.0, 0.0, -0.30), "y", 0, 150, 300, 4.0),
     Link("RLEG_LINK3", 2.5, (0.11, 0.10, 0.30), (0.0, 0.0, -0.15), (
         y_cylinder(0.045, 0.10, (0.0, 0.0, 0.0), "silver"),     # knee
         box((0.11, 0.10, 0.19), (0.0, 0.0, -0.155), "blue"),      # shank
         y_cylinder(0.045, 0.09, (0.0, 0.0, -0.30), "silver"),   # ankle
     ))),
    (Joint("RLEG_JOINT4", "RLEG_LINK3", "RLEG_LINK4", (0.0, 0.0, -0.30), "y", -75, 42, 200, 4.0),
     Link("RLEG_LINK4", 0.6, (0.08, 0.08, 0.06), (0.0, 0.0, 0.0))),
    (Joint("RLEG_JOINT5", "RLEG_LINK4", "RLEG_LINK5", (0.0, 0.0, 0.0), "x", -20, 35, 150, 3.5),
     Link("RLEG_LINK5", 1.4, (0.24, 0.14, 0.105), (0.015, -0.02, -0.0525), (
         box((0.24, 0.14, 0.03), (0.015, -0.02, -0.09), "dark"),   # sole plate, sole at -0.105
     ))),
)

TORSO: tuple[tuple[Joint, Link], ...] = (
    (Joint("CHEST_JOINT0", "WAIST", "CHEST_LINK0", (0.032, 0.0, 0.3507), "z", -45, 45, 150, 2.0),
     Link("CHEST_LINK0", 0.8, (0.10, 0.10, 0.05), (0.0, 0.0, 0.0))),
    (Joint("CHEST_JOINT1", "CHEST_LINK0", "CHEST_LINK1", (0.0, 0.0, 0.0), "y", -5, 60, 200, 2.0),
     Link("CHEST_LINK1", 14.0, (0.31, 0.34, 0.24), (-0.045, 0.0, 0.13), (
         box((0.22, 0.34, 0.22), (0.0, 0.0, 0.13), "silver"),       # chest
         box((0.09, 0.28, 0.22), (-0.155, 0.0, 0.12), "dark"),      # backpack (batteries)
         box((0.10, 0.06, 0.08), (0.008, -0.20, 0.181), "silver"),  # right shoulder bridge
         box((0.10, 0.06, 0.08), (0.008, 0.20, 0.181), "silver"),   # left shoulder bridge
         sphere(0.055, (0.008, -0.25, 0.181), "silver"),            # right shoulder
         sphere(0.055, (0.008, 0.25, 0.181), "silver"),             # left shoulder
     ))),
    (Joint("HEAD_JOINT0", "CHEST_LINK1", "HEAD_LINK0", (-0.007, 0.0, 0.2577), "z", -45, 45, 20, 3.0),
     Link("HEAD_LINK0", 0.4, (0.07, 0.07, 0.05), (0.0, 0.0, 0.0), (
         Shape("cylinder", (0.035, 0.05), (0.0, 0.0, 0.0), "dark"),  # neck
     ))),
    (Joint("HEAD_JOINT1", "HEAD_LINK0", "HEAD_LINK1", (0.0, 0.0, 0.0), "y", -30, 45, 20, 3.0),
     Link("HEAD_LINK1", 1.2, (0.20, 0.17, 0.253), (0.01, 0.0, 0.1565), (
         box((0.20, 0.17, 0.253), (0.01, 0.0, 0.1565), "silver"),   # head, top 0.283 above neck
         box((0.02, 0.14, 0.06), (0.115, 0.0, 0.17), "dark"),       # visor over the cameras
     ))),
)

RIGHT_ARM: tuple[tuple[Joint, Link], ...] = (
    (Joint("RARM_JOINT0", "CHEST_LINK1", "RARM_LINK0", (0.008, -0.25, 0.181), "y", -180, 60, 120, 3.5),
     Link("RARM_LINK0", 0.6, (0.08, 0.08, 0.08), (0.0, 0.0, 0.0))),
    (Joint("RARM_JOINT1", "RARM_LINK0", "RARM_LINK1", (0.0, 0.0, 0.0), "x", -95, 10, 120, 3.5),
     Link("RARM_LINK1", 0.6, (0.08, 0.08, 0.08), (0.0, 0.0, 0.0))),
    (Joint("RARM_JOINT2", "RARM_LINK1", "RARM_LINK2", (0.0, 0.0, 0.0), "z", -90, 90, 80, 3.5),
     Link("RARM_LINK2", 1.4, (0.09, 0.09, 0.25), (0.0, 0.0, -0.125), (
         box((0.09, 0.09, 0.15), (0.0, 0.0, -0.145), "blue"),       # upper arm
     ))),
    (Joint("RARM_JOINT3", "RARM_LINK2", "RARM_LINK3", (0.0, 0.0, -0.25), "y", -135, 0, 80, 3.5),
     Link("RARM_LINK3", 1.0, (0.08, 0.08, 0.25), (0.0, 0.0, -0.125), (
         y_cylinder(0.045, 0.09, (0.0, 0.0, 0.0), "silver"),      # elbow
         box((0.08, 0.08, 0.165), (0.0, 0.0, -0.1275), "blue"),     # forearm
     ))),
    (Joint("RARM_JOINT4", "RARM_LINK3", "RARM_LINK4", (0.0, 0.0, -0.25), "z", -90, 90, 40, 3.5),
     Link("RARM_LINK4", 0.4, (0.06, 0.06, 0.06), (0.0, 0.0, 0.0))),
    (Joint("RARM_JOINT5", "RARM_LINK4", "RARM_LINK5", (0.0, 0.0, 0.0), "y", -90, 90, 40, 3.5),
     Link("RARM_LINK5", 0.5, (0.12, 0.08, 0.13), (0.0, 0.0, -0.065), (
         sphere(0.03, (0.0, 0.0, 0.0), "silver"),                   # wrist
         box((0.03, 0.08, 0.11), (-0.04, 0.0, -0.075), "dark"),     # palm
         box((0.09, 0.08, 0.02), (0.0, 0.0, -0.03), "dark"),        # finger base
     ))),
    (Joint("RHAND_JOINT0", "RARM_LINK5", "RHAND_LINK0", (0.045, 0.0, -0.035), "y", -15, 45, 10, 3.0),
     Link("RHAND_LINK0", 0.1, (0.02, 0.06, 0.09), (0.01, 0.0, -0.05), (
         box((0.02, 0.06, 0.09), (0.01, 0.0, -0.05), "silver"),     # finger; closes for > 0
     ))),
)


# --- mirroring and assembly ------------------------------------------------------------------

def _mirror_name(name: str) -> str:
    for right, left in (("RLEG", "LLEG"), ("RARM", "LARM"), ("RHAND", "LHAND")):
        if name.startswith(right):
            return left + name[len(right):]
    return name


def _mirror_xyz(xyz: tuple[float, float, float]) -> tuple[float, float, float]:
    return (xyz[0], -xyz[1], xyz[2])


def mirror_joint(joint: Joint) -> Joint:
    """The left-side twin of a right-side joint (reflection in the x-z plane).

    A reflection keeps rotations about y and reverses those about x and z, so roll and yaw
    ranges ``[lo, hi]`` become ``[-hi, -lo]``.
    """
    lower, upper = joint.lower, joint.upper
    if joint.axis in ("x", "z"):
        lower, upper = -upper, -lower
    return replace(
        joint,
        name=_mirror_name(joint.name),
        parent=_mirror_name(joint.parent),
        child=_mirror_name(joint.child),
        xyz=_mirror_xyz(joint.xyz),
        lower=lower,
        upper=upper,
    )


def mirror_link(link: Link) -> Link:
    """The left-side twin of a right-side link (shapes are symmetric under the reflection)."""
    return replace(
        link,
        name=_mirror_name(link.name),
        com=_mirror_xyz(link.com),
        shapes=tuple(replace(s, xyz=_mirror_xyz(s.xyz)) for s in link.shapes),
    )


def robot_tables() -> tuple[tuple[Link, ...], tuple[Joint, ...]]:
    """All links and joints, in the order of the file.

    The order is a depth-first walk from ``WAIST`` visiting each link's child joints by name.
    That is the order in which pinocchio (through urdfdom, which keys joints by name) numbers
    the joints, and PyBullet numbers them in file order: written this way, the URDF, PyBullet
    and pinocchio's configuration vector all list the joints identically (CHEST, HEAD, LARM,
    LHAND, RARM, RHAND, LLEG, RLEG).
    """
    pairs = [
        *RIGHT_LEG,
        *((mirror_joint(j), mirror_link(k)) for j, k in RIGHT_LEG),
        *TORSO,
        *RIGHT_ARM,
        *((mirror_joint(j), mirror_link(k)) for j, k in RIGHT_ARM),
    ]
    link_of = {joint.child: link for joint, link in pairs}
    children: dict[str, list[Joint]] = {}
    for joint, _ in pairs:
        children.setdefault(joint.parent, []).append(joint)
    links, joints = [WAIST], []

    def visit(parent: str) -> None:
        for joint in sorted(children.get(parent, ()), key=lambda j: j.name):
            joints.append(joint)
            links.append(link_of[joint.child])
            visit(joint.child)

    visit(WAIST.name)
    return tuple(links), tuple(joints)


# --- URDF text -------------------------------------------------------------------------------

def _num(value: float) -> str:
    text = format(float(value), ".10g")
    return "0" if text == "-0" else text


def _vec(values) -> str:
    return " ".join(_num(v) for v in values)


def box_inertia(mass: float, size: tuple[float, float, float]) -> tuple[float, float, float]:
    """Principal moments (kg m^2) of a solid box of ``mass`` (kg) and full extents ``size`` (m)."""
    x, y, z = size
    return (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def _geometry(shape: Shape) -> str:
    if shape.kind == "box":
        return f'<box size="{_vec(shape.size)}"/>'
    if shape.kind == "cylinder":
        return f'<cylinder radius="{_num(shape.size[0])}" length="{_num(shape.size[1])}"/>'
    if shape.kind == "sphere":
        return f'<sphere radius="{_num(shape.size[0])}"/>'
    raise ValueError(f"unknown shape kind {shape.kind!r}")


def _link_xml(link: Link) -> list[str]:
    ixx, iyy, izz = box_inertia(link.mass, link.box)
    lines = [
        f'  <link name="{link.name}">',
        "    <inertial>",
        f'      <origin xyz="{_vec(link.com)}" rpy="0 0 0"/>',
        f'      <mass value="{_num(link.mass)}"/>',
        (f'      <inertia ixx="{_num(ixx)}" ixy="0" ixz="0" iyy="{_num(iyy)}" iyz="0" '
        f'izz="{_num(izz)}"/>'),
        "    </inertial>",
    ]
    for shape in link.shapes:
        origin = f'<origin xyz="{_vec(shape.xyz)}" rpy="{_vec(shape.rpy)}"/>'
        geometry = _geometry(shape)
        lines += [
            "    <visual>",
            f"      {origin}",
            f"      <geometry>{geometry}</geometry>",
            (f'      <material name="{shape.colour}"><color rgba="{_vec(COLOURS[shape.colour])}"/>'
            "</material>"),
            "    </visual>",
            "    <collision>",
            f"      {origin}",
            f"      <geometry>{geometry}</geometry>",
            "    </collision>",
        ]
    lines.append("  </link>")
    return lines


_AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}


def _joint_xml(joint: Joint) -> list[str]:
    return [
        f'  <joint name="{joint.name}" type="revolute">',
        f'    <parent link="{joint.parent}"/>',
        f'    <child link="{joint.child}"/>',
        f'    <origin xyz="{_vec(joint.xyz)}" rpy="0 0 0"/>',
        f'    <axis xyz="{_AXES[joint.axis]}"/>',
        (f'    <limit lower="{_num(math.radians(joint.lower))}" '
        f'upper="{_num(math.radians(joint.upper))}" effort="{_num(joint.effort)}" '
        f'velocity="{_num(joint.velocity)}"/>'),
        "  </joint>",
    ]


def render_urdf() -> str:
    """The complete URDF text of the hrp2 model."""
    links, joints = robot_tables()
    total = sum(link.mass for link in links)
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by tools/make_hrp2_urdf.py: edit the tables there, not this file. -->",
        ("<!-- HRP-2-class humanoid: 30 revolute joints, "
        f"{_num(round(total, 3))} kg, SI units (m, kg, rad, N m, rad/s). -->"),
        '<robot name="hrp2">',
    ]
    by_child = {joint.child: joint for joint in joints}
    for link in links:
        if link.name in by_child:
            lines += _joint_xml(by_child[link.name])
        lines += _link_xml(link)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point: write (or ``--check``) the URDF; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=DEFAULT_OUTPUT)
    parser.add_argument("--check", action="store_true", help="only check the file is current")
    args = parser.parse_args(argv)
    text = render_urdf()
    if args.check:
        current = args.output.read_text(encoding="utf-8") if args.output.exists() else ""
        if current != text:
            print(f"{args.output} is out of date: run tools/make_hrp2_urdf.py", file=sys.stderr)
            return 1
        return 0
    args.output.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.output.with_suffix(args.output.suffix + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())

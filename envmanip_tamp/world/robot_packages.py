"""URDFs from installed robot-data packages (``package://NAME/PATH`` in a robot description).

A description file may name its URDF as ``package://example-robot-data/robots/...``: the file
of an installed distribution (a PyPI wheel) that ships ROS-style package data. The wheels of
``example-robot-data`` are cmeel wheels: the package's files sit under
``<site-packages>/cmeel.prefix/share/<NAME>/``, found through the distribution's own file
list (:mod:`importlib.metadata`), so the lookup works offline and wherever it is installed.
A missing distribution is a :class:`MissingRobotPackage` naming what to install.

The planner needs primitive collision geometry (box, cylinder, sphere:
`envmanip_tamp.backends.urdf_collision`), and renderers need the meshes by a path they can
open. :func:`planning_urdf` therefore writes a **planning copy** of the URDF:

- every ``<collision>`` mesh becomes the box bounding the mesh's vertices in the collision
  element's frame (scaled as the element says); primitive collisions are kept. The vertices
  of each mesh's convex hull, in its box's frame, go to a file beside the copy
  (:func:`hull_file`; the URDF's bytes stay the same): self collision is tested on the hulls,
  as bounding boxes of a pelvis and a thigh overlap by 4 cm where the meshes are 2.5 cm apart;
- the collision boxes of a link attached by fixed joints (a wrist's force sensor, a gripper's
  fingers) move to the nearest link that a movable joint moves, so that self-collision
  checks see one rigid body where there is one: PyBullet would otherwise test the forearm
  against a sensor disc two joints below it that it cannot reach on the real robot (the
  SRDF's "Never" pairs);
- the ``<joint>`` elements are put in the order pinocchio numbers the joints (depth first from
  the root, a link's child joints by name, as urdfdom keeps them), so that the description's
  joint order (the URDF's) is the order of pinocchio's configuration vectors too;
- every mesh ``filename`` (``package://NAME/X``) becomes the relative path ``NAME/X``, and
  the copy's folder holds a symbolic link ``NAME`` to the package's share folder, so the
  visual meshes (STL) open from the copy's folder, as PyBullet and URDF viewers resolve them;
- ``<gazebo>`` and ``<transmission>`` elements are dropped; links and joints, inertias and
  limits are kept as they are.

The copy is a function of the upstream file and :data:`DERIVATION_VERSION` only (not of
where the package is installed), so the reachable area keyed by its bytes
(`envmanip_tamp.samplers.reach_map.cache_key`) is the same on every machine. It is written
once, atomically, to ``<cache>/robots/`` (:func:`envmanip_tamp.resources.cache_root`).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.metadata
import os
import secrets
import struct
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from envmanip_tamp.atomic import write_atomic
from envmanip_tamp.errors import InputError, InputProblem
from envmanip_tamp.resources import cache_root

SCHEME = "package://"
"""Prefix of a URDF reference into an installed robot-data package."""

DERIVATION_VERSION = 3
"""Bumped whenever :func:`planning_urdf` writes a different copy of the same upstream file."""

EXTRAS = {"example-robot-data": "robots"}
"""The ``envmanip-tamp`` extra that installs each known package."""

_SHARE = "cmeel.prefix/share"  # where cmeel wheels put a package's data, in site-packages
_DROPPED = ("gazebo", "transmission")


class MissingRobotPackage(InputError):
    """A robot description names a package (``package://NAME/...``) that is not installed.

    package: the distribution's name. install: the pip requirement that installs it.
    """

    def __init__(self, file: str | Path, package: str, *, field: str | None = "urdf"):
        self.package = package
        extra = EXTRAS.get(package)
        self.install = f"envmanip-tamp[{extra}]" if extra else package
        super().__init__(InputProblem(
            str(file), f"needs the optional package {package} (pip install '{self.install}')",
            field=field))


def split_reference(reference: str) -> tuple[str, str]:
    """``package://NAME/PATH`` -> ``(NAME, PATH)``; ``ValueError`` if it is not one."""
    if not reference.startswith(SCHEME):
        raise ValueError(f"not a package reference: {reference!r}")
    name, _, rest = reference[len(SCHEME):].partition("/")
    if not name or not rest or ".." in Path(rest).parts:
        raise ValueError(f"bad package reference {reference!r} (expected package://NAME/PATH)")
    return name, rest


def package_share(package: str) -> Path | None:
    """The share folder of the installed distribution ``package``, or ``None`` if it is not
    installed (or ships no ``cmeel.prefix/share/<package>/`` folder)."""
    try:
        distribution = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError:
        return None
    share = Path(str(distribution.locate_file(f"{_SHARE}/{package}")))
    return share if share.is_dir() else None


def resolve_reference(reference: str, description_file: Path) -> tuple[Path, Path]:
    """The package's share folder and the upstream file of ``package://NAME/PATH``.

    Raises :class:`MissingRobotPackage` if the package is not installed, and an
    :class:`InputError` naming ``description_file`` if it has no such file.
    """
    package, rest = split_reference(reference)
    share = package_share(package)
    if share is None:
        raise MissingRobotPackage(description_file, package)
    path = share / rest
    if not path.is_file():
        raise InputError.at(description_file, f"{package} has no file {rest!r}", field="urdf",
                            expected="a URDF of the installed package")
    return share, path


def planning_urdf(reference: str, description_file: Path, folder: Path | None = None) -> Path:
    """The planning copy (see the module docstring) of the package URDF ``reference``.

    folder: where copies go (default ``<cache>/robots``, falling back to
    ``envmanip-tamp-robots`` in the temporary directory when that cannot be written). Reuses
    a copy already there. Raises :class:`InputError` when no folder can be written.
    """
    package, _ = split_reference(reference)
    share, upstream = resolve_reference(reference, description_file)
    stat = upstream.stat()
    text, hulls = _derived(upstream, share, package, stat.st_mtime_ns, stat.st_size)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    candidates = [folder] if folder is not None else [
        cache_root() / "robots", Path(tempfile.gettempdir()) / "envmanip-tamp-robots"]
    error: OSError | None = None
    for place in candidates:
        target = Path(place) / f"{upstream.stem}-{digest}.urdf"
        try:
            Path(place).mkdir(parents=True, exist_ok=True)
            _link(Path(place) / package, share)
            if not hull_file(target).is_file():  # written first: a copy is never without its hulls
                write_atomic(hull_file(target), _hull_bytes(hulls))
            if not target.is_file() or target.read_text(encoding="utf-8") != text:
                write_atomic(target, text)
            return target
        except OSError as exc:
            error = exc
    raise InputError.at(description_file, f"cannot write the planning copy of {reference}: {error}",
                        field="urdf")


def _link(link: Path, target: Path) -> None:
    """Make ``link`` a symbolic link to ``target`` (atomically replacing a stale one)."""
    with contextlib.suppress(OSError):
        if link.is_symlink() and Path(os.readlink(link)) == target:
            return
    temp = link.with_name(f".{link.name}.{secrets.token_hex(4)}.tmp")
    os.symlink(target, temp, target_is_directory=True)
    try:
        os.replace(temp, link)
    except OSError:
        with contextlib.suppress(OSError):
            temp.unlink()
        raise


HULLS_SUFFIX = ".hulls.npz"
"""Suffix of the file beside a planning copy holding its collision meshes' convex hulls."""


def hull_file(urdf: Path) -> Path:
    """The file of the convex hulls of a planning copy's collision meshes: ``<copy>.hulls.npz``,
    one array (M, 3) of hull vertices (m, in the box's own frame) per mesh, named
    ``LINK/K`` for the ``K``-th ``<collision>`` of ``LINK`` in the copy (`read_hulls`)."""
    return Path(urdf).with_suffix(HULLS_SUFFIX)


def read_hulls(urdf: Path) -> dict[tuple[str, int], np.ndarray]:
    """The hulls of `hull_file` by (link, index of the collision in that link); {} for a URDF
    without such a file (primitive collision geometry) or an unreadable one."""
    try:
        with np.load(hull_file(urdf), allow_pickle=False) as data:
            out = {}
            for key in data.files:
                link, _, index = key.rpartition("/")
                out[(link, int(index))] = np.asarray(data[key], dtype=float)
            return out
    except (OSError, ValueError, KeyError):
        return {}


def _hull_bytes(hulls: dict[str, np.ndarray]) -> bytes:
    import io

    buffer = io.BytesIO()
    np.savez(buffer, **hulls)
    return buffer.getvalue()


@functools.lru_cache(maxsize=8)
def _derived(upstream: Path, share: Path, package: str, mtime_ns: int,
             size: int) -> tuple[str, dict[str, np.ndarray]]:
    """`derive_planning_copy`, once per process for each version (modification time, size) of a file."""
    return derive_planning_copy(upstream, share, package)


def derive_urdf(upstream: Path, share: Path, package: str) -> str:
    """The text of the planning copy of the URDF at ``upstream``, a file of package
    ``package`` whose share folder is ``share``."""
    return derive_planning_copy(upstream, share, package)[0]


def derive_planning_copy(upstream: Path, share: Path, package: str) -> tuple[str, dict[str, np.ndarray]]:
    """`derive_urdf`'s text and the convex hulls of its collision meshes (`hull_file`)."""
    try:
        root = ET.parse(upstream).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InputError.at(upstream, f"cannot read the URDF: {exc}") from exc
    for tag in _DROPPED:
        for element in root.findall(tag):
            root.remove(element)
    points: dict[int, np.ndarray] = {}  # id(<collision>) -> its mesh's vertices in the box's frame
    for link in root.findall("link"):
        for collision in link.findall("collision"):
            found = _box_collision(collision, share, package, upstream)
            if found is not None:
                points[id(collision)] = found
    _merge_fixed_collisions(root)
    hulls = {}
    for link in root.findall("link"):
        for k, collision in enumerate(link.findall("collision")):
            if id(collision) in points:
                hulls[f"{link.get('name', '')}/{k}"] = _hull_vertices(points[id(collision)])
    _order_joints(root)
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename", "")
        if filename.startswith(SCHEME):
            mesh.set("filename", filename[len(SCHEME):])
    ET.indent(root, space="  ")
    comment = (f"<!-- Planning copy of {package}/{Path(upstream).relative_to(share).as_posix()} "
               f"(envmanip_tamp.world.robot_packages, version {DERIVATION_VERSION}): "
               "collision meshes replaced by their bounding boxes. -->\n")
    return '<?xml version="1.0"?>\n' + comment + ET.tostring(root, encoding="unicode") + "\n", hulls


def _hull_vertices(points: np.ndarray) -> np.ndarray:
    """The vertices of the convex hull of ``points`` (N, 3)."""
    from scipy.spatial import ConvexHull

    return np.ascontiguousarray(points[ConvexHull(points).vertices])


def _box_collision(collision: ET.Element, share: Path, package: str, upstream: Path) -> np.ndarray | None:
    """Replace a ``<collision>``'s mesh by the box bounding it, in place; the mesh's vertices
    (N, 3) in the box's frame, or None if the element holds no mesh."""
    geometry = collision.find("geometry")
    mesh = None if geometry is None else geometry.find("mesh")
    if mesh is None:
        return None
    filename = mesh.get("filename", "")
    prefix = f"{SCHEME}{package}/"
    if not filename.startswith(prefix):
        raise InputError.at(upstream, f"collision mesh {filename!r} is not in {package}",
                            expected=f"{prefix}...")
    try:
        scale = np.array([float(v) for v in mesh.get("scale", "1 1 1").split()])
        points = read_stl_vertices(share / filename[len(prefix):]) * scale
    except (OSError, ValueError) as exc:
        raise InputError.at(upstream, f"cannot read the collision mesh {filename!r}: {exc}") from exc
    lower, upper = points.min(axis=0), points.max(axis=0)
    centre, size = (lower + upper) / 2.0, np.maximum(upper - lower, 1e-4)
    origin = collision.find("origin")
    if origin is None:
        origin = ET.Element("origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
        collision.insert(0, origin)
    xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
    rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
    origin.set("xyz", " ".join(f"{v:.6g}" for v in xyz + _rpy_matrix(*rpy) @ centre))
    geometry.remove(mesh)  # type: ignore[union-attr]
    ET.SubElement(geometry, "box", {"size": " ".join(f"{v:.6g}" for v in size)})  # type: ignore[arg-type]
    return points - centre


def _merge_fixed_collisions(root: ET.Element) -> None:
    """Move the ``<collision>`` elements of links attached by fixed joints to the nearest
    ancestor link moved by a movable joint (or the root), composing the joints' origins."""
    links = {link.get("name", ""): link for link in root.findall("link")}
    fixed: dict[str, tuple[str, np.ndarray]] = {}  # child -> (parent, 4x4 parent-from-child)
    for joint in root.findall("joint"):
        if joint.get("type") == "fixed":
            parent, child = joint.find("parent"), joint.find("child")
            if parent is not None and child is not None:
                fixed[child.get("link", "")] = (parent.get("link", ""), _origin_matrix(joint.find("origin")))
    for name, link in links.items():
        if name not in fixed:
            continue
        target, transform = name, np.eye(4)
        while target in fixed:
            parent, step = fixed[target]
            target, transform = parent, step @ transform
        for collision in link.findall("collision"):
            link.remove(collision)
            origin = collision.find("origin")
            matrix = transform @ _origin_matrix(origin)
            if origin is None:
                origin = ET.Element("origin")
                collision.insert(0, origin)
            origin.set("xyz", " ".join(f"{v:.6g}" for v in matrix[:3, 3]))
            origin.set("rpy", " ".join(f"{v:.6g}" for v in _matrix_rpy(matrix[:3, :3])))
            links[target].append(collision)


def _order_joints(root: ET.Element) -> None:
    """Re-append the ``<joint>`` elements depth first from the root link, each link's child
    joints sorted by name (pinocchio's numbering of a URDF's joints)."""
    joints = root.findall("joint")
    children: dict[str, list[ET.Element]] = {}
    child_links = set()
    for joint in joints:
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            return  # not a tree: left for the URDF reader to report
        children.setdefault(parent.get("link", ""), []).append(joint)
        child_links.add(child.get("link", ""))
    roots = [link.get("name", "") for link in root.findall("link") if link.get("name") not in child_links]
    order: list[ET.Element] = []
    stack = [joint for name in roots for joint in sorted(children.get(name, []),
                                                          key=lambda j: j.get("name", ""), reverse=True)]
    while stack:
        joint = stack.pop()
        order.append(joint)
        below = children.get(joint.find("child").get("link", ""), [])  # type: ignore[union-attr]
        stack.extend(sorted(below, key=lambda j: j.get("name", ""), reverse=True))
    if len(order) != len(joints):
        return  # a cycle or several trees: left for the URDF reader to report
    for joint in joints:
        root.remove(joint)
    root.extend(order)


def _origin_matrix(origin: ET.Element | None) -> np.ndarray:
    """The 4x4 transform of a URDF ``<origin xyz= rpy=>`` (identity if absent)."""
    matrix = np.eye(4)
    if origin is not None:
        matrix[:3, :3] = _rpy_matrix(*(float(v) for v in origin.get("rpy", "0 0 0").split()))
        matrix[:3, 3] = [float(v) for v in origin.get("xyz", "0 0 0").split()]
    return matrix


def _matrix_rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (rad) of a rotation matrix (the inverse of `_rpy_matrix`)."""
    pitch = float(np.arcsin(np.clip(-rotation[2, 0], -1.0, 1.0)))
    if abs(rotation[2, 0]) < 1.0 - 1e-9:
        return (float(np.arctan2(rotation[2, 1], rotation[2, 2])), pitch,
                float(np.arctan2(rotation[1, 0], rotation[0, 0])))
    return float(np.arctan2(-rotation[1, 2], rotation[1, 1])), pitch, 0.0


def read_stl_vertices(path: Path) -> np.ndarray:
    """The vertices (N, 3) of an STL file, binary or ASCII, in its units (m for URDF meshes)."""
    data = Path(path).read_bytes()
    if len(data) >= 84:
        count = struct.unpack_from("<I", data, 80)[0]
        if len(data) == 84 + 50 * count:
            records = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                          ("a", "<u2")]), count=count, offset=84)
            return records["v"].reshape(-1, 3).astype(float)
    vertices = [line.split()[1:4] for line in data.decode("ascii", "replace").splitlines()
                if line.strip().startswith("vertex")]
    if not vertices:
        raise ValueError(f"{path.name} holds no triangles")
    return np.array(vertices, dtype=float)


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF roll-pitch-yaw (rad) as a rotation: Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])

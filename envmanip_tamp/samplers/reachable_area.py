"""The reachable area of each hand (paper VI-A and Fig. 6), computed once and cached.

The map and its grid are `envmanip_tamp.samplers.reach_map`; building it,
`envmanip_tamp.samplers.reach_build`. This module keeps it.

A map is keyed by a sha256 of the URDF, the description's fields the IK reads, the grid, the
map's IK settings and :data:`ALGORITHM_VERSION` (:func:`cache_key`). :func:`load_or_build` takes it
from the cache (``.npz`` under :func:`default_cache_dir`), else from the file shipped beside
the robot's description (:func:`shipped_path`; the built-in hrp2 has one, written by
``tools/build_reachable_area.py --ship``), else builds it and caches it (written
atomically). A file whose key is not the robot's is never used; loading takes milliseconds.
"""

from __future__ import annotations

import io
import logging
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from envmanip_tamp.atomic import remove_stale_temporaries, write_atomic
from envmanip_tamp.backends.pinocchio_robot import PinocchioRobot
from envmanip_tamp.resources import cache_root
from envmanip_tamp.samplers.reach_build import build_reachable_area, mirror_configurations, mirror_joints
from envmanip_tamp.samplers.reach_map import (
    ALGORITHM_VERSION,
    Progress,
    ReachableArea,
    ReachGrid,
    cache_key,
)
from envmanip_tamp.world.robot import SIDES, RobotDescription

log = logging.getLogger(__name__)


def default_cache_dir() -> Path:
    """``$ENVMANIP_CACHE``, else ``$XDG_CACHE_HOME/envmanip-tamp``, else
    ``~/.cache/envmanip-tamp`` (`envmanip_tamp.resources.cache_root`)."""
    return cache_root()


def cache_path(description: RobotDescription, grid: ReachGrid,
               cache_dir: Path | None = None) -> Path:
    """Where the map of ``description`` on ``grid`` is cached."""
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return folder / f"reachable-{description.name}-{cache_key(description, grid)[:20]}.npz"


def shipped_path(description: RobotDescription) -> Path:
    """Where a robot's map ships: beside its description file (``hrp2.yaml`` ->
    ``hrp2.reachable.npz``), written by ``tools/build_reachable_area.py --ship``. It is used
    only while its key matches the robot's files (:func:`cache_key`)."""
    source = Path(description.source)
    return source.with_name(f"{source.stem}.reachable.npz")


Mirror = tuple[np.ndarray, np.ndarray]
"""``(partner, sign)`` of :func:`mirror_joints`."""


def save_reachable_area(area: ReachableArea, path: Path, *, mirror: Mirror | None = None) -> None:
    """Write ``area`` to ``path`` (.npz) atomically, creating the folder.

    The file is a function of the map alone (fixed member order and timestamps): the same
    map gives the same bytes; two processes writing the same map at once each replace the file
    whole, so a reader sees none or all of it (and temporary files that a killed writer left
    beside it are removed). Each hand's cells are packed bits; its postures are stored
    losslessly, column by column, as byte planes of the float32 bits' differences from the
    previous cell's. With ``mirror`` (the robot's :func:`mirror_joints`), a left hand whose
    map and postures are exactly the mirror image of the right one's is stored as such.
    """
    grid = area.grid
    members: dict[str, np.ndarray] = {
        "key": np.array(area.robot_hash),
        "robot": np.array(area.robot_name),
        "version": np.array(ALGORITHM_VERSION),
        "ranges": np.array([grid.x, grid.y, grid.z], dtype=float),
        "step": np.array(grid.step),
        "hands": np.array(list(area.maps)),
    }
    for hand, cells in area.maps.items():
        members[f"map_{hand}"] = np.packbits(cells, axis=None)
    if area.postures is not None:
        mirrored = (mirror is not None and set(area.maps) == set(SIDES)
                    and np.array_equal(area.maps["left"], area.maps["right"][:, ::-1, :])
                    and np.array_equal(_mirror_postures(area.maps, area.postures["right"], *mirror),
                                       area.postures["left"], equal_nan=True))
        for hand, table in area.postures.items():
            if mirrored and hand == "left":
                members["mirror_left"] = np.array("right")
                members["mirror_partner"] = np.asarray(mirror[0], dtype=np.int64)
                members["mirror_sign"] = np.asarray(mirror[1], dtype=np.float64)
            else:
                members[f"postures_{hand}_planes"] = _encode_postures(table)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    write_atomic(path, _npz_bytes(members))


def load_reachable_area(path: Path, expected_key: str | None = None) -> ReachableArea | None:
    """The map stored at ``path``; ``None`` if there is none, it cannot be read (truncated,
    corrupt, another format), or its key differs from ``expected_key``."""
    try:
        with np.load(Path(path), allow_pickle=False) as data:
            key = str(data["key"])
            if expected_key is not None and key != expected_key:
                return None
            if int(data["version"]) != ALGORITHM_VERSION:
                return None
            ranges = data["ranges"]
            grid = ReachGrid(tuple(ranges[0]), tuple(ranges[1]), tuple(ranges[2]),
                            float(data["step"]))
            size = int(np.prod(grid.shape))
            hands = [str(hand) for hand in data["hands"]]
            maps = {hand: np.unpackbits(data[f"map_{hand}"], count=size).astype(bool)
                    .reshape(grid.shape) for hand in hands}
            postures: dict[str, np.ndarray] = {}
            for hand in hands:
                if f"postures_{hand}_planes" in data:
                    postures[hand] = _decode_postures(data[f"postures_{hand}_planes"])
                elif f"postures_{hand}" in data:  # the plain float32 table of earlier files
                    postures[hand] = data[f"postures_{hand}"]
            if "mirror_left" in data and "right" in postures:
                if not np.array_equal(maps["left"], maps["right"][:, ::-1, :]):
                    return None
                postures["left"] = _mirror_postures(maps, postures["right"],
                                                    data["mirror_partner"], data["mirror_sign"])
            return ReachableArea(grid, maps, key, str(data["robot"]),
                                 postures if set(postures) == set(hands) else None)
    except (OSError, EOFError, KeyError, IndexError, TypeError, ValueError,
            zipfile.BadZipFile, zlib.error):
        return None


def load_or_build(robot: PinocchioRobot, cache_dir: Path | None = None,
                  progress: Progress | None = None, *, grid: ReachGrid | None = None,
                  workers: int | None = None) -> ReachableArea:
    """The reachable area of ``robot``: the one in the cache if there is one, else the one
    shipped beside the robot's description (:func:`shipped_path`), else built and cached.

    Either file is used only if its key is the robot's (:func:`cache_key`); one that is
    unreadable is passed over; a cache folder that cannot be written (read-only, full) is
    warned about and the map built is returned uncached. cache_dir: default
    :func:`default_cache_dir`. progress: see :func:`build_reachable_area`, called only when
    building.
    """
    grid = grid if grid is not None else ReachGrid()
    key = cache_key(robot.description, grid)
    path = cache_path(robot.description, grid, cache_dir)
    for source in (path, shipped_path(robot.description)):
        area = load_reachable_area(source, key)
        if area is not None:
            return area
    area = build_reachable_area(robot, grid=grid, progress=progress, workers=workers)
    try:
        save_reachable_area(area, path, mirror=mirror_joints(robot))
    except OSError as exc:  # a read-only or full cache folder: plan on without caching
        log.warning("cannot cache the reachable area in %s (%s); going on without caching: set "
                    "ENVMANIP_CACHE to a writable folder to keep it", path.parent, exc.strerror or exc)
    return area


def _encode_postures(table: np.ndarray) -> np.ndarray:
    """(cells, nq) float32 -> uint8 (4, nq, cells): per joint, the bits' differences (mod
    2**32) from the previous cell's, as little-endian byte planes (which deflate well)."""
    bits = np.ascontiguousarray(np.asarray(table, dtype=np.float32).T).view(np.uint32)
    delta = bits.copy()
    delta[:, 1:] -= bits[:, :-1]
    planes = delta.astype("<u4").view(np.uint8).reshape(delta.shape + (4,))
    return np.ascontiguousarray(planes.transpose(2, 0, 1))


def _decode_postures(planes: np.ndarray) -> np.ndarray:
    """The inverse of :func:`_encode_postures`."""
    if planes.dtype != np.uint8 or planes.ndim != 3 or planes.shape[0] != 4:
        raise ValueError(f"posture planes: expected uint8 (4, nq, cells), got {planes.shape}")
    delta = planes[0].astype(np.uint32)
    for byte in (1, 2, 3):
        delta |= planes[byte].astype(np.uint32) << np.uint32(8 * byte)
    bits = np.cumsum(delta, axis=1, dtype=np.uint32)
    return np.ascontiguousarray(bits.view(np.float32).T)


def _mirror_postures(maps: Mapping[str, np.ndarray], right: np.ndarray, partner: np.ndarray,
                     sign: np.ndarray) -> np.ndarray:
    """The left hand's posture table mirrored from the right one's, as the build makes it:
    the left cell (i, j, k) takes the image of the right cell (i, ny - 1 - j, k)'s posture."""
    rank = np.cumsum(maps["right"].ravel(), dtype=np.int64).reshape(maps["right"].shape) - 1
    return mirror_configurations(right[rank[:, ::-1, :][maps["left"]]], partner, sign)


def _npz_bytes(members: Mapping[str, np.ndarray]) -> bytes:
    """An .npz archive (deflated) of ``members``, byte for byte the same for the same arrays."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, value in members.items():
            array = io.BytesIO()
            np.lib.format.write_array(array, np.asanyarray(value), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = 0o644 << 16
            archive.writestr(info, array.getvalue(), compresslevel=9)
    return buffer.getvalue()

"""Quiet access to pybullet: the module imported and clients connected without console noise.

pybullet writes a build banner on stderr when imported and ``argv[0]=`` on stdout when a
client connects; both come from native code, so Python's ``sys.stdout`` cannot catch them.
`quiet` points the process's file descriptors at the null device meanwhile. Import
``pybullet`` and ``BulletClient`` from here, never directly.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator, Sequence

from envmanip_tamp.world.shapes import Box, Primitive


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):
        pass


@contextlib.contextmanager
def quiet(fds: Sequence[int] = (1, 2)) -> Iterator[None]:
    """Send what native code writes to the file descriptors ``fds`` to the null device."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(AttributeError, ValueError, OSError):
            stream.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    saved: list[tuple[int, int]] = []
    try:
        for fd in fds:
            try:
                saved.append((fd, os.dup(fd)))
            except OSError:
                continue
            os.dup2(devnull, fd)
        yield
    finally:
        _flush_c_stdio()
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


with quiet():  # pybullet writes a build banner on import
    import pybullet
    from pybullet_utils.bullet_client import BulletClient


def connect(*, gui: bool = False) -> BulletClient:
    """A new client of its own: a GUI window, or headless (DIRECT). Prints nothing."""
    with quiet():  # connecting prints "argv[0]=" on stdout
        return BulletClient(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)


def shape_arrays(parts: Sequence[Primitive]) -> dict[str, list]:
    """Keyword arguments common to ``createCollisionShapeArray`` and ``createVisualShapeArray``
    for ``parts`` (half extents, radii and lengths in m; frames are passed separately)."""
    arrays: dict[str, list] = {"shapeTypes": [], "halfExtents": [], "radii": [], "lengths": []}
    for part in parts:
        shape = part.shape
        if isinstance(shape, Box):
            arrays["shapeTypes"].append(pybullet.GEOM_BOX)
            arrays["halfExtents"].append([s / 2.0 for s in shape.size])
            arrays["radii"].append(0.0)
            arrays["lengths"].append(0.0)
        else:
            arrays["shapeTypes"].append(pybullet.GEOM_CYLINDER)
            arrays["halfExtents"].append([0.0, 0.0, 0.0])
            arrays["radii"].append(shape.radius)
            arrays["lengths"].append(shape.height)
    return arrays

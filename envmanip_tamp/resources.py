"""Where the shipped domain, geometry and scene files live.

In a source checkout (or an editable install) they are the top-level folders
``domains/``, ``geometry/`` and ``scenes/`` next to the package. A wheel installs
them under ``<prefix>/share/envmanip-tamp/`` (``[tool.setuptools.data-files]`` in
``pyproject.toml``). ``geometry/robots/`` holds, beside each built-in robot's description,
its precomputed reachable area (``hrp2.reachable.npz``, see
:func:`envmanip_tamp.samplers.reachable_area.shipped_path`).
"""

from __future__ import annotations

import os
import sys
from functools import cache
from pathlib import Path


@cache
def shipped_root() -> Path:
    """The folder holding ``domains/``, ``geometry/`` and ``scenes/``."""
    source = Path(__file__).resolve().parent.parent
    if (source / "geometry" / "robots").is_dir():
        return source
    for prefix in (sys.prefix, sys.base_prefix):
        installed = Path(prefix) / "share" / "envmanip-tamp"
        if (installed / "geometry").is_dir():
            return installed
    return source


def shipped_geometry() -> Path:
    return shipped_root() / "geometry"


def geometry_roots(domain_file: Path) -> tuple[Path, ...]:
    """Folders searched for robot and object type files, first match wins.

    A project's own ``geometry/`` beside its ``domains/`` folder (the folder that
    holds the domain file's folder) comes first, then the shipped geometry; this is
    how a new object type is added without touching the package.
    """
    roots: list[Path] = []
    own = domain_file.resolve().parent.parent / "geometry"
    if own.is_dir():
        roots.append(own)
    shipped = shipped_geometry().resolve()
    if shipped not in roots:
        roots.append(shipped)
    return tuple(roots)


def cache_root() -> Path:
    """The folder of the package's caches: ``$ENVMANIP_CACHE``, else
    ``$XDG_CACHE_HOME/envmanip-tamp``, else ``~/.cache/envmanip-tamp`` (the reachable-area
    maps of `envmanip_tamp.samplers.reachable_area` and the planning copies of package URDFs
    of `envmanip_tamp.world.robot_packages`)."""
    if os.environ.get("ENVMANIP_CACHE"):
        return Path(os.environ["ENVMANIP_CACHE"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "envmanip-tamp"
    return Path.home() / ".cache" / "envmanip-tamp"

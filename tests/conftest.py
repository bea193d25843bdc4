"""Shared fixtures: the repository's folders and loaders of the shipped inputs; and a cache
folder of the test session's own."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOMAIN = REPO / "domains" / "envmanip.pddl"
GEOMETRY = REPO / "geometry"
SCENES = REPO / "scenes"
BUILTIN_TYPES = frozenset({"chair", "trash_box", "box", "table"})


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def shipped_domain():
    from envmanip_tamp.symbolic import parse_domain

    return parse_domain(DOMAIN)


# --- the session's cache folder -------------------------------------------------------------

_CACHE = pytest.StashKey[tuple[Path, str | None]]()
"""The session's cache folder and the ``$ENVMANIP_CACHE`` it replaced."""


def pytest_configure(config: pytest.Config) -> None:
    """Point ``$ENVMANIP_CACHE`` at an empty folder of this session's for every test and every
    process a test starts (they inherit the environment): the suite never reads or writes the
    user's cache, and the built-in robot's reachable area comes from the shipped map."""
    folder = Path(tempfile.mkdtemp(prefix="envmanip-test-cache-"))
    config.stash[_CACHE] = (folder, os.environ.get("ENVMANIP_CACHE"))
    os.environ["ENVMANIP_CACHE"] = str(folder)


def pytest_sessionfinish(session: pytest.Session) -> None:
    """Fail the run if something built the built-in robot's map (30 s a process): the shipped
    map was stale or not found."""
    from envmanip_tamp.samplers.reach_map import ReachGrid
    from envmanip_tamp.samplers.reachable_area import cache_path
    from envmanip_tamp.world.robot import load_robot_description

    if _CACHE not in session.config.stash:
        return
    folder, _ = session.config.stash[_CACHE]
    description = load_robot_description(GEOMETRY / "robots" / "hrp2.yaml", allowed_roots=[GEOMETRY])
    built = cache_path(description, ReachGrid(), folder)
    if built.exists():
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter.write_line(f"error: the tests built hrp2's reachable area ({built.name}) instead of "
                                "loading the shipped map: run python tools/build_reachable_area.py --ship",
                                red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_unconfigure(config: pytest.Config) -> None:
    if _CACHE not in config.stash:
        return
    folder, before = config.stash[_CACHE]
    if before is None:
        os.environ.pop("ENVMANIP_CACHE", None)
    else:
        os.environ["ENVMANIP_CACHE"] = before
    shutil.rmtree(folder, ignore_errors=True)


# --- a folder that refuses new files -----------------------------------------------------------

@pytest.fixture
def read_only_folder(tmp_path, monkeypatch):
    """A folder that refuses new files, as a read-only mount does: chmod 0500, and, as root
    writes through the permission bits, the mount's `OSError` (EROFS) injected where
    `envmanip_tamp.atomic` creates a file in it. Writable again after the test."""
    import errno

    from envmanip_tamp import atomic

    folder = tmp_path / "readonly"
    folder.mkdir()
    folder.chmod(0o500)
    if os.geteuid() == 0:
        real_open = os.open

        def read_only(path, flags, *args):
            if Path(path).parent == folder and flags & os.O_CREAT:
                raise OSError(errno.EROFS, "Read-only file system", str(path))
            return real_open(path, flags, *args)

        monkeypatch.setattr(atomic.os, "open", read_only)
    try:
        yield folder
    finally:
        folder.chmod(0o700)

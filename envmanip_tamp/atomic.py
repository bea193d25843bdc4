"""Atomic file output: a reader sees the old file or the whole new one, never half of it.

Everything the package writes (plans, figures, reports) goes through here: the data is
written to a temporary file in the destination's folder (so the final rename stays on
one file system), flushed to disk, then renamed over the destination with
`os.replace`. On any failure the temporary file is removed and the destination is
left as it was. Only a process killed outright (SIGKILL, power loss) can leave its
temporary file behind; `remove_stale_temporaries` clears such leftovers.
"""

from __future__ import annotations

import contextlib
import glob
import os
import secrets
import time
from collections.abc import Iterator
from pathlib import Path

_TEMP_ATTEMPTS = 100
STALE_AFTER_S = 600.0
"""Age (s since last modified) past which a temporary file is taken for a dead writer's: a
live write keeps its temporary file for as long as writing and fsyncing the data take."""


def _temp_pattern(path: Path) -> str:
    """The glob of `_temp_path`'s names for ``path``."""
    return f".{glob.escape(path.name)}.*.tmp{glob.escape(path.suffix)}"


def _temp_path(path: Path) -> Path:
    """Create an empty temporary file next to ``path`` and return its name.

    The name keeps the destination's suffix (``.plan.json.1a2b3c4d.tmp.json``) so that
    writers choosing a format by suffix still work. Created with mode 0666 minus the
    umask, as an ordinary file would be (``tempfile.mkstemp`` would make it 0600).
    """
    for _ in range(_TEMP_ATTEMPTS):
        candidate = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp{path.suffix}"
        try:
            fd = os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return candidate
    raise FileExistsError(f"no free temporary name next to {path}")


def remove_stale_temporaries(path: Path | str, older_than_s: float = STALE_AFTER_S) -> int:
    """Remove the temporary files of writes of ``path`` that a killed process left behind:
    those not modified for ``older_than_s`` seconds (younger ones may be another process's
    write in progress). Returns how many were removed; a folder that cannot be listed or a
    file that cannot be removed is passed over.
    """
    path = Path(path)
    cutoff = time.time() - older_than_s
    removed = 0
    try:
        leftovers = list(path.parent.glob(_temp_pattern(path)))
    except OSError:
        return 0
    for temp in leftovers:
        with contextlib.suppress(OSError):
            if temp.stat().st_mtime < cutoff:
                temp.unlink()
                removed += 1
    return removed


def check_writable(folder: Path | str) -> None:
    """Prove that files can be created in ``folder`` by creating and removing one.

    Permission bits alone do not tell (root ignores them; a read-only mount or a full
    quota does not show in them), so this tries what `write_atomic` will do.

    Raises:
        OSError: the folder does not exist, is not a folder, or refuses new files.
    """
    _remove_quietly(_temp_path(Path(folder) / "probe"))


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(folder: Path) -> None:
    """Make the rename durable; a no-op where folders cannot be opened (Windows)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _remove_quietly(path: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        path.unlink()


def _publish(temp: Path, path: Path) -> None:
    """fsync ``temp`` and rename it to ``path``."""
    _fsync_file(temp)
    os.replace(temp, path)
    _fsync_dir(path.parent)


def write_atomic(path: Path | str, data: bytes | str) -> None:
    """Write ``data`` to ``path`` atomically.

    Args:
        path: the destination; its folder must exist.
        data: bytes, or text written as UTF-8 (newlines as given, no translation).

    Raises:
        OSError: if the folder does not exist or cannot be written; the destination
            is then untouched and no temporary file is left behind.
    """
    path = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    temp = _temp_path(path)
    try:
        with open(temp, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        _publish(temp, path)
    except BaseException:
        _remove_quietly(temp)
        raise


@contextlib.contextmanager
def atomic_output(path: Path | str) -> Iterator[Path]:
    """A temporary path to write to; renamed to ``path`` if the block succeeds.

    For writers that want a file name rather than bytes (matplotlib's ``savefig``).
    The temporary file has the destination's suffix, so format detection by suffix
    still works. If the block raises, the temporary file is removed, the destination
    is left untouched and the exception propagates.

    Example::

        with atomic_output(out) as tmp:
            figure.savefig(tmp)
    """
    path = Path(path)
    temp = _temp_path(path)
    try:
        yield temp
        _publish(temp, path)
    except BaseException:
        _remove_quietly(temp)
        raise

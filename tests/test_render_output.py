"""``envmanip render -o`` is checked before any work (issue 13, item 2): an output whose folder
refuses new files, is missing, or that is a folder, is exit 2 with one line, the scene unread
and nothing written."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from envmanip_tamp import atomic
from envmanip_tamp.cli import main
from tests.conftest import SCENES

SMALL = SCENES / "free_walk.yaml"


@pytest.fixture
def no_work(monkeypatch):
    def read(*args, **kwargs):
        raise AssertionError("the scene was read before the output was checked")

    monkeypatch.setattr("envmanip_tamp.inputs.load_inputs", read)


def refused(argv: list[str], capsys) -> str:
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    return lines[0]


def test_render_into_a_folder_that_refuses_new_files_is_refused_before_work(no_work, monkeypatch, tmp_path,
                                                                            capsys):
    """A read-only folder (chmod, and, as root ignores it, the refusal a read-only mount gives
    injected where the check creates its probe file)."""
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
    out = folder / "scene.png"
    try:
        line = refused(["render", str(SMALL), "-o", str(out)], capsys)
        assert line.startswith(f"error: {out}: -o: cannot write in its folder:")
        assert list(folder.iterdir()) == []
    finally:
        folder.chmod(0o700)


def test_render_into_a_missing_folder_is_refused_before_work(no_work, tmp_path, capsys):
    out = tmp_path / "missing" / "scene.png"
    assert refused(["render", str(SMALL), "-o", str(out)], capsys).startswith(
        f"error: {out}: -o: output folder does not exist")
    assert list(tmp_path.iterdir()) == []


def test_render_onto_a_folder_is_refused_before_work(no_work, tmp_path, capsys):
    out = tmp_path / "scene.png"
    out.mkdir()
    assert "is a folder" in refused(["render", str(SMALL), "-o", str(out)], capsys)
    assert list(out.iterdir()) == []

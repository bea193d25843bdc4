"""``envmanip render -o`` is checked before any work (issue 13, item 2): an output whose folder
refuses new files, is missing, or that is a folder, is exit 2 with one line, the scene unread
and nothing written."""

from __future__ import annotations

import pytest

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


def test_render_into_a_folder_that_refuses_new_files_is_refused_before_work(no_work, read_only_folder, capsys):
    """A read-only folder (`tests.conftest.read_only_folder`)."""
    out = read_only_folder / "scene.png"
    line = refused(["render", str(SMALL), "-o", str(out)], capsys)
    assert line.startswith(f"error: {out}: -o: cannot write in its folder:")
    assert list(read_only_folder.iterdir()) == []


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

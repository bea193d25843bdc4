"""The README's quick start cannot drift: CI runs its test command verbatim, and its
first command is executed here, in a fresh copy of the repository, with only python3."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.conftest import REPO

README = REPO / "README.md"


def quickstart(marker: str) -> str:
    """The single shell command in the code block after ``<!-- quickstart:MARKER -->``."""
    text = README.read_text()
    match = re.search(rf"<!-- quickstart:{marker} -->\s*```sh\n(.*?)\n```", text, re.DOTALL)
    assert match, f"README has no quickstart:{marker} block"
    lines = [line for line in match.group(1).splitlines() if line.strip()]
    assert len(lines) == 1, "each quick-start step is exactly one command"
    return lines[0]


def test_quick_start_has_exactly_two_commands():
    blocks = re.findall(r"<!-- quickstart:(\w+) -->", README.read_text())
    assert blocks == ["run", "test"]


def test_ci_runs_the_readme_test_command_verbatim():
    ci = (REPO / ".ci" / "run").read_text().splitlines()
    assert quickstart("test") in ci


def fresh_copy(dest: Path) -> Path:
    """The repository's tracked and unignored files, as a fresh clone would have them."""
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=REPO, capture_output=True, text=True, check=True,
    ).stdout.splitlines()
    for name in files:
        source = REPO / name
        if source.is_file():
            target = dest / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)
    return dest


@pytest.mark.slow  # a fresh venv and install: about 45 s
@pytest.mark.skipif(shutil.which("python3") is None, reason="needs python3 on PATH")
def test_first_quick_start_command_runs_on_a_fresh_copy(tmp_path):
    work = fresh_copy(tmp_path / "clone")
    command = quickstart("run")
    result = subprocess.run(["bash", "-c", command], cwd=work, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    picture = re.search(r"-o (\S+\.png)|--render (\S+\.png)", command)
    assert picture, "the first command writes a picture"
    png = work / (picture.group(1) or picture.group(2))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    assert "scene 'paper_lab'" in result.stdout

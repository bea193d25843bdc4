"""Fixtures of the benchmark tests: specs for fake runs, and the fakes' run log."""

from __future__ import annotations

from pathlib import Path

import pytest

from envmanip_tamp.bench.runs import RunSpec
from tests.bench.fakes import LOG_VARIABLE
from tests.conftest import REPO


def fake_spec(
    scene: str = "a",
    seed: int = 0,
    *,
    strategy: str = "task-graph",
    walk_planner: str = "lattice",
    cost: str = "distance",
    time_limit_s: float = 5.0,
) -> RunSpec:
    """A spec for a fake target (its files are never read)."""
    return RunSpec("domain.pddl", f"{scene}.yaml", scene, 2, strategy, walk_planner, cost, seed, time_limit_s)


class RunLog:
    """The lines the fakes append when a run starts."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def starts(self) -> list[str]:
        if not self.path.exists():
            return []
        return [line.split(" ", 1)[1].rsplit(" ", 1)[0] for line in self.path.read_text().splitlines()]


@pytest.fixture
def run_log(tmp_path, monkeypatch) -> RunLog:
    """Where the fakes log their starts; run processes find ``tests.bench.fakes`` from the
    repository's root."""
    path = tmp_path / "runs.log"
    monkeypatch.setenv(LOG_VARIABLE, str(path))
    monkeypatch.setenv("PYTHONPATH", str(REPO))
    return RunLog(path)

"""Start-up: the command line as a whole process, as a user waits for it (issue 13, item 6).

Run with ``pytest -p no:cacheprovider --benchmark-enable benchmarks/test_bench_startup.py``.
Targets: ``envmanip --help`` <= 0.3 s, ``envmanip check`` <= 0.8 s, a ``paper_lab`` solve
(start-up, planning and exit) <= 2.5 s median; ``extra_info`` of the solve carries its own
``planning_time_s``, so the start-up share shows. Nothing here asserts a time.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import DOMAIN, SCENES


def _envmanip() -> list[str]:
    """The ``envmanip`` console script beside this interpreter, else ``python -m envmanip_tamp``."""
    script = Path(sys.executable).with_name("envmanip")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "envmanip_tamp"]


def _run(*args: str) -> subprocess.CompletedProcess:
    done = subprocess.run([*_envmanip(), *args], check=False, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done


@pytest.mark.parametrize("args", [
    ("--help",),
    ("check", str(DOMAIN), str(SCENES / "paper_lab.yaml")),
], ids=["help", "check"])
def test_bench_startup(benchmark, args):
    benchmark.pedantic(lambda: _run(*args), rounds=10, iterations=1, warmup_rounds=1)


def test_bench_solve_paper_lab_as_a_process(benchmark):
    planning: list[float] = []

    def solve() -> None:
        out = _run("solve", str(DOMAIN), str(SCENES / "paper_lab.yaml")).stdout
        assert out.startswith("solved:"), out
        planning.append(float(re.search(r"planning time ([0-9.]+) s", out).group(1)))

    benchmark.pedantic(solve, rounds=5, iterations=1, warmup_rounds=1)
    benchmark.extra_info["planning_time_s"] = sorted(planning)[len(planning) // 2]

"""A sweep killed outright (SIGKILL, issue 13 item 5) and resumed: no row missing or doubled.

``envmanip bench --jobs 2`` is killed, its runs with it, once some rows are recorded and
before the last; ``--resume`` then runs only the missing runs. The rows are those of the
matrix, each once, in ``results.json`` and ``results.csv``, each with its plan file. A write
cut short by the kill may leave its hidden temporary file, ``.results.csv.<hex>.tmp.csv``;
the resumed sweep removes it: none is left.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from envmanip_tamp.bench.results import read_rows
from tests.conftest import DOMAIN, SCENES

SEEDS = 4
KEYS = {("free_walk", "task-graph", "lattice", "distance", seed) for seed in range(SEEDS)}


def _bench(out, *extra: str) -> list[str]:
    return [sys.executable, "-m", "envmanip_tamp", "bench", str(DOMAIN), str(SCENES / "free_walk.yaml"),
            "--strategies", "task-graph", "--costs", "distance", "--seeds", str(SEEDS), "--jobs", "2",
            "--time-limit", "30", "-o", str(out), *extra]


def _recorded(out) -> int:
    """The rows in ``out/results.json`` now (0 before the first)."""
    try:
        return len(json.loads((out / "results.json").read_text(encoding="utf-8"))["rows"])
    except FileNotFoundError:
        return 0


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_a_sweep_killed_half_way_and_resumed_has_every_row_once(tmp_path):
    out = tmp_path / "out"
    sweep = subprocess.Popen(_bench(out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             start_new_session=True)  # its own process group: the runs die with it
    try:
        deadline = time.monotonic() + 600
        while _recorded(out) == 0:
            assert sweep.poll() is None, sweep.stderr.read().decode()
            assert time.monotonic() < deadline, "no run finished"
            time.sleep(0.01)
        os.killpg(sweep.pid, signal.SIGKILL)
        sweep.wait(timeout=60)
    finally:
        if sweep.poll() is None:
            os.killpg(sweep.pid, signal.SIGKILL)
            sweep.wait(timeout=60)
    sweep.stderr.close()
    kept = read_rows(out / "results.json")  # whole: the tables are replaced atomically
    assert 0 < len(kept) < SEEDS, "the kill came after the last run: nothing left to resume"

    resumed = subprocess.run(_bench(out, "--resume"), capture_output=True, text=True, timeout=600, check=False)
    assert resumed.returncode == 0, resumed.stderr
    missing = SEEDS - len(kept)
    assert resumed.stdout.startswith(f"bench: {missing} run{'s' if missing != 1 else ''} (")  # only those
    assert f"{len(kept)} already in" in resumed.stdout
    rows = read_rows(out / "results.json")
    assert sorted(r.key for r in rows) == sorted(KEYS)  # each run once
    assert all(r in rows for r in kept)  # the killed sweep's rows, kept as they were
    with open(out / "results.csv", newline="", encoding="utf-8") as table:
        assert sorted(int(r["seed"]) for r in csv.DictReader(table)) == list(range(SEEDS))
    for row in rows:
        assert row.plan_file is not None and (out / row.plan_file).is_file(), row
    leftovers = [p for p in out.rglob(".*") if ".tmp." in p.name]
    assert leftovers == [], leftovers  # no hidden temporary file of the killed sweep left behind

"""The planner on a generated corpus (slow): 50 scenes of both families (30-100 movable objects,
`tools/make_corpus.py`), each solved by both strategies under ``workload`` in a fresh process
(``envmanip bench``, one seed, 60 s each), then from ``results.json``:

- every ``solved`` run's plan, kept in ``plans/``, passes validation again here (the planner
  validates before it reports ``solved``; this checks the file it wrote);
- no run took longer than its time limit + 5 % + 0.5 s (contract section 1), on the planner's
  clock, which starts when the run begins reading its inputs;
- the success rate of each strategy meets `TARGETS` (the issue's: the scenes are solvable by
  construction, so a run without a plan is the planner's failure).

Run with ``python -m pytest tests/test_corpus.py -m slow -s`` (about 20-40 minutes on two cores);
``-s`` shows the success rates and the runs without a plan. The helpers here are shared with
``benchmarks/test_bench_corpus.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import pytest

from tests.conftest import DOMAIN, REPO

pytestmark = pytest.mark.long

MAKE_CORPUS = REPO / "tools" / "make_corpus.py"
COUNT = 50
FAMILIES = "rooms,walls"
OBJECTS = "30-100"
SEED = 0
STRATEGIES = ("task-graph", "backtrack")
TIME_LIMIT_S = 60.0
TARGETS = {"task-graph": 0.98, "backtrack": 0.95}
"""Least share of the corpus's runs each strategy solves."""
OVERRUN_FRACTION, OVERRUN_SLACK_S = 0.05, 0.5
"""A run may end at most this share of its time limit, plus this much, after the limit."""


def make_corpus(folder: Path, *, count: int = COUNT, objects: str = OBJECTS, seed: int = SEED, jobs: int = 2,
                grasps: bool = True) -> dict:
    """Write the corpus with ``tools/make_corpus.py``; its index (``corpus.json``)."""
    argv = [sys.executable, str(MAKE_CORPUS), "--count", str(count), "--families", FAMILIES, "--objects", objects,
            "--seed", str(seed), "--jobs", str(jobs), "-q", "-o", str(folder)]
    if not grasps:
        argv.append("--no-grasp-check")
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads((folder / "corpus.json").read_text())


def run_bench(scenes: Sequence[Path], out: Path, *, time_limit_s: float, jobs: int = 2) -> list[dict]:
    """``envmanip bench`` over ``scenes`` with both strategies, ``workload``, one seed; the
    rows of its ``results.json``."""
    argv = [sys.executable, "-m", "envmanip_tamp", "bench", str(DOMAIN), *map(str, scenes),
            "--strategies", ",".join(STRATEGIES), "--costs", "workload", "--seeds", "1",
            "--time-limit", repr(float(time_limit_s)), "--jobs", str(jobs), "-q", "-o", str(out)]
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    return json.loads((out / "results.json").read_text())["rows"]


def run_time(row: dict) -> float:
    """A run's time (s) as the time limit counts it: the planner's clock, which starts when the
    run begins reading its inputs (as ``envmanip solve`` counts it; for a run killed or dead,
    until it was seen to end)."""
    return row["planning_time_s"]


def overrun(row: dict) -> float:
    """How long (s) after its time limit a run ended (negative: before)."""
    return run_time(row) - row["time_limit_s"]


def allowed_overrun(row: dict) -> float:
    return OVERRUN_FRACTION * row["time_limit_s"] + OVERRUN_SLACK_S


def success_rates(rows: Sequence[dict]) -> dict[str, float]:
    """The share of each strategy's runs that were solved."""
    out = {}
    for strategy in dict.fromkeys(r["strategy"] for r in rows):
        mine = [r for r in rows if r["strategy"] == strategy]
        out[strategy] = sum(r["status"] == "solved" for r in mine) / len(mine)
    return out


def by_family(rows: Sequence[dict], index: dict) -> dict[str, dict[str, float]]:
    """`success_rates` per family of the corpus's scenes."""
    family = {s["name"]: s["family"] for s in index["scenes"]}
    return {f: success_rates([r for r in rows if family[r["scene"]] == f]) for f in dict.fromkeys(family.values())}


def summary(rows: Sequence[dict], index: dict) -> str:
    """The success rates, the worst overrun and the runs without a plan, for the log."""
    lines = [f"success: {', '.join(f'{s} {v:.0%}' for s, v in success_rates(rows).items())}"]
    lines += [f"  {f}: {', '.join(f'{s} {v:.0%}' for s, v in rates.items())}"
              for f, rates in by_family(rows, index).items()]
    worst = max(rows, key=overrun)
    process = f", {worst['wall_s']:.2f} s in its process" if worst.get("wall_s") is not None else ""
    lines.append(f"worst overrun {overrun(worst):+.2f} s ({worst['scene']} {worst['strategy']} {worst['status']}: "
                 f"{run_time(worst):.2f} s for a {worst['time_limit_s']:g} s limit{process})")
    lines += [f"  {r['scene']} {r['strategy']}: {r['status']} after {run_time(r):.1f} s: {r['reason']}"
              for r in rows if r["status"] != "solved"]
    return "\n".join(lines)


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> tuple[Path, dict]:
    folder = tmp_path_factory.mktemp("corpus")
    return folder, make_corpus(folder)


@pytest.fixture(scope="module")
def bench(corpus, tmp_path_factory) -> tuple[Path, list[dict]]:
    folder, index = corpus
    out = tmp_path_factory.mktemp("bench") / "out"
    rows = run_bench([folder / s["file"] for s in index["scenes"]], out, time_limit_s=TIME_LIMIT_S)
    print("\n" + summary(rows, index))
    return out, rows


def test_the_corpus_holds_both_families_in_the_object_range(corpus):
    folder, index = corpus
    scenes = index["scenes"]
    assert len(scenes) == COUNT and {s["family"] for s in scenes} == {"rooms", "walls"}
    assert all(30 <= s["objects"] <= 100 and (folder / s["file"]).is_file() for s in scenes)
    assert sorted(p.name for p in folder.glob("*.yaml")) == sorted(s["file"] for s in scenes)


def test_every_run_has_a_row_and_every_solved_plan_validates(corpus, bench):
    from envmanip_tamp.inputs import load_inputs
    from envmanip_tamp.plan.reader import read_plan
    from envmanip_tamp.validation import validate_plan

    (_, index), (out, rows) = corpus, bench
    assert sorted((r["scene"], r["strategy"]) for r in rows) == sorted(
        (s["name"], strategy) for s in index["scenes"] for strategy in STRATEGIES)
    scenes = {}
    for row in (r for r in rows if r["status"] == "solved"):
        assert row["plan_file"], row["scene"]
        if row["scene"] not in scenes:
            scenes[row["scene"]] = load_inputs(DOMAIN, Path(row["scene_file"])).scene
        violation = validate_plan(read_plan(out / row["plan_file"]), scenes[row["scene"]])
        assert violation is None, f"{row['scene']} {row['strategy']}: {violation}"


def test_no_run_took_longer_than_its_time_limit(bench):
    late = [f"{r['scene']} {r['strategy']}: {run_time(r):.2f} s for a {r['time_limit_s']:g} s limit"
            for r in bench[1] if overrun(r) > allowed_overrun(r)]
    assert not late, late


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_the_success_rate_meets_the_target(bench, corpus, strategy):
    rows = bench[1]
    rate = success_rates(rows)[strategy]
    assert rate >= TARGETS[strategy], f"{strategy}: {rate:.0%} < {TARGETS[strategy]:.0%}\n{summary(rows, corpus[1])}"

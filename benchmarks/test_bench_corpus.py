"""The planner on a generated corpus under a short time limit: the corpus of
``tests/test_corpus.py`` (50 scenes of both families, 30-100 movable objects,
`tools/make_corpus.py`), both strategies under ``workload``, one seed, 5 s a run
(``envmanip bench --jobs 2``, each run in a fresh process).

Run with ``python -m pytest benchmarks/test_bench_corpus.py -p no:cacheprovider --benchmark-enable``
(about 15 minutes on two cores: the corpus is generated first, outside the timing). The
benchmark times the whole sweep; ``extra_info`` carries the success rate per strategy (and per
family), the worst overrun (the run's time minus its limit, s; the contract allows 5 % + 0.5 s)
with the run it was, and the runs without a plan by status.
"""

from __future__ import annotations

from collections import Counter

import pytest

from tests.test_corpus import by_family, make_corpus, overrun, run_bench, run_time, success_rates

TIME_LIMIT_S = 5.0


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("corpus")
    return folder, make_corpus(folder)


def test_bench_corpus_short_limit(benchmark, corpus, tmp_path_factory):
    folder, index = corpus
    scenes = [folder / s["file"] for s in index["scenes"]]
    sweeps: list[list[dict]] = []

    def sweep():
        out = tmp_path_factory.mktemp("bench") / "out"
        sweeps.append(run_bench(scenes, out, time_limit_s=TIME_LIMIT_S))

    benchmark.pedantic(sweep, rounds=1, iterations=1)
    rows = sweeps[-1]
    assert len(rows) == 2 * len(scenes)
    worst = max(rows, key=overrun)
    benchmark.extra_info.update({
        "scenes": len(scenes),
        "time_limit_s": TIME_LIMIT_S,
        "success_rate": {s: round(v, 4) for s, v in success_rates(rows).items()},
        "success_rate_by_family": {f: {s: round(v, 4) for s, v in r.items()} for f, r in by_family(rows, index).items()},
        "worst_overrun_s": round(overrun(worst), 4),
        "worst_overrun_run": f"{worst['scene']} {worst['strategy']} {worst['status']} ({run_time(worst):.2f} s)",
        "unsolved": dict(Counter(f"{r['strategy']} {r['status']}" for r in rows if r["status"] != "solved")),
    })

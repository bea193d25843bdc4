"""Small stand-ins for the planner, run in the worker process by the executor tests.

Each is a ``module:function`` target for `envmanip_tamp.bench.executors.Isolation`. When
the environment variable `LOG_VARIABLE` names a file, each appends one line to it when it
starts (``start LABEL PID``), so a test can count the runs that really happened.
"""

from __future__ import annotations

import os
import sys
import time

from envmanip_tamp.bench.runs import RunOutcome, RunSpec, spec_row

LOG_VARIABLE = "ENVMANIP_BENCH_FAKE_LOG"
TARGET = "tests.bench.fakes:"


def _log(spec: RunSpec) -> None:
    path = os.environ.get(LOG_VARIABLE)
    if path:
        with open(path, "a", encoding="utf-8") as handle:
            handle.write(f"start {spec.label} {os.getpid()}\n")


def solved(spec: RunSpec) -> RunOutcome:
    """A solved run that displaced one object, with sampler counts."""
    _log(spec)
    row = spec_row(
        spec,
        "solved",
        None,
        planning_time_s=0.01 * (spec.seed + 1),
        cost_value=2.0 + spec.seed,
        walk_distance_m=4.0,
        workload=3.0,
        displaced=("chair",),
        sampler_calls={"walking-path": 3},
        sampler_successes={"walking-path": 2},
        walk_bound_m=3.2,
        walk_efficiency=1.25,
        walk_efficiency_max=1.5,
    )
    return RunOutcome(row)


def raises_on_second_scene(spec: RunSpec) -> RunOutcome:
    """Solved, except on scene ``b``, where the planner raises."""
    if spec.scene == "b":
        _log(spec)
        raise RuntimeError("boom in the planner")
    return solved(spec)


def exits_hard(spec: RunSpec) -> RunOutcome:
    """The process dies without a word (a native crash would look the same)."""
    _log(spec)
    sys.stderr.write("native library: fatal error\n")
    sys.stderr.flush()
    os._exit(3)


def hangs(spec: RunSpec) -> RunOutcome:
    """A run that never returns on its own."""
    _log(spec)
    time.sleep(120)
    return solved(spec)


def hangs_on_scene_b(spec: RunSpec) -> RunOutcome:
    """Solved at once, except on scene ``b``, which never returns on its own."""
    return hangs(spec) if spec.scene == "b" else solved(spec)

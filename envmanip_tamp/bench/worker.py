"""The process of one benchmark run: ``python -m envmanip_tamp.bench.worker REQUEST RESULT``.

``REQUEST`` is a JSON file ``{"target": "module:function", "spec": {...}, "parent": PID}``;
the worker calls ``function(RunSpec)``, which returns a `RunOutcome`, and writes it
(`RunOutcome.to_json`) to ``RESULT``, atomically. Anything the target raises becomes an
``error`` row. The row gets ``wall_s``: the wall-clock time from the worker's start (before
it imports the package's modules) to its result. A run gets its own process so that it has
its own world and OMPL seed (`envmanip_tamp.backends.ompl_planning.seed_ompl` seeds once per
process), and so that a run that hangs or crashes can be killed without touching the others.

The worker exits on its own when its parent process goes away, so that an interrupted
sweep leaves no run behind. It is the entry point of its process: it configures logging
(warnings and errors, on stderr, which the executor keeps for crash messages).
"""

from __future__ import annotations

import importlib
import json
import logging
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

STARTED = time.perf_counter()
"""When this process began running the worker, before importing the package's modules (which
`main` does): the start of the row's ``wall_s``."""

if TYPE_CHECKING:
    from envmanip_tamp.bench.runs import RunOutcome, RunSpec

ORPHAN_CHECK_S = 0.5
"""How often (s) the worker checks that its parent is still there."""
EXIT_ORPHANED = 70


def resolve_target(target: str) -> Callable[[RunSpec], RunOutcome]:
    """The function named ``module:function``."""
    module, _, name = target.partition(":")
    if not module or not name:
        raise ValueError(f"not a 'module:function' target: {target!r}")
    return getattr(importlib.import_module(module), name)


def _exit_when_orphaned(parent: int) -> None:
    while True:
        time.sleep(ORPHAN_CHECK_S)
        if os.getppid() != parent:
            os._exit(EXIT_ORPHANED)


def main(argv: list[str]) -> int:
    from envmanip_tamp.atomic import write_atomic
    from envmanip_tamp.bench.runs import RunOutcome, RunSpec, error_message, spec_row

    request_path, result_path = Path(argv[0]), Path(argv[1])
    request = json.loads(request_path.read_text(encoding="utf-8"))
    parent = int(request.get("parent", os.getppid()))
    threading.Thread(target=_exit_when_orphaned, args=(parent,), daemon=True).start()
    logging.basicConfig(
        level=logging.WARNING, format="%(levelname)s: %(name)s: %(message)s", stream=sys.stderr
    )
    spec = RunSpec.from_dict(request["spec"])
    started = time.perf_counter()
    try:
        outcome = resolve_target(request["target"])(spec)
    except Exception as exc:  # the target's crash is the run's row
        logging.getLogger(__name__).debug("run %s raised", spec.label, exc_info=True)
        elapsed = time.perf_counter() - started
        outcome = RunOutcome(
            spec_row(spec, "error", error_message(exc), planning_time_s=elapsed, run_time_s=elapsed)
        )
    outcome = RunOutcome(replace(outcome.row, wall_s=time.perf_counter() - STARTED), outcome.plan_json)
    write_atomic(result_path, outcome.to_json())
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

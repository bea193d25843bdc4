"""Running a sweep: the runs not yet recorded go through an executor, and each row is
recorded as its run ends."""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable, Sequence
from contextlib import closing
from dataclasses import dataclass

from envmanip_tamp.bench.executors import Executor
from envmanip_tamp.bench.results import ResultStore
from envmanip_tamp.bench.runs import RUN_STATUSES, RunRow, RunSpec

log = logging.getLogger(__name__)

RowCallback = Callable[[int, int, RunRow], None]
"""``(runs done, runs to do, the row just recorded)``."""


@dataclass(frozen=True, slots=True)
class SweepSummary:
    """What a sweep did.

    Attributes:
        ran: runs carried out now.
        skipped: runs of the matrix already recorded (``--resume``), not run again.
        statuses: how many of the runs carried out now ended with each status.
        wall_time_s: wall-clock seconds of the sweep.
    """

    ran: int
    skipped: int
    statuses: tuple[tuple[str, int], ...]
    wall_time_s: float

    def describe(self) -> str:
        """``14 runs (12 solved, 2 unsolvable, 0 failed, 0 timeout, 0 error)``."""
        counts = dict(self.statuses)
        parts = ", ".join(f"{counts.get(s, 0)} {s}" for s in RUN_STATUSES)
        return f"{self.ran} run{'s' if self.ran != 1 else ''} ({parts})"


def pending_runs(specs: Sequence[RunSpec], store: ResultStore) -> list[RunSpec]:
    """The runs of ``specs`` that ``store`` has no row for."""
    return [spec for spec in specs if spec.key not in store]


def run_sweep(
    specs: Sequence[RunSpec],
    store: ResultStore,
    executor: Executor,
    *,
    on_row: RowCallback | None = None,
) -> SweepSummary:
    """Carry out the runs of ``specs`` that ``store`` does not hold yet, recording each row
    as soon as its run ends.

    An interrupt (KeyboardInterrupt) propagates after the executor has killed the runs
    still going; the rows recorded until then stay in the store's folder.
    """
    started = time.perf_counter()
    todo = pending_runs(specs, store)
    statuses: Counter[str] = Counter()
    with closing(executor.results(todo)) as outcomes:  # closing it kills the runs still going
        for done, outcome in enumerate(outcomes, 1):
            row = store.add(outcome)
            statuses[row.status] += 1
            log.info(
                "%d/%d %s: %s",
                done,
                len(todo),
                row.label,
                row.status if row.reason is None else f"{row.status} ({row.reason})",
            )
            if on_row is not None:
                on_row(done, len(todo), row)
    return SweepSummary(
        len(todo), len(specs) - len(todo), tuple(sorted(statuses.items())), time.perf_counter() - started
    )

"""Running a sweep: the runs not yet recorded go through an executor, and each row is
completed (the scene's shortest walk, the path efficiency) and recorded as its run ends."""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from contextlib import closing
from dataclasses import dataclass

from envmanip_tamp.bench.executors import Executor
from envmanip_tamp.bench.results import ResultStore
from envmanip_tamp.bench.runs import RUN_STATUSES, RunRow, RunSpec, error_message, with_shortest_walk
from envmanip_tamp.bench.shortest_walk import shortest_walk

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
        """``14 runs (12 solved, 2 unsolvable, 0 timeout, 0 error)``."""
        counts = dict(self.statuses)
        parts = ", ".join(f"{counts.get(s, 0)} {s}" for s in RUN_STATUSES)
        return f"{self.ran} run{'s' if self.ran != 1 else ''} ({parts})"


class ShortestWalks:
    """Each scene's shortest walk with its movables removed (m, or None), computed once on
    first use; a scene whose computation fails gets None (and a logged warning)."""

    def __init__(self, scenes: Mapping[str, object]) -> None:
        self._scenes = dict(scenes)
        self._memo: dict[str, float | None] = {}

    def __call__(self, name: str) -> float | None:
        if name not in self._memo:
            value = None
            scene = self._scenes.get(name)
            if scene is not None:
                try:
                    value = shortest_walk(scene).distance_m
                except Exception as exc:  # noqa: BLE001 - an analysis failing must not stop the sweep
                    log.warning("shortest walk of scene '%s' failed: %s", name, error_message(exc))
            self._memo[name] = value
        return self._memo[name]


def row_label(row: RunRow) -> str:
    return f"{row.scene} {row.strategy} {row.cost} seed {row.seed}"


def pending_runs(specs: Sequence[RunSpec], store: ResultStore) -> list[RunSpec]:
    """The runs of ``specs`` that ``store`` has no row for."""
    return [spec for spec in specs if spec.key not in store]


def run_sweep(
    specs: Sequence[RunSpec],
    store: ResultStore,
    executor: Executor,
    *,
    walks: Callable[[str], float | None],
    on_row: RowCallback | None = None,
) -> SweepSummary:
    """Carry out the runs of ``specs`` that ``store`` does not hold yet, recording each row
    (completed with ``walks(scene)``, the scene's shortest walk) as soon as its run ends.

    An interrupt (KeyboardInterrupt) propagates after the executor has killed the runs
    still going; the rows recorded until then stay in the store's folder.
    """
    started = time.perf_counter()
    todo = pending_runs(specs, store)
    statuses: Counter[str] = Counter()
    with closing(executor.results(todo)) as outcomes:  # closing it kills the runs still going
        for done, outcome in enumerate(outcomes, 1):
            row = store.add(outcome, with_shortest_walk(outcome.row, walks(outcome.row.scene)))
            statuses[row.status] += 1
            log.info(
                "%d/%d %s: %s",
                done,
                len(todo),
                row_label(row),
                row.status if row.reason is None else f"{row.status} ({row.reason})",
            )
            if on_row is not None:
                on_row(done, len(todo), row)
    return SweepSummary(
        len(todo), len(specs) - len(todo), tuple(sorted(statuses.items())), time.perf_counter() - started
    )

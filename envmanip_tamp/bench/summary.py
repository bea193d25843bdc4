"""Statistics over a sweep's rows, for the report's tables and plots (no files, no drawing).

Rows are grouped by scene x strategy x cost. Per group: the runs, the share solved, how
many ended with each status (``unsolvable`` and ``failed`` apart), the planning time of
every run (median, min and max; a run without a plan counts with the time it took to say
so), and over the solved runs the cost, the walking distance, the walk efficiency (walked
over the walks' lower bounds), its worst single walk and the objects displaced.
"""

from __future__ import annotations

import statistics
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from envmanip_tamp.bench.runs import RUN_STATUSES, RunRow


def _ordered(given: Iterable[str], found: Iterable[str]) -> tuple[str, ...]:
    given = tuple(dict.fromkeys(given))
    return given + tuple(sorted(set(found) - set(given)))


@dataclass(frozen=True, slots=True)
class Ordering:
    """The order of scenes, strategies and costs in tables and plots: the sweep's order,
    then any other names found in the rows (rows of an earlier sweep), sorted."""

    scenes: tuple[str, ...]
    strategies: tuple[str, ...]
    costs: tuple[str, ...]

    @classmethod
    def of(
        cls,
        rows: Sequence[RunRow],
        scenes: Iterable[str] = (),
        strategies: Iterable[str] = (),
        costs: Iterable[str] = (),
    ) -> Ordering:
        return cls(
            _ordered(scenes, (r.scene for r in rows)),
            _ordered(strategies, (r.strategy for r in rows)),
            _ordered(costs, (r.cost for r in rows)),
        )

    def group_key(self, row: RunRow) -> tuple[int, int, int]:
        return (self.scenes.index(row.scene), self.strategies.index(row.strategy), self.costs.index(row.cost))


@dataclass(frozen=True, slots=True)
class Spread:
    """Median, minimum and maximum of some values (None when there are none)."""

    median: float | None
    low: float | None
    high: float | None

    @classmethod
    def of(cls, values: Iterable[float | None]) -> Spread:
        xs = [float(v) for v in values if v is not None]
        if not xs:
            return cls(None, None, None)
        return cls(statistics.median(xs), min(xs), max(xs))


@dataclass(frozen=True, slots=True)
class GroupSummary:
    """One scene x strategy x cost of a sweep.

    Attributes:
        scene, movables, strategy, cost: the group.
        runs: its rows; solved: how many are solved.
        statuses: how many rows have each status (statuses in `RUN_STATUSES` order).
        time_s: planning time of every run (s).
        cost_value, walk_distance_m, walk_efficiency: over the solved runs.
        walk_efficiency_max: the worst single walk's ratio of each solved run.
        displaced: the objects displaced by most solved runs (their sequence), or None.
    """

    scene: str
    movables: int
    strategy: str
    cost: str
    runs: int
    solved: int
    statuses: tuple[tuple[str, int], ...]
    time_s: Spread
    cost_value: Spread
    walk_distance_m: Spread
    walk_efficiency: Spread
    walk_efficiency_max: Spread
    displaced: tuple[str, ...] | None

    @property
    def success_rate(self) -> float:
        """Solved runs / runs, 0..1."""
        return self.solved / self.runs if self.runs else 0.0


def summarise(rows: Sequence[RunRow], ordering: Ordering) -> list[GroupSummary]:
    """One summary per scene x strategy x cost present in ``rows``, in ``ordering``."""
    groups: dict[tuple[str, str, str], list[RunRow]] = {}
    for row in sorted(rows, key=lambda r: (ordering.group_key(r), r.seed)):
        groups.setdefault((row.scene, row.strategy, row.cost), []).append(row)
    out = []
    for (scene, strategy, cost), members in groups.items():
        solved = [r for r in members if r.solved]
        counts = Counter(r.status for r in members)
        common = Counter(r.displaced for r in solved).most_common(1)
        out.append(
            GroupSummary(
                scene=scene,
                movables=members[0].movables,
                strategy=strategy,
                cost=cost,
                runs=len(members),
                solved=len(solved),
                statuses=tuple((s, counts[s]) for s in RUN_STATUSES if counts[s]),
                time_s=Spread.of(r.planning_time_s for r in members),
                cost_value=Spread.of(r.cost_value for r in solved),
                walk_distance_m=Spread.of(r.walk_distance_m for r in solved),
                walk_efficiency=Spread.of(r.walk_efficiency for r in solved),
                walk_efficiency_max=Spread.of(r.walk_efficiency_max for r in solved),
                displaced=common[0][0] if common else None,
            )
        )
    return out


@dataclass(frozen=True, slots=True)
class SamplerTotal:
    """Calls and successes of one sampler over every run of a strategy."""

    strategy: str
    sampler: str
    calls: int
    successes: int

    @property
    def success_rate(self) -> float | None:
        return self.successes / self.calls if self.calls else None


def sampler_totals(rows: Sequence[RunRow], ordering: Ordering) -> list[SamplerTotal]:
    """Per strategy (in ``ordering``) and sampler (by name), the calls and successes summed
    over the runs."""
    calls: Counter[tuple[str, str]] = Counter()
    successes: Counter[tuple[str, str]] = Counter()
    for row in rows:
        for name, n in row.sampler_calls:
            calls[(row.strategy, name)] += n
        for name, n in row.sampler_successes:
            successes[(row.strategy, name)] += n
    keys = sorted(calls, key=lambda k: (ordering.strategies.index(k[0]), k[1]))
    return [SamplerTotal(s, name, calls[(s, name)], successes[(s, name)]) for s, name in keys]


def best_rows(rows: Sequence[RunRow], ordering: Ordering) -> dict[str, RunRow]:
    """Per scene (in ``ordering``), its best solved run with a plan file: the lowest cost
    under the first criterion of ``ordering.costs`` that has solved runs, ties broken by
    walking distance, then planning time, then seed."""
    best: dict[str, RunRow] = {}
    for scene in ordering.scenes:
        solved = [r for r in rows if r.scene == scene and r.solved and r.plan_file]
        if not solved:
            continue
        best[scene] = min(
            solved,
            key=lambda r: (
                ordering.costs.index(r.cost),
                r.cost_value or 0.0,
                r.walk_distance_m or 0.0,
                r.planning_time_s or 0.0,
                r.seed,
            ),
        )
    return best

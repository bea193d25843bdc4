"""Statistics over a sweep's rows, for the report's tables and plots (no files, no drawing).

Rows are grouped by scene x strategy x walk planner x cost. Per group: the runs, the share
solved, how many ended with each status (``unsolvable`` and ``failed`` apart), the planning
time of every run (median, min and max; a run without a plan counts with the time it took to
say so), and over the solved runs the cost, the walking distance, the walk efficiency (walked
over the walks' lower bounds), its worst single walk and the objects displaced.

What the tables and plots compare is a *series*: a strategy with a walk planner
(`Ordering.series`). Per series, besides: the samplers' calls and successes, and how the runs
kept their time limits (`TimeLimitSummary`).
"""

from __future__ import annotations

import statistics
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from envmanip_tamp.bench.runs import (
    DEFAULT_WALK_PLANNER,
    RUN_STATUSES,
    TIME_LIMIT_GRACE_S,
    TIME_LIMIT_SLACK,
    RunRow,
)

Series = tuple[str, str]
"""``(strategy, walk planner)``: what the tables and plots compare."""


def _ordered(given: Iterable[str], found: Iterable[str]) -> tuple[str, ...]:
    given = tuple(dict.fromkeys(given))
    return given + tuple(sorted(set(found) - set(given)))


@dataclass(frozen=True, slots=True)
class Ordering:
    """The order of scenes, strategies, walk planners and costs in tables and plots: the
    sweep's order, then any other names found in the rows (rows of an earlier sweep), sorted."""

    scenes: tuple[str, ...]
    strategies: tuple[str, ...]
    costs: tuple[str, ...]
    walk_planners: tuple[str, ...] = (DEFAULT_WALK_PLANNER,)

    @classmethod
    def of(
        cls,
        rows: Sequence[RunRow],
        scenes: Iterable[str] = (),
        strategies: Iterable[str] = (),
        costs: Iterable[str] = (),
        walk_planners: Iterable[str] = (),
    ) -> Ordering:
        found = _ordered(walk_planners, (r.walk_planner for r in rows))
        return cls(
            _ordered(scenes, (r.scene for r in rows)),
            _ordered(strategies, (r.strategy for r in rows)),
            _ordered(costs, (r.cost for r in rows)),
            found or (DEFAULT_WALK_PLANNER,),
        )

    @property
    def shows_walk_planner(self) -> bool:
        """Whether tables and plots name the walk planner: more than one, or not the default."""
        return self.walk_planners != (DEFAULT_WALK_PLANNER,)

    @property
    def series(self) -> tuple[Series, ...]:
        """Every strategy x walk planner, strategies outermost."""
        return tuple((s, w) for s in self.strategies for w in self.walk_planners)

    def series_label(self, strategy: str, walk_planner: str) -> str:
        """``strategy``, or ``strategy/walk planner`` when the walk planner is shown."""
        return f"{strategy}/{walk_planner}" if self.shows_walk_planner else strategy

    def group_key(self, row: RunRow) -> tuple[int, int, int, int]:
        return (
            self.scenes.index(row.scene),
            self.strategies.index(row.strategy),
            self.walk_planners.index(row.walk_planner),
            self.costs.index(row.cost),
        )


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
    """One scene x strategy x walk planner x cost of a sweep.

    Attributes:
        scene, movables, strategy, walk_planner, cost: the group.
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
    walk_planner: str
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
    """One summary per scene x strategy x walk planner x cost present in ``rows``, in
    ``ordering``."""
    groups: dict[tuple[str, str, str, str], list[RunRow]] = {}
    for row in sorted(rows, key=lambda r: (ordering.group_key(r), r.seed)):
        groups.setdefault((row.scene, row.strategy, row.walk_planner, row.cost), []).append(row)
    out = []
    for (scene, strategy, walk_planner, cost), members in groups.items():
        solved = [r for r in members if r.solved]
        counts = Counter(r.status for r in members)
        common = Counter(r.displaced for r in solved).most_common(1)
        out.append(
            GroupSummary(
                scene=scene,
                movables=members[0].movables,
                strategy=strategy,
                walk_planner=walk_planner,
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
    """Calls and successes of one sampler over every run of a strategy and walk planner."""

    strategy: str
    walk_planner: str
    sampler: str
    calls: int
    successes: int

    @property
    def success_rate(self) -> float | None:
        return self.successes / self.calls if self.calls else None


def sampler_totals(rows: Sequence[RunRow], ordering: Ordering) -> list[SamplerTotal]:
    """Per strategy and walk planner (in ``ordering``) and sampler (by name), the calls and
    successes summed over the runs."""
    calls: Counter[tuple[str, str, str]] = Counter()
    successes: Counter[tuple[str, str, str]] = Counter()
    for row in rows:
        for name, n in row.sampler_calls:
            calls[(row.strategy, row.walk_planner, name)] += n
        for name, n in row.sampler_successes:
            successes[(row.strategy, row.walk_planner, name)] += n
    keys = sorted(calls, key=lambda k: (ordering.series.index(k[:2]), k[2]))
    return [SamplerTotal(*key, calls[key], successes[key]) for key in keys]


@dataclass(frozen=True, slots=True)
class TimeLimitSummary:
    """How some runs kept their time limits S (`docs/contract.md` section 1: a run returns within
    S + 5 % + 0.5 s), by the planner's own clock (``planning_time_s``).

    Attributes:
        strategy, walk_planner: the series, or None for every run of the sweep.
        runs: the runs with a planning time.
        worst: the run that came closest to its limit or went farthest past it (None
            without runs).
        over: how many runs went past S + 5 % + 0.5 s.
        wall_overrun_s: the largest ``max(0, wall_s - S)`` (s) of the runs whose process
            reported its wall-clock time (None if none did); it counts the process's start
            and imports, which the planner's clock does not.
    """

    strategy: str | None
    walk_planner: str | None
    runs: int
    worst: RunRow | None
    over: int
    wall_overrun_s: float | None

    @classmethod
    def of(
        cls, rows: Iterable[RunRow], strategy: str | None = None, walk_planner: str | None = None
    ) -> TimeLimitSummary:
        timed = [r for r in rows if r.planning_time_s is not None]
        worst = max(timed, key=lambda r: (r.planning_time_s - r.time_limit_s, r.label), default=None)
        walls = [max(0.0, r.wall_s - r.time_limit_s) for r in timed if r.wall_s is not None]
        return cls(
            strategy,
            walk_planner,
            len(timed),
            worst,
            sum(r.over_time_limit for r in timed),
            max(walls, default=None),
        )

    @property
    def worst_overrun_s(self) -> float | None:
        """The largest ``max(0, planning_time_s - S)`` (s), None without runs."""
        return None if self.worst is None else self.worst.overrun_s

    def describe(self) -> str:
        """``time limit: worst overrun 0.12 s (run SCENE STRATEGY COST seed N), runs over
        S + 5 % + 0.5 s: 0 of 12``."""
        bound = f"S + {100 * TIME_LIMIT_SLACK:g} % + {TIME_LIMIT_GRACE_S:g} s"
        if self.worst is None:
            return f"time limit: no timed run, runs over {bound}: 0"
        return (
            f"time limit: worst overrun {self.worst_overrun_s:.2f} s (run {self.worst.label}), "
            f"runs over {bound}: {self.over} of {self.runs}"
        )


def time_limit_summaries(rows: Sequence[RunRow], ordering: Ordering) -> list[TimeLimitSummary]:
    """One `TimeLimitSummary` per strategy x walk planner with rows, in ``ordering``."""
    out = []
    for strategy, walk_planner in ordering.series:
        members = [r for r in rows if (r.strategy, r.walk_planner) == (strategy, walk_planner)]
        if members:
            out.append(TimeLimitSummary.of(members, strategy, walk_planner))
    return out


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

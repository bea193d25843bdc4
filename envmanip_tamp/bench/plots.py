"""The report's plots, as PNG files (matplotlib's Agg renderer, no display needed).

Each function draws one figure from a sweep's rows and writes it atomically; it returns
False, writing nothing, when the rows hold nothing to draw (no solved run for a cost
plot, no plan for a picture). The plots compare series, each a strategy with a walk planner
(`envmanip_tamp.bench.summary.Ordering.series`), named by the strategy alone when the sweep
has only the default walk planner.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from envmanip_tamp.atomic import atomic_output
from envmanip_tamp.bench.runs import RunRow
from envmanip_tamp.bench.summary import GroupSummary, Ordering, Series

DPI = 110
COST_UNITS = {"distance": "walking distance (m)", "workload": "workload (kg)", "objects": "displacements"}
"""The y-axis label of each cost criterion's plot."""


def _save(figure: Figure, out: Path) -> None:
    figure.tight_layout()
    with atomic_output(out) as tmp:
        figure.savefig(tmp, dpi=DPI, format="png")


def _colours(names: Sequence[str]) -> dict[str, str]:
    cycle = [f"C{i}" for i in range(10)]
    return {name: cycle[i % len(cycle)] for i, name in enumerate(names)}


def _times(rows: Sequence[RunRow]) -> list[float]:
    return [r.planning_time_s for r in rows if r.planning_time_s is not None]


def _of(rows: Sequence[RunRow], series: Series) -> list[RunRow]:
    return [r for r in rows if (r.strategy, r.walk_planner) == series]


def _labels(ordering: Ordering, items: Sequence[RunRow] | Sequence[GroupSummary]) -> dict[Series, str]:
    """The legend label of each series that ``items`` (rows or group summaries) have, in
    ``ordering``."""
    present = {(i.strategy, i.walk_planner) for i in items}
    return {s: ordering.series_label(*s) for s in ordering.series if s in present}


def _legend_title(ordering: Ordering) -> str:
    return "strategy / walk planner" if ordering.shows_walk_planner else "strategy"


def _log_scale_if_wide(ax, values: Sequence[float]) -> None:
    positive = [v for v in values if v > 0]
    if positive and max(positive) / min(positive) > 50:
        ax.set_yscale("log")


def plot_time_per_scene(rows: Sequence[RunRow], ordering: Ordering, out: Path) -> bool:
    """Planning time of every run per scene, one colour per strategy (and walk planner): a
    dot per run, a bar at the median."""
    if not _times(rows):
        return False
    figure = Figure(figsize=(max(6.0, 1.1 * len(ordering.scenes) + 2), 4.0))
    ax = figure.add_subplot()
    labels = _labels(ordering, rows)
    colours = _colours(list(labels.values()))
    width = 0.8 / max(len(labels), 1)
    rng = np.random.default_rng(0)  # jitter only; fixed so the figure is reproducible
    for k, (series, label) in enumerate(labels.items()):
        labelled = False
        mine = _of(rows, series)
        for i, scene in enumerate(ordering.scenes):
            times = _times([r for r in mine if r.scene == scene])
            if not times:
                continue
            x = i - 0.4 + width * (k + 0.5)
            ax.scatter(
                x + rng.uniform(-width / 4, width / 4, len(times)),
                times,
                s=14,
                alpha=0.7,
                color=colours[label],
                label=None if labelled else label,
            )
            labelled = True
            ax.hlines(float(np.median(times)), x - width / 2.5, x + width / 2.5, color=colours[label], lw=2)
    ax.set_xticks(range(len(ordering.scenes)), ordering.scenes, rotation=20, ha="right")
    ax.set_ylabel("planning time (s)")
    ax.set_title("Planning time per scene (every run; bar: median)")
    _log_scale_if_wide(ax, _times(rows))
    ax.legend(title=_legend_title(ordering), fontsize="small")
    ax.grid(axis="y", alpha=0.3)
    _save(figure, out)
    return True


def plot_success_rate(summaries: Sequence[GroupSummary], ordering: Ordering, out: Path) -> bool:
    """Share of solved runs per scene, one bar per strategy (and walk planner) x cost."""
    if not summaries:
        return False
    labels = _labels(ordering, summaries)
    bars_of = [(series, label, cost) for series, label in labels.items() for cost in ordering.costs]
    figure = Figure(figsize=(max(6.0, 1.1 * len(ordering.scenes) + 2), 4.0))
    ax = figure.add_subplot()
    width = 0.8 / len(bars_of)
    by_key = {(g.scene, g.strategy, g.walk_planner, g.cost): g for g in summaries}
    for k, ((strategy, walk_planner), label, cost) in enumerate(bars_of):
        xs, heights = [], []
        for i, scene in enumerate(ordering.scenes):
            g = by_key.get((scene, strategy, walk_planner, cost))
            if g is not None:
                xs.append(i - 0.4 + width * (k + 0.5))
                heights.append(100.0 * g.success_rate)
        bars = ax.bar(xs, heights, width * 0.9, label=f"{label} / {cost}", color=f"C{k % 10}")
        ax.bar_label(bars, fmt="%.0f", fontsize="x-small", padding=1)
    ax.set_xticks(range(len(ordering.scenes)), ordering.scenes, rotation=20, ha="right")
    ax.set_ylim(0, 112)
    ax.set_ylabel("solved runs (%)")
    ax.set_title("Success rate per scene")
    ax.legend(title=f"{_legend_title(ordering)} / cost", fontsize="small")
    ax.grid(axis="y", alpha=0.3)
    _save(figure, out)
    return True


def plot_cost_comparison(summaries: Sequence[GroupSummary], ordering: Ordering, out: Path) -> bool:
    """Median cost of the solved runs per scene and strategy (and walk planner; whiskers: min
    to max), one panel per cost criterion."""
    solved = [g for g in summaries if g.cost_value.median is not None]
    if not solved:
        return False
    costs = [c for c in ordering.costs if any(g.cost == c for g in solved)]
    figure = Figure(figsize=(max(6.0, 1.1 * len(ordering.scenes) + 2), 3.2 * len(costs)))
    labels = _labels(ordering, summaries)
    colours = _colours(list(labels.values()))
    width = 0.8 / max(len(labels), 1)
    by_key = {(g.scene, g.strategy, g.walk_planner, g.cost): g for g in solved}
    for row, cost in enumerate(costs):
        ax = figure.add_subplot(len(costs), 1, row + 1)
        for k, ((strategy, walk_planner), label) in enumerate(labels.items()):
            xs, med, low, high = [], [], [], []
            for i, scene in enumerate(ordering.scenes):
                g = by_key.get((scene, strategy, walk_planner, cost))
                if g is None:
                    continue
                xs.append(i - 0.4 + width * (k + 0.5))
                med.append(g.cost_value.median)
                low.append(g.cost_value.median - g.cost_value.low)
                high.append(g.cost_value.high - g.cost_value.median)
            if xs:
                ax.bar(xs, med, width * 0.9, yerr=[low, high], capsize=3, label=label, color=colours[label])
        ax.set_xticks(
            range(len(ordering.scenes)),
            ordering.scenes if row == len(costs) - 1 else [""] * len(ordering.scenes),
            rotation=20,
            ha="right",
        )
        ax.set_ylabel(COST_UNITS.get(cost, cost))
        ax.set_title(f"Cost of the solved runs, criterion '{cost}'")
        ax.legend(title=_legend_title(ordering), fontsize="small")
        ax.grid(axis="y", alpha=0.3)
    _save(figure, out)
    return True


def plot_time_vs_objects(rows: Sequence[RunRow], ordering: Ordering, out: Path) -> bool:
    """Planning time of every run against the scene's number of movable objects, one colour
    per strategy (and walk planner), one marker per cost; a line through each one's medians."""
    if not _times(rows):
        return False
    figure = Figure(figsize=(6.5, 4.0))
    ax = figure.add_subplot()
    labels = _labels(ordering, rows)
    colours = _colours(list(labels.values()))
    markers = dict(zip(ordering.costs, "os^vDP*X"))
    for series, label in labels.items():
        mine = [r for r in _of(rows, series) if r.planning_time_s is not None]
        for cost in ordering.costs:
            group = [r for r in mine if r.cost == cost]
            if group:
                ax.scatter(
                    [r.movables for r in group],
                    [r.planning_time_s for r in group],
                    s=18,
                    alpha=0.7,
                    color=colours[label],
                    marker=markers.get(cost, "o"),
                    label=f"{label} / {cost}",
                )
        counts = sorted({r.movables for r in mine})
        medians = [np.median(_times([r for r in mine if r.movables == n]) or [math.nan]) for n in counts]
        if counts:
            ax.plot(counts, medians, color=colours[label], lw=1, alpha=0.8)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("movable objects in the scene")
    ax.set_ylabel("planning time (s)")
    ax.set_title("Planning time against the number of movable objects")
    _log_scale_if_wide(ax, _times(rows))
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    _save(figure, out)
    return True


def plot_best_plan(folder: Path, row: RunRow, scene, out: Path) -> bool:
    """The plan of ``row`` (its file in ``folder``) drawn over ``scene``, top-down."""
    from envmanip_tamp.errors import InputError
    from envmanip_tamp.plan.reader import read_plan
    from envmanip_tamp.render import render_top_down

    if row.plan_file is None:
        return False
    try:
        plan = read_plan(folder / row.plan_file)
    except InputError:
        return False
    render_top_down(scene, out, plan=plan, title=f"{row.scene}: the sweep's best plan", dpi=DPI)
    return True

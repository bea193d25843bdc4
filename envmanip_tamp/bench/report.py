"""The sweep's report: ``report.md`` and ``report.html`` with the same tables, and the plots.

The markdown links the PNG files next to it; the HTML file is self-contained (the PNGs
embedded as base64, no script, no external style), so it can be mailed or archived alone.
Tables: per scene x strategy x walk planner x cost (success rate, outcomes, median and
min-max of the planning time, cost, walking distance, walk efficiency and worst walk, objects
displaced), how the runs kept their time limits per strategy (and walk planner), the runs
without a plan and why, and the samplers' calls and successes per strategy. The walk planner
is a column (and part of the plots' series) only when the sweep has another one than the
default lattice.
"""

from __future__ import annotations

import base64
import datetime
import html
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from envmanip_tamp import __version__
from envmanip_tamp.atomic import write_atomic
from envmanip_tamp.bench.plots import (
    plot_best_plan,
    plot_cost_comparison,
    plot_success_rate,
    plot_time_per_scene,
    plot_time_vs_objects,
)
from envmanip_tamp.bench.replays import replay_file, write_best_replay
from envmanip_tamp.bench.runs import RunRow
from envmanip_tamp.bench.summary import (
    GroupSummary,
    Ordering,
    Spread,
    TimeLimitSummary,
    best_rows,
    sampler_totals,
    summarise,
    time_limit_summaries,
)

REPORT_MD = "report.md"
REPORT_HTML = "report.html"
PLOTS = (
    ("time_per_scene.png", "Planning time per scene and strategy"),
    ("success_rate.png", "Success rate"),
    ("cost_comparison.png", "Cost comparison"),
    ("time_vs_objects.png", "Planning time against the number of movable objects"),
)
"""The plot files and their captions."""


@dataclass(frozen=True, slots=True)
class Table:
    """A table of text cells; ``right`` marks the columns aligned right (numbers)."""

    headers: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    right: frozenset[int] = frozenset()

    def markdown(self) -> str:
        def line(cells: Sequence[str]) -> str:
            return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

        rule = ["---:" if i in self.right else "---" for i in range(len(self.headers))]
        return "\n".join([line(self.headers), "| " + " | ".join(rule) + " |", *(line(r) for r in self.rows)])

    def html(self) -> str:
        def cells(tag: str, values: Sequence[str]) -> str:
            return "".join(
                f"<{tag}{' class=num' if i in self.right else ''}>{html.escape(v)}</{tag}>"
                for i, v in enumerate(values)
            )

        body = "\n".join(f"<tr>{cells('td', r)}</tr>" for r in self.rows)
        head = f"<thead><tr>{cells('th', self.headers)}</tr></thead>"
        return f"<table>\n{head}\n<tbody>\n{body}\n</tbody>\n</table>"


def _number(value: float | None, digits: int = 2) -> str:
    return "" if value is None else f"{value:.{digits}f}"


def _range(spread: Spread, digits: int = 2) -> str:
    if spread.low is None or spread.high is None or spread.low == spread.high:
        return ""
    return f"{spread.low:.{digits}f}–{spread.high:.{digits}f}"


def _outcomes(g: GroupSummary) -> str:
    return ", ".join(f"{n} {status}" for status, n in g.statuses)


def _with_walk_planner(table: Table, walk_planners: Sequence[str] | None, after: str = "strategy") -> Table:
    """``table`` with a ``walk planner`` column after the column ``after``, holding
    ``walk_planners`` (one per line); ``table`` itself when they are None."""
    if walk_planners is None:
        return table
    at = table.headers.index(after) + 1
    return Table(
        (*table.headers[:at], "walk planner", *table.headers[at:]),
        tuple((*r[:at], w, *r[at:]) for r, w in zip(table.rows, walk_planners, strict=True)),
        frozenset(i + (i >= at) for i in table.right),
    )


def results_table(summaries: Sequence[GroupSummary], show_walk_planner: bool = False) -> Table:
    """The main table: one line per scene x strategy x walk planner x cost (the walk planner
    column only with ``show_walk_planner``)."""
    headers = (
        "scene",
        "objects",
        "strategy",
        "cost",
        "runs",
        "solved",
        "outcomes",
        "time median (s)",
        "time min–max (s)",
        "cost median",
        "cost min–max",
        "walk (m)",
        "walk efficiency",
        "worst walk",
        "displaced",
    )
    rows = []
    for g in summaries:
        displaced = "" if g.displaced is None else (", ".join(g.displaced) or "nothing")
        rows.append(
            (
                g.scene,
                str(g.movables),
                g.strategy,
                g.cost,
                str(g.runs),
                f"{100 * g.success_rate:.0f} %",
                _outcomes(g),
                _number(g.time_s.median),
                _range(g.time_s),
                _number(g.cost_value.median),
                _range(g.cost_value),
                _number(g.walk_distance_m.median),
                _number(g.walk_efficiency.median),
                _number(g.walk_efficiency_max.high),
                displaced,
            )
        )
    table = Table(headers, tuple(rows), frozenset({1, 4, 5, 7, 8, 9, 10, 11, 12, 13}))
    return _with_walk_planner(table, [g.walk_planner for g in summaries] if show_walk_planner else None)


def unsolved_table(rows: Sequence[RunRow], ordering: Ordering) -> Table:
    """The runs without a plan: status and reason."""
    unsolved = sorted((r for r in rows if not r.solved), key=lambda r: (ordering.group_key(r), r.seed))
    table = Table(
        ("scene", "strategy", "cost", "seed", "status", "time (s)", "reason"),
        tuple(
            (r.scene, r.strategy, r.cost, str(r.seed), r.status, _number(r.planning_time_s), r.reason or "")
            for r in unsolved
        ),
        frozenset({3, 5}),
    )
    walk = [r.walk_planner for r in unsolved] if ordering.shows_walk_planner else None
    return _with_walk_planner(table, walk)


def sampler_table(rows: Sequence[RunRow], ordering: Ordering) -> Table:
    """Calls and successes per strategy (and walk planner) and sampler, summed over the runs."""
    totals = sampler_totals(rows, ordering)
    lines = []
    for t in totals:
        rate = "" if t.success_rate is None else f"{100 * t.success_rate:.0f} %"
        lines.append((t.strategy, t.sampler, str(t.calls), str(t.successes), rate))
    table = Table(
        ("strategy", "sampler", "calls", "successes", "success rate"), tuple(lines), frozenset({2, 3, 4})
    )
    walk = [t.walk_planner for t in totals] if ordering.shows_walk_planner else None
    return _with_walk_planner(table, walk)


def time_limit_table(rows: Sequence[RunRow], ordering: Ordering) -> Table:
    """Per strategy (and walk planner): the worst overrun of the planner's clock past the time
    limit and its run, the runs past S + 5 % + 0.5 s, and the worst wall-clock overrun."""
    summaries = time_limit_summaries(rows, ordering)
    lines = []
    for t in summaries:
        worst = "" if t.worst is None else f"{t.worst.scene} {t.worst.cost} seed {t.worst.seed}"
        lines.append(
            (
                t.strategy or "",
                str(t.runs),
                _number(t.worst_overrun_s),
                worst,
                str(t.over),
                _number(t.wall_overrun_s),
            )
        )
    table = Table(
        (
            "strategy",
            "runs",
            "worst overrun (s)",
            "worst run",
            "runs over S + 5 % + 0.5 s",
            "worst wall-clock overrun (s)",
        ),
        tuple(lines),
        frozenset({1, 2, 4, 5}),
    )
    walk = [t.walk_planner or "" for t in summaries] if ordering.shows_walk_planner else None
    return _with_walk_planner(table, walk)


@dataclass(frozen=True, slots=True)
class Picture:
    """A picture of the report: its file (in the report's folder) and caption, and the file of
    its 3-D replay (an HTML page beside the report) if it has one."""

    file: str
    caption: str
    replay: str | None = None


def write_report(
    folder: Path | str,
    rows: Sequence[RunRow],
    scenes: Mapping[str, object],
    ordering: Ordering,
    *,
    command: str | None = None,
) -> list[Path]:
    """Write the plots, ``report.md`` and ``report.html`` into ``folder``; returns the files
    written (the two reports first).

    Args:
        rows: every row of the sweep.
        scenes: the loaded scenes by name (for the best-plan pictures; others are skipped).
        ordering: the order of scenes, strategies and costs.
        command: the command line that made the sweep, quoted in the report.
    """
    folder = Path(folder)
    summaries = summarise(rows, ordering)
    figures: list[Picture] = []
    drawn = {
        "time_per_scene.png": lambda out: plot_time_per_scene(rows, ordering, out),
        "success_rate.png": lambda out: plot_success_rate(summaries, ordering, out),
        "cost_comparison.png": lambda out: plot_cost_comparison(summaries, ordering, out),
        "time_vs_objects.png": lambda out: plot_time_vs_objects(rows, ordering, out),
    }
    for name, caption in PLOTS:
        if drawn[name](folder / name):
            figures.append(Picture(name, caption))
    pictures: list[Picture] = []
    for scene, row in best_rows(rows, ordering).items():
        if scene in scenes:
            name = f"best_{scene}.png"
            if plot_best_plan(folder, row, scenes[scene], folder / name):
                replay = replay_file(scene)
                replayed = write_best_replay(folder, row, scenes[scene], folder / replay)
                pictures.append(
                    Picture(
                        name,
                        f"{scene}: {ordering.series_label(row.strategy, row.walk_planner)}, cost {row.cost}, "
                        f"seed {row.seed}, displaced {', '.join(row.displaced) or 'nothing'}",
                        replay if replayed else None,
                    )
                )
    tables = Tables(
        results_table(summaries, ordering.shows_walk_planner),
        time_limit_table(rows, ordering),
        unsolved_table(rows, ordering),
        sampler_table(rows, ordering),
    )
    summary = _summary_line(rows, ordering)
    time_limit = TimeLimitSummary.of(rows).describe()
    write_atomic(folder / REPORT_MD, _markdown(summary, time_limit, command, tables, figures, pictures))
    write_atomic(
        folder / REPORT_HTML, _html(folder, summary, time_limit, command, tables, figures, pictures)
    )
    replays = [folder / p.replay for p in pictures if p.replay is not None]
    return [folder / REPORT_MD, folder / REPORT_HTML, *(folder / f.file for f in figures + pictures), *replays]


@dataclass(frozen=True, slots=True)
class Tables:
    """The report's tables."""

    results: Table
    time_limit: Table
    unsolved: Table
    samplers: Table

    @property
    def results_title(self) -> str:
        if "walk planner" in self.results.headers:
            return "Results per scene, strategy, walk planner and cost"
        return "Results per scene, strategy and cost"


def _summary_line(rows: Sequence[RunRow], ordering: Ordering) -> str:
    seeds = len({r.seed for r in rows})
    when = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    walk = f"{len(ordering.walk_planners)} walk planners x " if ordering.shows_walk_planner else ""
    return (
        f"{len(rows)} runs: {len(ordering.scenes)} scenes x {len(ordering.strategies)} strategies x "
        f"{walk}{len(ordering.costs)} costs x {seeds} seeds; envmanip-tamp {__version__}, "
        f"{os.cpu_count()} CPUs, {when}."
    )


NOTES = (
    (
        "time",
        ("the planner's wall-clock time of every run from when it began reading its inputs, a run "
        "without a plan included"),
    ),
    ("cost", "the plan's cost under its criterion, over the solved runs"),
    ("walk", "the distance walked, approaches and carrying included (median of the solved runs)"),
    (
        "outcomes",
        "how many runs ended with each status: unsolvable is proven, failed gave up without a proof",
    ),
    (
        "walk efficiency",
        (
            "the distance walked divided by the summed lower bounds of the plan's walks, each the "
            "shortest path of the robot's inscribed disc between the walk's end poses among the objects "
            "where they stand then (median of the solved runs; 1 means every walk is a shortest one)"
        ),
    ),
    (
        "worst walk",
        ("the largest ratio of a single walk's walked length to its bound, walks whose bound is under "
        "5 cm left out (the worst of the solved runs)"),
    ),
    ("displaced", "the objects displaced by most solved runs, in order"),
)
"""What the main table's columns mean: (column, meaning)."""

TIME_LIMIT_NOTES = (
    (
        "worst overrun",
        ("the largest max(0, planning time - time limit S) by the planner's own clock, and its run "
        "(the run closest to its limit when none went past it)"),
    ),
    (
        "runs over S + 5 % + 0.5 s",
        ("the runs that broke the time-limit rule by the planner's clock (a run killed 30 s past its "
        "limit, a timeout row, counts)"),
    ),
    (
        "worst wall-clock overrun",
        ("the largest max(0, wall_s - S), wall_s the run's time as its process saw it, from the "
        "process's start (the package's imports included, which the planner's clock leaves out) "
        "to its result"),
    ),
)
"""What the time-limit table's columns mean: (column, meaning)."""


def _markdown(
    summary: str,
    time_limit: str,
    command: str | None,
    tables: Tables,
    figures: list[Picture],
    pictures: list[Picture],
) -> str:
    parts = ["# Benchmark report", "", summary]
    if command:
        parts += ["", f"Made by `{command}`"]
    parts += ["", f"## {tables.results_title}", "", tables.results.markdown(), ""]
    parts += [f"- *{term}*: {meaning}" for term, meaning in NOTES] + [""]
    parts += ["## Time limit", "", f"{time_limit}.", "", tables.time_limit.markdown(), ""]
    parts += [f"- *{term}*: {meaning}" for term, meaning in TIME_LIMIT_NOTES] + [""]
    if tables.unsolved.rows:
        parts += ["## Runs without a plan", "", tables.unsolved.markdown(), ""]
    if tables.samplers.rows:
        parts += ["## Sampler calls and successes", "", tables.samplers.markdown(), ""]
    if figures:
        parts += ["## Plots", ""]
        parts += [f"![{f.caption}]({f.file})\n" for f in figures]
    if pictures:
        parts += ["## Best plan per scene", ""]
        parts += [f"![{f.caption}]({f.file})\n\n{f.caption}{_replay_link_md(f)}\n" for f in pictures]
    return "\n".join(parts).rstrip() + "\n"


STYLE = """body{font-family:sans-serif;margin:2em;max-width:80em}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}
th,td{border:1px solid #bbb;padding:0.25em 0.5em;text-align:left}
th{background:#eee}td.num,th.num{text-align:right}
figure{margin:1em 0}img{max-width:100%}figcaption{font-size:0.9em;color:#444}
code{background:#f4f4f4;padding:0 0.2em}"""


def _html_notes(notes: Sequence[tuple[str, str]]) -> str:
    items = "\n".join(f"<li><em>{html.escape(t)}</em>: {html.escape(m)}</li>" for t, m in notes)
    return f"<ul>\n{items}\n</ul>"


def _replay_link_md(figure: Picture) -> str:
    return f" ([3-D replay]({figure.replay}))" if figure.replay else ""


def _embedded(folder: Path, figure: Picture) -> str:
    data = base64.b64encode((folder / figure.file).read_bytes()).decode("ascii")
    caption = html.escape(figure.caption)
    link = (f' (<a href="{html.escape(figure.replay)}">3-D replay</a>: play the plan in the browser)'
            if figure.replay else "")
    return (
        f'<figure><img alt="{caption}" src="data:image/png;base64,{data}">'
        f"<figcaption>{caption}{link}</figcaption></figure>"
    )


def _html(
    folder: Path,
    summary: str,
    time_limit: str,
    command: str | None,
    tables: Tables,
    figures: list[Picture],
    pictures: list[Picture],
) -> str:
    e = html.escape
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        "<title>Benchmark report</title>",
        f"<style>{STYLE}</style></head><body>",
        "<h1>Benchmark report</h1>",
        f"<p>{e(summary)}</p>",
    ]
    if command:
        parts.append(f"<p>Made by <code>{e(command)}</code></p>")
    parts += [
        f"<h2>{e(tables.results_title)}</h2>",
        tables.results.html(),
        _html_notes(NOTES),
        "<h2>Time limit</h2>",
        f"<p>{e(time_limit)}.</p>",
        tables.time_limit.html(),
        _html_notes(TIME_LIMIT_NOTES),
    ]
    if tables.unsolved.rows:
        parts += ["<h2>Runs without a plan</h2>", tables.unsolved.html()]
    if tables.samplers.rows:
        parts += ["<h2>Sampler calls and successes</h2>", tables.samplers.html()]
    if figures:
        parts += ["<h2>Plots</h2>", *(_embedded(folder, f) for f in figures)]
    if pictures:
        parts += ["<h2>Best plan per scene</h2>", *(_embedded(folder, f) for f in pictures)]
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"

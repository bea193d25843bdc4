"""A sweep's results on disk: ``results.json``, ``results.csv`` and the plans, kept current.

Each finished run is added at once: its plan (if any) is written to
``plans/SCENE.STRATEGY.WALK_PLANNER.COST.seedN.json``, then both tables are rewritten whole,
each atomically (`envmanip_tamp.atomic`). So at any moment, an interrupt or a crash included,
the folder holds every run finished so far and no half-written file. A sweep killed outright
(SIGKILL) may leave a write's hidden temporary file (``.results.csv.<hex>.tmp.csv``); resuming
removes them (`ResultStore.open`: one sweep writes a folder at a time). ``results.json`` is
the record ``--resume`` reads back; ``results.csv`` holds the same rows for spreadsheets,
with one column per sampler for calls (``calls.NAME``) and for successes
(``successes.NAME``), the displaced objects separated by ``;``, and the time-limit overrun
(``overrun_s``, derived from the planning time and the limit).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

from envmanip_tamp.atomic import remove_stale_temporaries, write_atomic
from envmanip_tamp.bench.runs import RunKey, RunOutcome, RunRow
from envmanip_tamp.errors import InputError

RESULTS_FORMAT = "envmanip-bench/1"
RESULTS_JSON = "results.json"
RESULTS_CSV = "results.csv"
PLANS = "plans"
CSV_COLUMNS = (
    "scene",
    "scene_file",
    "movables",
    "strategy",
    "walk_planner",
    "cost",
    "seed",
    "status",
    "reason",
    "planning_time_s",
    "run_time_s",
    "wall_s",
    "overrun_s",
    "cost_value",
    "walk_distance_m",
    "workload",
    "displaced_count",
    "displaced",
    "walk_bound_m",
    "walk_efficiency",
    "walk_efficiency_max",
    "time_limit_s",
    "plan_file",
)
"""The CSV's leading columns; the per-sampler ones follow, sorted by sampler name."""


def plan_file_name(key: RunKey) -> str:
    """The plan's path within the sweep's folder (scene, strategy, walk planner and cost names
    are file-safe)."""
    scene, strategy, walk_planner, cost, seed = key
    return f"{PLANS}/{scene}.{strategy}.{walk_planner}.{cost}.seed{seed}.json"


class ResultStore:
    """The rows of a sweep, in the order the runs finished, mirrored to its folder."""

    def __init__(self, folder: Path | str, rows: Iterable[RunRow] = ()) -> None:
        self.folder = Path(folder)
        self._rows: dict[RunKey, RunRow] = {row.key: row for row in rows}

    @classmethod
    def open(cls, folder: Path | str, *, resume: bool) -> ResultStore:
        """The store of ``folder``: with ``resume``, the rows of its ``results.json`` (none if
        it has none); without, an empty one, and the folder must not hold results yet.

        Raises:
            InputError: results exist and ``resume`` is off, or they cannot be read.
        """
        folder = Path(folder)
        path = folder / RESULTS_JSON
        if not resume:
            if path.exists():
                raise InputError.at(
                    path,
                    "holds the results of an earlier sweep",
                    expected="--resume to continue it, or a new folder",
                )
            return cls(folder)
        remove_leftovers(folder)
        if not path.exists():
            return cls(folder)
        return cls(folder, read_rows(path))

    @property
    def rows(self) -> tuple[RunRow, ...]:
        return tuple(self._rows.values())

    def __contains__(self, key: RunKey) -> bool:
        return key in self._rows

    def add(self, outcome: RunOutcome, row: RunRow | None = None) -> RunRow:
        """Record a finished run: its plan file, then both tables. ``row`` replaces the
        outcome's row (completed by the caller). Returns the row as recorded."""
        row = row or outcome.row
        if outcome.plan_json is not None:
            name = plan_file_name(row.key)
            (self.folder / PLANS).mkdir(exist_ok=True)
            write_atomic(self.folder / name, outcome.plan_json)
            row = replace(row, plan_file=name)
        self._rows[row.key] = row
        self.write()
        return row

    def write(self) -> None:
        """Rewrite ``results.json`` and ``results.csv`` (each atomically)."""
        rows = self.rows
        payload = {"format": RESULTS_FORMAT, "rows": [r.to_dict() for r in rows]}
        write_atomic(self.folder / RESULTS_JSON, json.dumps(payload, indent=1) + "\n")
        write_atomic(self.folder / RESULTS_CSV, rows_to_csv(rows))


def remove_leftovers(folder: Path) -> int:
    """Remove the temporary files that a sweep killed while writing left in ``folder``: those of
    its tables and of its plans, however young (the sweep that resumes is the folder's only
    writer). Returns how many were removed."""
    removed = sum(remove_stale_temporaries(folder / name, older_than_s=-1.0) for name in (RESULTS_JSON, RESULTS_CSV))
    plans = folder / PLANS
    for temp in plans.glob(".*.json.*.tmp.json") if plans.is_dir() else ():  # `write_atomic`'s names
        with contextlib.suppress(OSError):
            temp.unlink()
            removed += 1
    return removed


def read_rows(path: Path) -> list[RunRow]:
    """The rows of a ``results.json``.

    Raises:
        InputError: the file is unreadable, not JSON, of another format, or a row is bad.
    """
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError.at(
            path, f"cannot read: {exc}", expected="a results file of envmanip bench"
        ) from None
    except json.JSONDecodeError as exc:
        raise InputError.at(
            path,
            f"JSON syntax error: {exc.msg}",
            line=exc.lineno,
            expected="a results file of envmanip bench",
        ) from None
    if (
        not isinstance(data, dict)
        or data.get("format") != RESULTS_FORMAT
        or not isinstance(data.get("rows"), list)
    ):
        raise InputError.at(
            path, "not a results file", expected=f"format {RESULTS_FORMAT} with a list of rows"
        )
    rows = []
    for i, item in enumerate(data["rows"]):
        try:
            rows.append(RunRow.from_dict(item))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError.at(
                path, f"bad row: {exc}", field=f"rows[{i}]", expected="a row as envmanip bench writes it"
            ) from None
    return rows


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(round(value, 6))
    return str(value)


def rows_to_csv(rows: Iterable[RunRow]) -> str:
    """The rows as CSV text, a header line first."""
    rows = list(rows)
    samplers = sorted({name for r in rows for name, _ in r.sampler_calls + r.sampler_successes})
    header = [*CSV_COLUMNS, *(f"calls.{s}" for s in samplers), *(f"successes.{s}" for s in samplers)]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    for r in rows:
        values = r.to_dict()
        values["displaced_count"] = len(r.displaced)
        values["displaced"] = ";".join(r.displaced)
        calls, successes = dict(r.sampler_calls), dict(r.sampler_successes)
        line = [_cell(values[c]) for c in CSV_COLUMNS]
        line += [_cell(calls.get(s)) for s in samplers] + [_cell(successes.get(s)) for s in samplers]
        writer.writerow(line)
    return out.getvalue()

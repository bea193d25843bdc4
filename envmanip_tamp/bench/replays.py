"""The 3-D replay of a sweep's best plan per scene, written beside ``report.html``.

`write_best_replay` reads the plan file of a row (kept in the sweep's folder) and writes its
offline HTML replay (`envmanip_tamp.render.html_replay`); the report links it. A replay that
cannot be made (the plan file unreadable, a robot model the viewer cannot load) is logged and
left out: it never stops the report.
"""

from __future__ import annotations

import logging
from pathlib import Path

from envmanip_tamp.bench.runs import RunRow
from envmanip_tamp.errors import EnvmanipError

log = logging.getLogger(__name__)


def replay_file(scene: str) -> str:
    """The replay's file name in the report folder: ``best_SCENE.html``."""
    return f"best_{scene}.html"


def write_best_replay(folder: Path, row: RunRow, scene, out: Path) -> bool:
    """Write the replay of ``row``'s plan (its file in ``folder``) in ``scene`` to ``out``;
    False (and nothing written) if the row has no plan or the replay cannot be made."""
    from envmanip_tamp.plan.reader import read_plan
    from envmanip_tamp.render.html_replay import render_html

    if row.plan_file is None:
        return False
    try:
        render_html(scene, out, plan=read_plan(folder / row.plan_file))
    except (EnvmanipError, OSError, ValueError) as exc:
        log.warning("no 3-D replay of the best plan of %s: %s", row.scene, exc)
        return False
    return True

"""A fast common path (issue 13, item 6): ``envmanip --help``, ``envmanip check`` and argument
errors import none of the heavy backends, and the light name registries the command line's
choices come from agree with the implementations they name.

Start-up time itself is measured in ``benchmarks/test_bench_startup.py``, not asserted here.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from tests.conftest import DOMAIN, SCENES

HEAVY = ("pinocchio", "pybullet", "ompl", "fcl", "scipy", "matplotlib", "networkx")
"""Top-level modules that only planning, rendering and benchmarking may import."""

_PROBE = textwrap.dedent("""
    import contextlib, io, json, sys
    from envmanip_tamp.cli import build_parser, main

    def run(argv):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = main(argv)
            except SystemExit as stop:
                status = stop.code
        return status, out.getvalue(), err.getvalue()

    build_parser().format_help()
    results = [run(json.loads(argv)) for argv in sys.argv[2:]]
    heavy = sorted({name.split(".")[0] for name in sys.modules} & set(json.loads(sys.argv[1])))
    print(json.dumps({"results": results, "heavy": heavy}))
""")


def _probe(*argvs: list[str]) -> dict:
    """Run the command lines ``argvs`` in one fresh interpreter; what they returned and which
    heavy modules were imported by the end."""
    done = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(HEAVY), *map(json.dumps, argvs)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


@pytest.mark.parametrize("argv", [
    ["--help"],
    ["solve", "--help"],
    ["bench", "--help"],
    ["--version"],
    ["check", str(DOMAIN), str(SCENES / "paper_lab.yaml")],
    ["solve", str(DOMAIN), str(SCENES / "paper_lab.yaml"), "--strategy", "no-such-strategy"],
    ["solve", str(DOMAIN), str(SCENES / "paper_lab.yaml"), "--walk-planner", "no-such-planner"],
    ["bench", str(DOMAIN), str(SCENES / "paper_lab.yaml"), "--executor", "nowhere", "-o", "out"],
    ["solve"],
], ids=lambda argv: " ".join(a.rsplit("/", 1)[-1] for a in argv))
def test_help_check_and_argument_errors_import_no_heavy_backend(argv):
    probe = _probe(argv)
    [(status, out, err)] = probe["results"]
    assert status in (0, 2), err
    assert "Traceback" not in err
    if argv[0] == "check":
        assert status == 0 and out.startswith("ok: domain 'envmanip'"), err
    assert probe["heavy"] == [], f"{' '.join(argv)} imported {probe['heavy']}"


def test_the_walk_planner_names_are_the_planners_the_sampler_knows():
    from envmanip_tamp.backends.ompl_planning import SE2_PLANNERS
    from envmanip_tamp.samplers import walking_path
    from envmanip_tamp.samplers.walk_planner_names import LATTICE, SE2_PLANNER_NAMES, WALK_PLANNERS

    assert tuple(sorted(SE2_PLANNERS)) == SE2_PLANNER_NAMES
    assert WALK_PLANNERS == (LATTICE, *SE2_PLANNER_NAMES) == walking_path.walk_planners()
    assert walking_path.LATTICE == LATTICE


def test_every_registered_strategy_imports_to_a_function():
    from envmanip_tamp.strategies.backtrack import solve_backtrack
    from envmanip_tamp.strategies.registry import STRATEGIES, strategy
    from envmanip_tamp.strategies.task_graph import solve_task_graph

    assert list(STRATEGIES) == ["task-graph", "backtrack"]
    assert strategy("task-graph") is solve_task_graph
    assert strategy("backtrack") is solve_backtrack
    with pytest.raises(KeyError, match="unknown strategy 'astar'; known: task-graph, backtrack"):
        strategy("astar")

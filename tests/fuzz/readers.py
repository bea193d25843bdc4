"""The three readers as the command line calls them, fed corrupted bytes, and the property
each run must have: it returns, or raises `InputError` whose problems are one line each,
within `CASE_TIME_LIMIT_S`. Any other exception propagates and fails the test."""

from __future__ import annotations

import atexit
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from envmanip_tamp.errors import InputError
from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.plan.reader import read_plan

REPO = Path(__file__).resolve().parents[2]
DOMAIN = REPO / "domains" / "envmanip.pddl"
SCENES = tuple(sorted((REPO / "scenes").glob("*.yaml")))
PLAN = Path(__file__).resolve().parent / "fixtures" / "paper_lab.plan.json"
"""Written by ``envmanip solve domains/envmanip.pddl scenes/paper_lab.yaml -o PLAN``."""

CASE_TIME_LIMIT_S = 10.0
"""Wall-clock seconds one corrupted file may take to be read or rejected."""

_WORK = Path(tempfile.mkdtemp(prefix="envmanip-fuzz-"))
atexit.register(shutil.rmtree, _WORK, ignore_errors=True)


def _write(name: str, data: bytes) -> Path:
    """``data`` as ``name`` in a ``domains/`` folder of the fuzzing's own."""
    folder = _WORK / "domains"
    folder.mkdir(exist_ok=True)
    path = folder / name
    path.write_bytes(data)
    return path


def read_scene(data: bytes) -> None:
    """`envmanip check` on the shipped domain and ``data`` as the scene."""
    load_inputs(DOMAIN, _write("scene.yaml", data))


def read_domain(data: bytes) -> None:
    """`envmanip check` on ``data`` as the domain and the shipped ``paper_lab`` scene."""
    load_inputs(_write("fuzzed.pddl", data), REPO / "scenes" / "paper_lab.yaml")


def read_plan_bytes(data: bytes) -> None:
    """The plan reader of `envmanip validate` and `envmanip render --plan` on ``data``."""
    read_plan(_write("plan.json", data))


def assert_clean(reader: Callable[[bytes], None], data: bytes) -> None:
    """``reader(data)`` returns or raises an `InputError` of one-line problems, in time."""
    started = time.perf_counter()
    try:
        reader(data)
    except InputError as error:
        for problem in error.problems:
            text = str(problem)
            assert "\n" not in text and "\r" not in text, f"a problem of more than one line: {text!r}"
            assert problem.file and problem.what, f"a problem naming no file or nothing wrong: {text!r}"
    elapsed = time.perf_counter() - started
    assert elapsed < CASE_TIME_LIMIT_S, f"took {elapsed:.1f} s"

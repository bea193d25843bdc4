"""Scenes and plans of tests/fixtures for the plan tests, loaded without the domain parser."""

from __future__ import annotations

from pathlib import Path

import pytest

from envmanip_tamp.plan.reader import read_plan
from envmanip_tamp.world.scene import Scene, load_scene

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"
GEOMETRY = Path(__file__).resolve().parent.parent.parent / "geometry"
TYPES = frozenset({"chair", "trash_box", "box", "table"})


def fixture_scene(name: str) -> Scene:
    return load_scene(
        FIXTURES / "scenes" / f"{name}.yaml", movable_types=TYPES, geometry_roots=(GEOMETRY.resolve(),)
    )


@pytest.fixture(scope="session")
def doorway() -> Scene:
    return fixture_scene("doorway")


@pytest.fixture(scope="session")
def clutter() -> Scene:
    return fixture_scene("clutter")


@pytest.fixture(scope="session")
def doorway_plan():
    return read_plan(FIXTURES / "plans" / "doorway_solved.json")

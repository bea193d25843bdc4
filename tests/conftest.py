"""Shared fixtures: the repository's folders and loaders of the shipped inputs."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOMAIN = REPO / "domains" / "envmanip.pddl"
GEOMETRY = REPO / "geometry"
SCENES = REPO / "scenes"
BUILTIN_TYPES = frozenset({"chair", "trash_box", "box", "table"})


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def shipped_domain():
    from envmanip_tamp.symbolic import parse_domain

    return parse_domain(DOMAIN)

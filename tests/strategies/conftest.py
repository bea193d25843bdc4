"""Fixtures of the strategy tests."""

from __future__ import annotations

import pytest

from envmanip_tamp.inputs import load_inputs
from envmanip_tamp.strategies.context import PlanningContext
from tests.conftest import DOMAIN, SCENES


@pytest.fixture()
def doorway():
    """A planning context of ``doorway_chair.yaml`` with the shipped domain (a fresh one per
    test: tests may set its ``check_plan``)."""
    inputs = load_inputs(DOMAIN, SCENES / "doorway_chair.yaml")
    ctx = PlanningContext.build(inputs.scene, seed=0, domain=inputs.domain)
    yield ctx


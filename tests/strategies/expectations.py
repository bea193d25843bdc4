"""The catalogue's expectations (tests/catalogue.yaml) as one check, shared by the
end-to-end solve tests of every strategy."""

from __future__ import annotations

import pytest
import yaml

from envmanip_tamp.validation import validate_plan
from envmanip_tamp.world.footprint import Footprint, overlaps
from envmanip_tamp.world.shapes import Pose2D
from tests.conftest import REPO

CATALOGUE = {e["scene"]: e for e in yaml.safe_load((REPO / "tests" / "catalogue.yaml").read_text())["scenes"]}

SOLVE_CASES = (("paper_lab.yaml", "distance"), ("paper_lab.yaml", "workload"), ("free_walk.yaml", "distance"),
               ("doorway_chair.yaml", "distance"), ("future_blocking.yaml", "distance"),
               ("non_monotone.yaml", "distance"), ("two_routes.yaml", "distance"))
"""The end-to-end solves of the catalogue: (scene, cost)."""
DEFAULT_SOLVES = (("paper_lab.yaml", "distance"),)
"""Those of `SOLVE_CASES` in the default suite (the paper's scene, by each strategy); the others
are marked ``slow`` (`.ci/run` runs them as its second step)."""


def solve_cases(strategy: str) -> list:
    """The `SOLVE_CASES` the catalogue says ``strategy`` solves, as ``pytest.param`` values
    ``(scene, cost)`` with ids ``scene-cost``, those not in `DEFAULT_SOLVES` marked ``slow``."""
    return [pytest.param(scene, cost, id=f"{scene[:-5]}-{cost}",
                         marks=() if (scene, cost) in DEFAULT_SOLVES else pytest.mark.slow)
            for scene, cost in SOLVE_CASES if CATALOGUE[scene]["strategies"][strategy] == "solved"]


def assert_catalogued_answer(plan, inputs, scene: str, cost: str) -> None:
    """``plan`` (as read back from its JSON) is solved, displaces what the catalogue expects
    under ``cost`` (set, order, count), leaves no object on a forbidden place, and passes
    validation."""
    entry = CATALOGUE[scene]
    assert plan.status == "solved", plan.reason
    expected = entry["expected"][cost]
    assert set(plan.displaced) == set(expected["displaced_set"])
    if "displaced_order" in expected:
        assert list(plan.displaced) == expected["displaced_order"]
    if "max_displacements" in expected:
        assert len(plan.displaced) <= expected["max_displacements"]
    assert validate_plan(plan, inputs.scene) is None
    for name, boxes in entry.get("forbidden_final", {}).items():
        final = plan.final_object_poses().get(name)
        if final is None:
            continue
        footprint = inputs.scene.movable_named(name).footprint(Pose2D(*final))
        for xmin, ymin, xmax, ymax in boxes:
            box = Footprint.rectangle(Pose2D((xmin + xmax) / 2, (ymin + ymax) / 2, 0.0), xmax - xmin, ymax - ymin)
            assert not overlaps(footprint, box), (name, final)

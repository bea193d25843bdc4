"""A new object type is added by a domain file and a geometry file only (no Python):
a temporary project folder with a `stool` type loads, checks and renders."""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import pytest

from envmanip_tamp.cli import main
from envmanip_tamp.errors import InputError
from envmanip_tamp.inputs import load_inputs
from tests.conftest import DOMAIN

STOOL_DOMAIN = """\
; envmanip with stools: pass this file as DOMAIN.
(define (domain envmanip-stool)
  (:include "envmanip.pddl")
  (:types stool - movable))
"""

STOOL_GEOMETRY = """\
format: envmanip-object/1
type: stool
description: a round stool, lifted by its seat rim
shape: cylinder
radius: 0.18
height: 0.45
mass: 3.0
manipulation: lift
range: 1.2
grasps:
  - name: seat_rim
    symmetry: 4
    hands:
      right: {position: [0.0, -0.18, 0.44], approach: [0.0, 1.0, 0.0]}
      left: {position: [0.0, 0.18, 0.44], approach: [0.0, -1.0, 0.0]}
"""

SCENE = """\
format: envmanip-scene/1
name: stool_room
bounds: [[0.0, 0.0], [5.0, 4.0]]
robot: {model: hrp2, start: [1.0, 1.0, 0.0]}
goal: [4.0, 3.0]
movable:
  - {name: stool_1, type: stool, pose: [2.5, 2.0, 0.0]}
  - {name: chair_1, type: chair, pose: [3.5, 1.0, 0.0]}
"""


@pytest.fixture
def project(tmp_path: Path) -> Path:
    (tmp_path / "domains").mkdir()
    (tmp_path / "geometry" / "objects").mkdir(parents=True)
    (tmp_path / "scenes").mkdir()
    shutil.copy(DOMAIN, tmp_path / "domains" / "envmanip.pddl")
    (tmp_path / "domains" / "stool.pddl").write_text(STOOL_DOMAIN)
    (tmp_path / "geometry" / "objects" / "stool.yaml").write_text(STOOL_GEOMETRY)
    (tmp_path / "scenes" / "stool_room.yaml").write_text(SCENE)
    return tmp_path


def test_new_type_from_files_loads_with_its_geometry(project):
    inputs = load_inputs(project / "domains" / "stool.pddl", project / "scenes" / "stool_room.yaml")
    assert inputs.domain.is_subtype("stool", "movable")
    stool = inputs.scene.movable_named("stool_1")
    assert stool.type.name == "stool" and stool.type.manipulation == "lift"
    assert stool.mass == 3.0 and stool.workload == pytest.approx(3.0)
    assert len(stool.type.grasps) == 4
    # the built-in types still come from the shipped geometry
    assert inputs.scene.movable_named("chair_1").type.manipulation == "push"
    assert inputs.geometry_roots[0] == (project / "geometry").resolve()


def test_cli_checks_and_renders_the_extended_scene(project, capsys):
    domain = str(project / "domains" / "stool.pddl")
    scene = str(project / "scenes" / "stool_room.yaml")
    assert main(["check", domain, scene]) == 0
    assert "1 stool" in capsys.readouterr().out
    out = project / "stool_room.png"
    assert main(["render", scene, "--domain", domain, "-o", str(out)]) == 0
    assert out.stat().st_size > 10_000


def test_the_shipped_domain_does_not_know_the_new_type(project):
    with pytest.raises(InputError) as info:
        load_inputs(DOMAIN, project / "scenes" / "stool_room.yaml")
    assert "unknown type 'stool'" in str(info.value)


def test_type_declared_without_geometry_file_is_rejected(project):
    (project / "geometry" / "objects" / "stool.yaml").unlink()
    with pytest.raises(InputError) as info:
        load_inputs(project / "domains" / "stool.pddl", project / "scenes" / "stool_room.yaml")
    assert "no geometry file stool.yaml" in str(info.value)


def test_a_bad_geometry_file_names_its_own_file_and_field(project):
    path = project / "geometry" / "objects" / "stool.yaml"
    path.write_text(STOOL_GEOMETRY.replace("manipulation: lift", "manipulation: roll"))
    with pytest.raises(InputError) as info:
        load_inputs(project / "domains" / "stool.pddl", project / "scenes" / "stool_room.yaml")
    (problem,) = info.value.problems
    assert problem.file == str(path) and problem.field == "manipulation"
    assert textwrap.shorten(problem.expected, 30).startswith("one of lift, push")

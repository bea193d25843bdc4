"""Scene files: a valid scene loads, and every rejection of contract section 2 fires
with the file, the line, the field and what was expected."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pytest

from envmanip_tamp.errors import InputError
from envmanip_tamp.world.scene import load_scene
from envmanip_tamp.world.shapes import Box, Cylinder
from tests.conftest import BUILTIN_TYPES, GEOMETRY

BASE = """\
format: envmanip-scene/1
name: small_room
description: a room with a chair in the doorway
bounds: [[0.0, 0.0], [6.0, 4.0]]
robot:
  model: hrp2
  start: [1.0, 1.0, 0.0]
goal: [5.0, 3.0, 1.5708]
goal_tolerance: [0.05, 0.1]
fixed:
  - {name: wall_mid, shape: box, size: [0.1, 2.5, 2.0], pose: [3.0, 1.25, 0.0]}
  - {name: pillar, shape: cylinder, radius: 0.2, height: 2.5, pose: [4.5, 1.0, 0.0]}
movable:
  - {name: red_chair_2, type: chair, pose: [3.0, 3.0, 0.0]}
  - {name: blue_trash_box_7, type: trash_box, pose: [2.0, 3.3, 0.0], mass: 1.5}
  - {name: brown_box_5, type: box, pose: [1.0, 3.3, 0.5], size: [0.5, 0.3, 0.3], range: 2.0}
"""


def write(tmp_path: Path, text: str, name: str = "scene.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def load(path: Path, types=BUILTIN_TYPES):
    return load_scene(path, movable_types=types, geometry_roots=(GEOMETRY,))


def test_valid_scene_loads_with_types_and_overrides(tmp_path):
    scene = load(write(tmp_path, BASE))
    assert scene.name == "small_room"
    assert scene.bounds == ((0.0, 0.0), (6.0, 4.0))
    assert scene.robot.name == "hrp2"
    assert scene.start.as_tuple() == (1.0, 1.0, 0.0)
    assert scene.goal.yaw == pytest.approx(1.5708)
    assert [f.name for f in scene.fixed] == ["wall_mid", "pillar"]
    assert isinstance(scene.fixed[1].shape, Cylinder)
    chair = scene.movable_named("red_chair_2")
    assert chair.mass == 5.0 and chair.type.manipulation == "push"
    assert chair.workload == pytest.approx(3.0)
    trash = scene.movable_named("blue_trash_box_7")
    assert trash.mass == 1.5 and trash.workload == pytest.approx(1.5)
    box = scene.movable_named("brown_box_5")
    assert isinstance(box.type.shape, Box) and box.type.shape.size == (0.5, 0.3, 0.3)
    assert box.range == 2.0
    # grasp points scale with a size override (hands stay on the faces)
    ys = sorted(h.position[1] for g in box.type.grasps if g.name == "long_faces" for h in g.hands)
    assert ys == pytest.approx([-0.15, 0.15])
    xs = sorted(h.position[0] for g in box.type.grasps if g.name == "short_faces" for h in g.hands)
    assert xs == pytest.approx([-0.25, 0.25])


def test_goal_without_heading_means_any_heading(tmp_path):
    scene = load(write(tmp_path, BASE.replace("goal: [5.0, 3.0, 1.5708]", "goal: [5.0, 3.0]")))
    assert scene.goal.yaw is None
    assert scene.goal.position_tolerance == 0.05


def line_of(text: str, needle: str) -> int:
    for i, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return i
    raise AssertionError(needle)


# (case id, replace this, with this, expected phrase, field or None, line-marker or None)
REJECTIONS = [
    ("unknown-format", "format: envmanip-scene/1", "format: envmanip-scene/9",
     "unknown format 'envmanip-scene/9'", "format", "format:"),
    ("unknown-type", "type: chair,", "type: chiar,", "unknown type 'chiar'", "movable[0] (red_chair_2).type",
     "red_chair_2"),
    ("unknown-robot", "model: hrp2", "model: hrp9", "unknown robot 'hrp9'", "robot.model", "model:"),
    ("robot-path-escapes", "model: hrp2", "model: ../../etc/robot.yaml", "leaves the allowed folders",
     "robot.model", "model:"),
    ("missing-name", "name: small_room\n", "", "missing field 'name'", None, None),
    ("missing-goal", "goal: [5.0, 3.0, 1.5708]\n", "", "missing field 'goal'", None, None),
    ("missing-object-pose", "{name: red_chair_2, type: chair, pose: [3.0, 3.0, 0.0]}",
     "{name: red_chair_2, type: chair}", "missing field 'pose'", "movable[0] (red_chair_2)", "red_chair_2"),
    ("wrong-length-start", "start: [1.0, 1.0, 0.0]", "start: [1.0, 1.0]", "wrong length 2", "robot.start",
     "start:"),
    ("wrong-length-pose", "pose: [3.0, 3.0, 0.0]}", "pose: [3.0, 3.0, 0.0, 1.0]}", "wrong length 4",
     "movable[0] (red_chair_2).pose", "red_chair_2"),
    ("non-finite", "start: [1.0, 1.0, 0.0]", "start: [.nan, 1.0, 0.0]", "non-finite number", "robot.start",
     "start:"),
    ("infinite-size", "size: [0.1, 2.5, 2.0]", "size: [0.1, .inf, 2.0]", "non-finite number",
     "fixed[0] (wall_mid).size", "wall_mid"),
    ("not-a-number", "mass: 1.5", "mass: heavy", "not a number", "movable[1] (blue_trash_box_7).mass",
     "blue_trash_box_7"),
    ("negative-mass", "mass: 1.5", "mass: -1.5", "must be positive", "movable[1] (blue_trash_box_7).mass",
     "blue_trash_box_7"),
    ("duplicate-name", "name: blue_trash_box_7", "name: red_chair_2", "duplicate name 'red_chair_2'",
     "movable[1].name", "trash_box,"),
    ("duplicate-fixed-movable", "name: pillar", "name: red_chair_2", "duplicate name 'red_chair_2'",
     "movable[0].name", "type: chair"),
    ("bad-name", "name: brown_box_5", "name: 5_brown_box", "invalid name '5_brown_box'",
     "movable[2].name", "type: box"),
    ("unknown-key", "mass: 1.5}", "mass: 1.5, colour: blue}", "unknown field",
     "movable[1] (blue_trash_box_7).colour", "blue_trash_box_7"),
    ("unknown-top-key", "description:", "flavour: x\ndescription:", "unknown field", "flavour", "flavour"),
    ("size-on-cylinder", "mass: 1.5}", "mass: 1.5, size: [1, 1, 1]}", "is a cylinder",
     "movable[1] (blue_trash_box_7).size", "blue_trash_box_7"),
    ("start-outside-bounds", "start: [1.0, 1.0, 0.0]", "start: [-1.0, 1.0, 0.0]", "leaves the bounds",
     "robot.start", "start:"),
    ("goal-outside-bounds", "goal: [5.0, 3.0, 1.5708]", "goal: [7.0, 3.0, 1.5708]", "outside the bounds",
     "goal", "goal:"),
    ("start-in-fixed", "start: [1.0, 1.0, 0.0]", "start: [3.0, 1.0, 0.0]", "collides with fixed 'wall_mid'",
     "robot.start", "start:"),
    ("goal-in-fixed", "goal: [5.0, 3.0, 1.5708]", "goal: [4.5, 1.0, 1.5708]", "collides with fixed pillar",
     "goal", "goal:"),
    ("movable-in-fixed", "pose: [3.0, 3.0, 0.0]}", "pose: [3.0, 2.5, 0.0]}", "overlaps fixed 'wall_mid'",
     "movable[0] (red_chair_2).pose", "red_chair_2"),
    ("movables-overlap", "pose: [2.0, 3.3, 0.0]", "pose: [2.85, 3.0, 0.0]", "overlaps movable 'red_chair_2'",
     "movable[1] (blue_trash_box_7).pose", "blue_trash_box_7"),
    ("bad-bounds", "bounds: [[0.0, 0.0], [6.0, 4.0]]", "bounds: [[0.0, 0.0], [6.0]]", "invalid bounds",
     "bounds", "bounds:"),
    ("empty-bounds", "bounds: [[0.0, 0.0], [6.0, 4.0]]", "bounds: [[6.0, 0.0], [0.0, 4.0]]", "empty rectangle",
     "bounds", "bounds:"),
    ("bad-shape", "shape: cylinder", "shape: cone", "unknown value 'cone'", "fixed[1] (pillar).shape", "pillar"),
    ("bad-goal-tolerance", "goal_tolerance: [0.05, 0.1]", "goal_tolerance: [0.05, 0]", "must be positive",
     "goal_tolerance", "goal_tolerance"),
]


@pytest.mark.parametrize(
    "old,new,phrase,field,marker", [c[1:] for c in REJECTIONS], ids=[c[0] for c in REJECTIONS]
)
def test_rejection_names_file_line_field_and_expectation(tmp_path, old, new, phrase, field, marker):
    assert old in BASE
    text = BASE.replace(old, new, 1)
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load(path)
    matching = [p for p in info.value.problems if phrase in p.what]
    assert matching, [str(p) for p in info.value.problems]
    problem = matching[0]
    assert problem.file == str(path)
    assert problem.field == field
    assert problem.expected, "every rejection says what was expected"
    if marker is not None:
        assert problem.line == line_of(text, marker)
    assert str(problem).startswith(f"{path}:")


def test_yaml_syntax_error_gives_line(tmp_path):
    text = BASE.replace("  start: [1.0, 1.0, 0.0]", "  start: [1.0, 1.0, 0.0")
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load(path)
    (problem,) = info.value.problems
    assert "YAML syntax error" in problem.what
    assert problem.line is not None and problem.line >= line_of(text, "start:")


def test_unknown_type_lists_known_types(tmp_path):
    path = write(tmp_path, BASE.replace("type: chair,", "type: chiar,"))
    with pytest.raises(InputError) as info:
        load(path)
    expected = info.value.problems[0].expected
    assert "box, chair, table, trash_box" in expected


def test_type_declared_in_domain_but_without_geometry_file(tmp_path):
    path = write(tmp_path, BASE.replace("type: chair,", "type: sofa,"))
    with pytest.raises(InputError) as info:
        load(path, types=BUILTIN_TYPES | {"sofa"})
    assert "no geometry file sofa.yaml" in info.value.problems[0].what


def test_every_problem_of_a_file_is_reported(tmp_path):
    text = BASE.replace("type: chair,", "type: chiar,").replace("mass: 1.5", "mass: -1")
    with pytest.raises(InputError) as info:
        load(write(tmp_path, text))
    assert len(info.value.problems) == 2


def test_robot_description_path_inside_scene_folder_is_allowed(tmp_path):
    (tmp_path / "robots").mkdir()
    desc = (GEOMETRY / "robots" / "hrp2.yaml").read_text()
    urdf = GEOMETRY / "robots" / "hrp2.urdf"
    (tmp_path / "robots" / "hrp2.urdf").write_text(urdf.read_text())
    (tmp_path / "robots" / "my_robot.yaml").write_text(desc)
    scene = load(write(tmp_path, BASE.replace("model: hrp2", "model: robots/my_robot.yaml")))
    assert scene.robot.urdf_path.parent == (tmp_path / "robots").resolve()
    assert math.isclose(scene.robot.footprint[0], 0.36)

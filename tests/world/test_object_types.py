"""Object type files: the built-in ones match the contract, and bad files are rejected
with the field named."""

from __future__ import annotations

import math

import pytest

from envmanip_tamp.errors import InputError
from envmanip_tamp.world.object_types import load_object_type
from envmanip_tamp.world.shapes import Box, Cylinder
from tests.conftest import GEOMETRY

CONTRACT = {
    # type: (shape kind, footprint, height, mass, manipulation, workload)
    "chair": (Box, (0.45, 0.45), 0.90, 5.0, "push", 3.0),
    "trash_box": (Cylinder, (0.17,), 0.40, 2.0, "lift", 2.0),
    "box": (Box, (0.40, 0.30), 0.30, 4.0, "lift", 4.0),
    "table": (Box, (1.20, 0.60), 0.72, 15.0, "push", 9.0),
}


@pytest.mark.parametrize("name", sorted(CONTRACT))
def test_builtin_type_matches_the_contract(name):
    kind, footprint, height, mass, mode, workload = CONTRACT[name]
    otype = load_object_type(GEOMETRY / "objects" / f"{name}.yaml")
    assert isinstance(otype.shape, kind)
    if kind is Box:
        assert otype.shape.size[:2] == footprint
    else:
        assert (otype.shape.radius,) == footprint
    assert otype.height == pytest.approx(height)
    assert otype.mass == mass and otype.manipulation == mode
    assert otype.mass * otype.workload_factor == pytest.approx(workload)
    assert otype.grasps, "every type can be grasped"
    assert otype.range > 0


@pytest.mark.parametrize("name", sorted(CONTRACT))
def test_parts_and_grasp_points_lie_within_the_envelope(name):
    otype = load_object_type(GEOMETRY / "objects" / f"{name}.yaml")
    tol = 0.03
    for grasp in otype.grasps:
        for hand in grasp.hands:
            x, y, z = hand.position
            assert 0.0 <= z <= otype.height + tol
            if isinstance(otype.shape, Box):
                assert abs(x) <= otype.shape.size[0] / 2 + tol and abs(y) <= otype.shape.size[1] / 2 + tol
            else:
                assert math.hypot(x, y) <= otype.shape.radius + tol
            assert math.isclose(math.dist(hand.approach, (0, 0, 0)), 1.0)
    for part in otype.parts:
        assert part.position[2] - part.shape.height / 2 >= -1e-9
        assert part.position[2] + part.shape.height / 2 <= otype.height + 1e-9


def test_rotational_symmetry_expands_grasps():
    otype = load_object_type(GEOMETRY / "objects" / "trash_box.yaml")
    assert len(otype.grasps) == 8
    angles = sorted(round(math.degrees(math.atan2(g.hands[0].position[1], g.hands[0].position[0]))) % 360
                    for g in otype.grasps)
    assert angles == [0, 45, 90, 135, 180, 225, 270, 315]


GOOD = (GEOMETRY / "objects" / "box.yaml").read_text()


@pytest.mark.parametrize(
    "old,new,field,phrase",
    [
        ("manipulation: lift", "manipulation: throw", "manipulation", "unknown value 'throw'"),
        ("mass: 4.0", "mass: 0", "mass", "must be positive"),
        ("size: [0.40, 0.30, 0.30]", "size: [0.40, 0.30]", "size", "wrong length 2"),
        ("type: box", "type: crate", "type", "does not match the file name"),
        ("format: envmanip-object/1", "format: other/1", "format", "unknown format"),
        ("range: 1.5", "range: .nan", "range", "non-finite"),
        ("approach: [0.0, 1.0, 0.0]", "approach: [0.0, 0.0, 0.0]", "grasps[0].hands.right.approach", "zero vector"),
        ("      right:", "      middle:", "grasps[0].hands", "unknown hand 'middle'"),
        ("symmetry: 2\n    hands:\n      right: {position: [0.20",
         "symmetry: 2.5\n    hands:\n      right: {position: [0.20", "grasps[1].symmetry", "not an integer"),
    ],
)
def test_bad_type_file_is_rejected_with_field(tmp_path, old, new, field, phrase):
    assert old in GOOD
    path = tmp_path / "box.yaml"
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(InputError) as info:
        load_object_type(path)
    problems = [p for p in info.value.problems if phrase in p.what]
    assert problems, [str(p) for p in info.value.problems]
    assert problems[0].field == field
    assert problems[0].line is not None

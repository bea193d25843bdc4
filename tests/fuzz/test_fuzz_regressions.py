"""One test per crash the fuzzer found in the readers (each raised something other than an
`InputError` before it was fixed), on the smallest corruption that showed it."""

from __future__ import annotations

import json

import pytest

from envmanip_tamp.errors import InputError
from envmanip_tamp.plan.reader import plan_from_json
from envmanip_tamp.symbolic.sexpr import MAX_DEPTH, read_sexprs
from tests.fuzz.readers import DOMAIN, PLAN, SCENES, read_domain, read_plan_bytes, read_scene

PAPER_LAB = next(path for path in SCENES if path.name == "paper_lab.yaml").read_bytes()
PLAN_DATA = json.loads(PLAN.read_bytes())


def problems(reader, data: bytes) -> list[str]:
    with pytest.raises(InputError) as caught:
        reader(data)
    return [str(p) for p in caught.value.problems]


def test_a_control_character_in_a_scene_is_one_line_naming_its_line():
    # was: PyYAML's ReaderError, whose message spans two lines
    data = PAPER_LAB.replace(b"bounds:", b"\x1fbounds:", 1)
    line = PAPER_LAB[:PAPER_LAB.index(b"bounds:")].count(b"\n") + 1
    (text,) = problems(read_scene, data)
    assert "\n" not in text
    assert f"scene.yaml:{line}: YAML syntax error: character '\\x1f' is not allowed" in text


def test_a_scene_nested_thousands_deep_is_an_input_error():
    # was: RecursionError in PyYAML's composer
    data = PAPER_LAB.replace(b"goal: ", b"goal: " + b"[" * 3000 + b"1" + b"]" * 3000 + b"\nx_goal: ", 1)
    (text,) = problems(read_scene, data)
    assert "YAML nested too deeply to read" in text


@pytest.mark.parametrize("huge", [b"1" + b"0" * 400, b"-1" + b"0" * 400])
def test_a_scene_number_too_large_for_a_float_is_non_finite(huge):
    # was: OverflowError from float() on a YAML integer of 400 digits
    text = PAPER_LAB.decode()
    start = text.index("start: [") + len("start: [")
    data = (text[:start] + huge.decode() + text[text.index(",", start):]).encode()
    found = problems(read_scene, data)
    assert any("robot.start: non-finite number" in p for p in found), found


def test_scene_bounds_too_large_for_a_float_are_invalid_bounds():
    data = PAPER_LAB.replace(b"bounds: [[0.0, 0.0]", b"bounds: [[-1" + b"0" * 400 + b", 0.0]", 1)
    found = problems(read_scene, data)
    assert any("bounds: invalid bounds" in p for p in found), found


def test_a_domain_nested_thousands_deep_is_an_input_error():
    # was: RecursionError while showing the expression in a message
    text = DOMAIN.read_text()
    at = text.index("(:action walk")
    data = (text[:at] + "(" * 3000 + ")" * 3000 + text[at:]).encode()
    (message,) = problems(read_domain, data)
    assert f"parentheses nested more than {MAX_DEPTH} deep" in message


def test_nesting_up_to_the_bound_is_read():
    (node,) = read_sexprs("(" * MAX_DEPTH + ")" * MAX_DEPTH, "<text>")
    assert node.line == 1


def test_a_ragged_trajectory_in_a_plan_without_joint_names_is_an_input_error():
    # was: ValueError from the plan model ("joint vectors of different lengths")
    data = json.loads(json.dumps(PLAN_DATA))
    del data["joint_names"]
    grasp = next(s for s in data["steps"] if s["action"] == "grasp")
    grasp["trajectory"][1] = grasp["trajectory"][1][:-1]
    found = problems(read_plan_bytes, json.dumps(data).encode())
    assert any("trajectory[1]: wrong length 29 (expected a joint vector of 30 finite numbers, as long as the "
               "first)" in p for p in found), found


def test_a_plan_number_too_large_for_a_float_is_non_finite():
    # was: OverflowError from float() on a JSON integer of 400 digits
    data = json.loads(json.dumps(PLAN_DATA))
    data["steps"][0]["path"][0][0] = 10**400
    found = problems(read_plan_bytes, json.dumps(data).encode())
    assert any("steps[0] (walk).path[0]: non-finite number" in p for p in found), found


def test_a_plan_nested_thousands_deep_is_an_input_error():
    # was: RecursionError from the JSON decoder
    text = "[" * 100_000 + "]" * 100_000
    with pytest.raises(InputError, match="JSON nested too deeply to read"):
        plan_from_json(text, "deep.json")


@pytest.mark.parametrize("value", ['"\\r"', '"a\\nb"', '"\\x1f"'])
def test_a_quoted_value_holding_a_line_break_stays_on_one_line(value):
    # was: ``unknown format '\r'`` printed as two lines (found by the long run)
    data = PAPER_LAB.replace(b"format: envmanip-scene/1", f"format: {value}".encode(), 1)
    (text,) = problems(read_scene, data)
    assert "\n" not in text and "\r" not in text and "\x1f" not in text
    assert "format: unknown format '" in text

"""A few corruptions the fuzzer found, through the real command line: exit 0, 1 or 2, no
traceback, every stderr line one ``error:`` line, none repeated."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.fuzz.readers import DOMAIN, PLAN, REPO

pytestmark = pytest.mark.slow  # subprocess runs of the command line: in .ci/run's second step

SCENE = REPO / "scenes" / "paper_lab.yaml"
PLAN_DATA = json.loads(PLAN.read_bytes())


def _plan_with(edit) -> bytes:
    data = json.loads(json.dumps(PLAN_DATA))
    edit(data)
    return json.dumps(data).encode()


def _ragged(data) -> None:
    del data["joint_names"]
    data["steps"][1]["trajectory"][1].pop()


def _moved_start(data) -> None:  # well formed, but the walk no longer begins at the start
    data["steps"][0]["path"][0][0] += 0.5


CASES = {
    "scene with a control character": ("check", "scene", SCENE.read_bytes().replace(b"name:", b"\x1fname:", 1)),
    "scene nested 3000 deep": ("check", "scene", SCENE.read_bytes().replace(
        b"goal:", b"deep: " + b"[" * 3000 + b"]" * 3000 + b"\ngoal:", 1)),
    "domain nested 3000 deep": ("check", "domain", DOMAIN.read_bytes().replace(
        b"(:action walk", b"(" * 3000 + b")" * 3000 + b"(:action walk", 1)),
    "plan with a 400-digit number": ("validate", "plan", _plan_with(
        lambda d: d["steps"][0]["path"][0].__setitem__(0, 10**400))),
    "plan with a ragged trajectory and no joint names": ("validate", "plan", _plan_with(_ragged)),
    "plan that reads but does not replay": ("validate", "plan", _plan_with(_moved_start)),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_corrupted_file_through_the_command_line_never_shows_a_traceback(case, tmp_path):
    command, role, data = CASES[case]
    files = {"domain": DOMAIN, "scene": SCENE, "plan": PLAN}
    files[role] = tmp_path / {"domain": "domain.pddl", "scene": "scene.yaml", "plan": "plan.json"}[role]
    files[role].write_bytes(data)
    args = [str(files["domain"]), str(files["scene"])] + ([str(files["plan"])] if command == "validate" else [])
    result = subprocess.run([sys.executable, "-m", "envmanip_tamp", command, *args], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode in (0, 1, 2), result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert all(line.startswith("error: ") for line in lines), lines
    assert len(set(lines)) == len(lines)
    if result.returncode == 2:
        assert lines and all(line.startswith(f"error: {files[role]}") for line in lines), lines
    else:  # the plan read and was replayed: valid or not, it says which on stdout
        assert result.stdout.startswith(("valid:", "invalid:")), result.stdout

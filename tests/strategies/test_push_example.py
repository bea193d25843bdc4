"""``examples/push/`` end to end, installed as a user would: the plugin package is really
installed (pip, into a temporary folder on the path), its ``pushing-motion`` sampler is found
through the ``envmanip_tamp.samplers`` entry point, and ``envmanip solve --strategy
backtrack`` plans the crate scene with a ``push`` step that ``envmanip validate`` accepts."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import replace
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import pytest

from envmanip_tamp.plan.model import PushStep
from envmanip_tamp.plan.reader import read_plan
from envmanip_tamp.resources import geometry_roots
from envmanip_tamp.validation import validate_plan
from envmanip_tamp.world.scene import load_scene

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "push"
DOMAIN = EXAMPLE / "domains" / "push.pddl"
SCENE = EXAMPLE / "scenes" / "crate_doorway.yaml"


def envmanip(*args: str, path: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if path is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, (str(path), env.get("PYTHONPATH"))))
    return subprocess.run([sys.executable, "-m", "envmanip_tamp", *args], capture_output=True, text=True, check=False,
                          env=env, cwd=REPO, timeout=600)


def installed_in_venv() -> bool:
    try:
        distribution("envmanip-push-plugin")
    except PackageNotFoundError:
        return False
    return True


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory) -> Path:
    """A folder holding the plugin, installed by pip (a copy is built: the example stays clean)."""
    work = tmp_path_factory.mktemp("push-plugin")
    source = shutil.copytree(EXAMPLE / "envmanip-push-plugin", work / "source")
    target = work / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--target", str(target), str(source)], check=True, timeout=600)
    return target


@pytest.mark.skipif(installed_in_venv(), reason="the plugin is installed in this environment")
def test_without_the_plugin_check_names_the_missing_sampler_and_exits_2():
    out = envmanip("check", str(DOMAIN), str(SCENE))
    assert out.returncode == 2
    assert "sampler 'pushing-motion' has no implementation" in out.stderr
    assert "Traceback" not in out.stderr and len(out.stderr.strip().splitlines()) == 1


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_with_the_plugin_installed_the_domain_checks(plugin_path):
    out = envmanip("check", str(DOMAIN), str(SCENE), path=plugin_path)
    assert out.returncode == 0, out.stderr
    assert "5 actions, 7 samplers" in out.stdout


@pytest.mark.slow  # two solves in subprocesses: 15-30 s on two shared cores
def test_backtrack_pushes_the_crate_out_of_the_door_and_the_plan_validates(plugin_path, tmp_path):
    plan_file = tmp_path / "plan.json"
    out = envmanip("solve", str(DOMAIN), str(SCENE), "--strategy", "backtrack", "-o", str(plan_file),
                   path=plugin_path)
    assert out.returncode == 0, out.stdout + out.stderr
    plan = read_plan(plan_file)
    pushes = [s for s in plan.steps if isinstance(s, PushStep)]
    assert [s.object for s in pushes] == ["crate_1"] == list(plan.displaced)
    assert [s.action for s in plan.steps] == ["walk", "push", "walk"]
    check = envmanip("validate", str(DOMAIN), str(SCENE), str(plan_file), path=plugin_path)
    assert check.returncode == 0, check.stdout + check.stderr



@pytest.mark.slow  # two solves in subprocesses: 15-30 s on two shared cores
def test_a_push_that_turns_or_strays_sideways_is_rejected(plugin_path, tmp_path):
    plan_file = tmp_path / "plan.json"
    envmanip("solve", str(DOMAIN), str(SCENE), "--strategy", "backtrack", "-o", str(plan_file), path=plugin_path)
    plan = read_plan(plan_file)
    scene = load_scene(SCENE, movable_types=["crate"], geometry_roots=geometry_roots(DOMAIN))
    i = next(n for n, s in enumerate(plan.steps) if isinstance(s, PushStep))
    push = plan.steps[i]
    (x0, y0, h), (x1, y1, _) = push.path
    for mutated in (((x0, y0, h), (x1, y1, h + 0.5)), ((x0, y0, h), (x1, y1 + 0.3, h))):
        steps = (*plan.steps[:i], replace(push, path=mutated), *plan.steps[i + 1:])
        found = validate_plan(replace(plan, steps=steps), scene)
        assert found is not None and (found.step, found.check) == (i, "push_direction"), found

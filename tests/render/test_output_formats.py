"""The output's suffix picks the format (issue 12, items 1 and 5): ``.png``, ``.html``,
``.gif``; any other is exit 2 with one line listing them, and nothing written."""

from __future__ import annotations

import pytest

from envmanip_tamp.cli import main
from envmanip_tamp.errors import InputError
from envmanip_tamp.render.formats import RENDER_FORMATS, output_format
from tests.conftest import DOMAIN, SCENES
from tests.render.conftest import DATA

SCENE = str(SCENES / "free_walk.yaml")


def test_each_known_suffix_names_its_format_whatever_its_case():
    assert [output_format(f"out{s.upper()}") for s in RENDER_FORMATS] == list(RENDER_FORMATS)


@pytest.mark.parametrize("argv", [
    ["render", SCENE, "-o", "{out}"],
    ["solve", str(DOMAIN), SCENE, "--render", "{out}"],
])
def test_an_unknown_suffix_is_exit_2_with_one_line_that_lists_the_formats_and_writes_nothing(
        argv, tmp_path, capsys):
    out = tmp_path / "replay.xyz"
    assert main([a.format(out=out) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {out}: unknown output format '.xyz' (expected .png, .html or .gif)"]
    assert list(tmp_path.iterdir()) == []


def test_an_output_without_a_suffix_is_refused_with_the_formats():
    with pytest.raises(InputError, match=r"no suffix .* \(expected \.png, \.html or \.gif\)"):
        output_format("replay")


@pytest.mark.parametrize("options, suffix", [(["--view", "3d"], ".html"), (["--reachable-area"], ".gif")])
def test_png_only_options_with_a_replay_format_are_exit_2_before_any_work(options, suffix, tmp_path, capsys):
    out = tmp_path / f"replay{suffix}"
    assert main(["render", SCENE, *options, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {out}: ")
    assert list(tmp_path.iterdir()) == []


def test_render_writes_a_scene_only_html_page(tmp_path, capsys):
    out = tmp_path / "scene.html"
    assert main(["render", SCENE, "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    page = out.read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in page
    assert [p.name for p in tmp_path.iterdir()] == ["scene.html"]  # no temporary file left


def test_a_plan_naming_joints_the_robot_lacks_is_exit_2_and_writes_nothing(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    plan.write_text((DATA / "paper_lab_plan.json").read_text().replace('"RLEG_JOINT0"', '"TAIL_JOINT"', 1))
    out = tmp_path / "replay.html"
    assert main(["render", str(SCENES / "paper_lab.yaml"), "--plan", str(plan), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "TAIL_JOINT" in err[0] and err[0].startswith("error: ")
    assert not out.exists()

"""Corpora of generated scenes (`envmanip_tamp.world.generate_corpus`, ``tools/make_corpus.py``):
every scene derived from the master seed, the families in turn, the object counts in range,
and a folder holding what its index says (each file written again byte for byte by the
command in its header); bad arguments exit 2 with one line."""

from __future__ import annotations

import json
import runpy
import shlex

import pytest
import yaml

from envmanip_tamp.world.generate_corpus import corpus_plan, read_corpus
from envmanip_tamp.world.generate_parts import ParameterError
from tests.conftest import REPO

MAKE_CORPUS = REPO / "tools" / "make_corpus.py"


@pytest.fixture(scope="module")
def tools() -> dict:
    return {"corpus": runpy.run_path(str(MAKE_CORPUS)), "scene": runpy.run_path(str(REPO / "tools" /
                                                                                  "generate_scene.py"))}


def run(main, capsys, *argv: str) -> tuple[int, str, str]:
    try:
        status = main(list(argv))
    except SystemExit as exc:
        status = exc.code
    out = capsys.readouterr()
    return status, out.out, out.err


def test_the_plan_is_derived_from_the_master_seed_with_the_families_in_turn():
    plan = corpus_plan(7, ["rooms", "walls"], (30, 100), 0)
    assert plan == corpus_plan(7, ["rooms", "walls"], (30, 100), 0)
    assert plan != corpus_plan(7, ["rooms", "walls"], (30, 100), 1)
    assert [e.family for e in plan] == ["rooms", "walls"] * 3 + ["rooms"]
    assert [e.name for e in plan][:2] == ["rooms_001", "walls_002"] and plan[1].file == "walls_002.yaml"
    assert all(30 <= e.objects <= 100 for e in plan) and len({e.seed for e in plan}) == 7
    assert corpus_plan(3, ["walls"], (50, 50), 4)[0].objects == 50


@pytest.mark.parametrize("bad, words", [
    ((0, ["rooms"], (30, 40)), "at least 1 scene"), ((2, [], (30, 40)), "at least one family"),
    ((2, ["hall"], (30, 40)), "expected one of rooms, walls"), ((2, ["rooms"], (40, 30)), "LO-HI"),
    ((2, ["walls"], (3, 5)), "scene walls_001"),
])
def test_a_bad_plan_is_refused_with_what_is_wrong(bad, words):
    with pytest.raises(ParameterError, match=words):
        corpus_plan(*bad, seed=0)


@pytest.mark.slow  # subprocess runs: in .ci/run's second step
def test_the_tool_writes_the_scenes_and_the_index_it_says(tools, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = ["--count", "2", "--objects", "6-8", "--seed", "3", "--no-grasp-check", "-o", "corpus"]
    status, printed, err = run(tools["corpus"]["main"], capsys, *argv)
    assert status == 0, err
    index = read_corpus(tmp_path / "corpus")
    assert index["command"] == ("python tools/make_corpus.py --count 2 --families rooms,walls --objects 6-8 "
                                "--seed 3 --no-grasp-check -o corpus")
    assert [(s["family"], s["seed"], s["objects"]) for s in index["scenes"]] == [
        (e.family, e.seed, e.objects) for e in corpus_plan(2, ["rooms", "walls"], (6, 8), 3)]
    assert sorted(p.name for p in (tmp_path / "corpus").iterdir()) == ["corpus.json", "rooms_001.yaml",
                                                                        "walls_002.yaml"]
    for row in index["scenes"]:
        text = (tmp_path / "corpus" / row["file"]).read_text()
        document = yaml.safe_load(text)
        assert document["name"] == row["name"] and len(document["movable"]) == row["objects"]
        assert document["bounds"][1] == row["floor"]
        command = shlex.split(text.splitlines()[1].removeprefix("#"))
        assert command[command.index("--seed") + 1] == str(row["seed"]) and command[-1] == f"corpus/{row['file']}"
        assert ("--family" in command) == (row["family"] != "rooms")
    assert printed.splitlines()[-1] == "wrote corpus/corpus.json: 2 scenes (1 rooms, 1 walls)"
    # a scene's header command writes it again, byte for byte
    first = (tmp_path / "corpus" / "rooms_001.yaml").read_bytes()
    (tmp_path / "corpus" / "rooms_001.yaml").unlink()
    command = shlex.split(first.decode().splitlines()[1].removeprefix("#"))
    assert tools["scene"]["main"](command[2:]) == 0
    assert (tmp_path / "corpus" / "rooms_001.yaml").read_bytes() == first
    assert json.loads((tmp_path / "corpus" / "corpus.json").read_text()) == index


@pytest.mark.parametrize("argv", [
    ["--count", "0", "--objects", "30-40"], ["--count", "2", "--objects", "thirty"],
    ["--count", "2", "--objects", "30-40", "--families", "rooms,hall"], ["--count", "2", "--objects", "3-5"],
    ["--count", "2", "--objects", "30-40", "--jobs", "0"],
], ids=["no-scenes", "objects-not-a-range", "unknown-family", "too-few-objects-for-walls", "no-jobs"])
def test_bad_arguments_exit_2_with_one_error_line_and_write_nothing(tools, capsys, tmp_path, argv):
    status, printed, err = run(tools["corpus"]["main"], capsys, *argv, "-o", str(tmp_path / "corpus"))
    assert status == 2 and printed == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: "), err
    assert not (tmp_path / "corpus").exists()


def test_a_folder_holding_other_scenes_is_refused(tools, capsys, tmp_path):
    (tmp_path / "mine.yaml").write_text("format: envmanip-scene/1\n")
    status, _, err = run(tools["corpus"]["main"], capsys, "--count", "2", "--objects", "30-40", "-o", str(tmp_path))
    assert status == 2 and "mine.yaml" in err and not (tmp_path / "corpus.json").exists()

"""Resuming a sweep removes the hidden temporary files a killed sweep left (issue 13, item 5):
the writes of its tables and plans cut short by SIGKILL (`envmanip_tamp.atomic` names them
``.results.csv.<hex>.tmp.csv``), and nothing else."""

from __future__ import annotations

from envmanip_tamp.bench.results import ResultStore

LEFTOVERS = (".results.csv.1a2b3c4d.tmp.csv", ".results.json.5e6f7a8b.tmp.json",
             "plans/.free_walk.task-graph.lattice.distance.seed1.json.0badcafe.tmp.json")


def _killed_sweep(folder):
    (folder / "plans").mkdir(parents=True)
    for name in LEFTOVERS:
        (folder / name).write_text("half a write")
    kept = ("notes.txt", "plans/free_walk.task-graph.lattice.distance.seed0.json", ".hidden_by_the_user")
    for name in kept:
        (folder / name).write_text("mine")
    return kept


def test_resuming_removes_the_temporary_files_of_a_killed_sweep_however_young(tmp_path):
    kept = _killed_sweep(tmp_path)
    store = ResultStore.open(tmp_path, resume=True)
    assert store.rows == ()
    for name in LEFTOVERS:
        assert not (tmp_path / name).exists(), name
    for name in kept:
        assert (tmp_path / name).read_text() == "mine", name


def test_a_resumed_sweep_writes_its_tables_without_leaving_a_temporary_file(tmp_path):
    _killed_sweep(tmp_path)
    ResultStore.open(tmp_path, resume=True).write()
    hidden = sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".") and p.name.endswith(
        (".tmp.csv", ".tmp.json")))
    assert hidden == []
    assert (tmp_path / "results.csv").is_file() and (tmp_path / "results.json").is_file()

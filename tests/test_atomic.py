"""Atomic output: the destination holds the old content or the whole new one, never a part."""

from __future__ import annotations

import os
import stat

import pytest

from envmanip_tamp import atomic
from envmanip_tamp.atomic import atomic_output, write_atomic


def test_write_atomic_writes_bytes_and_text(tmp_path):
    write_atomic(tmp_path / "a.bin", b"\x00\x01")
    write_atomic(tmp_path / "b.txt", "h\u00e9\nllo\n")
    assert (tmp_path / "a.bin").read_bytes() == b"\x00\x01"
    assert (tmp_path / "b.txt").read_bytes() == "h\u00e9\nllo\n".encode()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin", "b.txt"]


def test_write_atomic_replaces_an_existing_file(tmp_path):
    target = tmp_path / "plan.json"
    target.write_text("old")
    write_atomic(target, "new")
    assert target.read_text() == "new"
    assert list(tmp_path.iterdir()) == [target]


def test_write_atomic_gives_the_usual_permissions(tmp_path):
    umask = os.umask(0o022)
    try:
        write_atomic(tmp_path / "f", "x")
    finally:
        os.umask(umask)
    assert stat.S_IMODE((tmp_path / "f").stat().st_mode) == 0o644


def test_write_atomic_failure_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "plan.json"
    target.write_text("old")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        write_atomic(target, "new")
    assert target.read_text() == "old"
    assert list(tmp_path.iterdir()) == [target]


def test_write_atomic_interrupted_leaves_no_file(tmp_path, monkeypatch):
    def interrupted(path):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic, "_fsync_file", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_atomic(tmp_path / "plan.json", "new")
    assert list(tmp_path.iterdir()) == []


def test_write_atomic_into_a_missing_folder_raises(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_atomic(tmp_path / "missing" / "plan.json", "x")
    assert list(tmp_path.iterdir()) == []


def test_atomic_output_publishes_on_success_only(tmp_path):
    target = tmp_path / "figure.png"
    with atomic_output(target) as tmp:
        assert tmp.parent == tmp_path
        assert tmp.suffix == ".png"  # writers choosing a format by suffix still work
        assert tmp != target
        tmp.write_bytes(b"png")
        assert not target.exists()
    assert target.read_bytes() == b"png"
    assert list(tmp_path.iterdir()) == [target]


def test_atomic_output_removes_the_temporary_on_error(tmp_path):
    target = tmp_path / "figure.png"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="boom"), atomic_output(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("boom")
    assert target.read_bytes() == b"old"
    assert list(tmp_path.iterdir()) == [target]


def test_atomic_output_when_the_writer_wrote_nothing_publishes_an_empty_file(tmp_path):
    target = tmp_path / "empty.txt"
    with atomic_output(target):
        pass
    assert target.read_bytes() == b""


def test_temporary_names_do_not_collide(tmp_path):
    names = {atomic._temp_path(tmp_path / "x.json") for _ in range(20)}
    assert len(names) == 20


def test_stale_temporaries_of_a_killed_writer_are_removed_and_live_ones_kept(tmp_path):
    target = tmp_path / "map[1].npz"
    stale = atomic._temp_path(target)  # as a writer killed outright leaves it
    live = atomic._temp_path(target)  # another process's write in progress
    other = atomic._temp_path(tmp_path / "other.npz")
    for old in (stale, other):
        os.utime(old, (0, 0))
    assert atomic.remove_stale_temporaries(target) == 1
    assert not stale.exists() and live.exists() and other.exists()
    assert atomic.remove_stale_temporaries(tmp_path / "missing" / "x.npz") == 0

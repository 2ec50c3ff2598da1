"""Atomic writes: a target is either its old bytes or its new ones, never half of either."""
import hashlib

import pytest

from groundwork.atomic import (
    TMP_MARK,
    atomic_path,
    remove_stale_temps,
    sha256_file,
    write_bytes,
    write_csv,
    write_text,
)


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "deep" / "result.json"
    write_text(target, "old\n")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp.suffix == ".json" and TMP_MARK in tmp.name
        tmp.write_text("half")
        raise RuntimeError("crash mid-write")
    assert target.read_text() == "old\n"
    assert [p.name for p in target.parent.iterdir()] == ["result.json"]


def test_a_ctrl_c_mid_write_is_a_failed_write_too(tmp_path):
    target = tmp_path / "a.bin"
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        tmp.write_bytes(b"x")
        raise KeyboardInterrupt
    assert not target.exists() and not list(tmp_path.iterdir())


def test_writes_replace_the_target_and_create_its_folder(tmp_path):
    target = tmp_path / "a" / "b" / "c.txt"
    write_bytes(target, b"one")
    write_text(target, "twö")
    assert target.read_bytes() == "twö".encode()
    assert sha256_file(target) == hashlib.sha256("twö".encode()).hexdigest()


def test_csv_header_from_fields_or_the_first_row(tmp_path):
    write_csv(tmp_path / "r.csv", [{"a": 1, "b": 2}, {"a": 3, "b": 4}])
    assert (tmp_path / "r.csv").read_text().splitlines() == ["a,b", "1,2", "3,4"]
    write_csv(tmp_path / "r.csv", [{"b": 2, "a": 1}], fields=("a", "b"))
    assert (tmp_path / "r.csv").read_text().splitlines() == ["a,b", "1,2"]


def test_stale_temporaries_of_an_interrupted_run_are_removed(tmp_path):
    (tmp_path / f".meta{TMP_MARK}123.json").write_text("{")
    (tmp_path / f".x{TMP_MARK}9").write_text("")
    (tmp_path / "meta.json").write_text("{}")
    assert remove_stale_temps(tmp_path) == 2
    assert [p.name for p in tmp_path.iterdir()] == ["meta.json"]
    assert remove_stale_temps(tmp_path / "missing") == 0

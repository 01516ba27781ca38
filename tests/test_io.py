"""Atomic outputs: a failed write leaves neither the target nor a temporary file."""

import json

import pytest

from cafe_ad.io import atomic_path, write_json


def test_atomic_file_is_renamed_only_on_success(tmp_path):
    target = tmp_path / "out" / "x.json"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("partial")
            raise RuntimeError("crash")
    assert not target.exists()
    assert list((tmp_path / "out").iterdir()) == []
    write_json(target, {"b": 1, "a": 2})
    assert json.loads(target.read_text()) == {"a": 2, "b": 1}
    assert target.read_text().index('"a"') < target.read_text().index('"b"')  # sorted keys: stable bytes


def test_atomic_directory_replaces_whole(tmp_path):
    target = tmp_path / "d"
    target.mkdir()
    (target / "old").write_text("1")
    with atomic_path(target) as tmp:
        tmp.mkdir()
        (tmp / "new").write_text("2")
    assert sorted(p.name for p in target.iterdir()) == ["new"]


def test_resumable_dir_keeps_work_only_for_the_same_fingerprint(tmp_path):
    from cafe_ad.io import prepare_resumable_dir

    out = tmp_path / "shards"
    assert prepare_resumable_dir(out, {"a": 1}) is False
    (out / "piece").write_text("done")
    assert prepare_resumable_dir(out, {"a": 1}) is True
    assert (out / "piece").exists()
    assert prepare_resumable_dir(out, {"a": 2}) is False
    assert not (out / "piece").exists()

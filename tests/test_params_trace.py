"""The params trace records what is read: leaves by their dotted key, mappings read whole by their own."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pytest

from cafe_ad import params_trace
from cafe_ad.config import from_mapping, load_section, load_value


@dataclass(frozen=True)
class _Inner:
    a: int
    b: int


@pytest.fixture
def trace(tmp_path, monkeypatch):
    out = tmp_path / "trace.jsonl"
    monkeypatch.setenv(params_trace.TRACE_ENV, str(out))
    monkeypatch.setattr(params_trace, "_seen", set())
    params = tmp_path / "params.yaml"
    params.write_text("inner: {a: 1, b: 2}\nother: {x: 3, y: {z: 4}}\nunread: 5\n")

    def keys() -> list[str]:
        return [json.loads(line)["key"] for line in out.read_text().splitlines()] if out.exists() else []

    return params, keys


def test_a_section_read_whole_is_recorded_by_its_key(trace):
    params, keys = trace
    assert load_section(_Inner, "inner", params) == _Inner(1, 2)
    assert keys()[0] == "inner"  # then its leaves, which "inner" covers; nothing of "other"
    assert set(keys()) <= {"inner", "inner.a", "inner.b"}


def test_a_leaf_is_recorded_by_its_dotted_key_and_once(trace):
    params, keys = trace
    assert load_value(params, "other.y.z", int) == 4
    assert load_value(params, "other.y.z", int) == 4
    assert keys() == ["other.y.z"]  # "other" and "other.y" were only passed through


def test_nothing_is_recorded_without_the_variable(tmp_path, monkeypatch):
    monkeypatch.delenv(params_trace.TRACE_ENV, raising=False)
    params = tmp_path / "params.yaml"
    params.write_text("inner: {a: 1, b: 2}\n")
    assert type(load_section.__globals__["read_yaml"](params)) is dict
    assert from_mapping(_Inner, {"a": 1, "b": 2}) == _Inner(1, 2)


def test_covered_by_follows_dotted_prefixes():
    declared = {"cache.out_dir", "train"}
    assert params_trace.uncovered({"train.seed", "cache.out_dir", "train"}, declared) == set()
    assert params_trace.uncovered({"cache", "cache.history_s", "model.dim"}, declared) == {
        "cache",
        "cache.history_s",
        "model.dim",
    }


@dataclass(frozen=True)
class _WithMapping:
    table: dict[str, int]


def test_no_traced_mapping_leaves_the_loader(trace):
    """Configurations are pickled into checkpoints (torch's weights-only loader refuses classes)."""
    import dataclasses
    import pickle

    params, keys = trace
    params.write_text("sec: {table: {x: 1, y: 2}}\n")
    cfg = load_section(_WithMapping, "sec", params)
    assert type(cfg.table) is dict and type(dataclasses.asdict(cfg)["table"]) is dict
    assert type(load_value(params, "sec", dict)) is dict
    assert b"TracedParams" not in pickle.dumps(dataclasses.asdict(cfg))
    assert "sec" in keys()

"""The executor section: strict keys and values, RAY_ADDRESS honoured, ray's import error explained."""

from __future__ import annotations

import sys
from dataclasses import replace

import pytest
import yaml

from cafe_ad.config import ParamsError
from cafe_ad.execution import load_executor_config, run_tasks
from tests.execution import tasks
from tests.support.feature_world import PARAMS


def _params(tmp_path, **executor):
    doc = yaml.safe_load(PARAMS.read_text())
    doc["executor"].update(executor)
    p = tmp_path / "params.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_unknown_keys_and_bad_values_are_rejected(tmp_path):
    with pytest.raises(ParamsError, match=r"unknown key\(s\) executor.workers"):
        load_executor_config(_params(tmp_path, workers=2))
    with pytest.raises(ParamsError, match=r"'executor'.*kind must be one of local, ray"):
        load_executor_config(_params(tmp_path, kind="dask"))
    with pytest.raises(ParamsError, match=r"max_failure_share must be in \[0, 1\]"):
        load_executor_config(_params(tmp_path, max_failure_share=1.5))


def test_the_address_comes_from_params_then_ray_address(tmp_path, monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    cfg = load_executor_config(_params(tmp_path, address=None))
    assert cfg.ray_address() is None  # a local Ray is started
    monkeypatch.setenv("RAY_ADDRESS", "head:6379")
    assert cfg.ray_address() == "head:6379"
    assert replace(cfg, address="other:6379").ray_address() == "other:6379"


def test_ray_missing_is_explained(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if not installed
    cfg = replace(load_executor_config(PARAMS), kind="ray")
    with pytest.raises(ImportError, match=r"executor.kind is 'ray' but the ray package is not installed"):
        run_tasks(tasks.square, [1], cfg, 1, "squares", progress=False)

"""The resumable stages' code fingerprints: each covers every module that shapes its pieces (a
change anywhere in them redoes the pieces instead of reusing stale ones), and dvc.yaml declares
the same code as the stage's deps (so DVC reruns the stage when any of it changes)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest
import yaml

from cafe_ad.io import source_digest, source_files
from cafe_ad.stages.cache import CACHE_CODE
from cafe_ad.stages.synth import SYNTH_CODE

REPO = Path(__file__).resolve().parents[1]
# Plumbing that reads params, writes files or runs tasks: it does not shape what a piece holds
# (the params themselves are in each fingerprint).
PLUMBING = {"cafe_ad.config", "cafe_ad.io", "cafe_ad.outputs", "cafe_ad.execution", "cafe_ad.params_trace"}


def _top(name: str) -> str:
    """The module a fingerprint would name for an import: a package's sub-module is its package's."""
    parts = name.split(".")
    return ".".join(parts[:2])


def _imported(module: str) -> set[str]:
    """The cafe_ad modules (package level) the sources of ``module`` import."""
    found = set()
    for f in source_files(module)[1]:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("cafe_ad."):
                found.add(_top(node.module))
            elif isinstance(node, ast.Import):
                found |= {_top(a.name) for a in node.names if a.name.startswith("cafe_ad.")}
    return found


def _closure(modules: tuple[str, ...]) -> set[str]:
    seen, todo = set(), list(modules)
    while todo:
        m = todo.pop()
        if m in seen or m in PLUMBING:
            continue
        seen.add(m)
        todo += sorted(_imported(m) - seen)
    return seen


@pytest.mark.parametrize(("stage", "code"), [("synth", SYNTH_CODE), ("cache", CACHE_CODE)])
def test_a_stage_fingerprint_covers_every_module_its_code_imports(stage, code):
    missing = sorted(_closure(code) - set(code))
    assert not missing, f"{stage}: its code imports {missing}, which its fingerprint does not cover"


@pytest.mark.parametrize(("stage", "code"), [("synth", SYNTH_CODE), ("cache", CACHE_CODE)])
def test_dvc_yaml_declares_a_stage_fingerprinted_code_as_deps(stage, code):
    deps = set(yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"][stage]["deps"])
    for module in code:
        base, files = source_files(module)
        declared = files[0] if files == [base / f"{module.rsplit('.', 1)[1]}.py"] else base  # a module: its file
        assert str(declared.relative_to(REPO)) in deps, f"dvc.yaml {stage}: {module} is not among its deps"


def test_source_digest_of_a_module_follows_its_file_alone_and_of_a_package_every_file(tmp_path, monkeypatch):
    (tmp_path / "fp_pkg").mkdir()
    (tmp_path / "fp_pkg" / "__init__.py").write_text("")
    (tmp_path / "fp_pkg" / "part.py").write_text("A = 1\n")
    (tmp_path / "fp_mod.py").write_text("B = 1\n")
    (tmp_path / "fp_other.py").write_text("C = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in ("fp_pkg", "fp_mod", "fp_other"):
        sys.modules.pop(name, None)
    pkg, mod = source_digest("fp_pkg"), source_digest("fp_mod")
    (tmp_path / "fp_other.py").write_text("C = 2\n")  # beside the module, not part of it
    assert source_digest("fp_mod") == mod
    (tmp_path / "fp_mod.py").write_text("B = 2\n")
    assert source_digest("fp_mod") != mod
    (tmp_path / "fp_pkg" / "part.py").write_text("A = 2\n")
    assert source_digest("fp_pkg") != pkg
    assert source_digest("fp_pkg", "fp_mod") == source_digest("fp_mod", "fp_pkg")  # order-free

"""The resumable stages' code fingerprints: each covers every module that shapes its pieces (a
change anywhere in them redoes the pieces instead of reusing stale ones), and dvc.yaml declares
the same code as the stage's deps (so DVC reruns the stage when any of it changes)."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import pytest
import yaml

from cafe_ad.io import source_digest, source_files
from cafe_ad.stages.cache import CACHE_CODE
from cafe_ad.stages.synth import SYNTH_CODE
from tests.support.code_graph import REPO, closure, module_name, top_level


def _fingerprint_reach(code: tuple[str, ...]) -> set[str]:
    """The units (top-level packages, plain modules) the fingerprinted modules' files reach."""
    files = [f for module in code for f in source_files(module)[1]]
    return {top_level(f) for f in closure(files)}


@functools.cache
def _stages() -> dict[str, dict]:
    """dvc.yaml's stages, read once for every test here."""
    return yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]


@pytest.mark.parametrize(("stage", "code"), [("synth", SYNTH_CODE), ("cache", CACHE_CODE)])
def test_a_stage_fingerprint_covers_every_module_its_code_imports(stage, code):
    missing = sorted(_fingerprint_reach(code) - set(code))
    assert not missing, f"{stage}: its code imports {missing}, which its fingerprint does not cover"


@pytest.mark.parametrize(("stage", "code"), [("synth", SYNTH_CODE), ("cache", CACHE_CODE)])
def test_dvc_yaml_declares_a_stage_fingerprinted_code_as_deps(stage, code):
    deps = set(_stages()[stage]["deps"])
    for module in code:
        base, files = source_files(module)
        declared = files[0] if files == [base / f"{module.rsplit('.', 1)[1]}.py"] else base  # a module: its file
        assert str(declared.relative_to(REPO)) in deps, f"dvc.yaml {stage}: {module} is not among its deps"


def _covered(path: Path, deps: list[str]) -> bool:
    rel = path.relative_to(REPO)
    return any(rel == Path(d) or Path(d) in rel.parents for d in deps)


@pytest.mark.parametrize("stage", sorted(_stages()))
def test_dvc_yaml_declares_every_module_a_stage_code_reaches(stage):
    """DVC reruns a stage only for the deps it names: code the stage module reaches through its
    imports but dvc.yaml leaves out would change the stage's outputs without a rerun."""
    deps = [d for d in _stages()[stage].get("deps", []) if isinstance(d, str)]
    entry = [REPO / d for d in deps if d.startswith("cafe_ad/stages/")]
    assert len(entry) == 1, f"dvc.yaml {stage}: names {len(entry)} cafe_ad/stages/ modules, not one"
    script = Path(_stages()[stage]["cmd"].split()[1])
    assert str(script) in deps, f"dvc.yaml {stage}: its script {script} is not among its deps"
    missing = sorted(str(f.relative_to(REPO)) for f in closure(entry) if not _covered(f, deps))
    assert not missing, f"dvc.yaml {stage}: its code reaches {missing}, which its deps leave out"


def test_the_import_graph_follows_from_imports_and_stops_at_plumbing():
    reached = {module_name(f) for f in closure([REPO / "cafe_ad" / "stages" / "synth.py"])}
    assert {"cafe_ad.stages.synth", "cafe_ad.synth", "cafe_ad.idm", "cafe_ad.nuplan"} <= reached
    assert not any(m.startswith(("cafe_ad.config", "cafe_ad.execution", "cafe_ad.io")) for m in reached)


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

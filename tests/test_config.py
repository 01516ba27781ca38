"""The strict params loader: unknown, missing and mistyped keys are errors naming file and key."""

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import pytest
import yaml

from cafe_ad.config import ParamsError, apply_profile, deep_merge, from_mapping, load_section

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Inner:
    ratio: float
    names: tuple[str, ...]


@dataclass(frozen=True)
class Outer:
    seed: int
    root: Optional[str]
    inner: Inner

    def validate(self) -> None:
        if self.seed < 0:
            raise ValueError("seed must be >= 0")


GOOD = {"seed": 3, "root": None, "inner": {"ratio": 1, "names": ["a", "b"]}}


def test_builds_nested_frozen_dataclasses_and_normalises_types():
    cfg = from_mapping(Outer, GOOD, source="p.yaml")
    assert cfg == Outer(3, None, Inner(1.0, ("a", "b")))
    assert isinstance(cfg.inner.ratio, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.seed = 4  # frozen


@pytest.mark.parametrize(
    "data, message",
    [
        ({**GOOD, "extra": 1}, "unknown key(s) extra"),
        ({"seed": 1, "inner": GOOD["inner"]}, "missing key(s) root"),
        ({**GOOD, "inner": {"ratio": 1.0, "names": ["a"], "typo": 2}}, "unknown key(s) inner.typo"),
        ({**GOOD, "seed": "3"}, "'seed' should be int"),
        ({**GOOD, "seed": True}, "'seed' should be int"),
        ({**GOOD, "inner": {"ratio": "x", "names": []}}, "'inner.ratio' should be float"),
        ({**GOOD, "seed": -1}, "seed must be >= 0"),
    ],
)
def test_rejects_bad_params_naming_file_and_key(data, message):
    with pytest.raises(ParamsError) as err:
        from_mapping(Outer, data, source="p.yaml")
    assert "p.yaml" in str(err.value) and message in str(err.value)


def test_deep_merge_rejects_unknown_profile_keys():
    base = {"a": {"b": 1, "c": 2}}
    assert deep_merge(base, {"a": {"b": 5}}) == {"a": {"b": 5, "c": 2}}
    with pytest.raises(ParamsError, match="unknown key a.zz"):
        deep_merge(base, {"a": {"zz": 1}}, source="tiny.yaml")


def test_apply_profile_keeps_comments_and_changes_only_profile_keys(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("# top comment\nsynth:\n  logs: 12   # number of logs\n  seed: 0\n")
    (tmp_path / "profiles").mkdir()
    (tmp_path / "profiles" / "tiny.yaml").write_text("synth:\n  logs: 2\n")
    apply_profile(params, "tiny", tmp_path / "profiles")
    text = params.read_text()
    assert "# top comment" in text and "# number of logs" in text
    assert yaml.safe_load(text) == {"synth": {"logs": 2, "seed": 0}}
    with pytest.raises(ParamsError, match="no such profile"):
        apply_profile(params, "nope", tmp_path / "profiles")


def test_repo_profiles_only_override_known_keys():
    base = yaml.safe_load((REPO / "params.yaml").read_text())
    for prof in sorted((REPO / "profiles").glob("*.yaml")):
        deep_merge(base, yaml.safe_load(prof.read_text()) or {}, source=str(prof))


def test_load_section_names_missing_section(tmp_path):
    p = tmp_path / "params.yaml"
    p.write_text("other: {}\n")
    with pytest.raises(ParamsError, match="missing section 'inner'"):
        load_section(Inner, "inner", p)


def test_load_value_reads_one_typed_key_and_names_what_is_wrong(tmp_path):
    from cafe_ad.config import ParamsError, load_value

    p = tmp_path / "params.yaml"
    p.write_text("cache:\n  out_dir: data/cache\n  workers: 2\n")
    assert load_value(p, "cache.out_dir", str) == "data/cache"
    with pytest.raises(ParamsError, match=r"params.yaml: missing key 'cache.nope'"):
        load_value(p, "cache.nope", str)
    with pytest.raises(ParamsError, match=r"'cache.workers' must be str, got int"):
        load_value(p, "cache.workers", str)


def test_profiles_may_add_planners_to_the_open_mappings_only():
    base = {"evaluate": {"planner_splits": {"apt": ["hard"]}, "workers": 2}}
    merged = deep_merge(base, {"evaluate": {"planner_splits": {"cafe_hybrid": ["random"]}}})
    assert merged["evaluate"]["planner_splits"] == {"apt": ["hard"], "cafe_hybrid": ["random"]}
    with pytest.raises(ParamsError, match="unknown key evaluate.worker"):
        deep_merge(base, {"evaluate": {"worker": 1}})


def test_every_profile_gives_a_valid_evaluate_section(tmp_path):
    from cafe_ad.sim.metrics.config import EvaluateConfig

    for prof in sorted((REPO / "profiles").glob("*.yaml")):
        params = tmp_path / "params.yaml"
        params.write_text((REPO / "params.yaml").read_text())
        apply_profile(params, prof.stem, REPO / "profiles")
        load_section(EvaluateConfig, "evaluate", params)  # raises on a bad planner, split or observation


def test_a_profile_naming_an_unknown_planner_is_refused(tmp_path):
    from cafe_ad.stages.params import check_profile_planners

    for prof in sorted((REPO / "profiles").glob("*.yaml")):
        check_profile_planners(prof)  # the repo's own pass
    bad = tmp_path / "study.yaml"
    bad.write_text("evaluate:\n  planner_observations:\n    plutoo: [nonreactive]\n")
    with pytest.raises(
        ParamsError, match=r"study.yaml: unknown planner\(s\) \['plutoo'\] in evaluate.planner_observations"
    ):
        check_profile_planners(bad)


def test_the_study_overlays_apply_over_the_study_profile(tmp_path):
    from cafe_ad.model.config import load_model_config
    from cafe_ad.training.config import load_train_config

    overlays = sorted((REPO / "benchmarks" / "overlays").glob("*.yaml"))
    assert overlays  # the published study points are reproducible from these files
    for overlay in overlays:
        params = tmp_path / "params.yaml"
        params.write_text((REPO / "params.yaml").read_text())
        apply_profile(params, "study", REPO / "profiles")
        (tmp_path / "profiles").mkdir(exist_ok=True)
        (tmp_path / "profiles" / overlay.name).write_text(overlay.read_text())
        apply_profile(params, overlay.stem, tmp_path / "profiles")  # unknown keys raise
        assert load_train_config(params).limit_train_batches == 1000
        load_model_config(params)  # validated

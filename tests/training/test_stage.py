"""The train stage on a tiny feature store: its outputs, resume and the inference entry point."""

from __future__ import annotations

import json

import pytest
import torch

from cafe_ad.cli import main
from cafe_ad.config import load_section
from cafe_ad.features.config import FeatureConfig
from cafe_ad.features.dataset import collate_samples
from cafe_ad.features.store import FeatureStore, iter_samples
from cafe_ad.model.config import load_model_config
from cafe_ad.sim.planners.config import load_planner_config
from cafe_ad.sim.planners.learned import resolve_model
from cafe_ad.training.inference import load_planner, plan
from tests.support.training import N_TYPES, stage_setup


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("stage")
    params = stage_setup(tmp)
    assert main(["train", "--variant", "cafe", "--params", str(params), "--split-root", str(tmp)]) == 0
    return tmp, params


def test_stage_writes_checkpoints_model_and_metrics(trained):
    tmp, _ = trained
    run = tmp / "data" / "train" / "cafe"
    assert sorted(p.name for p in run.glob("*.ckpt")) == ["epoch-000.ckpt", "epoch-001.ckpt", "last.ckpt"]
    metrics = json.loads((tmp / "reports" / "train" / "cafe.json").read_text())
    assert metrics["epochs"] == 2 and metrics["steps"] == 4  # 2 epochs x limit 2 batches
    for key in ("ade_1s", "ade_3s", "ade_8s", "min_ade", "classifier_accuracy"):
        assert key in metrics["val"] and metrics["val"][key] >= 0
    assert metrics["val"]["min_ade"] <= metrics["val"]["ade_8s"] + 1e-9
    curves = tmp / "reports" / "train" / "cafe" / "plots" / "metrics" / "train"
    assert (curves / "loss.tsv").exists() and (curves / "e_prime" / "total.tsv").exists()


def test_load_planner_and_plan(trained):
    tmp, params = trained
    run = tmp / "data" / "train" / "cafe"
    model, cfg = load_planner(run / "model.pt")
    from_ckpt, _ = load_planner(run / "last.ckpt")
    for a, b in zip(model.state_dict().values(), from_ckpt.state_dict().values()):
        assert torch.equal(a, b)
    samples = list(iter_samples(FeatureStore(tmp / "cache")))[:3]
    batch = collate_samples(samples)
    result = plan(model, batch)
    r, m = batch.reference_lines.present.shape[1], cfg.num_modes
    assert result.trajectory.shape == (3, cfg.future_steps, 3)
    assert result.candidates.shape == (3, r * m, cfg.future_steps, 3)
    assert torch.allclose(result.scores.sum(1), torch.ones(3))
    best, _ = model.plan(batch)
    assert torch.allclose(best, result.trajectory)
    # the closed-loop planner's loader takes model.pt as it is
    learned = load_planner_config(params).learned
    import dataclasses

    sim_model, features = resolve_model(None, dataclasses.replace(learned, checkpoint=str(run / "model.pt")))
    assert torch.allclose(sim_model.plan(batch)[0], best)
    assert features == load_section(FeatureConfig, "cache", params)  # the model carries what it was trained on


def test_missing_split_files_are_named(tmp_path):
    params = stage_setup(tmp_path)
    (tmp_path / "data" / "split" / "dominant_types.json").unlink()
    with pytest.raises(FileNotFoundError, match="dominant_types.json"):
        main(["train", "--variant", "pluto", "--params", str(params), "--split-root", str(tmp_path)])


def test_validation_covers_the_whole_val_split_per_type(tmp_path):
    n_val = 7  # not a multiple of the batch size: the last, short batch counts too
    params = stage_setup(tmp_path, n_val=n_val, limit_val_batches=None)
    assert main(["train", "--variant", "pluto", "--params", str(params), "--split-root", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "reports" / "train" / "pluto.json").read_text())
    assert metrics["val"]["samples"] == n_val
    per_type = metrics["val_per_type"]
    assert sum(t["samples"] for t in per_type.values()) == n_val
    # write_store labels sample i with type i % N_TYPES; the val rows follow the 12 train rows
    expected = {f"type_{i % N_TYPES}" for i in range(12, 12 + n_val)}
    assert set(per_type) == expected and all("ade_8s" in t and t["ade_8s"] >= 0 for t in per_type.values())
    modes = metrics["val_modes"]  # the mode choice against its target, every mode bin listed
    num_modes = load_model_config(params).num_modes
    assert len(modes["target"]) == len(modes["chosen"]) == num_modes
    assert sum(modes["target"]) == pytest.approx(1.0) and sum(modes["chosen"]) == pytest.approx(1.0)
    assert 0.0 <= metrics["val"]["mode_accuracy"] <= 1.0 and metrics["val"]["mode_ce"] > 0
    assert metrics["val"]["target_mode_entropy"] >= 0 and not any("mode_share" in k for k in metrics["val"])


def test_accelerator_override_trains_into_the_same_layout_and_plans_on_cpu(tmp_path):
    # the `make train-gpu` path, run here with --accelerator cpu: same outputs, a CPU-loadable model
    params = stage_setup(tmp_path)
    args = ["train", "--variant", "pluto", "--params", str(params), "--split-root", str(tmp_path)]
    assert main([*args, "--accelerator", "cpu"]) == 0
    run = tmp_path / "data" / "train" / "pluto"
    assert (run / "model.pt").exists() and (run / "last.ckpt").exists()
    metrics = json.loads((tmp_path / "reports" / "train" / "pluto.json").read_text())
    assert metrics["device"] == "cpu" and metrics["steps"] == 4
    model, _ = load_planner(run / "model.pt", "cpu")
    assert all(p.device.type == "cpu" for p in model.parameters())
    batch = collate_samples(list(iter_samples(FeatureStore(tmp_path / "cache")))[:2])
    assert torch.isfinite(model.plan(batch)[0]).all()


def _curated_split(tmp, tokens: list[str], dominant: list[str]) -> None:
    """data/curate/uniform/ as the curate stage writes it: the split table and the manifest."""
    import pandas as pd

    from cafe_ad import outputs
    from cafe_ad.curation.manifest import Manifest

    folder = tmp / "data" / "curate" / "uniform"
    folder.mkdir(parents=True)
    pd.DataFrame({"token": tokens, "split": "train"}).to_parquet(folder / outputs.CURATED_SPLIT_FILE)
    doc = Manifest("uniform", len(tokens), 12, {"type_2": len(tokens)}, tuple(dominant), 1.0, 0.0, 0.0, 1, 0.0, None)
    (folder / outputs.CURATION_MANIFEST_FILE).write_text(json.dumps(doc.to_json()))


def _curated_train(variant: str, params, root) -> list[str]:
    """``cafe-ad train`` of ``variant`` on the curated split ``uniform`` under ``root``."""
    return ["train", "--variant", variant, "--params", str(params), "--split-root", str(root), "--curated", "uniform"]


def test_a_curated_training_trains_on_its_tokens_into_its_own_root(tmp_path):
    from cafe_ad.features.store import cached_tokens

    params = stage_setup(tmp_path)
    train_tokens = sorted(cached_tokens(tmp_path / "cache", ("train",)))
    _curated_split(tmp_path, train_tokens[:5], ["type_2"])
    assert main(_curated_train("cafe", params, tmp_path)) == 0
    root = tmp_path / "data" / "curated_runs" / "uniform"
    assert (root / "train" / "cafe" / "model.pt").exists()
    assert not (tmp_path / "data" / "train" / "cafe").exists()  # the uncurated run is not touched
    report = json.loads((root / "reports" / "cafe.json").read_text())
    assert report["curated"] == "uniform" and report["train_samples"] == 5
    hist = report["target_modes"]["train"]
    assert sum(hist["counts"]) + hist["without_line"] == 5  # the histogram counts the curated samples only
    assert report["steps"] == 4  # 2 epochs x limit 2 batches, as the uncurated run


def test_a_curated_token_missing_from_the_cache_is_refused(tmp_path, capsys):
    params = stage_setup(tmp_path)
    _curated_split(tmp_path, ["ffffffffffffffff"], [])
    assert main(_curated_train("pluto", params, tmp_path)) == 1
    assert "1 of the 1 training tokens of curated split 'uniform' are not cached" in capsys.readouterr().err

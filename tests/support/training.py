"""Training helpers of the tests and benchmarks: a fast model config, fake batches, a tiny feature store
and a params file for `cafe-ad train`."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from cafe_ad.features.store import FeatureStore, write_shard
from cafe_ad.model.config import ModelConfig, load_model_config
from cafe_ad.model.losses import TripletLayout
from cafe_ad.training.config import TrainConfig, load_train_config
from cafe_ad.training.data import TrainBatch
from tests.model.fake_batch import make_batch
from tests.support.feature_world import random_sample

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
N_TYPES = 5


def fast_model_config() -> ModelConfig:
    """The params.yaml ``small`` model, narrowed further so a step takes milliseconds."""
    cfg = load_model_config(PARAMS)
    ae = dataclasses.replace(cfg.agent_encoder, stem_dim=8, level_dims=(8, 16, 16), level_heads=(1, 1, 1))
    return dataclasses.replace(
        cfg,
        dim=16,
        num_heads=2,
        decoder_depth=1,
        fourier_frequencies=4,
        points_hidden=(8, 16),
        agent_encoder=ae,
        drop_path=0.0,
        decoder_dropout=0.0,
    )


def train_config(**changes) -> TrainConfig:
    cfg = load_train_config(PARAMS)
    optim = dataclasses.replace(cfg.optim, **changes.pop("optim", {}))
    return dataclasses.replace(
        cfg, optim=optim, num_workers=0, limit_train_batches=None, limit_val_batches=None, **changes
    )


def fake_train_batch(anchors: int = 2, seed: int = 0, negative_valid: tuple[bool, ...] | None = None) -> TrainBatch:
    """A [anchors; positives; negatives] fake batch (labels of the copies = the anchors')."""
    fb = make_batch(b=3 * anchors, seed=seed)
    labels = fb.meta.type_id[:anchors].repeat(3)
    fb = dataclasses.replace(fb, meta=dataclasses.replace(fb.meta, type_id=labels, dominant=labels < 2))
    valid = torch.tensor(negative_valid if negative_valid is not None else (True,) * anchors)
    return TrainBatch(fb, TripletLayout(valid), None)


def loader(batches: list[TrainBatch]) -> DataLoader:
    return DataLoader(batches, batch_size=None, collate_fn=lambda b: b)


def write_store(root: Path, n_train: int, n_val: int, seed: int = 0) -> FeatureStore:
    """A cache folder of random samples (two shards, row groups of 4), train then val rows."""
    samples = [
        random_sample(i, 6, 10, 2, 2, 3, seed=seed + i, split="train" if i < n_train else "val")
        for i in range(n_train + n_val)
    ]
    samples = [
        dataclasses.replace(s, meta=dataclasses.replace(s.meta, type_id=i % N_TYPES, dominant=i % N_TYPES < 2))
        for i, s in enumerate(samples)
    ]
    store = FeatureStore(root)
    store.shards_dir.mkdir(parents=True, exist_ok=True)
    half = len(samples) // 2
    write_shard(store.shards_dir / "a-0000.parquet", samples[:half], [], row_group_size=4)
    write_shard(store.shards_dir / "b-0000.parquet", samples[half:], [], row_group_size=4)
    return store


def stage_setup(tmp: Path, n_train: int = 12, n_val: int = 4, **train: object) -> Path:
    """A tiny store, the split stage's json files and a params.yaml for ``cafe-ad train`` in ``tmp``."""
    import json

    import yaml

    write_store(tmp / "cache", n_train, n_val)
    split = tmp / "data" / "split"
    split.mkdir(parents=True, exist_ok=True)
    (split / "scenario_types.json").write_text(json.dumps({f"type_{i}": i for i in range(N_TYPES)}))
    (split / "dominant_types.json").write_text(json.dumps({"dominant_type_ids": [0, 1]}))
    params = yaml.safe_load(PARAMS.read_text())
    params["cache"]["out_dir"] = str(tmp / "cache")
    fast = dataclasses.asdict(fast_model_config())
    params["model"].update(
        {
            k: fast[k]
            for k in ("dim", "num_heads", "decoder_depth", "fourier_frequencies", "points_hidden", "agent_encoder")
        }
    )
    t = params["train"]
    t.update(
        batch_size=2,
        num_workers=0,
        limit_train_batches=2,
        limit_val_batches=2,
        out_dir=str(tmp / "data" / "train"),
        reports_dir=str(tmp / "reports" / "train"),
    )
    t["optim"].update(epochs=2, warmup_epochs=1)
    for key, value in train.items():
        if key == "optim":
            t["optim"].update(value)
        else:
            t[key] = value
    path = tmp / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    return path

"""Training throughput and per-variant wall time on the default (``small``) profile.

1. Samples/s consumed by one training step (forward, backward, both optimiser steps) of the
   params.yaml model at ``train.batch_size`` anchors (x3 with the contrastive triplet), for a
   one-pass variant (pluto) and a two-pass one after warm-up (cafe); scenes of the paper's size
   (48 agents, 150 polygons, 5 statics, 4 reference lines). Compared with the feature loader's
   rate (the cache author measured ~650-1100 samples/s with 2 workers).
2. Wall time of ``cafe-ad train`` for each variant on the default profile: on the pipeline's
   feature store when data/cache and data/split exist, else on a synthetic store in a temp dir.

Run: ``.venv/bin/python benchmarks/bench_train.py``.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import torch
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cafe_ad.cli import main  # noqa: E402
from cafe_ad.features.dataset import collate_samples  # noqa: E402
from cafe_ad.model.config import load_model_config  # noqa: E402
from cafe_ad.model.losses import TripletLayout  # noqa: E402
from cafe_ad.training.config import load_train_config  # noqa: E402
from cafe_ad.training.data import TrainBatch  # noqa: E402
from cafe_ad.training.module import PlannerModule  # noqa: E402
from tests.support.feature_world import random_sample  # noqa: E402

LOADER_RATE = (650.0, 1100.0)  # samples/s, the feature-cache author's DataLoader measurement
AGENTS, POLYGONS, STATICS, LINES, FREE = 48, 150, 5, 4, 5
REPEATS = 3


def step_rate(variant: str, params: Path) -> float:
    model_cfg, cfg = load_model_config(params), load_train_config(params)
    n_types = 20
    dominant = torch.arange(n_types) < 8
    module = PlannerModule(model_cfg, cfg, variant, [str(i) for i in range(n_types)], dominant, None, 0.1)
    b = cfg.batch_size
    samples = [random_sample(i, AGENTS, POLYGONS, STATICS, LINES, FREE, seed=i) for i in range(3 * b)]
    samples = [
        dataclasses.replace(s, meta=dataclasses.replace(s.meta, type_id=i % n_types)) for i, s in enumerate(samples)
    ]
    batch = TrainBatch(collate_samples(samples), TripletLayout(torch.ones(b, dtype=torch.bool)), None)
    opts, _ = module.configure_optimizers()
    module.optimizers = lambda: opts  # outside a Trainer: plain optimisers
    module.manual_backward = lambda loss: loss.backward()
    module.log = module.log_dict = lambda *a, **k: None
    module.in_warmup = lambda: False
    module.train()
    module.training_step(batch, 0)  # warm up allocations
    start = time.perf_counter()
    for _ in range(REPEATS):
        module.training_step(batch, 0)
    return REPEATS * 3 * b / (time.perf_counter() - start)


def stage_times(params: Path) -> tuple[str, dict[str, float]]:
    have_pipeline = (REPO / "data" / "cache" / "index.parquet").exists() and (REPO / "data" / "split").exists()
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        p = yaml.safe_load(params.read_text())
        if have_pipeline:
            source, split_root = "pipeline data/cache", REPO
            p["cache"]["out_dir"] = str(REPO / p["cache"]["out_dir"])
        else:
            from tests.support.training import N_TYPES, write_store

            source, split_root = "synthetic store (40 train + 16 val random samples)", tmp
            write_store(tmp / "cache", 40, 16)
            (tmp / "data" / "split").mkdir(parents=True)
            (tmp / "data" / "split" / "scenario_types.json").write_text(
                json.dumps({f"t{i}": i for i in range(N_TYPES)})
            )
            (tmp / "data" / "split" / "dominant_types.json").write_text(json.dumps({"dominant_type_ids": [0, 1]}))
            p["cache"]["out_dir"] = str(tmp / "cache")
        p["train"]["out_dir"], p["train"]["reports_dir"] = str(tmp / "train"), str(tmp / "reports")
        params_tmp = tmp / "params.yaml"
        params_tmp.write_text(yaml.safe_dump(p))
        times = {}
        for variant in ("pluto", "apt", "csfi", "cafe"):
            start = time.perf_counter()
            main(["train", "--variant", variant, "--params", str(params_tmp), "--split-root", str(split_root)])
            times[variant] = time.perf_counter() - start
    return source, times


def bench() -> None:
    params = REPO / "params.yaml"
    cfg = load_train_config(params)
    print(f"torch threads {torch.get_num_threads()}, batch {cfg.batch_size} anchors x3 (triplet)")
    for variant in ("pluto", "cafe"):
        rate = step_rate(variant, params)
        lo, hi = LOADER_RATE
        print(
            f"train step [{variant}]: {rate:.1f} samples/s consumed; loader/train ratio {lo / rate:.0f}-{hi / rate:.0f}x"
        )
    source, times = stage_times(params)
    print(
        f"cafe-ad train on the default profile ({source}): "
        + ", ".join(f"{v} {t:.1f} s" for v, t in times.items())
        + f"; total {sum(times.values()):.1f} s"
    )


if __name__ == "__main__":
    bench()

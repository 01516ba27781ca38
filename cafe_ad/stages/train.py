"""``cafe-ad train --variant {pluto,apt,csfi,cafe}``: train one planner variant.

Reads the feature store (``cache.out_dir``), ``data/split/scenario_types.json`` and
``dominant_types.json``; writes ``<train.out_dir>/<variant>/`` (``epoch-NNN.ckpt`` per epoch,
``last.ckpt``, ``model.pt``), the training curves with dvclive to ``<train.reports_dir>/<variant>/``
and the final open-loop validation metrics (DVC metrics) to ``<train.reports_dir>/<variant>.json``.

Resume: the run folder carries a fingerprint of the params that shape it; with the same
params a rerun continues from ``last.ckpt`` (``--resume auto``, the default), otherwise the
folder is wiped and training starts over.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import logging
import sys
import time
from pathlib import Path

import lightning as L
import torch

from cafe_ad import outputs
from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.curation.runs import REPORTS_DIR, TRAIN_DIR, curated_training, runs_root
from cafe_ad.features.config import FeatureConfig
from cafe_ad.features.store import INDEX_FILE, cached_tokens
from cafe_ad.io import prepare_resumable_dir, source_digest, write_json
from cafe_ad.model.config import load_model_config
from cafe_ad.model.export import export_model
from cafe_ad.model.variants import VARIANTS
from cafe_ad.outputs import MODEL_FILE
from cafe_ad.training.augmentation import ContrastiveGenerator
from cafe_ad.training.checkpoint import epoch_checkpoints, last_checkpoint
from cafe_ad.training.config import TrainConfig, load_train_config
from cafe_ad.training.data import FeatureDataModule
from cafe_ad.training.ddp import RankConsistency
from cafe_ad.training.mode_stats import target_mode_histogram
from cafe_ad.training.module import PlannerModule

log = logging.getLogger(__name__)

DDP_STRATEGY = "ddp_find_unused_parameters_true"  # the release trains DDP with find_unused=True
DVCLIVE_DIR = "{reports}/{variant}"
ACCELERATORS = ("auto", "cpu", "gpu")  # Lightning accelerator names --accelerator accepts


def read_types(split_root: Path) -> tuple[list[str], torch.Tensor]:
    """Type names by id and the (n_types,) dominant mask from the split stage's json files."""
    types_path, dom_path = split_root / outputs.SCENARIO_TYPES, split_root / outputs.DOMINANT_TYPES
    for p in (types_path, dom_path):
        if not p.exists():
            raise FileNotFoundError(f"{p}: missing; run the split stage first")
    mapping = json.loads(types_path.read_text())
    names = [None] * len(mapping)
    for name, i in mapping.items():
        if not 0 <= i < len(mapping) or names[i] is not None:
            raise ValueError(f"{types_path}: ids must be 0..{len(mapping) - 1}, each once")
        names[i] = name
    ids = json.loads(dom_path.read_text()).get("dominant_type_ids")
    if ids is None:
        raise ValueError(f"{dom_path}: no 'dominant_type_ids' entry")
    dominant = torch.zeros(len(names), dtype=torch.bool)
    dominant[torch.as_tensor(ids, dtype=torch.long)] = True
    return names, dominant


def file_md5(path: Path) -> str | None:
    """md5 of a file (the store's index: a rebuilt cache restarts training), None if absent."""
    return hashlib.md5(path.read_bytes()).hexdigest() if path.exists() else None


def device_count(cfg: TrainConfig) -> int:
    if cfg.devices != "auto":
        return int(cfg.devices)
    return torch.cuda.device_count() if cfg.accelerator in ("auto", "gpu", "cuda") and torch.cuda.is_available() else 1


def build_trainer(
    cfg: TrainConfig,
    run_dir: Path,
    reports_dir: Path,
    variant: str,
    resume: bool,
    callbacks: tuple[L.Callback, ...] = (),
) -> L.Trainer:
    from dvclive.lightning import DVCLiveLogger  # dvclive must not touch dvc.yaml or make experiments

    logger = DVCLiveLogger(
        dir=str(reports_dir / variant), dvcyaml=False, save_dvc_exp=False, resume=resume, report=None
    )
    return L.Trainer(
        max_epochs=cfg.optim.epochs, accelerator=cfg.accelerator, devices=cfg.devices, precision=cfg.precision,
        num_nodes=cfg.num_nodes, strategy=DDP_STRATEGY if device_count(cfg) * cfg.num_nodes > 1 else "auto",
        limit_train_batches=cfg.limit_train_batches, limit_val_batches=cfg.limit_val_batches,
        callbacks=[epoch_checkpoints(run_dir), *callbacks], logger=logger, log_every_n_steps=cfg.log_every_n_steps,
        num_sanity_val_steps=0, reload_dataloaders_every_n_epochs=1, use_distributed_sampler=False,
        deterministic=False, enable_model_summary=False,
    )  # fmt: skip


def train_variant(
    variant: str,
    params: Path,
    split_root: Path,
    resume: str,
    accelerator: str | None = None,
    curated: str | None = None,
) -> dict:
    """The whole stage for one variant; returns the metrics json's content.

    ``accelerator`` overrides ``train.accelerator`` for this run (``make train-gpu``: the same
    params on a CUDA machine); the model and its outputs do not depend on it. ``curated``: train
    on that strategy's curated split instead (its training tokens and its own dominant mask),
    into ``<curate.runs.root>/<strategy>/`` (``cafe_ad/curation/runs.py``)."""
    model_cfg, cfg = load_model_config(params), load_train_config(params)
    if accelerator is not None:
        cfg = dataclasses.replace(cfg, accelerator=accelerator)
    if cfg.torch_threads > 0:
        torch.set_num_threads(cfg.torch_threads)
    feat = load_section(FeatureConfig, "cache", params)
    type_names, dominant = read_types(split_root)
    run_dir, reports, tokens = Path(cfg.out_dir) / variant, Path(cfg.reports_dir), None
    if curated is not None:
        tokens, dominant = curated_training(curated, type_names, params, split_root)
        missing = len(tokens - cached_tokens(Path(feat.out_dir), cfg.train_splits))
        if missing:
            raise ValueError(
                f"{Path(feat.out_dir)}: {missing} of the {len(tokens)} training tokens of curated split "
                f"{curated!r} are not cached as {list(cfg.train_splits)} (the cache holds the split "
                "stage's training sample: make split.train_size at least the curated pool)"
            )
        root = split_root / runs_root(curated, params)
        run_dir, reports = root / TRAIN_DIR / variant, root / REPORTS_DIR
    fingerprint = {
        "variant": variant,
        "model": dataclasses.asdict(model_cfg),
        "train": dataclasses.asdict(cfg),
        "types": type_names,
        "dominant": dominant.tolist(),
        "code": source_digest("cafe_ad.training", "cafe_ad.model"),
        "cache_index_md5": file_md5(Path(feat.out_dir) / INDEX_FILE),
        "curated": None if tokens is None else [curated, hashlib.md5("\n".join(sorted(tokens)).encode()).hexdigest()],
    }
    reusable = prepare_resumable_dir(run_dir, fingerprint)
    ckpt = None
    if resume == "auto":
        ckpt = last_checkpoint(run_dir) if reusable else None
    elif resume != "never":
        ckpt = Path(resume)
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    res = feat.cost_map.resolution_m if feat.cost_map.enabled else None
    dt = 1.0 / feat.sample_rate_hz
    generator = (
        ContrastiveGenerator(cfg.augmentation, cfg.seed, feat.history_steps, dt, res) if cfg.contrastive else None
    )
    data = FeatureDataModule(
        Path(feat.out_dir), cfg.seed, cfg.batch_size, cfg.num_workers, cfg.train_splits, cfg.val_splits, generator,
        cfg.shuffle_window_groups, tokens,
    )  # fmt: skip
    module = PlannerModule(model_cfg, cfg, variant, type_names, dominant, res, dt)
    ranks = RankConsistency()
    trainer = build_trainer(cfg, run_dir, reports, variant, resume=ckpt is not None, callbacks=(ranks,))
    start = time.perf_counter()
    # our checkpoints hold RNG states (numpy arrays): not loadable with weights_only
    trainer.fit(module, datamodule=data, ckpt_path=str(ckpt) if ckpt else None, weights_only=False)
    if not module.val_metrics and cfg.val_splits and cfg.limit_val_batches != 0:
        # resumed after the last epoch: fit ran no validation, and the report would have none
        trainer.validate(module, datamodule=data, verbose=False)
    wall = time.perf_counter() - start
    result = {
        "variant": variant,
        "curated": curated,
        "train_samples": None if tokens is None else len(tokens),
        "epochs": trainer.current_epoch,
        "steps": module.planner_steps(),
        "resumed_from": str(ckpt) if ckpt else None,
        "parameters": sum(p.numel() for p in module.model.parameters()),
        "device": str(module.device),
        "wall_s": wall,
        "ddp": ranks.report,  # every rank's parameter and CSFI-generator digests (cafe_ad/training/ddp.py)
        "val": {k: v for k, v in sorted(module.val_metrics.items()) if "/" not in k},
        "val_per_type": per_type(module.val_metrics),
        # the mode choice against its target on the val samples (a prior-only classifier piles
        # its choices on one mode: cafe_ad/training/metrics.py)
        "val_modes": module.val_modes,
        # the classification targets' distribution (mode bins vs the data's speeds)
        "target_modes": {
            split: target_mode_histogram(
                data.store, (split,), model_cfg, cfg.batch_size, tokens if split in cfg.train_splits else None
            ).as_json()
            for split in (*cfg.train_splits, *cfg.val_splits)
        },
    }
    if trainer.is_global_zero:
        export_model(run_dir / MODEL_FILE, module.model, model_cfg, feat, cfg, variant, type_names)
        write_json(reports / f"{variant}.json", result)
    return result


def per_type(metrics: dict[str, float]) -> dict[str, dict[str, float]]:
    """``{type: {metric: value}}`` from the flat ``<metric>/<type>`` entries of the validation metrics."""
    out: dict[str, dict[str, float]] = {}
    for key, value in sorted(metrics.items()):
        if "/" in key:
            name, scenario_type = key.split("/", 1)
            out.setdefault(scenario_type, {})[name] = value
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--variant", required=True, choices=sorted(VARIANTS), help="planner variant to train")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file")
    p.add_argument("--split-root", type=Path, default=Path("."), help="folder holding data/split/ (and data/curate/)")
    p.add_argument(
        "--curated",
        default=None,
        metavar="STRATEGY",
        help="train on this curate.runs strategy's curated split, into <curate.runs.root>/<strategy>/",
    )
    p.add_argument(
        "--resume",
        default="auto",
        help="'auto': continue from last.ckpt when the params match; 'never'; or a checkpoint path",
    )
    p.add_argument(
        "--accelerator",
        choices=ACCELERATORS,
        default=None,
        help="override train.accelerator for this run (e.g. gpu on a CUDA machine; the outputs "
        "land in the same train.out_dir/<variant>/ for the CPU stages)",
    )


def run(args: argparse.Namespace) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    try:
        result = train_variant(args.variant, args.params, args.split_root, args.resume, args.accelerator, args.curated)
    except (FileNotFoundError, ValueError) as err:
        if args.curated is None:
            raise
        print(f"cafe-ad train: {err}", file=sys.stderr)
        return 1
    val = result["val"]
    shown = ", ".join(f"{k} {val[k]:.3f}" for k in ("ade_8s", "fde_8s", "min_ade") if k in val)
    print(
        f"train {args.variant}: {result['epochs']} epochs, {result['steps']} steps in "
        f"{result['wall_s']:.0f} s on {result['device']}; val {shown}"
    )
    return 0

"""Training throughput on this CPU, where a step's time goes, and the model's FLOPs vs matmul rate.

On the pipeline's feature store (data/cache, after ``dvc repro cache``), else on a synthetic
store of random samples in a temp dir, with the params.yaml model and ``train`` section:

1. Per-stage cost, measured one stage at a time in this process (``train.torch_threads``):
   loading (row-group read + decode, per sample), augmentation (PLUTO's contrastive generator,
   per anchor), collation (per step), and per variant forward (+ loss), backward and the
   optimiser steps; ``cafe``/``csfi`` after warm-up, whose second pass with CSFI is the
   difference to ``pluto``/``apt``.
   Times are this process's CPU seconds (one torch thread), robust to other jobs on the cores.
2. Anchors/s of a step = batch_size / (forward + backward + optimiser), and with the loader's
   per-anchor cost (load x 1 + augment + collate share) added serially (num_workers = 0) or
   hidden behind the step (workers on the other cores: the step bounds the rate).
3. FLOPs per anchor of forward + backward (torch's FlopCounterMode: matmuls, convolutions and
   attention; element-wise work is not counted) against a measured fp32 matmul rate at the
   same thread count: headroom = rate / (FLOPs per anchor x anchors/s).

    .venv/bin/python benchmarks/bench_train_profile.py [--steps 12] [--variants pluto cafe]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cafe_ad.config import load_section  # noqa: E402
from cafe_ad.features.config import FeatureConfig  # noqa: E402
from cafe_ad.features.dataset import ShardedFeatureDataset  # noqa: E402
from cafe_ad.features.store import FeatureStore  # noqa: E402
from cafe_ad.model.config import load_model_config  # noqa: E402
from cafe_ad.training.augmentation import ContrastiveGenerator  # noqa: E402
from cafe_ad.training.config import load_train_config  # noqa: E402
from cafe_ad.training.data import collate_plain, collate_triplets  # noqa: E402
from cafe_ad.training.module import PlannerModule  # noqa: E402

PARAMS = REPO / "params.yaml"
N_TYPES = 20  # classifier classes on the synthetic store (the pipeline's come from data/split)
MATMUL_N = 512
# this process's CPU seconds: on cores shared with other jobs, wall time counts their work too
# (one torch thread, so CPU time is the work done); the matmul rate is the best of 20 runs
CLOCK = time.process_time


def matmul_gflops(n: int = MATMUL_N, repeats: int = 20) -> float:
    """Best fp32 GFLOP/s of an n x n matmul at the current thread count."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    a @ b
    best = float("inf")
    for _ in range(repeats):
        t = CLOCK()
        a @ b
        best = min(best, CLOCK() - t)
    return 2 * n**3 / best / 1e9


def store_and_types(tmp: Path) -> tuple[FeatureStore, list[str], torch.Tensor, str]:
    """The pipeline's store and types when built, else a synthetic store."""
    feat = load_section(FeatureConfig, "cache", PARAMS)
    root = REPO / feat.out_dir
    if (root / "index.parquet").exists() and (REPO / "data" / "split" / "scenario_types.json").exists():
        from cafe_ad.stages.train import read_types

        names, dominant = read_types(REPO)
        return FeatureStore(root), names, dominant, f"pipeline {feat.out_dir}"
    from tests.support.training import write_store

    store = write_store(tmp / "cache", 64, 8)
    return store, [f"t{i}" for i in range(N_TYPES)], torch.arange(N_TYPES) < 4, "synthetic store (64 random samples)"


def module_for(variant: str, names: list[str], dominant: torch.Tensor) -> tuple[PlannerModule, list]:
    """A module outside a Trainer: plain optimisers, no logging, after warm-up."""
    model_cfg, cfg = load_model_config(PARAMS), load_train_config(PARAMS)
    feat = load_section(FeatureConfig, "cache", PARAMS)
    torch.manual_seed(0)
    module = PlannerModule(model_cfg, cfg, variant, names, dominant, None, feat.dt_s)
    opts, _ = module.configure_optimizers()
    module.optimizers = lambda: opts
    module.in_warmup = lambda: False
    module.train()
    return module, opts


def step_parts(module: PlannerModule, opts: list, batch) -> tuple[float, float, float]:
    """(forward + loss, backward, optimiser) seconds of one training step (as ``training_step``)."""
    t0 = CLOCK()
    passes = module.planner_passes(batch)
    total = torch.stack([terms.total for _, _, terms in passes]).mean()
    logits = passes[-1][1].scenario_logits
    if logits is not None:
        total = total + torch.nn.functional.cross_entropy(logits, batch.features.meta.type_id)
    if len(passes) > 1:
        module.relevance_step += 1
    t1 = CLOCK()
    for opt in opts:
        opt.zero_grad()
    total.backward()
    t2 = CLOCK()
    for opt in opts:
        opt.step()
    return t1 - t0, t2 - t1, CLOCK() - t2


def step_flops(module: PlannerModule, batch) -> int:
    """Counted FLOPs of forward + loss + backward of one step.

    The counter cannot follow CSFI's inner ``autograd.grad`` (the relevance probe), so a
    two-pass step counts one plain pass twice: an upper bound where ``forward_pair`` shares the
    encoder prefix (the CSFI interpolation and probe themselves are small)."""
    v = module.variant
    with FlopCounterMode(display=False) as counter:
        out = module.model(batch.features, prune=v.apt and not v.csfi)
        module._loss(out, batch).total.backward()
    module.zero_grad()
    return counter.get_total_flops() * (2 if v.csfi else 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=12, help="timed steps per variant (after 2 warm-up steps)")
    ap.add_argument("--variants", nargs="+", default=["pluto", "apt", "csfi", "cafe"])
    args = ap.parse_args()
    cfg, feat = load_train_config(PARAMS), load_section(FeatureConfig, "cache", PARAMS)
    if cfg.torch_threads > 0:
        torch.set_num_threads(cfg.torch_threads)
    b = cfg.batch_size
    with tempfile.TemporaryDirectory() as tmp:
        store, names, dominant, source = store_and_types(Path(tmp))
        n_anchor = (args.steps + 2) * b
        base = ShardedFeatureDataset(
            store, cfg.seed, True, splits=cfg.train_splits, window_groups=cfg.shuffle_window_groups
        )
        t = CLOCK()
        epoch = list(base)  # a whole epoch: row-group reads amortised as in training
        load = (CLOCK() - t) / len(epoch)
        anchors = epoch[:n_anchor]
        gen = ContrastiveGenerator(cfg.augmentation, cfg.seed, feat.history_steps, feat.dt_s, None)
        t = CLOCK()
        triplets = [(a, *gen(a, 0)) for a in anchors] if cfg.contrastive else anchors
        augment = (CLOCK() - t) / len(anchors) if cfg.contrastive else 0.0
        collate = collate_triplets if cfg.contrastive else collate_plain
        t = CLOCK()
        batches = [collate(triplets[i : i + b]) for i in range(0, len(triplets) - b + 1, b)]
        coll = (CLOCK() - t) / len(batches)
    rate = matmul_gflops()
    print(
        f"{source}; torch {torch.__version__}, {torch.get_num_threads()} thread(s); batch {b} anchors"
        f"{' x3 (triplet)' if cfg.contrastive else ''}; model D={load_model_config(PARAMS).dim}, "
        f"M={load_model_config(PARAMS).num_modes}"
    )
    print(f"fp32 matmul {MATMUL_N}^3: {rate:.1f} GFLOP/s")
    print(
        f"loader per anchor: load {load * 1e3:.1f} ms, augment {augment * 1e3:.1f} ms, "
        f"collate {coll / b * 1e3:.1f} ms (collate per step {coll * 1e3:.1f} ms)"
    )
    loader_anchor = load + augment + coll / b
    for variant in args.variants:
        module, opts = module_for(variant, names, dominant)
        parts = []
        for i, batch in enumerate(batches):
            f, bw, o = step_parts(module, opts, batch)
            if i >= 2:
                parts.append((f, bw, o))
        fwd, bwd, opt = (statistics.median(p[k] for p in parts) for k in range(3))
        flops = step_flops(module, batches[0])
        step = fwd + bwd + opt
        model_rate, serial_rate = b / step, b / (step + b * loader_anchor)
        used = flops / step / 1e9
        print(
            f"{variant:6s}: forward {fwd * 1e3:6.1f} ms, backward {bwd * 1e3:6.1f} ms, optimiser {opt * 1e3:5.1f} ms"
            f" (median of {len(parts)} steps) -> {model_rate:5.1f} anchors/s (step only), "
            f"{serial_rate:5.1f} anchors/s with the loader in-line; "
            f"{flops / b / 1e6:7.1f} MFLOP/anchor (fwd+bwd){' (upper bound)' if module.variant.csfi else ''}, "
            f"{used:5.2f} GFLOP/s used, headroom {rate / used:5.1f}x"
        )


if __name__ == "__main__":
    main()

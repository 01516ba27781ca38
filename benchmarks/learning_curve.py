"""Learning curve: open-loop ADE and closed-loop CLS-NR (no post-processing) vs training budget.

    make bench-curve   (= .venv/bin/python benchmarks/learning_curve.py)
    .venv/bin/python benchmarks/learning_curve.py --budgets 250 1000 4000 16000 --variants pluto cafe

Needs the pipeline's data up to the cache (``dvc repro cache``: data/nuplan, data/split,
data/cache). For each (variant, budget, seed) it trains the params.yaml model with ``cafe-ad
train`` into ``--workspace``/<variant>-<steps>-s<seed>/ (resumable: a finished run is reused),
then measures:

- ADE@8s of the selected candidate over every sample of the val split (per-sample values, so
  the mean carries its bootstrap interval over samples);
- CLS-NR without post-processing (the ``pluto`` / ``cafe`` evaluate planners, non-reactive
  agents, failed simulations scored 0) on a fixed evaluation set: ``--per-type`` test-split
  scenarios of every type present, drawn with ``--eval-seed`` (stated in the output), the same
  set for every run, with its bootstrap interval over scenarios;
- the wall time of training and of the evaluation on this machine.

A budget of S optimiser steps runs E = max(--min-epochs, ceil(S / full epoch)) epochs of
ceil(S / E) batches (capped at a full epoch; ``train.optim.warmup_epochs`` keeps the CSFI-free
first epoch), so the schedule's warm-up and cosine cover the whole budget; the steps actually
taken are printed. With several ``--seeds`` the spread over seeds is printed per budget.
Not part of ``make bench`` (it trains).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cafe_ad.analysis.bootstrap import mean_ci  # noqa: E402
from cafe_ad.config import load_section  # noqa: E402
from cafe_ad.features.dataset import ShardedFeatureDataset, collate_samples  # noqa: E402
from cafe_ad.features.store import FeatureStore  # noqa: E402
from cafe_ad.model.losses import future_state  # noqa: E402
from cafe_ad.outputs import MODEL_FILE  # noqa: E402
from cafe_ad.sim.evaluation import simulate_table  # noqa: E402
from cafe_ad.sim.metrics.aggregate import SCORE  # noqa: E402
from cafe_ad.sim.metrics.config import EvaluateConfig  # noqa: E402
from cafe_ad.sim.runner import STATUS_OK  # noqa: E402
from cafe_ad.training.inference import load_planner  # noqa: E402
from cafe_ad.training.metrics import XY, ade_fde, displacement, selected_trajectory  # noqa: E402

PARAMS = REPO / "params.yaml"
EGO = 0
RESAMPLES, CONFIDENCE = 2000, 0.95
EVAL_BATCH = 16


def budget_schedule(steps: int, full_epoch: int, min_epochs: int) -> tuple[int, int]:
    """(epochs, batches per epoch) for a budget of ``steps`` optimiser steps."""
    epochs = max(min_epochs, math.ceil(steps / full_epoch))
    return epochs, min(full_epoch, math.ceil(steps / epochs))


def write_params(path: Path, run_dir: Path, epochs: int, batches: int, seed: int, overrides: dict) -> Path:
    p = yaml.safe_load(PARAMS.read_text())
    t = p["train"]
    t["optim"]["epochs"], t["limit_train_batches"], t["seed"] = epochs, batches, seed
    p["model"]["csfi_seed"] = seed
    t["out_dir"], t["reports_dir"] = str(run_dir / "train"), str(run_dir / "reports")
    for dotted, value in overrides.items():
        node = p
        *parents, leaf = dotted.split(".")
        for k in parents:
            node = node[k]
        node[leaf] = value
    p["cache"]["out_dir"] = str(REPO / p["cache"]["out_dir"])
    path.write_text(yaml.safe_dump(p, sort_keys=False))
    return path


def val_ade(model_path: Path, store: FeatureStore, splits: tuple[str, ...], horizon_steps: int) -> np.ndarray:
    """(n,) per-sample ADE over the first ``horizon_steps`` of the selected candidate, val split."""
    model, cfg = load_planner(model_path)
    out = []
    samples = list(ShardedFeatureDataset(store, 0, False, splits=splits))
    with torch.no_grad():
        for i in range(0, len(samples), EVAL_BATCH):
            fb = collate_samples(samples[i : i + EVAL_BATCH])
            pred = model(fb, prune=False)
            state, valid = future_state(fb.agents, cfg.history_frames, cfg.future_steps)
            err = displacement(selected_trajectory(pred)[..., XY], state[:, EGO, :, :2])
            s, c, _, _ = ade_fde(err, valid[:, EGO], horizon_steps)
            out.append((s / c.clamp(min=1)).numpy())
    return np.concatenate(out)


def eval_set(split_path: Path, per_type: int, seed: int) -> pd.DataFrame:
    """``per_type`` test scenarios of every type present (fewer where a type has fewer), seeded."""
    t = pd.read_parquet(split_path)
    t = t[t["split"] == "test"].sort_values(["scenario_type", "token"], kind="stable")
    rng = np.random.default_rng(seed)
    parts = [
        g.iloc[np.sort(rng.choice(len(g), size=min(per_type, len(g)), replace=False))]
        for _, g in t.groupby("scenario_type", sort=True)
    ]
    return pd.concat(parts, ignore_index=True)[["token", "log_name", "scenario_type"]]


def losses_text(res: pd.DataFrame) -> str:
    """Where the closed-loop points go, over the simulated scenarios that ran: the ego's progress
    along the expert's route against the expert's, and the shares with an at-fault collision (by
    what was hit) and with a drivable-area violation."""
    ok = res[res["status"] == STATUS_OK]
    if ok.empty:
        return "no scenario ran"
    hit = ok["no_ego_at_fault_collisions"] < 1
    return (
        f"progress {ok['ego_progress_along_expert_route.ego_progress_m'].mean():.1f} m of the expert's "
        f"{ok['ego_progress_along_expert_route.expert_progress_m'].mean():.1f} m; making progress "
        f"{ok['ego_is_making_progress'].mean():.0%}; at-fault collision {hit.mean():.0%} (vehicle "
        f"{(ok['no_ego_at_fault_collisions.at_fault_vehicle'] > 0).mean():.0%}, pedestrian or cyclist "
        f"{(ok['no_ego_at_fault_collisions.at_fault_vru'] > 0).mean():.0%}); off the drivable area "
        f"{(ok['drivable_area_compliance'] < 1).mean():.0%}"
    )


def ci_text(values: np.ndarray, scale: float, rng: np.random.Generator) -> str:
    iv = mean_ci(values * scale, RESAMPLES, CONFIDENCE, rng)
    return f"{iv.estimate:6.2f} [{iv.low:6.2f}, {iv.high:6.2f}]"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budgets", type=int, nargs="+", default=[250, 1000, 4000, 16000])
    ap.add_argument("--variants", nargs="+", default=["pluto", "cafe"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--per-type", type=int, default=1, help="evaluation scenarios per test-split type")
    ap.add_argument("--eval-seed", type=int, default=0)
    ap.add_argument("--types", nargs="*", default=None, help="evaluate only these types (default: every test type)")
    ap.add_argument("--min-epochs", type=int, default=5)
    ap.add_argument("--workers", type=int, default=None, help="simulation processes (default evaluate.workers)")
    ap.add_argument("--workspace", type=Path, default=REPO / "data" / "learning_curve")
    ap.add_argument(
        "--set",
        dest="overrides",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="extra params overrides, e.g. train.accelerator=gpu (YAML values)",
    )
    args = ap.parse_args()
    from cafe_ad.cli import main as cli

    overrides = {k: yaml.safe_load(v) for k, v in (o.split("=", 1) for o in args.overrides)}
    base = yaml.safe_load(PARAMS.read_text())
    store = FeatureStore(REPO / base["cache"]["out_dir"])
    train_rows = int(
        sum(1 for _ in ShardedFeatureDataset(store, 0, False, splits=tuple(base["train"]["train_splits"])))
    )
    full_epoch = train_rows // int(base["train"]["batch_size"]) or 1
    horizon = int(round(max(base["train"]["metric_horizons_s"]) * base["cache"]["sample_rate_hz"]))
    table = eval_set(REPO / "data" / "split" / "split.parquet", args.per_type, args.eval_seed)
    if args.types:
        table = table[table["scenario_type"].isin(args.types)].reset_index(drop=True)
    workers = load_section(EvaluateConfig, "evaluate", PARAMS).workers if args.workers is None else args.workers
    print(
        f"fixed evaluation set: {len(table)} test scenarios ({args.per_type} per type, seed {args.eval_seed}, "
        f"{table['scenario_type'].nunique()} types); val split ADE over every sample; "
        f"{train_rows} training samples = {full_epoch} batches per full epoch",
        flush=True,
    )
    rows = []
    for steps in args.budgets:
        epochs, batches = budget_schedule(steps, full_epoch, args.min_epochs)
        for variant in args.variants:
            for seed in args.seeds:
                run_dir = args.workspace / f"{variant}-{steps}-s{seed}"
                run_dir.mkdir(parents=True, exist_ok=True)
                params = write_params(run_dir / "params.yaml", run_dir, epochs, batches, seed, overrides)
                t0 = time.perf_counter()
                cli(["train", "--variant", variant, "--params", str(params), "--split-root", str(REPO)])
                train_s = time.perf_counter() - t0
                report = json.loads((run_dir / "reports" / f"{variant}.json").read_text())
                ade = val_ade(
                    run_dir / "train" / variant / MODEL_FILE, store, tuple(base["train"]["val_splits"]), horizon
                )
                t1 = time.perf_counter()
                res = simulate_table(table, variant, "nonreactive", "curve", workers, params, False, REPO)
                eval_s = time.perf_counter() - t1
                res.to_parquet(run_dir / "closed_loop.parquet")  # every metric of every scenario, for a closer look
                scores = np.where(res["status"] == STATUS_OK, res[SCORE].astype(float), 0.0)  # failed = 0
                rows.append(
                    dict(
                        variant=variant,
                        budget=steps,
                        steps=report["steps"],
                        seed=seed,
                        train_wall_s=train_s,
                        eval_wall_s=eval_s,
                        ade=ade,
                        cls=np.nan_to_num(scores),
                        failed=int((res["status"] != STATUS_OK).sum()),
                    )
                )
                rng = np.random.default_rng(0)
                print(
                    f"{variant:5s} budget {steps:6d} (steps {report['steps']:6d}, {epochs} x {batches}) seed {seed}: "
                    f"train {train_s:7.0f} s, eval {eval_s:5.0f} s; val ADE@8s {ci_text(ade, 1.0, rng)} m "
                    f"(n={len(ade)}); CLS-NR {ci_text(rows[-1]['cls'], 100.0, rng)} (n={len(scores)}, "
                    f"{rows[-1]['failed']} failed)\n      where it loses: {losses_text(res)}",
                    flush=True,
                )
    print("\nvariant budget steps seeds  train_s  ADE@8s mean (seed sd)  CLS-NR mean (seed sd)")
    for (variant, steps), grp in pd.DataFrame(rows).groupby(["variant", "budget"], sort=False):
        ade_m = np.array([a.mean() for a in grp["ade"]])
        cls_m = np.array([100 * c.mean() for c in grp["cls"]])
        sd = lambda v: f"{v.std(ddof=1):5.2f}" if len(v) > 1 else "  n/a"  # noqa: E731
        print(
            f"{variant:7s} {steps:6d} {int(grp['steps'].mean()):5d} {len(grp):5d} {grp['train_wall_s'].mean():8.0f}"
            f"  {ade_m.mean():6.2f} ({sd(ade_m)})        {cls_m.mean():6.2f} ({sd(cls_m)})"
        )


if __name__ == "__main__":
    main()

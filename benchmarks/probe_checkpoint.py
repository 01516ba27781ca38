"""What a trained planner does open-loop: the mode choice and the plan's endpoint against the expert.

    .venv/bin/python benchmarks/probe_checkpoint.py --checkpoint data/train/pluto/model.pt \
        --cache data/cache --split val [--limit 1500]

Prints, over the first ``--limit`` samples of a cache split (store order, so two checkpoints see the
same samples): the validation metrics of ``cafe_ad.training.metrics`` (ADE@8s, minADE, the mode
accuracy, the mode cross-entropy against the entropy of the target modes, the shares of target and
chosen modes), the chosen and the target mode per band of the ego's current speed (a classifier
that reads the scene follows the speed), and on the samples whose expert ends more than
``--turn-m`` to the side at 8 s the planned lateral endpoint against the expert's. Not part of
``make bench``; it is how the standing-still prior was diagnosed (README, "Training").
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cafe_ad.features.containers import StateIndex  # noqa: E402
from cafe_ad.features.dataset import ShardedFeatureDataset, collate_samples  # noqa: E402
from cafe_ad.features.store import FeatureStore  # noqa: E402
from cafe_ad.model.losses import future_state  # noqa: E402
from cafe_ad.training.inference import load_planner  # noqa: E402
from cafe_ad.training.metrics import OpenLoopAccumulator, mode_shares, selected_trajectory  # noqa: E402
from cafe_ad.training.mode_stats import mode_target  # noqa: E402

EGO, HORIZON_S, BATCH = 0, 8.0, 32
SPEED_BANDS_MPS = (0.5, 3.0, 6.0, 9.0)  # edges between the printed speed bands


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", type=Path, required=True, help="model.pt or a .ckpt of the train stage")
    ap.add_argument("--cache", type=Path, required=True, help="the feature cache folder")
    ap.add_argument("--split", default="val")
    ap.add_argument("--limit", type=int, default=1500, help="samples read (store order)")
    ap.add_argument("--turn-m", type=float, default=3.0, help="|lateral| of the expert at 8 s that counts as a turn")
    args = ap.parse_args()
    model, cfg = load_planner(args.checkpoint)
    samples = list(
        itertools.islice(
            iter(ShardedFeatureDataset(FeatureStore(args.cache), 0, False, splits=(args.split,))), args.limit
        )
    )
    if not samples:
        raise SystemExit(f"{args.cache}: no samples of split {args.split!r}")
    acc = OpenLoopAccumulator((HORIZON_S,), [cfg.future_steps], 0)
    speed, m_target, m_chosen, has, end_gt, end_plan, end_ok = ([] for _ in range(7))
    with torch.no_grad():
        for start in range(0, len(samples), BATCH):
            batch = collate_samples(samples[start : start + BATCH])
            out = model(batch, prune=False)
            state, valid = future_state(batch.agents, cfg.history_frames, cfg.future_steps)
            target = mode_target(batch, cfg)
            acc.update(out, state[:, EGO, :, :2], valid[:, EGO], out.line_valid, None, target)
            flat = out.logits.reshape(batch.batch_size, -1)
            speed.append(batch.current_state[:, StateIndex.V_LONG])
            m_target.append(target.mode)
            m_chosen.append(flat.argmax(dim=1) % cfg.num_modes)
            has.append(target.has_line)
            end_gt.append(state[:, EGO, -1, :2])
            end_plan.append(selected_trajectory(out)[:, -1, :2])
            end_ok.append(valid[:, EGO, -1])
    shares, metrics = mode_shares(acc.state()), OpenLoopAccumulator.compute_from(acc.state())
    print(f"{args.checkpoint} on {len(samples)} {args.split} samples of {args.cache}")
    for key in ("ade_8s", "min_ade", "mode_accuracy", "mode_ce", "target_mode_entropy"):
        print(f"  {key:>20}: {metrics.get(key, float('nan')):.3f}")
    print("  target mode shares:", " ".join(f"{v:.2f}" for v in shares["target"]))
    print("  chosen mode shares:", " ".join(f"{v:.2f}" for v in shares["chosen"]))
    v, mt, mc, h = (torch.cat(x).numpy() for x in (speed, m_target, m_chosen, has))
    band = np.digitize(v, SPEED_BANDS_MPS)
    edges = (0.0, *SPEED_BANDS_MPS, float("inf"))
    print("  speed band m/s | n | mean target mode | mean chosen mode")
    for b in range(len(edges) - 1):
        sel = (band == b) & h
        if sel.any():
            print(f"  [{edges[b]:.1f}, {edges[b + 1]:.1f}) | {sel.sum()} | {mt[sel].mean():.2f} | {mc[sel].mean():.2f}")
    gt, plan, ok = (torch.cat(x).numpy() for x in (end_gt, end_plan, end_ok))
    gt, plan = gt[ok], plan[ok]
    turn = np.abs(gt[:, 1]) > args.turn_m
    print(
        f"  endpoint at 8 s, {ok.sum()} samples: corr(x) {np.corrcoef(gt[:, 0], plan[:, 0])[0, 1]:.2f}, corr(y) {np.corrcoef(gt[:, 1], plan[:, 1])[0, 1]:.2f}"
    )
    if turn.any():
        agree = (np.sign(gt[turn, 1]) == np.sign(plan[turn, 1])).mean()
        print(
            f"  turns (|y| > {args.turn_m:g} m at 8 s), {turn.sum()} samples: expert |y| {np.abs(gt[turn, 1]).mean():.1f} m, "
            f"plan |y| {np.abs(plan[turn, 1]).mean():.1f} m, same side {agree:.2f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

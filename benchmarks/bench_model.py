"""Training-step time of each planner variant relative to ``pluto``, and CSFI time vs batch size.

A step is forward + backward + AdamW step (+ the classifier's own step); ``csfi`` / ``cafe`` run
the post-warm-up step, (L(E) + L(E')) / 2, with two ``forward`` passes and (``+pair``) with
``forward_pair``'s shared encoder prefix. Run: ``PYTHONPATH=. .venv/bin/python
benchmarks/bench_model.py [--batch 8 --agents 33 --polygons 80 --repeats 5]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import torch
import torch.nn.functional as F

from cafe_ad.model.config import load_model_config
from cafe_ad.model.csfi import CsfiInputs, ScenarioClassifier, interpolate
from cafe_ad.model.losses import planner_loss
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.schedule import parameter_groups
from cafe_ad.model.variants import VARIANTS, Variant
from tests.model.fake_batch import make_batch

N_TYPES = 50
COST_MAP_RES = 0.2


def train_step(model: CafeModel, variant: Variant, batch, opt, clf_opt, gen: torch.Generator, pair: bool) -> None:
    """One optimiser step; ``pair`` runs the CSFI step's two passes through ``forward_pair``."""
    cfg = model.cfg
    if variant.csfi:
        csfi = CsfiInputs(batch.meta.type_id, torch.arange(N_TYPES) < 8, 0.7, gen)
        if pair:
            out1, out2 = model.forward_pair(batch, csfi)
        else:
            out1, out2 = model(batch, prune=False), model(batch, prune=variant.apt, csfi=csfi)
        loss = 0.5 * (
            planner_loss(out1, batch, cfg, None, COST_MAP_RES).total
            + planner_loss(out2, batch, cfg, None, COST_MAP_RES).total
        )
        clf_loss = F.cross_entropy(out2.scenario_logits, batch.meta.type_id)
        clf_opt.zero_grad()
        clf_loss.backward()
        clf_opt.step()
    else:
        loss = planner_loss(model(batch, prune=variant.apt), batch, cfg, None, COST_MAP_RES).total
    opt.zero_grad()
    loss.backward()
    opt.step()


def make_runner(cfg, variant: Variant, pair: bool):
    """A closure doing one training step of a fresh ``variant`` model."""
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, variant)
    opt = torch.optim.AdamW(parameter_groups(model, 1e-4), lr=1e-3)
    clf_opt = None
    if model.classifier is not None:  # the planner optimiser must not step the classifier
        opt = torch.optim.AdamW(model.planner_parameters(), lr=1e-3)
        clf_opt = torch.optim.AdamW(model.classifier.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(0)
    return lambda batch: train_step(model, variant, batch, opt, clf_opt, gen, pair)


def runners(cfg) -> dict[str, object]:
    """Every variant; the CSFI variants twice: two ``forward`` passes, and ``forward_pair`` with
    the shared encoder prefix (``+pair``)."""
    out = {name: make_runner(cfg, v, pair=False) for name, v in VARIANTS.items()}
    shared = dataclasses.replace(cfg, share_encoder_prefix=True)
    for name, v in VARIANTS.items():
        if v.two_pass:
            out[f"{name}+pair"] = make_runner(shared, v, pair=True)
    return out


CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}  # cpu: this process's CPU seconds


def time_variants(cfg, batch, repeats: int, warmup: int, clock: str = "wall") -> dict[str, list[float]]:
    """Step times per variant, measured round-robin so machine load hits all variants alike.

    ``clock="cpu"`` counts this process's CPU time, which a loaded machine inflates less than
    wall time (it does not count time the process waits for a core).
    """
    now = CLOCKS[clock]
    steps = runners(cfg)
    times: dict[str, list[float]] = {name: [] for name in steps}
    for i in range(warmup + repeats):
        for name, run in steps.items():
            t = now()
            run(batch)
            if i >= warmup:
                times[name].append(now() - t)
    return times


def time_csfi(batch_size: int, tokens: int, dim: int, repeats: int) -> float:
    torch.manual_seed(0)
    clf = ScenarioClassifier(dim, N_TYPES)
    feats = torch.randn(batch_size, tokens, dim, requires_grad=True)
    inputs = CsfiInputs(torch.randint(0, N_TYPES, (batch_size,)), torch.arange(N_TYPES) < 8, 0.7, torch.Generator())
    times = []
    for _ in range(repeats + 1):
        t = time.perf_counter()
        interpolate(feats, clf, inputs).features.sum().backward()
        times.append(time.perf_counter() - t)
    return statistics.median(times[1:])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--agents", type=int, default=33, help="agent rows incl. the ego")
    p.add_argument("--polygons", type=int, default=80)
    p.add_argument("--statics", type=int, default=5)
    p.add_argument("--lines", type=int, default=3)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--clock", choices=sorted(CLOCKS), default="wall")
    p.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's choice)")
    args = p.parse_args()
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    cfg = load_model_config()
    batch = make_batch(args.batch, args.agents, args.polygons, args.statics, args.lines, seed=0, cost_map=100)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, small config (D={cfg.dim})")
    print(f"batch B={args.batch} A={args.agents} M={args.polygons} S={args.statics} R={args.lines}")
    print(f"clock {args.clock}")
    times = time_variants(cfg, batch, args.repeats, args.warmup, args.clock)
    base_min, base_med = min(times["pluto"]), statistics.median(times["pluto"])
    for name, ts in times.items():
        lo, med = min(ts), statistics.median(ts)
        print(
            f"train step {name:10s} min {lo * 1000:7.1f} ms ({lo / base_min:4.2f}x pluto)"
            f"  median {med * 1000:7.1f} ms ({med / base_med:4.2f}x pluto)"
        )
    tokens = 1 + args.agents - 1 + args.polygons + args.statics
    for bs in (8, 16, 32, 64):
        t = time_csfi(bs, tokens, cfg.dim, args.repeats)
        print(f"CSFI fwd+bwd B={bs:3d} N={tokens} D={cfg.dim}: {t * 1000:7.2f} ms")


if __name__ == "__main__":
    main()

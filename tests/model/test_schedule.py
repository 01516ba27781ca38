"""pi_o's exact 500-step cycle and the WarmupCos learning rate."""

from __future__ import annotations

import math

import pytest
import torch

from cafe_ad.model.schedule import lr_scheduler, parameter_groups, relevance_quantile, warmup_cos_lr
from cafe_ad.training.config import load_train_config
from tests.model.conftest import PARAMS


def test_relevance_quantile_cycle_over_2000_steps(cfg):
    got = [relevance_quantile(s, cfg.relevance_schedule) for s in range(2000)]
    one_cycle = [0.9] * 100 + [0.8] * 100 + [0.7] * 100 + [0.6] * 100 + [0.5] * 100
    assert got == one_cycle * 4


def test_warmup_cos():
    o = load_train_config(PARAMS).optim
    lrs = [warmup_cos_lr(e, o) for e in range(o.epochs)]
    assert lrs[: o.warmup_epochs] == pytest.approx([o.lr * (e + 1) / o.warmup_epochs for e in range(o.warmup_epochs)])
    assert lrs[o.warmup_epochs] == pytest.approx(o.lr)
    assert all(a >= b for a, b in zip(lrs[o.warmup_epochs :], lrs[o.warmup_epochs + 1 :]))
    mid = o.warmup_epochs + (o.epochs - o.warmup_epochs) / 2
    assert warmup_cos_lr(int(mid), o) == pytest.approx(
        o.min_lr
        + 0.5
        * (o.lr - o.min_lr)
        * (1 + math.cos(math.pi * (int(mid) - o.warmup_epochs) / (o.epochs - o.warmup_epochs)))
    )
    assert warmup_cos_lr(o.epochs, o) == pytest.approx(o.min_lr)
    model = torch.nn.Sequential(torch.nn.Linear(2, 2), torch.nn.LayerNorm(2))
    opt = torch.optim.AdamW(parameter_groups(model, o.weight_decay), lr=o.lr)
    sched = lr_scheduler(opt, o)
    seen = []
    for _ in range(o.epochs):
        seen.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    assert seen == pytest.approx(lrs)
    # decay on the Linear weight only, not on its bias or the LayerNorm
    assert [len(g["params"]) for g in opt.param_groups] == [1, 3]

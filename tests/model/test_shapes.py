"""Shapes through every variant, with padded agents, polygons, statics and reference lines."""

from __future__ import annotations

import pytest
import torch

from cafe_ad.model.apt import kept_count
from cafe_ad.model.csfi import CsfiInputs
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import VARIANTS, get_variant
from tests.model.fake_batch import FUTURE, make_batch

N_TYPES = 5


@pytest.mark.parametrize("name", list(VARIANTS))
def test_forward_and_plan_shapes(cfg, name):
    v = get_variant(name)
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, v)
    b, a, m, s, r = 4, 9, 12, 3, 3
    batch = make_batch(b, a, m, s, r)
    csfi = None
    if v.csfi:
        csfi = CsfiInputs(batch.meta.type_id, torch.arange(N_TYPES) < 2, 0.7, torch.Generator().manual_seed(0))
    out = model(batch, prune=v.apt, csfi=csfi)
    ka, km, ks = a - 1, m, s
    if v.apt:
        for _ in cfg.apt.prune_after_blocks:
            ka, km, ks = (kept_count(n, cfg.apt.keep_ratio) for n in (ka, km, ks))
    assert out.trajectory.shape == (b, r, cfg.num_modes, FUTURE, 6)
    assert out.logits.shape == (b, r, cfg.num_modes)
    assert out.agent_prediction.shape == (b, ka, FUTURE, 6)
    assert out.ref_free.shape == (b, FUTURE, 4)
    assert out.hidden.shape == (b, cfg.dim)
    assert out.encoder.x.shape == (b, 1 + ka + km + ks, cfg.dim)
    assert out.encoder.key_padding.shape == out.encoder.x.shape[:2]
    assert (out.scenario_logits is not None) == v.csfi
    assert torch.isfinite(out.trajectory).all() and torch.isfinite(out.logits).all()
    # padded reference lines can never be chosen
    padded = ~batch.reference_lines.valid_mask.any(-1)
    assert (out.logits[padded] == -1e6).all()
    model.eval()
    traj, scores = model.plan(batch)
    assert traj.shape == (b, FUTURE, 3)
    assert scores.shape == (b, r * cfg.num_modes)
    torch.testing.assert_close(scores.sum(1), torch.ones(b))


def test_variant_guards(cfg):
    batch = make_batch()
    with pytest.raises(ValueError, match="no APT"):
        CafeModel(cfg, N_TYPES, get_variant("pluto"))(batch, prune=True)
    csfi = CsfiInputs(batch.meta.type_id, torch.ones(N_TYPES, dtype=torch.bool), 0.5, torch.Generator())
    with pytest.raises(ValueError, match="no CSFI"):
        CafeModel(cfg, N_TYPES, get_variant("apt"))(batch, prune=True, csfi=csfi)
    with pytest.raises(ValueError, match="unknown model variant"):
        get_variant("plutoo")


def test_determinism(cfg):
    """Same seed -> identical parameters, outputs and gradients (training mode, CSFI on)."""

    def run() -> tuple[torch.Tensor, torch.Tensor]:
        torch.manual_seed(3)
        model = CafeModel(cfg, N_TYPES, get_variant("cafe"))
        batch = make_batch(seed=5)
        csfi = CsfiInputs(batch.meta.type_id, torch.arange(N_TYPES) < 3, 0.6, torch.Generator().manual_seed(1))
        out = model(batch, prune=True, csfi=csfi)
        out.trajectory.sum().backward()
        grad = torch.cat([p.grad.flatten() for p in model.parameters() if p.grad is not None])
        return out.trajectory.detach(), grad

    (t1, g1), (t2, g2) = run(), run()
    assert torch.equal(t1, t2) and torch.equal(g1, g2)

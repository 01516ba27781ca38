"""Batches with an empty token group: no non-ego agent, polygon, static object or reference line,
either for the whole batch (the padded axis has size 0) or for some samples only (padding)."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from cafe_ad.model.csfi import CsfiInputs
from cafe_ad.model.decoder import PADDED_LINE_LOGIT
from cafe_ad.model.losses import planner_loss
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import get_variant
from tests.model.fake_batch import EMPTIABLE, FUTURE, make_batch, without

N_TYPES = 5
COST_MAP_RES = 0.2
B, A, M, S, R = 4, 6, 7, 3, 3
BLANKED = (1, 3)  # the samples emptied in the "some samples" case


def _small(cfg):
    return dataclasses.replace(cfg, dim=32, decoder_depth=1, num_modes=4)


def _batch(group: str, whole_batch: bool):
    if whole_batch:  # the collate's padded size of the group is 0
        sizes = {"agents": dict(a=1), "map": dict(m=0), "static_objects": dict(s=0), "reference_lines": dict(r=0)}
        return make_batch(**{**dict(b=B, a=A, m=M, s=S, r=R), **sizes[group]}, cost_map=40)
    return without(make_batch(B, A, M, S, R, cost_map=40), group, BLANKED)


def _csfi(batch, seed: int = 0) -> CsfiInputs:
    return CsfiInputs(batch.meta.type_id, torch.arange(N_TYPES) < 2, 0.7, torch.Generator().manual_seed(seed))


def _lineless(batch) -> torch.Tensor:
    return ~batch.reference_lines.valid_mask.any(-1).any(-1)  # (B,) sample without any line


@pytest.mark.parametrize("whole_batch", [True, False], ids=["batch", "some_samples"])
@pytest.mark.parametrize("group", EMPTIABLE)
@pytest.mark.parametrize("name", ["pluto", "cafe"])
def test_forward_losses_and_plan_with_an_empty_group(cfg, name, group, whole_batch):
    cfg = _small(cfg)
    variant = get_variant(name)
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, variant)
    batch = _batch(group, whole_batch)
    out = model(batch, prune=variant.apt, csfi=_csfi(batch) if variant.csfi else None)
    r_out = max(batch.reference_lines.valid_mask.shape[1], 1)
    assert out.trajectory.shape == (B, r_out, cfg.num_modes, FUTURE, 6)
    assert out.agent_prediction.shape[:2] == (B, out.kept.groups.agents)
    for t in (out.trajectory, out.logits, out.agent_prediction, out.ref_free, out.hidden, out.encoder.x):
        assert torch.isfinite(t).all()
    expect_lines = batch.reference_lines.valid_mask.any(-1)
    if expect_lines.shape[1] == 0:  # one padded candidate line
        expect_lines = torch.zeros(B, 1, dtype=torch.bool)
    assert torch.equal(out.line_valid, expect_lines)

    # samples without a line: no valid plan, every logit -1e6
    lineless = _lineless(batch)
    assert (out.logits[lineless] == PADDED_LINE_LOGIT).all()
    assert lineless.any() == (group == "reference_lines")

    # losses: finite, and the line-less samples' candidates get no gradient from the plan terms
    out.trajectory.retain_grad()
    out.logits.retain_grad()
    terms = planner_loss(out, batch, cfg, None, COST_MAP_RES)
    assert all(torch.isfinite(getattr(terms, k)) for k in ("reg", "cls", "pred", "collision", "ref_free", "total"))
    (terms.reg + terms.cls + terms.collision).backward(retain_graph=True)
    assert (out.trajectory.grad[lineless] == 0).all() and (out.logits.grad[lineless] == 0).all()
    assert (~lineless).any() == (out.trajectory.grad[~lineless].abs().sum() > 0)
    model.zero_grad()
    terms.total.backward()
    grads = [p.grad for p in model.planner_parameters() if p.grad is not None]
    assert grads and all(torch.isfinite(g).all() for g in grads)

    model.eval()
    traj, scores = model.plan(batch)
    assert traj.shape == (B, FUTURE, 3) and torch.isfinite(traj).all()
    torch.testing.assert_close(scores.sum(1), torch.ones(B))
    n_candidates = scores.shape[1]
    torch.testing.assert_close(scores[lineless], torch.full_like(scores[lineless], 1.0 / n_candidates))


@pytest.mark.parametrize("name", ["csfi", "cafe"])
def test_forward_pair_with_everything_empty(cfg, name):
    """Only the ego token: no agent, polygon, static object or line in the whole batch."""
    cfg = _small(cfg)
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, get_variant(name))
    batch = make_batch(b=3, a=1, m=0, s=0, r=0, cost_map=40)
    plain, augmented = model.forward_pair(batch, _csfi(batch))
    for out in (plain, augmented):
        assert out.encoder.x.shape == (3, 1, cfg.dim)
        assert (out.logits == PADDED_LINE_LOGIT).all()
        total = planner_loss(out, batch, cfg, None, COST_MAP_RES).total
        assert torch.isfinite(total)
    (planner_loss(plain, batch, cfg, None, COST_MAP_RES).total
     + planner_loss(augmented, batch, cfg, None, COST_MAP_RES).total).backward()  # fmt: skip
    assert all(torch.isfinite(p.grad).all() for p in model.planner_parameters() if p.grad is not None)


@pytest.mark.parametrize("group", EMPTIABLE)
def test_padding_does_not_leak_into_other_samples(cfg, group):
    """In eval (no batch statistics), emptying samples 1 and 3 leaves samples 0 and 2 alone."""
    cfg = _small(cfg)
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, get_variant("pluto")).eval()
    full = make_batch(B, A, M, S, R)
    with torch.no_grad():
        a, b = model(full, prune=False), model(without(full, group, BLANKED), prune=False)
    keep = [0, 2]
    torch.testing.assert_close(b.trajectory[keep], a.trajectory[keep])
    torch.testing.assert_close(b.logits[keep], a.logits[keep])
    torch.testing.assert_close(b.hidden[keep], a.hidden[keep])

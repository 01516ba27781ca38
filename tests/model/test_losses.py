"""The objective: mode assignment, contrastive and collision terms, and a tiny overfit run."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from cafe_ad.model.collision import ego_circles, sample_cost_map
from cafe_ad.model.csfi import CsfiInputs
from cafe_ad.model.losses import TripletLayout, assign_modes, contrastive_loss, planner_loss
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.schedule import relevance_quantile
from cafe_ad.model.variants import VARIANTS, get_variant
from tests.model.fake_batch import make_batch


def test_assign_modes_picks_nearest_valid_line_and_arc_mode():
    proj = torch.zeros(2, 3, 8, 2)
    proj[..., 1] = torch.tensor([0.5, -0.2, 3.0])[None, :, None]  # |lateral| per line
    proj[..., 0] = 35.0
    valid_points = torch.ones(2, 3, 4, dtype=torch.bool)
    valid_points[1, 1] = False  # sample 1: the nearest line is padding
    ego_valid = torch.ones(2, 80, dtype=torch.bool)
    ego_valid[1, 25:] = False  # 25 valid steps -> endpoint index 2
    proj[1, 0, 2, 0] = 500.0  # beyond the last mode: clamped
    r, m, has = assign_modes(proj, valid_points, ego_valid, num_modes=12, mode_interval_m=10.0)
    assert r.tolist() == [1, 0] and m.tolist() == [3, 11] and has.tolist() == [True, True]


def test_contrastive_loss_uses_valid_negatives_only():
    h = torch.tensor([[1.0, 0], [1.0, 0], [1.0, 0], [0, 1.0], [1.0, 0], [-1.0, 0]])
    valid = torch.tensor([True, False])
    loss = contrastive_loss(h, TripletLayout(valid), temperature=0.1)
    # anchor 0: positive (1, 0), negative (1, 0): both similarities 1 -> CE = log 2
    torch.testing.assert_close(loss, torch.log(torch.tensor(2.0)))


def test_cost_map_sampling_and_circles():
    g, res = 40, 0.5
    half = g * res / 2
    c = (torch.arange(g) + 0.5) * res - half
    yy, xx = torch.meshgrid(c, c, indexing="ij")  # row = y, column = x
    cmap = (xx + 2 * yy).unsqueeze(0)  # linear: bilinear sampling is exact inside the grid
    pts = torch.tensor([[[1.3, -2.1], [0.0, 0.0], [-4.2, 3.3]]])
    torch.testing.assert_close(sample_cost_map(cmap, pts, res), pts[..., 0] + 2 * pts[..., 1])
    centres, radius = ego_circles(torch.zeros(1, 2), torch.tensor([0.0]), margin_m=0.2)
    assert centres.shape == (1, 3, 2) and radius > 0
    assert (centres[0, :, 1] == 0).all() and centres[0, 0, 0] < 0 < centres[0, 2, 0]


def test_collision_term_penalises_off_road_plans(cfg):
    batch = make_batch(b=2, cost_map=50)
    model = CafeModel(cfg, 5, get_variant("pluto"))
    out = model(batch, prune=False)
    on_road = dataclasses.replace(batch, cost_map=torch.full((2, 50, 50), 100.0))
    off_road = dataclasses.replace(batch, cost_map=torch.full((2, 50, 50), 0.5))  # ego on road, but 0.5 m margin
    assert planner_loss(out, on_road, cfg, None, 0.2).collision == 0
    assert planner_loss(out, off_road, cfg, None, 0.2).collision > 0


def _train_step(model, batch, variant, opt, step):
    if variant.csfi:
        csfi = CsfiInputs(
            batch.meta.type_id, torch.arange(5) < 3, relevance_quantile(step, model.cfg.relevance_schedule),
            torch.Generator().manual_seed(step),
        )  # fmt: skip
        l1 = planner_loss(model(batch, prune=False), batch, model.cfg, None, 0.2).total
        l2 = planner_loss(model(batch, prune=variant.apt, csfi=csfi), batch, model.cfg, None, 0.2).total
        loss = 0.5 * (l1 + l2)
    else:
        loss = planner_loss(model(batch, prune=variant.apt), batch, model.cfg, None, 0.2).total
    opt.zero_grad()
    loss.backward()
    opt.step()
    return float(loss.detach())


@pytest.mark.parametrize("name", list(VARIANTS))
def test_tiny_overfit_loss_falls(cfg, name):
    small = dataclasses.replace(cfg, dim=32, decoder_depth=1, num_modes=4)
    torch.manual_seed(0)
    variant = get_variant(name)
    model = CafeModel(small, 5, variant)
    batch = make_batch(b=4, a=5, m=6, s=2, r=2, seed=1)
    opt = torch.optim.AdamW(model.planner_parameters(), lr=1e-2)
    losses = [_train_step(model, batch, variant, opt, s) for s in range(20)]
    assert sum(losses[-5:]) / 5 < 0.8 * sum(losses[:5]) / 5, losses

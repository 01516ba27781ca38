"""CSFI: contribution, channel split, partner draw and the interpolation itself."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.model.csfi import (
    CsfiInputs,
    ScenarioClassifier,
    channel_contribution,
    draw_partners,
    interpolate,
    relevant_channels,
)

B, N, D, N_TYPES = 6, 7, 16, 4


def _setup(seed: int = 0):
    torch.manual_seed(seed)
    clf = ScenarioClassifier(D, N_TYPES)
    feats = torch.randn(B, N, D, requires_grad=True)
    labels = torch.tensor([0, 1, 2, 3, 1, 0])
    return clf, feats, labels


def test_contribution_equals_the_analytic_pooled_form():
    clf, feats, labels = _setup()
    c = channel_contribution(clf, feats, labels)
    pooled = feats.detach().mean(1)
    p = F.softmax(clf(feats.detach()), dim=-1)
    g_logits = (p - F.one_hot(labels, N_TYPES)) / B  # d mean-CE / d logits
    g_pooled = g_logits @ clf.linear.weight  # (B, D); each token gets g_pooled / N
    torch.testing.assert_close(c, g_pooled / N * pooled)
    assert clf.linear.weight.grad is None  # the probe never trains the classifier


def test_channel_split_matches_the_quantile():
    g = torch.Generator().manual_seed(0)
    c = torch.randn(B, D, generator=g)
    for q in (0.5, 0.6, 0.7, 0.8, 0.9):
        r = relevant_channels(c, q)
        expect = [(row > np.quantile(row, q)).sum() for row in c.numpy()]
        assert r.sum(1).tolist() == expect


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 3), min_size=1, max_size=24), st.integers(0, 2**31 - 1))
def test_partner_differs_in_type_whenever_possible(labels, seed):
    lab = torch.tensor(labels)
    partner = draw_partners(lab, torch.Generator().manual_seed(seed))
    for i, d in enumerate(partner.tolist()):
        if (lab != lab[i]).any():
            assert lab[d] != lab[i]
        else:
            assert d == i


def test_only_dominant_types_are_augmented_with_the_partner_mask():
    clf, feats, labels = _setup(1)
    dominant = torch.tensor([True, False, True, False])
    res = interpolate(feats, clf, CsfiInputs(labels, dominant, 0.7, torch.Generator().manual_seed(3)))
    dom = dominant[labels]
    assert torch.equal(res.augmented, dom)
    assert torch.equal(res.features[~dom], feats[~dom])  # bit-identical pass-through
    f, r = feats.detach(), res.relevant.float()[:, None]
    lam = res.lam[:, None, None]
    expect = f * (1 - r) + (1 - lam) * f * r + lam * f[res.partner] * r[res.partner]
    torch.testing.assert_close(res.features[dom].detach(), expect[dom])
    assert not torch.equal(res.features[dom].detach(), f[dom])
    # gradients reach both the sample and its partner (F_r' is not detached)
    res.features[dom].sum().backward()
    assert feats.grad[res.partner[dom]].abs().sum() > 0

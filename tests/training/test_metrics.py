"""Open-loop metrics on constructed predictions with known errors, and frame changes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from cafe_ad.training.metrics import (
    ModeTarget,
    OpenLoopAccumulator,
    ade_fde,
    displacement,
    horizon_steps,
    min_ade,
    mode_shares,
)
from cafe_ad.training.sample_ops import to_frame
from tests.support.feature_world import random_sample

T = 80


def fake_output(traj: torch.Tensor, logits: torch.Tensor):
    """Only the fields the metrics read."""
    from types import SimpleNamespace

    return SimpleNamespace(trajectory=traj, logits=logits, scenario_logits=None)


def test_horizon_steps():
    assert horizon_steps((1.0, 3.0, 5.0, 8.0), 0.1, T) == [10, 30, 50, 80]
    assert horizon_steps((10.0,), 0.1, T) == [80]


def test_ade_fde_of_a_constant_offset_and_a_growing_error():
    target = torch.zeros(2, T, 2)
    pred = torch.zeros(2, T, 2)
    pred[0, :, 0] = 2.0  # sample 0: 2 m everywhere
    pred[1, :, 1] = torch.arange(1, T + 1, dtype=torch.float32) * 0.1  # sample 1: 0.1 m per step
    valid = torch.ones(2, T, dtype=torch.bool)
    err = displacement(pred, target)
    s, c, fde, ok = ade_fde(err, valid, 10)
    assert (s / c).tolist() == pytest.approx([2.0, 0.55])  # mean of 0.1 .. 1.0
    assert fde.tolist() == pytest.approx([2.0, 1.0]) and ok.all()
    valid[1, 5:] = False  # only the first 5 steps count; step 10 is invalid -> no FDE
    s, c, fde, ok = ade_fde(err, valid, 10)
    assert (s / c)[1].item() == pytest.approx(0.3) and ok.tolist() == [True, False]


def test_accumulator_selects_the_argmax_mode_and_min_ade_over_modes():
    b, r, m = 2, 2, 3
    traj = torch.zeros(b, r, m, T, 6)
    for k in range(m):
        traj[:, :, k, :, 0] = float(k + 1)  # mode k is k + 1 m off in x on every line
    logits = torch.zeros(b, r, m)
    logits[0, 0, 2] = 5.0  # sample 0 selects the 3 m mode
    logits[1, 1, 0] = 5.0  # sample 1 selects the 1 m mode
    present = torch.tensor([[True, True], [True, False]])
    target, valid = torch.zeros(b, T, 2), torch.ones(b, T, dtype=torch.bool)
    acc = OpenLoopAccumulator((1.0, 8.0), [10, 80], 0)
    acc.update(fake_output(traj, logits), target, valid, present, None)
    out = OpenLoopAccumulator.compute_from(acc.state())
    assert out["ade_1s"] == pytest.approx(2.0) and out["fde_8s"] == pytest.approx(2.0)
    assert out["min_ade"] == pytest.approx(1.0)
    best, ok = min_ade(traj, present, target, valid)
    assert best.tolist() == pytest.approx([1.0, 1.0]) and ok.all()


def test_classifier_accuracy_overall_and_per_type():
    from types import SimpleNamespace

    acc = OpenLoopAccumulator((1.0,), [10], 3)
    traj, logits = torch.zeros(4, 1, 1, T, 6), torch.zeros(4, 1, 1)
    scores = torch.tensor([[5.0, 0, 0], [5.0, 0, 0], [0, 5.0, 0], [0, 0, 5.0]])
    labels = torch.tensor([0, 1, 1, 2])
    out = SimpleNamespace(trajectory=traj, logits=logits, scenario_logits=scores)
    acc.update(
        out, torch.zeros(4, T, 2), torch.ones(4, T, dtype=torch.bool), torch.ones(4, 1, dtype=torch.bool), labels
    )
    res = OpenLoopAccumulator.compute_from(acc.state(), ["a", "b", "c"])
    assert res["classifier_accuracy"] == pytest.approx(0.75)
    assert (
        res["classifier_accuracy/a"] == 1.0
        and res["classifier_accuracy/b"] == 0.5
        and res["classifier_accuracy/c"] == 1.0
    )


def test_to_frame_moves_points_and_resamples_the_cost_map():
    s = random_sample(0, 3, 4, 2, 2, 2, seed=0, cost_px=40)
    res = 0.5
    g = 40
    c = (np.arange(g) + 0.5) * res - g * res / 2
    x, _ = np.meshgrid(c, c)
    s = dataclasses.replace(s, cost_map=x.astype(np.float32))  # cost = x (a ramp)
    shifted = to_frame(s, np.array([2.0, 0.0, 0.0]), 20, res)
    inner = slice(5, 30)  # away from the border the ramp is x + 2 in the new frame
    assert np.allclose(shifted.cost_map[inner, inner], x[inner, inner] + 2.0, atol=1e-4)
    rotated = to_frame(s, np.array([0.0, 0.0, np.pi / 2]), 20, res)
    p_old, p_new = s.static_objects.position, rotated.static_objects.position
    assert np.allclose(p_new, np.stack([p_old[:, 1], -p_old[:, 0]], -1), atol=1e-5)


def test_mode_choice_metrics_against_the_target_and_the_prior_entropy():
    b, r, m = 4, 2, 3
    traj = torch.zeros(b, r, m, T, 6)
    logits = torch.full((b, r, m), -1e6)
    logits[:, 0] = torch.tensor([[3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [3.0, 0.0, 0.0], [0.0, 0.0, 3.0]])
    present = torch.tensor([[True, False]] * b)
    target = ModeTarget(
        line=torch.zeros(b, dtype=torch.long),
        mode=torch.tensor([0, 1, 1, 2]),
        has_line=torch.tensor([True, True, True, False]),  # the last has no line: not counted
    )
    acc = OpenLoopAccumulator((8.0,), [80], 0)
    acc.update(
        fake_output(traj, logits), torch.zeros(b, T, 2), torch.ones(b, T, dtype=torch.bool), present, None, target
    )
    out = OpenLoopAccumulator.compute_from(acc.state())
    assert out["mode_accuracy"] == pytest.approx(2 / 3)  # samples 0 and 1 right, 2 wrong
    ce_right = -torch.log_softmax(torch.tensor([3.0, 0.0, 0.0]), 0)[0].item()
    ce_wrong = -torch.log_softmax(torch.tensor([3.0, 0.0, 0.0]), 0)[1].item()
    assert out["mode_ce"] == pytest.approx((2 * ce_right + ce_wrong) / 3, rel=1e-6)
    p = torch.tensor([1 / 3, 2 / 3])  # targets m* = 0, 1, 1
    assert out["target_mode_entropy"] == pytest.approx(float(-(p * p.log()).sum()))
    shares = mode_shares(acc.state())
    assert shares["target"] == pytest.approx([1 / 3, 2 / 3, 0.0])
    assert shares["chosen"] == pytest.approx([2 / 3, 1 / 3, 0.0])
    assert "mode_ce" in out and not any("mode_share" in k for k in out)  # lists stay out of the flat metrics
    plain = OpenLoopAccumulator((8.0,), [80], 0)
    plain.update(fake_output(traj, logits), torch.zeros(b, T, 2), torch.ones(b, T, dtype=torch.bool), present, None)
    assert "mode_ce" not in OpenLoopAccumulator.compute_from(plain.state())
    assert mode_shares(plain.state()) == {"target": [], "chosen": []}

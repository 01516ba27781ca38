"""Trajectories regressed along the reference line (``model.trajectory_frame: reference_line``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.features.transforms import project_to_polyline
from cafe_ad.model.config import ModelConfig
from cafe_ad.model.line_frame import along_line, rotate, to_ego_frame
from cafe_ad.model.planner_model import CafeModel
from cafe_ad.model.variants import get_variant
from tests.model.fake_batch import make_batch

finite = st.floats(-50.0, 50.0, allow_nan=False)


def _straight(heading: float, origin: tuple[float, float], n: int, valid_points: int) -> tuple[torch.Tensor, ...]:
    u = np.array([math.cos(heading), math.sin(heading)])
    pts = np.array(origin)[None] + np.arange(n)[:, None] * u[None]
    valid = np.arange(n) < valid_points
    pts[~valid] = 0.0  # the collate's padding
    return torch.tensor(pts[None], dtype=torch.float64), torch.tensor(valid[None]), torch.tensor(u)


@settings(max_examples=60, deadline=None)
@given(
    heading=st.floats(-math.pi, math.pi), ox=finite, oy=finite, valid_points=st.integers(2, 12),
    s=st.lists(st.floats(-20.0, 40.0), min_size=1, max_size=6), lat=finite,
)  # fmt: skip
def test_straight_line_is_a_rotated_translated_frame(heading, ox, oy, valid_points, s, lat):
    """On a straight line every (s, l), inside or beyond its ends, is origin + s u + l n."""
    pos, valid, u = _straight(heading, (ox, oy), 12, valid_points)
    s_t = torch.tensor([s], dtype=torch.float64)
    xy, tangent = along_line(pos, valid, s_t, torch.full_like(s_t, lat))
    n = torch.stack([-u[1], u[0]])
    expected = torch.tensor([ox, oy], dtype=torch.float64) + s_t[0, :, None] * u + lat * n
    torch.testing.assert_close(xy[0], expected)
    torch.testing.assert_close(tangent[0], u.expand(len(s), 2))


@settings(max_examples=40, deadline=None)
@given(
    radius=st.floats(15.0, 200.0), left=st.booleans(), frac=st.floats(0.02, 0.98), lat=st.floats(-2.0, 2.0),
)  # fmt: skip
def test_round_trip_with_the_cache_projection(radius, left, frac, lat):
    """``project_to_polyline`` (the expert's projection in the cache) inverts ``along_line`` on a
    curve: the lateral offset exactly up to the polyline's corners, the arc length within
    |l| x the turn between two segments."""
    n = 60
    turn = 1.0 / radius * (1 if left else -1)  # 1 m segments
    headings = np.concatenate([[0.0], np.cumsum(np.full(n - 2, turn))])
    pts = np.concatenate([[[0.0, 0.0]], np.cumsum(np.stack([np.cos(headings), np.sin(headings)], -1), 0)])
    valid = np.ones((1, n), bool)
    s = frac * (n - 1)
    f64 = torch.float64
    xy, _ = along_line(
        torch.tensor(pts[None]), torch.tensor(valid), torch.tensor([[s]], dtype=f64), torch.tensor([[lat]], dtype=f64)
    )
    arc, lateral = project_to_polyline(pts[None], valid, xy.numpy()[0])
    tol = abs(lat) * abs(turn) + 1e-9
    assert abs(arc[0, 0] - s) <= tol
    assert abs(lateral[0, 0] - lat) <= tol * abs(lat) + 1e-9


def test_padded_line_is_the_ego_frame():
    pos = torch.zeros(1, 2, 5, 2)
    valid = torch.zeros(1, 2, 5, dtype=torch.bool)
    s, lat = torch.tensor([[[1.0, -2.0], [3.5, 0.0]]]), torch.tensor([[[0.5, 4.0], [-1.0, 2.0]]])
    xy, tangent = along_line(pos, valid, s, lat)
    torch.testing.assert_close(xy, torch.stack([s, lat], dim=-1))
    torch.testing.assert_close(tangent, torch.tensor([1.0, 0.0]).expand(1, 2, 2, 2))


def test_turn_beyond_the_end_extends_the_last_segment():
    # east 2 m, then north 2 m; points past the end continue north
    pos = torch.tensor([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0]]])
    valid = torch.ones(1, 5, dtype=torch.bool)
    xy, tangent = along_line(pos, valid, torch.tensor([[1.5, 3.0, 6.0]]), torch.tensor([[1.0, 0.0, -1.0]]))
    torch.testing.assert_close(xy[0], torch.tensor([[1.5, 1.0], [2.0, 1.0], [3.0, 4.0]]))
    torch.testing.assert_close(tangent[0], torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]]))


def test_rotate_is_a_rotation():
    tangent = torch.tensor([[0.0, 1.0], [math.sqrt(0.5), math.sqrt(0.5)]])
    out = rotate(torch.tensor([[1.0, 0.0], [2.0, -1.0]]), tangent)
    torch.testing.assert_close(out[0], torch.tensor([0.0, 1.0]))
    torch.testing.assert_close(out.norm(dim=-1), torch.tensor([1.0, math.sqrt(5.0)]))


def _models(cfg: ModelConfig) -> tuple[CafeModel, CafeModel]:
    torch.manual_seed(0)
    ego = CafeModel(dataclasses.replace(cfg, trajectory_frame="ego"), 5, get_variant("pluto")).eval()
    line = CafeModel(dataclasses.replace(cfg, trajectory_frame="reference_line"), 5, get_variant("pluto")).eval()
    line.load_state_dict(ego.state_dict())  # same parameters: only the heads' frame differs
    return ego, line


def test_decoder_maps_the_same_heads_along_each_line(cfg):
    """With the same weights, the line-frame decoder's trajectory is ``to_ego_frame`` of the
    ego-frame decoder's raw heads on each candidate's own line."""
    ego, line = _models(cfg)
    batch = make_batch(b=3, r=3)
    with torch.no_grad():
        raw, line_out = ego(batch, prune=False), line(batch, prune=False)
    loc, yaw, vel = raw.trajectory.split(2, dim=-1)
    lines = batch.reference_lines
    expected = to_ego_frame(loc, yaw, vel, lines.position, lines.valid_mask)
    torch.testing.assert_close(line_out.trajectory, expected)
    torch.testing.assert_close(line_out.logits, raw.logits)
    assert not torch.allclose(line_out.trajectory, raw.trajectory)


def test_line_frame_trains(cfg):
    """Gradients reach the heads through the line mapping, and stay finite with padded lines."""
    _, line = _models(cfg)
    line.train()
    batch = make_batch(b=4, r=3)
    out = line(batch, prune=False)
    out.trajectory.square().mean().backward()
    grads = [p.grad for p in line.decoder.loc.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert any(g.abs().sum() > 0 for g in grads)


def test_unknown_frame_is_rejected(cfg):
    with pytest.raises(ValueError, match="trajectory_frame 'frenet'"):
        dataclasses.replace(cfg, trajectory_frame="frenet").validate()

"""PLUTO's ESDF collision auxiliary loss: 3 circles of the ego along the planned trajectory.

The cost map (``features/cost_map.py``) is a G x G signed distance (m) centred on the ego,
row = y, column = x, positive on the drivable part; pixel centres at (k + 0.5) res - G res / 2.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from cafe_ad.nuplan.vehicle import PACIFICA

# nuPlan's ego vehicle: width, rear axle to front bumper, rear axle to rear bumper (m).
EGO_WIDTH_M = PACIFICA.width
EGO_FRONT_M = PACIFICA.front_length
EGO_REAR_M = PACIFICA.rear_length
N_CIRCLES = 3  # PLUTO covers the ego box with three circles spaced L/3 apart


def ego_circles(xy: torch.Tensor, heading: torch.Tensor, margin_m: float) -> tuple[torch.Tensor, float]:
    """Circle centres (..., 3, 2) for rear-axle poses (..., 2), (...), and the common radius (m)."""
    length = EGO_FRONT_M + EGO_REAR_M
    centre_offset = (EGO_FRONT_M - EGO_REAR_M) / 2.0  # box centre ahead of the rear axle
    offsets = centre_offset + length / N_CIRCLES * torch.arange(-1, 2, device=xy.device, dtype=xy.dtype)
    direction = torch.stack([heading.cos(), heading.sin()], dim=-1)  # (..., 2)
    centres = xy.unsqueeze(-2) + offsets[:, None] * direction.unsqueeze(-2)
    radius = math.sqrt(EGO_WIDTH_M**2 + (length / N_CIRCLES) ** 2) / 2.0 - margin_m
    return centres, radius


def sample_cost_map(cost_map: torch.Tensor, points: torch.Tensor, resolution_m: float) -> torch.Tensor:
    """Bilinear SDF (B, P) at ego-frame points (B, P, 2) of a (B, G, G) map (border-clamped)."""
    half = cost_map.shape[-1] * resolution_m / 2.0
    grid = (points / half).unsqueeze(1)  # (B, 1, P, 2): (x -> columns, y -> rows) in [-1, 1]
    out = F.grid_sample(cost_map.unsqueeze(1), grid, mode="bilinear", padding_mode="border", align_corners=False)
    return out[:, 0, 0]


def collision_loss(
    xy: torch.Tensor, heading: torch.Tensor, cost_map: torch.Tensor, resolution_m: float, margin_m: float
) -> torch.Tensor:
    """Sum of max(0, r - d) over circles and steps / the number of violations.

    Args:
        xy: (B, T, 2) planned rear-axle positions (m), heading: (B, T) rad.
        cost_map: (B, G, G) signed distance (m).
    Only samples whose ego currently sits on the drivable part (d(0, 0) > 0) contribute.
    """
    b, t, _ = xy.shape
    centres, radius = ego_circles(xy, heading, margin_m)  # (B, T, 3, 2)
    d = sample_cost_map(cost_map, centres.reshape(b, t * N_CIRCLES, 2), resolution_m)
    on_road = sample_cost_map(cost_map, xy.new_zeros(b, 1, 2), resolution_m)[:, 0] > 0
    cost = (radius - d).clamp(min=0.0) * on_road[:, None]
    return cost.sum() / (cost > 0).sum().clamp(min=1)

"""Map polygon tokens: a PointNet over each polygon's points plus semantic embeddings."""

from __future__ import annotations

import torch
from torch import nn

from cafe_ad.features.containers import MapBatch, MapSide, PolygonType
from cafe_ad.model.embedding import FourierEmbedding
from cafe_ad.model.layers import masked_max, mlp
from cafe_ad.nuplan.schema import TrafficLightStatusType

MAP_POINT_CHANNELS = 10  # centre - polygon centre 2, vector 2, cos/sin 2, left - centre 2, right - centre 2
ON_ROUTE_VALUES = 2  # off route / on route


class PointsEncoder(nn.Module):
    """PLUTO's PointNet: (N, P, C) points with (N, P) valid -> (N, D).

    MLP C -> h1 -> h2 (BatchNorm) on the valid points, concatenated with its max-pool over the
    polygon, MLP 2 h2 -> h2 -> D, max-pool. Only valid points enter the BatchNorm statistics.
    """

    def __init__(self, in_channels: int, hidden: tuple[int, int], dim: int) -> None:
        super().__init__()
        h1, h2 = hidden
        self.first = mlp([in_channels, h1, h2], norm="bn")
        self.second = mlp([2 * h2, h2, dim], norm="bn")
        self.dim = dim

    def forward(self, points: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        n, p, _ = points.shape
        first = points.new_zeros(n, p, self.first[-1].out_features)
        first[valid] = self.first(points[valid])
        pooled = masked_max(first, valid, dim=1)  # (N, h2)
        joint = torch.cat([first, pooled.unsqueeze(1).expand(-1, p, -1)], dim=-1)
        second = points.new_zeros(n, p, self.dim)
        second[valid] = self.second(joint[valid])
        return masked_max(second, valid, dim=1)


def polygon_point_features(map_batch: MapBatch) -> torch.Tensor:
    """(B, M, P, 10) per-point channels of every polygon (PLUTO's map encoder input)."""
    pos = map_batch.point_position
    center = pos[:, :, MapSide.CENTER]
    orient = map_batch.point_orientation[:, :, MapSide.CENTER]
    return torch.cat(
        [
            center - map_batch.polygon_center[:, :, None, :2],
            map_batch.point_vector[:, :, MapSide.CENTER],
            torch.stack([orient.cos(), orient.sin()], dim=-1),
            pos[:, :, MapSide.LEFT] - center,
            pos[:, :, MapSide.RIGHT] - center,
        ],
        dim=-1,
    )


class MapEncoder(nn.Module):
    """``MapBatch`` -> (B, M, D) polygon tokens."""

    def __init__(self, dim: int, points_hidden: tuple[int, int], n_frequencies: int) -> None:
        super().__init__()
        self.points = PointsEncoder(MAP_POINT_CHANNELS, points_hidden, dim)
        self.polygon_type = nn.Embedding(len(PolygonType), dim)
        self.on_route = nn.Embedding(ON_ROUTE_VALUES, dim)
        self.traffic_light = nn.Embedding(len(TrafficLightStatusType), dim)
        self.speed_limit = FourierEmbedding(1, dim, n_frequencies)
        self.unknown_speed_limit = nn.Parameter(torch.zeros(dim))

    def forward(self, map_batch: MapBatch) -> torch.Tensor:
        feats = polygon_point_features(map_batch)
        b, m, p, c = feats.shape
        # explicit D: a batch without polygons (m = 0) has no elements to infer it from
        points = self.points(feats.reshape(b * m, p, c), map_batch.valid_mask.reshape(b * m, p))
        tokens = points.view(b, m, self.points.dim)
        speed = torch.where(
            map_batch.polygon_has_speed_limit.unsqueeze(-1),
            self.speed_limit(map_batch.polygon_speed_limit.unsqueeze(-1)),
            self.unknown_speed_limit,
        )
        return (
            tokens
            + self.polygon_type(map_batch.polygon_type)
            + self.on_route(map_batch.polygon_on_route.long())
            + self.traffic_light(map_batch.polygon_tl_status)
            + speed
        )

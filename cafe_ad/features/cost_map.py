"""Signed-distance cost map of the drivable lanes around the ego (PLUTO ``cost_maps``).

Grid: G x G pixels of ``resolution_m``, centred on the ego; pixel (i, j) has its centre at
x = (j + 0.5) * res - G * res / 2, y = (i + 0.5) * res - G * res / 2 (row = y, column = x, ego
frame). Value: distance (m) to the edge of lanes + connectors with static objects and parked
agents carved out; positive on the drivable part, negative off it.
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy.ndimage import distance_transform_edt

from cafe_ad.features.causal import box_polygons
from cafe_ad.features.config import CostMapConfig
from cafe_ad.features.containers import AgentFeatures, StaticFeatures
from cafe_ad.features.transforms import global_to_local
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.map_layers import Layer


def pixel_centers(cfg: CostMapConfig) -> tuple[np.ndarray, np.ndarray]:
    """(G, G) x and y of every pixel centre (ego frame, metres)."""
    half = cfg.size_px * cfg.resolution_m / 2.0
    c = (np.arange(cfg.size_px) + 0.5) * cfg.resolution_m - half
    x, y = np.meshgrid(c, c)  # x varies along columns, y along rows
    return x, y


def parked_agents(agents: AgentFeatures, cfg: CostMapConfig) -> np.ndarray:
    """(A,) bool: non-ego agents valid >= parked_min_valid_frames that moved < the threshold."""
    valid = agents.valid_mask
    pos = agents.position.astype(np.float64)
    big = np.where(valid[..., None], pos, np.nan)
    span = np.nanmax(big, axis=1, initial=-np.inf) - np.nanmin(big, axis=1, initial=np.inf)
    moved = np.linalg.norm(np.nan_to_num(span, posinf=0.0, neginf=0.0), axis=-1)
    out = (valid.sum(axis=1) >= cfg.parked_min_valid_frames) & (moved < cfg.parked_max_displacement_m)
    out[0] = False
    return out


def build_cost_map(
    api: MapAPI,
    origin: np.ndarray,
    yaw: float,
    agents: AgentFeatures,
    static: StaticFeatures,
    history: int,
    cfg: CostMapConfig,
) -> np.ndarray:
    """(G, G) float32 signed distance map (see the module docstring)."""
    half_diag = cfg.size_px * cfg.resolution_m / np.sqrt(2.0)
    found = api.objects_within(float(origin[0]), float(origin[1]), half_diag, [Layer.LANES, Layer.LANE_CONNECTORS])
    polys = [api.lane(i).polygon for i in found[Layer.LANES]]
    polys += [api.lane_connector(i).polygon for i in found[Layer.LANE_CONNECTORS]]
    polys = [p for p in polys if p is not None]
    x, y = pixel_centers(cfg)
    inside = np.zeros(x.shape, dtype=bool)
    if polys:
        local = shapely.transform(shapely.union_all(polys), lambda c: global_to_local(c, origin, yaw))
        shapely.prepare(local)
        inside = shapely.contains_xy(local, x, y)
    parked = parked_agents(agents, cfg)
    centers = np.concatenate([static.position, agents.position[parked, history]]).astype(np.float64)
    heads = np.concatenate([static.heading, agents.heading[parked, history]]).astype(np.float64)
    shapes = np.concatenate([static.shape, agents.shape[parked, history]]).astype(np.float64)
    if len(centers):
        carve = shapely.union_all(box_polygons(centers, heads, shapes))
        shapely.prepare(carve)
        inside &= ~shapely.contains_xy(carve, x, y)
    d_in = distance_transform_edt(inside) * cfg.resolution_m
    d_out = distance_transform_edt(~inside) * cfg.resolution_m
    return (d_in - d_out).astype(np.float32)

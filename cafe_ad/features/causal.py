"""PLUTO's causal labels for the contrastive augmentation: leading agents, red lights on the
ego path, the free path, and per-agent interaction labels.

The ego path is the reference line the expert follows (smallest mean |lateral| of its future
projection); every reference line starts at the ego, so arc length along it is distance ahead.
"""

from __future__ import annotations

import numpy as np
import shapely

from cafe_ad.features.agents import EGO_WIDTH_M
from cafe_ad.features.config import CausalConfig
from cafe_ad.features.containers import (
    AgentFeatures,
    CausalFeatures,
    MapFeatures,
    MapSide,
    PolygonType,
    ProjectionIndex,
)
from cafe_ad.features.reference_lines import ReferencePaths
from cafe_ad.features.transforms import rotate
from cafe_ad.nuplan.schema import TrafficLightStatusType

NO_EGO_PATH = -1


def ego_path_index(ref: ReferencePaths) -> int:
    """The line with the smallest mean |lateral| of the expert projection (NO_EGO_PATH if none)."""
    proj = ref.features.future_projection
    if proj.shape[0] == 0:
        return NO_EGO_PATH
    return int(np.argmin(np.abs(proj[..., ProjectionIndex.LATERAL]).mean(axis=1)))


def box_polygons(center: np.ndarray, heading: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """(N,) shapely boxes from (N, 2) centres, (N,) headings and (N, 2) (width, length)."""
    half = shape[:, ::-1] / 2.0  # (half length, half width)
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=np.float64)
    corners = rotate(signs[None] * half[:, None, :], heading[:, None]) + center[:, None, :]
    return shapely.polygons(corners)


def interaction_labels(agents: AgentFeatures, history: int, distance_m: float) -> np.ndarray:
    """(A,) int16: t_ego - t_agent (frames) at the closest approach of the futures, if < distance.

    Pairs every valid ego future frame with every valid agent future frame (F x F per agent).
    """
    pos = agents.position.astype(np.float64)[:, history + 1 :]  # (A, F, 2)
    ok = agents.valid_mask[:, history + 1 :]
    labels = np.zeros(pos.shape[0], dtype=np.int16)
    # Only the agents with a valid future frame can be close to a valid ego frame; in simulation
    # no future is known and the (A, F, F) distance table is skipped altogether.
    agent_rows = np.flatnonzero(ok[1:].any(axis=1)) + 1
    if not ok[0].any() or len(agent_rows) == 0:
        return labels
    d = np.linalg.norm(pos[0][None, :, None, :] - pos[agent_rows, None, :, :], axis=-1)  # (N, Fe, Fa)
    d = np.where(ok[0][None, :, None] & ok[agent_rows, None, :], d, np.inf)
    n, f = d.shape[0], d.shape[-1]
    flat = d.reshape(n, -1).argmin(axis=1)
    t_ego, t_agent = np.divmod(flat, f)
    close = d.reshape(n, -1)[np.arange(n), flat] < distance_m
    labels[agent_rows] = np.where(close, t_ego - t_agent, 0)
    return labels


def build_causal(
    agents: AgentFeatures,
    map_feats: MapFeatures,
    ref: ReferencePaths,
    ego_speed_mps: float,
    history: int,
    cfg: CausalConfig,
) -> CausalFeatures:
    """Causal labels of one sample (ego frame)."""
    A, M = agents.position.shape[0], map_feats.polygon_type.shape[0]
    leading = np.zeros(A, dtype=bool)
    lead_dist = np.zeros(A, dtype=np.float32)
    red = np.zeros(M, dtype=bool)
    free = np.zeros((0, 3), np.float32)
    r = ego_path_index(ref)
    if r != NO_EGO_PATH:
        rl = ref.features
        pts = rl.position[r][rl.valid_mask[r]].astype(np.float64)
        heads = rl.orientation[r][rl.valid_mask[r]].astype(np.float64)
        path = shapely.LineString(pts) if len(pts) >= 2 else None
        path_len = float(path.length) if path is not None else 0.0
        if path is not None and A > 1:
            now = agents.valid_mask[1:, history]
            boxes = box_polygons(
                agents.position[1:, history].astype(np.float64),
                agents.heading[1:, history].astype(np.float64),
                agents.shape[1:, history].astype(np.float64),
            )
            hit = shapely.intersects(boxes, path.buffer(EGO_WIDTH_M / 2.0)) & now
            arc = shapely.line_locate_point(path, shapely.points(agents.position[1:, history]))
            hit &= arc > 0.0
            leading[1:] = hit
            lead_dist[1:] = np.where(hit, arc, 0.0)
        if path is not None and M:
            center = map_feats.point_position[:, MapSide.CENTER, 0].astype(np.float64)
            arc_m = shapely.line_locate_point(path, shapely.points(center))
            on_path = np.isin(map_feats.polygon_id, np.array(ref.lane_ids[r], dtype=np.int64))
            red = (
                on_path
                & (map_feats.polygon_type == PolygonType.LANE_CONNECTOR)
                & (map_feats.polygon_tl_status == TrafficLightStatusType.RED)
                & (arc_m <= cfg.red_light_lookahead_m)
            )
        if len(pts):
            arc_pts = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
            start = ego_speed_mps**2 / (2.0 * cfg.braking_decel_mps2) + cfg.free_path_margin_m
            end = (lead_dist[leading].min() if leading.any() else path_len) - cfg.free_path_margin_m
            sel = (arc_pts >= start) & (arc_pts <= end)
            free = np.concatenate([pts[sel], heads[sel, None]], axis=1).astype(np.float32)
    return CausalFeatures(
        leading_agent_mask=leading,
        leading_distance=lead_dist,
        ego_care_red_light_mask=red,
        interaction_label=interaction_labels(agents, history, cfg.interaction_distance_m),
        free_path_points=free.reshape(-1, 3),
        free_path_valid_mask=np.ones(len(free), dtype=bool),
    )

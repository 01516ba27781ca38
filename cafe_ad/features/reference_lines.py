"""Route reference lines from the ego (PLUTO ``_get_reference_line_feature``) and the expert's
projection onto them.

1. Start lanes: on-route lanes / connectors whose centerline passes within ``start_radius_m`` of
   the ego, longer than ``start_min_length_m``, heading error below the limit.
2. Depth-first search over route successors (``max_length_m`` ahead, ``max_lanes`` lanes).
3. Each path's centerline is trimmed to [ego progress, + max_length_m] and sampled every
   ``spacing_m`` (at most ``num_points``); paths shorter than ``prefer_length_ratio`` x the
   longest are dropped, and so are near-duplicates.

The DFS visits a handful of lanes per sample (Python over lanes, not over points); everything per
point is numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cafe_ad.features.config import ReferenceLineConfig
from cafe_ad.features.containers import PolygonType, ReferenceLineFeatures
from cafe_ad.features.map_features import MapPolylines
from cafe_ad.features.transforms import global_to_local, heading_of, polyline_arclength, project_to_polyline
from cafe_ad.geometry import wrap_angle
from cafe_ad.nuplan.map_api import MapAPI


@dataclass(frozen=True)
class ReferencePaths:
    """The reference lines of a sample plus which map lanes compose each.

    Attributes:
        features: the stored arrays (ego frame).
        lane_ids: per line, the map fids of its lanes / connectors in driving order. Every
            line starts at the ego's foot point, so arc length along it is distance ahead.
    """

    features: ReferenceLineFeatures
    lane_ids: tuple[tuple[int, ...], ...]


def _empty(cfg: ReferenceLineConfig, num_projections: int) -> ReferenceLineFeatures:
    L = cfg.num_points
    return ReferenceLineFeatures(
        position=np.zeros((0, L, 2), np.float32),
        vector=np.zeros((0, L, 2), np.float32),
        orientation=np.zeros((0, L), np.float32),
        valid_mask=np.zeros((0, L), bool),
        future_projection=np.zeros((0, num_projections, 2), np.float32),
    )


def _foot(line: np.ndarray, point: np.ndarray) -> tuple[float, float, float]:
    """(arc length, distance, segment heading) of ``point``'s foot on an (N, 2) polyline."""
    valid = np.ones((1, len(line)), dtype=bool)
    arc, lat = project_to_polyline(line[None], valid, point[None])
    s = float(arc[0, 0])
    cum = polyline_arclength(line)
    seg = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(line) - 2))
    return s, abs(float(lat[0, 0])), float(heading_of(line[seg + 1] - line[seg]))


def _start_lanes(
    api: MapAPI, polys: MapPolylines, origin: np.ndarray, yaw: float, route: np.ndarray, cfg: ReferenceLineConfig
) -> list[tuple[int, float]]:
    """(lane fid, ego arc length on it) of every start lane, sorted by fid."""
    lane_like = polys.polygon_type != PolygonType.CROSSWALK
    near = np.linalg.norm(polys.center - origin, axis=1) <= cfg.start_radius_m + polys.extent
    cand = np.nonzero(lane_like & near & np.isin(polys.roadblock_id, route))[0]
    out = []
    for fid in np.sort(polys.ids[cand]).tolist():
        line = api.baseline_path(str(fid))
        if len(line) < 2 or polyline_arclength(line)[-1] <= cfg.start_min_length_m:
            continue
        s, dist, heading = _foot(line, origin)
        if dist <= cfg.start_radius_m and abs(float(wrap_angle(heading - yaw))) < cfg.start_max_heading_error_rad:
            out.append((fid, s))
    return out


def _dfs(api: MapAPI, start: int, start_s: float, route: set[int], cfg: ReferenceLineConfig) -> list[list[int]]:
    """Lane paths from ``start`` over on-route successors (explicit stack, deterministic order)."""
    paths: list[list[int]] = []
    first_len = float(polyline_arclength(api.baseline_path(str(start)))[-1]) - start_s
    stack: list[tuple[list[int], float]] = [([start], first_len)]
    while stack:
        path, length = stack.pop()
        nxt = []
        if length < cfg.max_length_m and len(path) < cfg.max_lanes:
            for succ in api.successors(str(path[-1])):
                info = api.lane_or_connector(succ)
                if int(info.roadblock_id) in route and int(succ) not in path and len(info.centerline) >= 2:
                    nxt.append((int(succ), float(polyline_arclength(info.centerline)[-1])))
        if not nxt:
            paths.append(path)
        for succ, succ_len in sorted(nxt, reverse=True):  # reversed push: pops in fid order
            stack.append((path + [succ], length + succ_len))
    return paths


def _sample_path(api: MapAPI, path: list[int], start_s: float, cfg: ReferenceLineConfig) -> np.ndarray:
    """(n, 2) global points every spacing_m from the ego's foot point along the path."""
    parts = [api.baseline_path(str(path[0]))] + [api.baseline_path(str(f))[1:] for f in path[1:]]
    line = np.concatenate(parts)
    cum = polyline_arclength(line)
    end = min(cum[-1], start_s + cfg.max_length_m)
    n = min(cfg.num_points, int(np.floor((end - start_s) / cfg.spacing_m)) + 1)
    s = start_s + np.arange(max(n, 1)) * cfg.spacing_m
    return np.stack([np.interp(s, cum, line[:, 0]), np.interp(s, cum, line[:, 1])], axis=1)


def build_reference_lines(
    api: MapAPI,
    polys: MapPolylines,
    origin: np.ndarray,
    yaw: float,
    route_roadblocks: np.ndarray,
    future_xy: np.ndarray,
    future_ok: np.ndarray,
    cfg: ReferenceLineConfig,
) -> ReferencePaths:
    """Reference lines of one sample (ego frame) and the expert's future projection.

    Args:
        future_xy: (K, 2) expert ego positions at t = 1..K s, ego frame. future_ok: (K,) bool.
    """
    route = set(int(r) for r in route_roadblocks)
    lines: list[np.ndarray] = []
    lane_ids: list[tuple[int, ...]] = []
    for fid, s in _start_lanes(api, polys, origin, yaw, route_roadblocks, cfg):
        for path in _dfs(api, fid, s, route, cfg):
            lines.append(_sample_path(api, path, s, cfg))
            lane_ids.append(tuple(path))
    if not lines:
        return ReferencePaths(_empty(cfg, len(future_xy)), ())
    lengths = np.array([len(l) for l in lines]) * cfg.spacing_m
    long_enough = lengths > cfg.prefer_length_ratio * lengths.max()
    keep: list[int] = []
    for i in np.nonzero(long_enough)[0] if long_enough.any() else range(len(lines)):
        if len(keep) >= cfg.max_lines:
            break
        if not any(_near_duplicate(lines[i], lines[j], cfg.duplicate_distance_m) for j in keep):
            keep.append(int(i))

    R, L = len(keep), cfg.num_points
    pos = np.zeros((R, L, 2))
    valid = np.zeros((R, L), dtype=bool)
    for r, i in enumerate(keep):
        n = len(lines[i])
        pos[r, :n] = global_to_local(lines[i], origin, yaw)
        valid[r, :n] = True
    vec = np.diff(pos, axis=1, append=pos[:, -1:])
    last = valid.sum(axis=1) - 1  # the last valid point repeats the previous vector
    rows = np.arange(R)
    vec[rows, last] = vec[rows, np.maximum(last - 1, 0)]
    vec[~valid] = 0.0
    orient = np.where(valid, heading_of(vec), 0.0)
    arc, lat = project_to_polyline(pos, valid, future_xy)
    proj = np.stack([arc, lat], axis=-1) * future_ok[None, :, None]
    feats = ReferenceLineFeatures(
        position=pos.astype(np.float32),
        vector=vec.astype(np.float32),
        orientation=orient.astype(np.float32),
        valid_mask=valid,
        future_projection=proj.astype(np.float32),
    )
    return ReferencePaths(feats, tuple(lane_ids[i] for i in keep))


def _near_duplicate(a: np.ndarray, b: np.ndarray, tol_m: float) -> bool:
    """Every point of the shorter line within ``tol_m`` of the same-index point of the other."""
    n = min(len(a), len(b))
    return bool(np.all(np.linalg.norm(a[:n] - b[:n], axis=1) < tol_m))

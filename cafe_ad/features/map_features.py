"""Map polygons (lanes, lane connectors, crosswalks) and static objects of one sample.

The map side is resampled once per map (``MapPolylines.from_map``, global float64); a sample
then selects the polylines near the ego and transforms them with array operations only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from cafe_ad.features.containers import MapFeatures, MapSide, PolygonType, StaticCategory, StaticFeatures
from cafe_ad.features.transforms import global_to_local, heading_of, ragged_resample
from cafe_ad.geometry import wrap_angle
from cafe_ad.nuplan.containers import TrackedObjects
from cafe_ad.nuplan.map_api import LaneInfo, MapAPI
from cafe_ad.nuplan.schema import TrackedObjectType, TrafficLightStatusType

NO_ROADBLOCK = -1

# TrackedObjectType -> StaticCategory (moving agents map to -1).
STATIC_CATEGORY = np.full(len(TrackedObjectType), -1, dtype=np.int8)
STATIC_CATEGORY[TrackedObjectType.CZONE_SIGN] = StaticCategory.CZONE_SIGN
STATIC_CATEGORY[TrackedObjectType.BARRIER] = StaticCategory.BARRIER
STATIC_CATEGORY[TrackedObjectType.TRAFFIC_CONE] = StaticCategory.TRAFFIC_CONE
STATIC_CATEGORY[TrackedObjectType.GENERIC_OBJECT] = StaticCategory.GENERIC_OBJECT


@dataclass(frozen=True)
class MapPolylines:
    """Every lane, connector and crosswalk of a map, resampled to P + 1 points per side.

    Attributes:
        ids: (K,) int64 map fid. polygon_type: (K,) int8 ``PolygonType``.
        roadblock_id: (K,) int64 lane group (connector) fid; NO_ROADBLOCK for crosswalks.
        speed_limit: (K,) float64 m/s, NaN unknown.
        points: (K, 3, P + 1, 2) float64 global, sides ``MapSide``.
        center: (K, 2) float64 bounding-circle centre; extent: (K,) float64 its radius.
    """

    ids: np.ndarray
    polygon_type: np.ndarray
    roadblock_id: np.ndarray
    speed_limit: np.ndarray
    points: np.ndarray
    center: np.ndarray
    extent: np.ndarray

    @classmethod
    def from_map(cls, api: MapAPI, points_per_side: int) -> "MapPolylines":
        """Resample every lane / connector side and crosswalk rectangle once (per map)."""
        lanes = [api.lane(i) for i in api.lane_ids] + [api.lane_connector(i) for i in api.lane_connector_ids]
        lanes = [l for l in lanes if len(l.centerline) >= 1]
        sides = [_lane_sides(l) for l in lanes]
        cw = api.crosswalks()
        cw_sides = _crosswalk_sides(cw.geometry)
        polylines = [p for s in sides for p in s] + [p for s in cw_sides for p in s]
        k = len(sides) + len(cw_sides)
        if polylines:
            counts = np.array([len(p) for p in polylines])
            flat = np.concatenate(polylines)
            offsets = np.concatenate([[0], np.cumsum(counts)])
            pts = ragged_resample(flat, offsets, points_per_side + 1).reshape(k, 3, points_per_side + 1, 2)
        else:
            pts = np.zeros((0, 3, points_per_side + 1, 2))
        types = np.array(
            [PolygonType.LANE_CONNECTOR if l.is_connector else PolygonType.LANE for l in lanes]
            + [PolygonType.CROSSWALK] * len(cw_sides),
            dtype=np.int8,
        )
        ids = np.array([int(l.id) for l in lanes] + [int(i) for i in cw.ids], dtype=np.int64)
        roadblock = np.array([int(l.roadblock_id) for l in lanes] + [NO_ROADBLOCK] * len(cw_sides), np.int64)
        speed = np.array(
            [np.nan if l.speed_limit_mps is None else l.speed_limit_mps for l in lanes] + [np.nan] * len(cw_sides),
            dtype=np.float64,
        )
        flat_pts = pts.reshape(k, -1, 2)
        lo, hi = flat_pts.min(axis=1, initial=np.inf), flat_pts.max(axis=1, initial=-np.inf)
        center = (lo + hi) / 2 if k else np.zeros((0, 2))
        extent = np.linalg.norm(hi - lo, axis=1) / 2 if k else np.zeros(0)
        return cls(ids, types, roadblock, speed, pts, center, extent)


def _align(side: np.ndarray, centerline: np.ndarray) -> np.ndarray:
    """A boundary in the centerline's direction ((0, 2) boundaries fall back to the centerline)."""
    if len(side) == 0:
        return centerline
    keep = np.linalg.norm(side[0] - centerline[0]) + np.linalg.norm(side[-1] - centerline[-1])
    flip = np.linalg.norm(side[-1] - centerline[0]) + np.linalg.norm(side[0] - centerline[-1])
    return side[::-1] if flip < keep else side


def _lane_sides(lane: LaneInfo) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    c = np.asarray(lane.centerline, dtype=np.float64)
    return (
        c,
        _align(np.asarray(lane.left_boundary, np.float64), c),
        _align(np.asarray(lane.right_boundary, np.float64), c),
    )


def _crosswalk_sides(geometry: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Minimum rotated rectangle of each crosswalk -> (midline, long edge, other long edge)."""
    if len(geometry) == 0:
        return []
    rect = shapely.oriented_envelope(geometry)
    out = []
    for r in rect:  # once per map, not per sample
        ring = np.asarray(shapely.get_coordinates(r))[:4]
        if len(ring) < 4:  # degenerate (a line): use it as every side
            line = np.asarray(shapely.get_coordinates(r))
            out.append((line, line, line))
            continue
        e01 = np.linalg.norm(ring[1] - ring[0])
        e12 = np.linalg.norm(ring[2] - ring[1])
        a, b = (ring[[0, 1]], ring[[3, 2]]) if e01 >= e12 else (ring[[1, 2]], ring[[0, 3]])
        out.append(((a + b) / 2, a, b))
    return out


def build_map_features(
    polys: MapPolylines,
    origin: np.ndarray,
    yaw: float,
    route_roadblocks: np.ndarray,
    tl_connector_ids: np.ndarray,
    tl_status: np.ndarray,
    radius_m: float,
) -> MapFeatures:
    """Polygons with a centerline point inside |x|, |y| < radius of the ego frame.

    Args:
        polys: the map's resampled polylines. origin: (2,) global ego xy. yaw: ego heading.
        route_roadblocks: (R,) int64 route roadblock ids.
        tl_connector_ids / tl_status: (C,) lane-connector fids and their ``TrafficLightStatusType``
            at the current frame.
    """
    near = np.linalg.norm(polys.center - origin, axis=1) <= radius_m * np.sqrt(2.0) + polys.extent
    idx = np.nonzero(near)[0]
    local = global_to_local(polys.points[idx], origin, yaw)  # (n, 3, P+1, 2)
    pos, vec = local[:, :, :-1], np.diff(local, axis=2)
    valid = np.all(np.abs(pos[:, MapSide.CENTER]) < radius_m, axis=-1)  # (n, P)
    keep = valid.any(axis=1)
    idx, pos, vec, valid = idx[keep], pos[keep], vec[keep], valid[keep]
    orient = heading_of(vec)
    mid = pos.shape[2] // 2
    center = np.concatenate([pos[:, MapSide.CENTER, mid], orient[:, MapSide.CENTER, mid, None]], axis=-1)

    ptype = polys.polygon_type[idx]
    status = np.full(len(idx), TrafficLightStatusType.UNKNOWN, dtype=np.int8)
    if len(tl_connector_ids):
        order = np.argsort(tl_connector_ids, kind="stable")
        sorted_ids = tl_connector_ids[order]
        at = np.clip(np.searchsorted(sorted_ids, polys.ids[idx]), 0, len(sorted_ids) - 1)
        hit = (sorted_ids[at] == polys.ids[idx]) & (ptype == PolygonType.LANE_CONNECTOR)
        status[hit] = tl_status[order][at[hit]]
    speed = polys.speed_limit[idx]
    has_speed = ~np.isnan(speed)
    return MapFeatures(
        point_position=pos.astype(np.float32),
        point_vector=vec.astype(np.float32),
        point_orientation=orient.astype(np.float32),
        polygon_center=center.astype(np.float32),
        polygon_type=ptype,
        polygon_on_route=np.isin(polys.roadblock_id[idx], route_roadblocks) & (ptype != PolygonType.CROSSWALK),
        polygon_tl_status=status,
        polygon_has_speed_limit=has_speed,
        polygon_speed_limit=np.where(has_speed, speed, 0.0).astype(np.float32),
        valid_mask=valid,
        polygon_id=polys.ids[idx],
    )


def build_static_objects(
    boxes: TrackedObjects, rows: np.ndarray, origin: np.ndarray, yaw: float, radius_m: float, api: MapAPI
) -> StaticFeatures:
    """Static objects among ``rows`` (the current frame's boxes) within radius and drivable area."""
    cat = STATIC_CATEGORY[boxes.category[rows]]
    r = rows[cat >= 0]
    xy = np.stack([boxes.x[r], boxes.y[r]], axis=1)
    inside = np.linalg.norm(xy - origin, axis=1) <= radius_m
    if inside.any():
        inside[inside] = api.in_drivable_area(xy[inside])
    r, xy = r[inside], xy[inside]
    return StaticFeatures(
        position=global_to_local(xy, origin, yaw).astype(np.float32).reshape(-1, 2),
        heading=wrap_angle(boxes.heading[r] - yaw).astype(np.float32),
        shape=np.stack([boxes.width[r], boxes.length[r]], axis=1).astype(np.float32).reshape(-1, 2),
        category=STATIC_CATEGORY[boxes.category[r]],
        valid_mask=np.ones(len(r), dtype=bool),
    )

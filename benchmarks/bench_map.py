"""Map API query throughput on a synthetic grid of ~1000 lanes (prints figures; no targets asserted).

The grid: ``ROADS`` parallel eastbound roads of ``SEGMENTS`` lane groups each (one lane per group),
consecutive groups joined by a lane connector across a ``GAP``-metre junction. Queries are
``N_POINTS`` uniform random points over the grid's bounding box (plus a margin).
Also times building the MapAPI and a GeoPackage write/read of the whole map.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import shapely

from cafe_ad.nuplan.gpkg import read_gpkg_layer, write_gpkg
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.map_layers import Layer, MapData, MapLayer, layers_from

ROADS, SEGMENTS = 50, 20  # 1000 lanes, 950 connectors
LANE_LEN, GAP, WIDTH, ROAD_PITCH = 50.0, 10.0, 3.5, 12.0  # metres
N_POINTS, REPEATS, SEED = 10_000, 5, 0
OX, OY = 664_000.0, 3_997_000.0


def grid_map() -> MapData:
    r, s = np.meshgrid(np.arange(ROADS), np.arange(SEGMENTS), indexing="ij")
    r, s = r.ravel(), s.ravel()
    x0 = OX + s * (LANE_LEN + GAP)
    y0 = OY + r * ROAD_PITCH
    lane_fid = 1 + np.arange(r.size)
    lanes = MapLayer.build(
        Layer.LANES,
        lane_fid,
        shapely.box(x0, y0, x0 + LANE_LEN, y0 + WIDTH),
        lane_fid=lane_fid,
        lane_group_fid=lane_fid,
        lane_index=np.zeros_like(lane_fid),
        left_boundary_fid=lane_fid,
        right_boundary_fid=lane_fid,
        speed_limit_mps=np.full(r.size, 15.0),
    )
    has_next = s < SEGMENTS - 1
    exit_ = lane_fid[has_next]
    conn_fid = 100_000 + np.arange(exit_.size)
    cx0 = x0[has_next] + LANE_LEN
    cy = y0[has_next] + WIDTH / 2
    conn_lines = shapely.linestrings(np.stack([np.column_stack([cx0, cy]), np.column_stack([cx0 + GAP, cy])], 1))
    conns = MapLayer.build(
        Layer.LANE_CONNECTORS,
        conn_fid,
        conn_lines,
        exit_lane_fid=exit_,
        entry_lane_fid=exit_ + 1,
        lane_group_connector_fid=conn_fid,
        speed_limit_mps=np.full(exit_.size, 10.0),
        traffic_light_stop_line_fids=[None] * exit_.size,
        intersection_fid=np.full(exit_.size, np.nan),
    )
    polys = MapLayer.build(
        Layer.LANE_CONNECTOR_POLYGONS,
        conn_fid,
        shapely.buffer(conn_lines, WIDTH / 2, cap_style="flat"),
        lane_connector_fid=conn_fid,
        left_boundary_fid=exit_,
        right_boundary_fid=exit_,
    )
    centre = shapely.linestrings(
        np.stack([np.column_stack([x0, y0 + WIDTH / 2]), np.column_stack([x0 + LANE_LEN, y0 + WIDTH / 2])], 1)
    )
    baselines = MapLayer.build(
        Layer.BASELINE_PATHS,
        np.arange(lane_fid.size + conn_fid.size),
        np.concatenate([centre, conn_lines]),
        lane_fid=np.concatenate([lane_fid, np.full(conn_fid.size, np.nan)]),
        lane_connector_fid=np.concatenate([np.full(lane_fid.size, np.nan), conn_fid]),
    )
    groups = MapLayer.build(Layer.LANE_GROUPS, lane_fid, lanes.geometry)
    lgc = MapLayer.build(
        Layer.LANE_GROUP_CONNECTORS,
        conn_fid,
        polys.geometry,
        from_lane_group_fid=exit_,
        to_lane_group_fid=exit_ + 1,
        intersection_fid=np.full(exit_.size, np.nan),
    )
    bounds = MapLayer.build(Layer.BOUNDARIES, lane_fid, centre, boundary_type_fid=np.zeros_like(lane_fid))
    roads = MapLayer.build(Layer.ROAD_SEGMENTS, lane_fid, lanes.geometry)
    return MapData(
        "us-nv-las-vegas-strip",
        "9.15.1915",
        32611,
        dict(layers_from(lanes, conns, polys, baselines, groups, lgc, bounds, roads)),
    )


def timed(fn, repeats: int = REPEATS) -> float:
    """Best wall time of ``repeats`` calls (s)."""
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    t = time.perf_counter()
    data = grid_map()
    t_data = time.perf_counter() - t
    t = time.perf_counter()
    api = MapAPI(data)
    t_api = time.perf_counter() - t
    n_lanes, n_conns = len(api.lane_ids), len(api.lane_connector_ids)
    rng = np.random.default_rng(SEED)
    pts = np.column_stack(
        [
            rng.uniform(OX - 20, OX + SEGMENTS * (LANE_LEN + GAP) + 20, N_POINTS),
            rng.uniform(OY - 20, OY + ROADS * ROAD_PITCH + 20, N_POINTS),
        ]
    )
    print(f"map: {n_lanes} lanes, {n_conns} connectors; build MapData {t_data:.3f} s, MapAPI {t_api:.3f} s")
    t_near = timed(lambda: api.nearest_lanes(pts))
    t_in = timed(lambda: api.is_in_lane_or_connector(pts))
    t_drive = timed(lambda: api.in_drivable_area(pts))
    t_dist = timed(lambda: api.distance_to_drivable(pts))
    few = pts[:1000]
    t_scalar = timed(lambda: [api.nearest_lane(x, y) for x, y in few], repeats=1)
    inside = api.is_in_lane_or_connector(pts).mean()
    print(f"nearest_lanes          {N_POINTS / t_near:12,.0f} points/s  ({t_near * 1e3:.1f} ms / {N_POINTS})")
    print(f"is_in_lane_or_connector{N_POINTS / t_in:12,.0f} points/s  ({t_in * 1e3:.1f} ms; {inside:.0%} inside)")
    print(f"in_drivable_area       {N_POINTS / t_drive:12,.0f} points/s")
    print(f"distance_to_drivable   {N_POINTS / t_dist:12,.0f} points/s")
    print(f"nearest_lane (scalar)  {len(few) / t_scalar:12,.0f} calls/s")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "map.gpkg"
        t_write = timed(lambda: write_gpkg(path, data.layers.values(), data.epsg, {}), repeats=1)
        t_read = timed(lambda: [read_gpkg_layer(path, n) for n in data.layers], repeats=1)
        size = path.stat().st_size
    print(f"gpkg write {t_write:.3f} s, read all layers {t_read:.3f} s, {size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()

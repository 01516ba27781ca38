"""A small nuPlan-format world for the simulator tests: a map root and logs (tests/support/nuplan_log).

Map (Las Vegas UTM, local metres shifted by (OX, OY)): lane group 100 (lanes 1 at y = 1.75 and
2 at y = 5.25) over x 0..100; connectors 10 (1 -> 3, traffic light with stop line 500 at
x 98.5..100) and 11 (2 -> 4, no light) over x 100..110 in group connector 300 / intersection 400;
lane group 200 (lanes 3, 4) over x 110..400. Speed limit 15 m/s. The other three devkit
locations get ``tests/nuplan/test_map_io.small_map`` (a map root needs all four).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from shapely.geometry import LineString, box

from cafe_ad.nuplan.map_io import write_map_root
from cafe_ad.nuplan.map_layers import LOCATIONS, Layer, MapData, MapLayer, layers_from
from cafe_ad.nuplan.schema import CATEGORY_NAMES
from tests.nuplan.test_map_io import small_map
from tests.support.nuplan_log import (
    FRAME_US,
    MAP_NAME,
    BoxRows,
    EgoRows,
    LightRows,
    SceneRows,
    TrackRows,
    write_synthetic_log,
)

OX, OY = 664_000.0, 3_997_000.0
W = 3.5
T0_US = 1_600_000_000_000_000
XA, XB, XC = 100.0, 110.0, 400.0
STOP_LINE_X = (98.5, 100.0)
SPEED_LIMIT = 15.0


def _b(x0, y0, x1, y1):
    return box(OX + x0, OY + y0, OX + x1, OY + y1)


def _l(*pts):
    return LineString([(OX + x, OY + y) for x, y in pts])


def build_map() -> MapData:
    lanes = MapLayer.build(
        Layer.LANES,
        [1, 2, 3, 4],
        [_b(0, 0, XA, W), _b(0, W, XA, 2 * W), _b(XB, 0, XC, W), _b(XB, W, XC, 2 * W)],
        lane_fid=[1, 2, 3, 4],
        lane_group_fid=[100, 100, 200, 200],
        lane_index=[1, 0, 1, 0],
        left_boundary_fid=[1001, 1002, 1004, 1005],
        right_boundary_fid=[1000, 1001, 1003, 1004],
        speed_limit_mps=[SPEED_LIMIT] * 4,
    )
    ends = {10: ((XA, 0.5 * W), (XB, 0.5 * W)), 11: ((XA, 1.5 * W), (XB, 1.5 * W))}
    conns = MapLayer.build(
        Layer.LANE_CONNECTORS,
        [10, 11],
        [_l(*ends[10]), _l(*ends[11])],
        exit_lane_fid=[1, 2],
        entry_lane_fid=[3, 4],
        lane_group_connector_fid=[300, 300],
        speed_limit_mps=[SPEED_LIMIT] * 2,
        traffic_light_stop_line_fids=["500", None],
        intersection_fid=[400, 400],
    )
    lc_polys = MapLayer.build(
        Layer.LANE_CONNECTOR_POLYGONS,
        [20, 21],
        [_b(XA, 0, XB, W), _b(XA, W, XB, 2 * W)],
        lane_connector_fid=[10, 11],
        left_boundary_fid=[1006, 1007],
        right_boundary_fid=[1008, 1006],
    )
    paths = {
        1: ((0, 0.5 * W), (XA, 0.5 * W)),
        2: ((0, 1.5 * W), (XA, 1.5 * W)),
        3: ((XB, 0.5 * W), (XC, 0.5 * W)),
        4: ((XB, 1.5 * W), (XC, 1.5 * W)),
    }
    baselines = MapLayer.build(
        Layer.BASELINE_PATHS,
        [31, 32, 33, 34, 40, 41],
        [_l(*paths[f]) for f in (1, 2, 3, 4)] + [_l(*ends[10]), _l(*ends[11])],
        lane_fid=[1, 2, 3, 4, None, None],
        lane_connector_fid=[None, None, None, None, 10, 11],
    )
    bounds = MapLayer.build(
        Layer.BOUNDARIES,
        list(range(1000, 1009)),
        [
            _l((0, 0), (XA, 0)),
            _l((0, W), (XA, W)),
            _l((0, 2 * W), (XA, 2 * W)),
            _l((XB, 0), (XC, 0)),
            _l((XB, W), (XC, W)),
            _l((XB, 2 * W), (XC, 2 * W)),
            _l((XA, W), (XB, W)),
            _l((XA, 2 * W), (XB, 2 * W)),
            _l((XA, 0), (XB, 0)),
        ],
        boundary_type_fid=[0] * 9,
    )
    layers = layers_from(
        lanes,
        conns,
        lc_polys,
        baselines,
        bounds,
        MapLayer.build(Layer.LANE_GROUPS, [100, 200], [_b(0, 0, XA, 2 * W), _b(XB, 0, XC, 2 * W)]),
        MapLayer.build(
            Layer.LANE_GROUP_CONNECTORS,
            [300],
            [_b(XA, 0, XB, 2 * W)],
            from_lane_group_fid=[100],
            to_lane_group_fid=[200],
            intersection_fid=[400],
        ),
        MapLayer.build(Layer.INTERSECTIONS, [400], [_b(XA, 0, XB, 2 * W)], intersection_type_fid=[1]),
        MapLayer.build(
            Layer.STOP_POLYGONS, [500], [_b(STOP_LINE_X[0], 0, STOP_LINE_X[1], W)], stop_polygon_type_fid=[2]
        ),
        MapLayer.build(Layer.ROAD_SEGMENTS, [800, 801], [_b(0, 0, XA, 2 * W), _b(XB, 0, XC, 2 * W)]),
    )
    return MapData(MAP_NAME, LOCATIONS[MAP_NAME].version, LOCATIONS[MAP_NAME].epsg, dict(layers))


def write_root(root: Path) -> Path:
    """A map root with this world as Las Vegas; returns ``root``."""
    write_map_root(root, [build_map() if loc == MAP_NAME else small_map(loc) for loc in LOCATIONS])
    return root


@dataclass
class Track:
    """One object over the log's frames (local coordinates; NaN x = absent at that frame)."""

    category: str
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    length: float
    width: float


@dataclass
class LogSpec:
    """Ego arrays (T,) in local coordinates, tracks, and per-frame light statuses of connectors."""

    ego_x: np.ndarray
    ego_y: np.ndarray
    ego_heading: np.ndarray
    ego_v: np.ndarray
    ego_a: np.ndarray
    tracks: list[Track] = field(default_factory=list)
    lights: dict[int, str] = field(default_factory=dict)  # connector fid -> status at every frame


def write_log(path: Path, spec: LogSpec) -> list[str]:
    """Write the log; returns its lidar_pc tokens (20 Hz)."""
    n = len(spec.ego_x)
    rows = [(f, k) for f in range(n) for k, tr in enumerate(spec.tracks) if np.isfinite(tr.x[f])]
    fr = np.array([r[0] for r in rows], dtype=np.int64)
    tk = np.array([r[1] for r in rows], dtype=np.int64)
    col = lambda name: np.array([getattr(spec.tracks[k], name)[f] for f, k in rows], dtype=float)  # noqa: E731
    size = lambda name: np.array([getattr(spec.tracks[k], name) for k in tk], dtype=float)  # noqa: E731
    lc = sorted(spec.lights)
    written = write_synthetic_log(
        path,
        start_us=T0_US,
        map_version=MAP_NAME,
        category_descriptions={c: c for c in CATEGORY_NAMES},
        ego=EgoRows(OX + spec.ego_x, OY + spec.ego_y, spec.ego_heading, spec.ego_v, ax=spec.ego_a),
        scenes=SceneRows(["scene-0"], np.zeros(n, np.int64), [n - 1], [["100", "300", "200"]]),
        tracks=TrackRows(
            [t.category for t in spec.tracks],
            [t.width for t in spec.tracks],
            [t.length for t in spec.tracks],
            [1.5] * len(spec.tracks),
        ),
        boxes=BoxRows(
            fr,
            tk,
            OX + col("x"),
            OY + col("y"),
            col("heading"),
            col("vx"),
            col("vy"),
            size("width"),
            size("length"),
            np.full(len(rows), 1.5),
        ),
        lights=LightRows(
            [f for f in range(n) for _ in lc],
            [c for _ in range(n) for c in lc],
            [spec.lights[c] for _ in range(n) for c in lc],
        ),
    )
    return written.frames


def moving(
    n: int,
    x0: float,
    y: float,
    v: float,
    start: int = 0,
    category: str = "vehicle",
    length: float = 4.5,
    width: float = 2.0,
) -> Track:
    """A box driving +x at constant speed ``v`` from frame ``start`` (absent before)."""
    t = np.arange(n) * FRAME_US * 1e-6
    x = x0 + v * t
    x[:start] = np.nan
    return Track(category, x, np.full(n, y), np.zeros(n), np.full(n, v), np.zeros(n), length, width)


def curvy_expert(n: int) -> LogSpec:
    """An ego on lane 1 changing to lane 2 while its speed varies (6 +- 2 m/s)."""
    t = np.arange(n) * FRAME_US * 1e-6
    v = 6.0 + 2.0 * np.sin(0.4 * t)
    x = 10.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * FRAME_US * 1e-6)])
    y = 0.5 * W + 0.5 * W * (1.0 - np.cos(np.pi * np.clip((t - 4.0) / 6.0, 0.0, 1.0)))
    dy = np.gradient(y, x)
    heading = np.arctan(dy)
    return LogSpec(x, y, heading, v / np.cos(heading), 0.8 * np.cos(0.4 * t))

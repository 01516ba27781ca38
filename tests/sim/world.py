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

from cafe_ad.nuplan.map_io import write_map_root
from cafe_ad.nuplan.map_layers import LOCATIONS, Layer, MapData, MapLayer
from cafe_ad.nuplan.schema import CATEGORY_NAMES
from tests.nuplan.test_map_io import small_map
from tests.support.junction_map import OX, OY, XA, XB, JunctionRoad, W, b, junction_map  # noqa: F401  (XA, XB: the tests read world.XA)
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

T0_US = 1_600_000_000_000_000
XC = 400.0
STOP_LINE_X = (98.5, 100.0)
SPEED_LIMIT = 15.0


def build_map() -> MapData:
    """The junction road to x 400 at 15 m/s, connector 10 behind a light with stop polygon 500."""
    road = JunctionRoad(XC, [SPEED_LIMIT] * 4, [SPEED_LIMIT] * 2, stop_line_fids=("500", None))
    stop = MapLayer.build(
        Layer.STOP_POLYGONS, [500], [b(STOP_LINE_X[0], 0, STOP_LINE_X[1], W)], stop_polygon_type_fid=[2]
    )
    return junction_map(road, stop)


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

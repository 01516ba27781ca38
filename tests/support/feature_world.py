"""A small world for the feature tests and benchmarks (fixtures in tests/features/conftest.py): a
straight two-lane road through a junction, and logs of an ego driving east on lane 1 with a lead car, a pedestrian, a cone on the road and a far car.

Map (local metres, shifted by a UTM offset): lane group 100 (lanes 1 at y = 1.75 and 2 at
y = 5.25) over x 0..100, connectors 10 (1 -> 3, red light) and 11 (2 -> 4) over x 100..110 in
group connector 300, lane group 200 (lanes 3, 4) over x 110..300; a crosswalk at x 150..154.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cafe_ad.config import from_mapping, read_yaml
from cafe_ad.features.config import FeatureConfig
from cafe_ad.features.containers import (
    AgentCategory,
    AgentFeatures,
    CausalFeatures,
    FeatureSample,
    MapFeatures,
    ReferenceLineFeatures,
    SampleMeta,
    StaticFeatures,
)
from cafe_ad.nuplan.map_layers import Layer, MapData, MapLayer
from cafe_ad.nuplan.schema import CATEGORY_NAMES
from tests.support.junction_map import OX, OY, JunctionRoad, W, b, junction_map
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

EGO_X0, EGO_SPEED = 20.0, 5.0  # m, m/s along +x on lane 1 (y = 1.75)
LEAD_GAP = 10.0  # the lead car's centre is this far ahead of the ego rear axle
FAR_X = 1000.0  # a car beyond the radius
CONE_X = 60.0
PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


def build_map() -> MapData:
    """The junction road to x 300, lane 2 without a speed limit, no lights, boundary 1000 stored
    reversed (to check that sides are aligned with the centreline), a crosswalk at x 150..154."""
    road = JunctionRoad(300.0, [15.0, None, 15.0, 15.0], [10.0, 10.0], reversed_boundary=True)
    return junction_map(road, MapLayer.build(Layer.CROSSWALKS, [600], [b(150, 0, 154, 2 * W)]))


def write_log(path: Path, n_frames: int = 200, seed: int = 0) -> list[str]:
    """Write the ego + 4 objects log; returns the lidar_pc tokens (20 Hz frames)."""
    t = np.arange(n_frames) * FRAME_US * 1e-6
    ex = OX + EGO_X0 + EGO_SPEED * t
    ey = np.full(n_frames, OY + 0.5 * W)
    zeros = np.zeros(n_frames)
    # tracks: lead car, pedestrian (walking +y on the kerb), cone on lane 1, far car
    width, length = [2.0, 0.5, 0.3, 2.0], [4.5, 0.5, 0.3, 4.5]
    bx = (
        np.stack(
            [ex - OX + LEAD_GAP, np.full(n_frames, 40.0), np.full(n_frames, CONE_X), np.full(n_frames, FAR_X)], axis=1
        )
        + OX
    )
    by = np.stack([ey - OY, -2.0 + 0.5 * t, np.full(n_frames, 0.5 * W), np.full(n_frames, 0.5 * W)], axis=1) + OY
    bvx = np.stack([np.full(n_frames, EGO_SPEED), zeros, zeros, zeros], axis=1)
    bvy = np.stack([zeros, np.full(n_frames, 0.5), zeros, zeros], axis=1)
    n_box = n_frames * 4
    written = write_synthetic_log(
        path,
        map_version=MAP_NAME,
        category_descriptions={n: n for n in CATEGORY_NAMES},
        ego=EgoRows(ex, ey, zeros, np.full(n_frames, EGO_SPEED)),
        scenes=SceneRows(["scene-0"], np.zeros(n_frames, np.int64), [n_frames - 1], [["100", "300", "200"]]),
        tracks=TrackRows(["vehicle", "pedestrian", "traffic_cone", "vehicle"], width, length, [1.5] * 4),
        boxes=BoxRows(
            np.repeat(np.arange(n_frames), 4),
            np.tile(np.arange(4), n_frames),
            bx.reshape(-1),
            by.reshape(-1),
            np.zeros(n_box),
            bvx.reshape(-1),
            bvy.reshape(-1),
            np.tile(width, n_frames),
            np.tile(length, n_frames),
            np.ones(n_box),
        ),
        lights=LightRows(range(n_frames), [10] * n_frames, ["red"] * n_frames),
    )
    return written.frames


def feature_config(**overrides) -> FeatureConfig:
    """The repository's ``cache:`` params with top-level overrides."""
    data = dict(read_yaml(PARAMS)["cache"])
    data.update(overrides)
    return from_mapping(FeatureConfig, data)


def split_rows(log_name: str, tokens: list[str], split: str = "train") -> pd.DataFrame:
    return pd.DataFrame(
        {
            "token": tokens,
            "log_name": log_name,
            "map_name": MAP_NAME,
            "timestamp_us": np.arange(len(tokens), dtype=np.int64),
            "scenario_type": "following_lane_with_lead",
            "split": split,
            "type_id": 3,
            "dominant": True,
        }
    )


# --- random samples of given sizes (store, collate and loader tests) ---
T, F, P, L, K = 101, 80, 20, 120, 8


def random_sample(
    token_index: int,
    n_agents: int,
    n_map: int,
    n_static: int,
    n_ref: int,
    n_free: int,
    seed: int,
    cost_px: int | None = None,
    split: str = "train",
) -> FeatureSample:
    rng = np.random.default_rng(seed)
    f32 = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
    b = lambda *s: rng.random(s) < 0.5  # noqa: E731
    A = 1 + n_agents
    cat = rng.integers(1, 4, A).astype(np.int8)
    cat[0] = AgentCategory.EGO
    meta = SampleMeta(
        token=f"{token_index:016x}",
        log_name="log",
        scenario_type="stationary",
        type_id=4,
        dominant=bool(token_index % 2),
        split=split,
        timestamp_us=token_index,
        origin_x=1.5,
        origin_y=-2.0,
        origin_yaw=0.25,
    )
    return FeatureSample(
        meta=meta,
        current_state=f32(7),
        agents=AgentFeatures(f32(A, T, 2), f32(A, T), f32(A, T, 2), f32(A, T, 2), cat, b(A, T), f32(A, F, 3)),
        map=MapFeatures(
            f32(n_map, 3, P, 2),
            f32(n_map, 3, P, 2),
            f32(n_map, 3, P),
            f32(n_map, 3),
            rng.integers(0, 3, n_map).astype(np.int8),
            b(n_map),
            rng.integers(0, 4, n_map).astype(np.int8),
            b(n_map),
            f32(n_map),
            b(n_map, P),
            rng.integers(0, 10**9, n_map),
        ),
        static_objects=StaticFeatures(
            f32(n_static, 2),
            f32(n_static),
            f32(n_static, 2),
            rng.integers(0, 4, n_static).astype(np.int8),
            np.ones(n_static, bool),
        ),
        reference_lines=ReferenceLineFeatures(
            f32(n_ref, L, 2), f32(n_ref, L, 2), f32(n_ref, L), b(n_ref, L), f32(n_ref, K, 2)
        ),
        causal=CausalFeatures(
            b(A), f32(A), b(n_map), rng.integers(-80, 80, A).astype(np.int16), f32(n_free, 3), np.ones(n_free, bool)
        ),
        cost_map=None if cost_px is None else f32(cost_px, cost_px),
    )

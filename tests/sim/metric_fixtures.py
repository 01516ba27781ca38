"""Constructed scenarios for the metric tests, on the two-roadblock map of tests/nuplan.

Map (tests/nuplan/test_map_api.build_network, UTM offset OX, OY): lanes 1 (left, y 3.5..7) and
2 (right, y 0..3.5) run +x over x 0..50 (roadblock 100), connectors 10/11/12 cross the
intersection x 50..60, lanes 3/4 continue over x 60..110 (roadblock 200). Lane 1: 15 m/s.
"""

from __future__ import annotations

import numpy as np

from cafe_ad.config import load_section
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.schema import TrackedObjectType
from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.sim.metrics import EgoTrace, MetricsConfig, ScenarioTrace, TrackFrames
from tests.nuplan.test_map_api import OX, OY, W, build_network

DT_US = 100_000
LANE1_Y = 1.5 * W  # centre line of lane 1
CAR_LEN, CAR_WID = 4.5, 1.9


def metrics_config() -> MetricsConfig:
    from pathlib import Path

    return load_section(MetricsConfig, "metrics", Path(__file__).resolve().parents[2] / "params.yaml")


def network() -> MapAPI:
    return MapAPI(build_network())


def ego_trace(cx, cy, heading, speed, ax=None) -> EgoTrace:
    """An ego whose box centre is at local (cx, cy) (arrays over T frames)."""
    cx, cy, heading, speed = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (cx, cy, heading, speed)))
    d = PACIFICA.rear_axle_to_center
    ax = np.zeros_like(cx) if ax is None else np.asarray(ax, dtype=np.float64)
    return EgoTrace(
        timestamp_us=np.arange(len(cx), dtype=np.int64) * DT_US + 1_000_000,
        x=OX + cx - d * np.cos(heading),
        y=OY + cy - d * np.sin(heading),
        heading=heading.copy(),
        speed=speed.copy(),
        center_ax=ax,
        center_ay=np.zeros_like(cx),
        accel_magnitude=np.abs(ax),
        length=PACIFICA.length,
        width=PACIFICA.width,
        rear_axle_to_center=d,
    )


def straight_ego(x0: float, speed: float, frames: int, y: float = LANE1_Y, heading: float = 0.0) -> EgoTrace:
    t = np.arange(frames) * DT_US / 1e6
    return ego_trace(x0 + speed * t * np.cos(heading), y + speed * t * np.sin(heading), heading, abs(speed))


def tracks(rows: list[tuple]) -> TrackFrames:
    """rows: (frame, track, category, local x, y, heading, speed along heading[, length, width])."""
    if not rows:
        return TrackFrames.empty()
    full = [r + (CAR_LEN, CAR_WID) if len(r) == 7 else r for r in rows]
    f, tok, cat, x, y, h, v, length, width = (np.array(c) for c in zip(*full))
    return TrackFrames.build(f, tok.astype(str), cat, OX + x, OY + y, h, length, width, v * np.cos(h), v * np.sin(h))


def scenario(ego: EgoTrace, trks: TrackFrames = None, expert_xy=None, expert_heading=None) -> ScenarioTrace:
    expert = ego.center_xy if expert_xy is None else np.asarray(expert_xy) + [OX, OY]
    if expert_heading is None:  # the ego's own headings where the expert is the ego, else straight along +x
        expert_heading = ego.heading if expert_xy is None else np.zeros(len(expert))
    return ScenarioTrace(ego, TrackFrames.empty() if trks is None else trks, expert, np.asarray(expert_heading, float))


VEHICLE, PED, CONE = (
    int(TrackedObjectType.VEHICLE),
    int(TrackedObjectType.PEDESTRIAN),
    int(TrackedObjectType.TRAFFIC_CONE),
)

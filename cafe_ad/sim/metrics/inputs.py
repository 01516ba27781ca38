"""What the metrics read: the simulated ego trace, the observed tracks and the expert's path.

Plain struct-of-arrays containers, so the metric math runs on numpy arrays and is testable on
constructed trajectories; ``from_history`` adapters build them from the simulator's
``SimulationHistory`` (see ``cafe_ad/sim/metrics/adapters.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Optional

import numpy as np

from cafe_ad.constants import US_PER_S
from cafe_ad.geometry import centred_box_corners
from cafe_ad.nuplan.schema import TrackedObjectType

AGENT_TYPES = (TrackedObjectType.VEHICLE, TrackedObjectType.PEDESTRIAN, TrackedObjectType.BICYCLE)
"""The devkit's ``Agent`` classes (they carry a velocity); every other type is a StaticObject."""


@dataclass(frozen=True)
class EgoTrace:
    """The ego at T simulated frames (iteration 0 = the logged initial state).

    Attributes:
        timestamp_us: (T,) int64, strictly increasing, µs.
        x, y, heading: (T,) float64, rear-axle pose, global m / rad.
        speed: (T,) float64, |rear-axle velocity|, m/s (``dynamic_car_state.speed``).
        center_ax, center_ay: (T,) float64, ``center_acceleration_2d`` in the ego frame, m/s².
        accel_magnitude: (T,) float64, |rear-axle acceleration|, m/s² (``dynamic_car_state.acceleration``).
        length, width: ego box size, m. rear_axle_to_center: m, box centre ahead of the rear axle.
    """

    timestamp_us: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    center_ax: np.ndarray
    center_ay: np.ndarray
    accel_magnitude: np.ndarray
    length: float
    width: float
    rear_axle_to_center: float

    def __post_init__(self) -> None:
        n = len(self.timestamp_us)
        for name in ("x", "y", "heading", "speed", "center_ax", "center_ay", "accel_magnitude"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"EgoTrace.{name}: length {len(getattr(self, name))}, expected {n}")
        if n < 2 or not np.all(np.diff(self.timestamp_us) > 0):
            raise ValueError("EgoTrace: needs >= 2 frames with strictly increasing timestamps")

    def __len__(self) -> int:
        return len(self.timestamp_us)

    @cached_property
    def center_xy(self) -> np.ndarray:
        """(T, 2) box centre, global m."""
        d = self.rear_axle_to_center
        return np.stack([self.x + d * np.cos(self.heading), self.y + d * np.sin(self.heading)], axis=-1)

    @cached_property
    def corners(self) -> np.ndarray:
        """(T, 4, 2) box corners (cafe_ad.geometry.Corner order)."""
        c = self.center_xy
        return centred_box_corners(c[:, 0], c[:, 1], self.heading, self.length, self.width)

    @cached_property
    def time_s(self) -> np.ndarray:
        """(T,) float64 seconds since the first frame."""
        return (self.timestamp_us - self.timestamp_us[0]) / US_PER_S

    @property
    def mean_dt_s(self) -> float:
        return float(np.mean(np.diff(self.timestamp_us))) / US_PER_S


@dataclass(frozen=True)
class TrackFrames:
    """Observed objects, one row per (frame, object), N rows in any order.

    Attributes:
        frame: (N,) int64, index into the EgoTrace frames.
        track_id: (N,) int64, a stable per-track id (codes of the track tokens).
        category: (N,) int8, schema.TrackedObjectType value.
        x, y, heading: (N,) float64, box centre and yaw, global m / rad.
        length, width: (N,) float64, box size, m.
        speed: (N,) float64, |velocity| m/s; forced to 0 for static objects (devkit StaticObject).
    """

    frame: np.ndarray
    track_id: np.ndarray
    category: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    length: np.ndarray
    width: np.ndarray
    speed: np.ndarray = field(repr=False)

    def __post_init__(self) -> None:
        n = len(self.frame)
        for name in ("track_id", "category", "x", "y", "heading", "length", "width", "speed"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"TrackFrames.{name}: length {len(getattr(self, name))}, expected {n}")

    def __len__(self) -> int:
        return len(self.frame)

    @classmethod
    def empty(cls) -> "TrackFrames":
        z = np.zeros(0)
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int8), z, z, z, z, z, z)

    @classmethod
    def build(cls, frame, track_token, category, x, y, heading, length, width, vx, vy) -> "TrackFrames":
        """From flat per-row arrays with track tokens (any hashable) and global velocities."""
        _, codes = np.unique(np.asarray(track_token, dtype=object).astype(str), return_inverse=True)
        category = np.asarray(category, dtype=np.int8)
        speed = np.where(np.isin(category, [int(t) for t in AGENT_TYPES]), np.hypot(vx, vy), 0.0)
        f64 = lambda a: np.asarray(a, dtype=np.float64)  # noqa: E731
        return cls(
            np.asarray(frame, np.int64),
            codes.astype(np.int64),
            category,
            f64(x),
            f64(y),
            f64(heading),
            f64(length),
            f64(width),
            f64(speed),
        )

    @cached_property
    def corners(self) -> np.ndarray:
        """(N, 4, 2) box corners."""
        return centred_box_corners(self.x, self.y, self.heading, self.length, self.width)

    @cached_property
    def is_agent(self) -> np.ndarray:
        """(N,) bool: a devkit Agent (vehicle, pedestrian, bicycle), not a static object."""
        return np.isin(self.category, [int(t) for t in AGENT_TYPES])


@dataclass(frozen=True)
class OpenLoopSource:
    """What the open-loop metrics read from a run.

    Attributes:
        plan_time_s: T arrays (K_t,) float64, each frame's plan times relative to the frame, s.
        plan_x, plan_y, plan_heading: T arrays (K_t,) float64, the plans' rear-axle poses, global.
        expert_xy: (E, 2) float64 box-centre positions of the logged ego at the iteration spacing,
            from the run's first frame on (the window, then the log after it). expert_heading: (E,).
        rear_axle_to_center: m, box centre ahead of the rear axle.
    """

    plan_time_s: tuple[np.ndarray, ...]
    plan_x: tuple[np.ndarray, ...]
    plan_y: tuple[np.ndarray, ...]
    plan_heading: tuple[np.ndarray, ...]
    expert_xy: np.ndarray
    expert_heading: np.ndarray
    rear_axle_to_center: float


@dataclass(frozen=True)
class ScenarioTrace:
    """Everything one scenario's metrics need besides the map.

    Attributes:
        ego: the simulated ego. tracks: the observation at each ego frame.
        expert_center_xy: (E, 2) float64, the logged expert's box-centre positions over the whole
            scenario (the devkit's ``get_expert_ego_trajectory``).
        expert_heading: (E,) float64, the expert's heading, rad.
        open_loop: the plans and the expert's future for the open-loop metrics (None: not kept).
    """

    ego: EgoTrace
    tracks: TrackFrames
    expert_center_xy: np.ndarray
    expert_heading: np.ndarray
    open_loop: Optional[OpenLoopSource] = None

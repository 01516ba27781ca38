"""What one closed-loop simulation leaves behind, for the metrics (``cafe_ad.sim.metrics``).

As in the devkit's ``SimulationHistory``, frame i holds iteration i's ego state, the observation
and traffic lights of that iteration, and the trajectory the planner returned at it. The loop runs
while ``index < N - 1`` (N = scenario iterations, ~150), so the history has T = N - 1 frames
(iterations 0 ... N-2, ~149). Frame 0's ego state is the logged initial state (with the logged
acceleration); later frames are simulated (lateral velocity and acceleration 0, pitfall 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.state import EgoStateArray, Observation, TrafficLightFrame, Trajectory


@dataclass(frozen=True)
class ScenarioMeta:
    """token: initial lidar_pc token (hex). log_name: the log DB's stem. scenario_type: the tag
    ('unknown' when untagged). map_name: log.map_version (= map location)."""

    token: str
    log_name: str
    scenario_type: str
    map_name: str


@dataclass(frozen=True)
class TrackSeries:
    """Observations of T frames aligned by track, padded: arrays are (T, U), U = distinct tracks.

    Attributes:
        track_token: (U,) object str, in order of first appearance. category: (U,) int8.
        valid: (T, U) bool, the track is observed at that frame.
        x, y, heading, length, width, vx, vy: (T, U) float64 (NaN where not valid).
    """

    track_token: np.ndarray
    category: np.ndarray
    valid: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    length: np.ndarray
    width: np.ndarray
    vx: np.ndarray
    vy: np.ndarray

    @classmethod
    def from_observations(cls, observations: tuple[Observation, ...]) -> "TrackSeries":
        tokens = [o.track_token for o in observations]
        flat = np.concatenate(tokens) if tokens else np.zeros(0, dtype=object)
        uniq, first = np.unique(flat.astype(str), return_index=True)
        order = np.argsort(first, kind="stable")
        uniq, first = uniq[order], first[order]
        col_of = {t: k for k, t in enumerate(uniq.tolist())}
        t_n, u_n = len(observations), len(uniq)
        rows = np.repeat(np.arange(t_n), [len(o) for o in observations])
        cols = np.fromiter((col_of[t] for t in flat.astype(str).tolist()), dtype=np.int64, count=len(flat))
        out = {}
        for name in ("x", "y", "heading", "length", "width", "vx", "vy"):
            arr = np.full((t_n, u_n), np.nan)
            if len(flat):
                arr[rows, cols] = np.concatenate([getattr(o, name) for o in observations])
            out[name] = arr
        valid = np.zeros((t_n, u_n), dtype=bool)
        valid[rows, cols] = True
        cats = np.concatenate([o.category for o in observations]) if tokens else np.zeros(0, np.int8)
        return cls(uniq.astype(object), cats[first].astype(np.int8), valid, **out)


@dataclass(frozen=True)
class SimulationHistory:
    """One simulated scenario.

    Attributes:
        meta: which scenario.
        planner_name: ``Planner.name``. observation_kind: 'nonreactive' or 'reactive'.
        ego: (T,) EgoStateArray, ego state at each recorded iteration (T = N - 1).
        observations: T Observations (what the planner saw at each iteration).
        traffic_lights: T TrafficLightFrames.
        trajectories: T Trajectories, the planner's output at each iteration.
        expert: (N,) EgoStateArray, the logged ego over the whole scenario window (N iterations).
        map_api: the scenario's map. route_roadblock_ids: the scene's route.
        mission_goal: (x, y, heading) or None.
        expert_future: (F,) the logged ego after the window at the iteration spacing, to the
            log's end (the open-loop metrics compare plans with it); None when not attached.
    """

    meta: ScenarioMeta
    planner_name: str
    observation_kind: str
    ego: EgoStateArray
    observations: tuple[Observation, ...]
    traffic_lights: tuple[TrafficLightFrame, ...]
    trajectories: tuple[Trajectory, ...]
    expert: EgoStateArray
    map_api: MapAPI
    route_roadblock_ids: tuple[str, ...]
    mission_goal: Optional[tuple[float, float, float]]
    expert_future: Optional[EgoStateArray] = None

    def __post_init__(self) -> None:
        n = len(self.ego)
        for name in ("observations", "traffic_lights", "trajectories"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"SimulationHistory: {name} has {len(getattr(self, name))} frames, ego has {n}")

    def __len__(self) -> int:
        return len(self.ego)

    @property
    def time_us(self) -> np.ndarray:
        """(T,) int64 frame timestamps."""
        return np.asarray(self.ego.time_us)

    def tracks(self) -> TrackSeries:
        """The observations aligned by track token, (T, U) padded with a valid mask."""
        return TrackSeries.from_observations(self.observations)

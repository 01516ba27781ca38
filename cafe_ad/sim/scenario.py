"""A simulation scenario read from a log: the devkit's ``NuPlanScenario`` as the simulator uses it.

The window is the project's ``scenario`` params (the devkit's mapping: 15 s from 3 s before the
anchor, 20 Hz rows subsampled to 10 Hz, ~150 iterations). The history buffer before iteration 0
is read as ``SimulationHistoryBuffer.initialize_from_scenario`` does: ``buffer_size`` past samples
spaced one scenario step apart (``get_ego_past_trajectory`` / ``get_past_tracked_objects``).
Logged ego states carry steering angle, yaw rate and yaw acceleration 0: the devkit's ego queries
build them with ``tire_steering_angle=0`` and do not read the angular rates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from cafe_ad.constants import LOG_ROW_INTERVAL_S
from cafe_ad.nuplan.containers import EgoStates, TrackedObjects, TrafficLights
from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.nuplan.log_reader import LogDB
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.nuplan.scenario import ScenarioConfig, window_indices
from cafe_ad.sim.history import ScenarioMeta
from cafe_ad.sim.state import EgoStateArray, Observation, TrafficLightFrame

UNKNOWN_TYPE = "unknown"  # devkit DEFAULT_SCENARIO_NAME for untagged frames


def ego_from_log(ego: EgoStates, rows: np.ndarray) -> EgoStateArray:
    """Logged ego rows as simulator states (steering / yaw rate 0, as the devkit builds them)."""
    return EgoStateArray.build(
        ego.timestamp_us[rows],
        ego.x[rows],
        ego.y[rows],
        ego.heading[rows],
        ego.vx[rows],
        ego.vy[rows],
        ego.ax[rows],
        ego.ay[rows],
    )


def split_observations(boxes: TrackedObjects, times_us: np.ndarray) -> tuple[Observation, ...]:
    """Boxes grouped by ``frame`` (0..F-1, sorted) -> one Observation per frame."""
    bounds = np.searchsorted(boxes.frame, np.arange(len(times_us) + 1))
    out = []
    for f, t in enumerate(times_us):
        s = slice(bounds[f], bounds[f + 1])
        out.append(
            Observation(
                int(t),
                boxes.track_token[s],
                boxes.category[s],
                boxes.x[s],
                boxes.y[s],
                boxes.heading[s],
                boxes.length[s],
                boxes.width[s],
                boxes.height[s],
                boxes.vx[s],
                boxes.vy[s],
            )
        )
    return tuple(out)


def split_lights(lights: TrafficLights, times_us: np.ndarray) -> tuple[TrafficLightFrame, ...]:
    bounds = np.searchsorted(lights.frame, np.arange(len(times_us) + 1))
    ids = lights.lane_connector_id.astype(str).astype(object)
    return tuple(
        TrafficLightFrame(int(t), ids[bounds[f] : bounds[f + 1]], lights.status[bounds[f] : bounds[f + 1]])
        for f, t in enumerate(times_us)
    )


def history_buffer_size(buffer_duration_s: float, interval_s: float) -> int:
    """Frames in the planner's history buffer: the devkit adds one interval to the configured
    duration, then ``int(duration / interval + 1)`` (2.0 s at 0.1 s -> 22)."""
    return int((buffer_duration_s + interval_s) / interval_s + 1)


@dataclass(frozen=True)
class SimScenario:
    """Everything the simulator needs from one log scenario. N = iterations, P = past frames.

    Attributes:
        meta: token, log name, type, map name. db_path: the log file.
        map_api: the scenario's map.
        expert: (N,) logged ego states at the iterations (``expert.time_us`` = iteration times).
        observations: N logged Observations. traffic_lights: N TrafficLightFrames.
        past_ego: (P,) logged ego states before iteration 0, oldest first (P <= buffer size).
        past_observations: P Observations aligned with ``past_ego``.
        route_roadblock_ids: the scene's route. mission_goal: (x, y, heading) or None.
        log_ego: every 20 Hz ego row of the log (the expert planner reads the future from it).
        iteration_rows: (N,) int64 rows of ``log_ego`` of the iterations.
        buffer_size: history buffer length in frames.
    """

    meta: ScenarioMeta
    db_path: Path
    map_api: MapAPI
    expert: EgoStateArray
    observations: tuple[Observation, ...]
    traffic_lights: tuple[TrafficLightFrame, ...]
    past_ego: EgoStateArray
    past_observations: tuple[Observation, ...]
    route_roadblock_ids: tuple[str, ...]
    mission_goal: Optional[tuple[float, float, float]]
    log_ego: EgoStateArray
    iteration_rows: np.ndarray
    buffer_size: int

    @property
    def num_iterations(self) -> int:
        return len(self.expert)

    @property
    def time_us(self) -> np.ndarray:
        return np.asarray(self.expert.time_us)

    def expert_after(self) -> EgoStateArray:
        """(F,) the logged ego after the window's last iteration, at the iteration spacing, to the
        log's end (the expert future of the open-loop metrics)."""
        rows = self.iteration_rows
        step = int(rows[1] - rows[0]) if len(rows) > 1 else 1
        return self.log_ego[np.arange(int(rows[-1]) + step, len(self.log_ego), step)]

    @classmethod
    def from_log(
        cls,
        db_path: Path,
        token: str,
        map_api: MapAPI,
        scenario_cfg: ScenarioConfig,
        buffer_duration_s: float,
        scenario_type: Optional[str] = None,
    ) -> "SimScenario":
        """Read the scenario anchored at lidar_pc ``token`` of ``db_path``.

        ``scenario_type`` is the caller's (from the scenario listing); when None it is looked up
        (MAX of the frame's tags, 'unknown' when untagged). Raises NuPlanFormatError when the
        window has fewer than 2 frames or the log's map is not ``map_api``'s.
        """
        db_path = Path(db_path)
        with LogDB(db_path) as db:
            ego = db.ego_poses_all()
            pos = np.flatnonzero(ego.token == token)
            if not len(pos):
                raise KeyError(f"{db_path}: no MergedPointCloud lidar_pc with token {token}")
            anchor = int(ego.timestamp_us[pos[0]])
            rows = window_indices(ego.timestamp_us, anchor, scenario_cfg)
            if len(rows) < 2:
                raise NuPlanFormatError(db_path, f"scenario {token}: window has {len(rows)} frame(s), needs 2")
            map_name = db.map_name
            if map_name != map_api.location:
                raise NuPlanFormatError(
                    db_path, f"log map '{map_name}' differs from the map given ({map_api.location})"
                )
            interval_s = LOG_ROW_INTERVAL_S * scenario_cfg.step
            size = history_buffer_size(buffer_duration_s, interval_s)
            past = rows[0] - scenario_cfg.step * np.arange(size, 0, -1)
            past = past[past >= 0]
            frames = np.concatenate([past, rows])
            boxes = db.tracked_objects_for(list(ego.token[frames]))
            lights = db.traffic_lights_for(list(ego.token[rows]))
            # route and goal come from the anchor's scene (devkit: the scenario's initial_lidar_token)
            route = tuple(db.roadblock_ids(token))
            goal = db.mission_goal(token)
            if scenario_type is None:
                listed = db.scenarios(tokens=[token])
                scenario_type = (
                    str(listed.scenario_type[0]) if len(listed) and listed.scenario_type[0] else UNKNOWN_TYPE
                )
        obs = split_observations(boxes, ego.timestamp_us[frames])
        meta = ScenarioMeta(token=token, log_name=db_path.stem, scenario_type=scenario_type, map_name=map_name)
        all_rows = np.arange(len(ego))
        return cls(
            meta=meta,
            db_path=db_path,
            map_api=map_api,
            expert=ego_from_log(ego, rows),
            observations=obs[len(past) :],
            traffic_lights=split_lights(lights, ego.timestamp_us[rows]),
            past_ego=ego_from_log(ego, past),
            past_observations=obs[: len(past)],
            route_roadblock_ids=route,
            mission_goal=goal,
            log_ego=ego_from_log(ego, all_rows),
            iteration_rows=rows,
            buffer_size=size,
        )

"""One simulated drive: the container the world fills, the taggers read and the log writer serialises.

Everything is struct-of-arrays numpy over frames at 20 Hz (nuPlan's lidar_pc rate). ``T`` is the
number of frames of the drive, ``N`` the number of agent tracks that ever appear in it, ``C`` the
number of signalised lane connectors, ``S`` the number of scenes and ``K`` the number of tags.
Global coordinates are float64 UTM metres of the location (the map frame); headings are radians,
counter-clockwise from +x (east), wrapped to (-pi, pi]. Lane ids are the RoadNetwork / GeoPackage
fids (``lanes_polygons`` fid or ``lane_connectors`` fid); -1 means "on no lane".

This module is a contract between ``cafe_ad.synth.world`` (writes it), ``cafe_ad.synth.taggers``
(reads it) and ``cafe_ad.synth.generator`` (writes it to a log DB). Keep it stable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from cafe_ad.constants import LOG_ROW_HZ
from cafe_ad.nuplan.schema import CATEGORY_TYPES, TRAFFIC_LIGHT_STRINGS, TrackedObjectType, TrafficLightStatusType
from cafe_ad.nuplan.vehicle import PACIFICA

# nuPlan's lidar_pc rate (devkit: _database_row_interval = 0.05 s).
FRAME_RATE_HZ = LOG_ROW_HZ  # the nuPlan row rate the recorder samples at
DT_S = 1.0 / FRAME_RATE_HZ
NO_LANE = -1
NO_AGENT = -1


class Pacifica:
    """Ego vehicle geometry, devkit ``get_pacifica_parameters()`` (metres)."""

    WIDTH = PACIFICA.width
    LENGTH = PACIFICA.length
    FRONT_LENGTH = PACIFICA.front_length  # rear axle to front bumper
    REAR_LENGTH = PACIFICA.rear_length  # rear axle to rear bumper
    WHEEL_BASE = PACIFICA.wheel_base
    HEIGHT = PACIFICA.height
    REAR_AXLE_TO_CENTER = PACIFICA.rear_axle_to_center


# The log format's enums are the one home of these values (cafe_ad/nuplan/schema.py).
Category = TrackedObjectType  # tracked-object category; CATEGORY_NAMES[c] is its category.name
# nuPlan category names (devkit raw_mapping global2local), indexed by Category value.
CATEGORY_NAMES: tuple[str, ...] = tuple(name for name, _ in sorted(CATEGORY_TYPES.items(), key=lambda kv: kv[1]))

LightStatus = TrafficLightStatusType  # values 0..3 as the devkit's TrafficLightStatusType
# traffic_light_status.status strings, indexed by LightStatus value.
LIGHT_STATUS_NAMES: tuple[str, ...] = tuple(
    name for name, _ in sorted(TRAFFIC_LIGHT_STRINGS.items(), key=lambda kv: kv[1])
)


@dataclass
class EgoTrack:
    """The expert ego, one entry per frame.

    Attributes (all shape (T,)):
        timestamp_us: int64 µs, the lidar_pc timestamp of the frame (strictly increasing, 50 ms apart).
        x, y: float64 m, global rear-axle position.
        heading: float64 rad, global yaw.
        vx, vy: float64 m/s, rear-axle velocity in the ego-local frame (x forward, y left).
        ax, ay: float64 m/s², rear-axle acceleration in the ego-local frame.
        yaw_rate: float64 rad/s.
        lane_id: int64, the lane or connector the rear axle is on (the route lane being tracked),
            NO_LANE where none (e.g. in a car park).
        route_lane_ids: (R,) int64, the ego's planned lane path over the whole drive, in order.
    """

    timestamp_us: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    yaw_rate: np.ndarray
    lane_id: np.ndarray
    route_lane_ids: np.ndarray

    @property
    def speed(self) -> np.ndarray:
        """(T,) float64 m/s, magnitude of the local velocity."""
        return np.hypot(self.vx, self.vy)

    def center_xy(self) -> np.ndarray:
        """(T, 2) float64 m, centre of the ego bounding box (rear axle + REAR_AXLE_TO_CENTER ahead)."""
        off = Pacifica.REAR_AXLE_TO_CENTER
        return np.stack([self.x + off * np.cos(self.heading), self.y + off * np.sin(self.heading)], axis=1)


@dataclass
class AgentTracks:
    """Every tracked object of the drive; column n is track n (its ``track_index`` is n).

    Per-track attributes (shape (N,)):
        category: int8 Category.
        width, length, height: float64 m, box size (constant along the track).
        is_parked: bool, a vehicle parked at the curb for its whole life.
        is_long: bool, a vehicle longer than 8 m (bus / truck).
        is_static: bool, a static object (cone, barrier, czone sign, generic object) or a parked car.
    Per-frame attributes (shape (T, N)); values where ``valid`` is False are meaningless (zeros):
        valid: bool, the track is observed in this frame (one lidar_box row).
        x, y: float64 m, global box centre.
        heading: float64 rad, global yaw.
        vx, vy: float64 m/s, global velocity (the devkit treats lidar_box velocities as absolute).
        lane_id: int64, the lane/connector a vehicle or cyclist is on, NO_LANE otherwise.
    """

    category: np.ndarray
    width: np.ndarray
    length: np.ndarray
    height: np.ndarray
    is_parked: np.ndarray
    is_long: np.ndarray
    is_static: np.ndarray
    valid: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    lane_id: np.ndarray

    @property
    def num_tracks(self) -> int:
        return int(self.category.shape[0])

    @property
    def track_index(self) -> np.ndarray:
        """(N,) int64, the track index of each column (0..N-1); Tags.agent refers to it."""
        return np.arange(self.num_tracks, dtype=np.int64)

    @property
    def speed(self) -> np.ndarray:
        """(T, N) float64 m/s."""
        return np.hypot(self.vx, self.vy)


@dataclass
class SignalStates:
    """Signal state of every lane connector of a signalised intersection.

    Attributes:
        connector_ids: (C,) int64 lane-connector fids (traffic_light_status.lane_connector_id).
        status: (T, C) int8 LightStatus (the plan's state, whether observed or not).
        observed: (T, C) bool, the connector is near enough to the ego to be reported in that
            frame (a traffic_light_status row is written only there); None means everywhere.
    """

    connector_ids: np.ndarray
    status: np.ndarray
    observed: Optional[np.ndarray] = None


@dataclass
class Scenes:
    """Scene boundaries (~20 s each, contiguous, in time order).

    Attributes:
        start, stop: (S,) int64 frame indices, half-open [start, stop); stop[s] == start[s+1].
        goal_frame: (S,) int64, the frame whose ego pose is the scene's mission goal (the ego pose
            at the end of the scene's route segment, here the scene's last frame).
        roadblock_ids: length-S tuple of int tuples, the route roadblocks (lane groups and lane
            group connectors) the ego traverses in the scene, in order.
    """

    start: np.ndarray
    stop: np.ndarray
    goal_frame: np.ndarray
    roadblock_ids: tuple[tuple[int, ...], ...]

    @property
    def num_scenes(self) -> int:
        return int(self.start.shape[0])

    def scene_of_frame(self, num_frames: int) -> np.ndarray:
        """(T,) int64, the scene index of every frame."""
        out = np.empty(num_frames, dtype=np.int64)
        for s in range(self.num_scenes):
            out[self.start[s] : self.stop[s]] = s
        return out


@dataclass
class Tags:
    """Scenario tags: one row per (frame, type) trigger.

    Attributes:
        frame: (K,) int64 frame index (its lidar_pc row).
        type: (K,) tuple of str, nuPlan scenario type names.
        agent: (K,) int64 track index of the agent the type refers to, NO_AGENT (-1) if none.
    """

    frame: np.ndarray
    type: tuple[str, ...]
    agent: np.ndarray

    @staticmethod
    def empty() -> "Tags":
        return Tags(np.zeros(0, np.int64), (), np.zeros(0, np.int64))

    @staticmethod
    def concat(parts: "list[Tags]") -> "Tags":
        """Concatenate, sorted by (frame, type) so output order is deterministic."""
        if not parts:
            return Tags.empty()
        frame = np.concatenate([p.frame for p in parts]).astype(np.int64)
        types = tuple(t for p in parts for t in p.type)
        agent = np.concatenate([p.agent for p in parts]).astype(np.int64)
        order = sorted(range(len(types)), key=lambda i: (int(frame[i]), types[i], int(agent[i])))
        idx = np.asarray(order, dtype=np.int64)
        return Tags(frame[idx], tuple(types[i] for i in order), agent[idx])

    def __len__(self) -> int:
        return len(self.type)


@dataclass
class Recording:
    """One simulated drive (one log).

    Attributes:
        log_name: nuPlan-style log name, e.g. '2021.07.16.20.45.29_veh-35_01095_01486'.
        location: nuPlan location / map name, e.g. 'us-nv-las-vegas-strip'.
        vehicle_name: 'veh-NN'.
        epsg: UTM EPSG code of the location (ego_pose.epsg).
        ego: the expert ego track.
        agents: every other tracked object.
        lights: signal status per connector and frame.
        scenes: scene boundaries, goals and routes.
        episode: (T,) int16, index into ``episode_names`` of the episode the ego was driving
            (diagnostics only: taggers must derive tags from states, not from this).
        episode_names: names of the episode kinds.
    """

    log_name: str
    location: str
    vehicle_name: str
    epsg: int
    ego: EgoTrack
    agents: AgentTracks
    lights: SignalStates
    scenes: Scenes
    episode: np.ndarray
    episode_names: tuple[str, ...]

    @property
    def num_frames(self) -> int:
        return int(self.ego.timestamp_us.shape[0])

    @property
    def duration_s(self) -> float:
        return self.num_frames * DT_S

"""Compact simulation histories on disk: what a person needs to replay a closed-loop run.

The evaluate stage scores each history inside the simulation worker and then drops it (only the
metrics row travels back). ``HistoryRecorder`` wraps that scoring so that the worker also writes a
compact copy of the history, one compressed ``.npz`` per (planner, observation, scenario):
ego states, every ``trajectory_stride``-th pose of the planner's chosen trajectory at each step,
the expert, the observed tracks aligned by track (``TrackSeries``), the traffic lights and the
route. Floats are stored as float32 (centimetre precision on maps a few km wide); the map is not
stored (the map root has it). ``load_history`` reads a file back into a ``StoredHistory``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable

import numpy as np

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.io import atomic_path
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.history import SimulationHistory

SUFFIX = ".npz"
FLOAT = np.float32  # see the module docstring: precision vs size


@dataclass(frozen=True)
class HistoryConfig:
    """``history`` section: where the evaluate stage keeps its compact histories.

    Attributes:
        out_dir: root folder; a history is ``<out_dir>/<planner>/<observation>/<token>_<type>.npz``.
        trajectory_stride: keep every n-th pose of the planner's trajectory at each step.
    """

    out_dir: str
    trajectory_stride: int

    def validate(self) -> None:
        if self.trajectory_stride < 1:
            raise ValueError("trajectory_stride must be >= 1")


def load_history_config(params: Path = DEFAULT_PARAMS) -> HistoryConfig:
    return load_section(HistoryConfig, "history", params)


def history_path(root: Path, planner: str, observation: str, token: str, scenario_type: str) -> Path:
    """The file of one run's history under ``root`` (= ``HistoryConfig.out_dir``)."""
    return Path(root) / planner / observation / f"{token}_{scenario_type}{SUFFIX}"


@dataclass(frozen=True)
class StoredHistory:
    """One simulation as stored. T = simulated frames, N = expert frames, K = kept plan poses,
    U = distinct tracks, L = traffic-light entries over all frames.

    Attributes:
        token, log_name, scenario_type, map_name, planner_name, observation_kind: which run.
        time_us: (T,) int64. ego_x, ego_y, ego_heading, ego_vx: (T,) ego rear axle and speed.
        plan_x, plan_y, plan_heading: (T, K) the planner's chosen trajectory at each step (NaN-padded).
        expert_x, expert_y, expert_heading: (N,) the logged ego.
        track_token: (U,) str. track_category: (U,) int8 (``TrackedObjectType``).
        track_valid: (T, U) bool. track_x ... track_vy: (T, U) (NaN where not valid).
        light_frame: (L,) int32 frame of each entry. light_connector: (L,) str lane-connector id.
        light_status: (L,) int8 (``TrafficLightStatusType``).
        route_roadblock_ids: (R,) str. mission_goal: (3,) x, y, heading (NaN when none).
    """

    token: str
    log_name: str
    scenario_type: str
    map_name: str
    planner_name: str
    observation_kind: str
    time_us: np.ndarray
    ego_x: np.ndarray
    ego_y: np.ndarray
    ego_heading: np.ndarray
    ego_vx: np.ndarray
    plan_x: np.ndarray
    plan_y: np.ndarray
    plan_heading: np.ndarray
    expert_x: np.ndarray
    expert_y: np.ndarray
    expert_heading: np.ndarray
    track_token: np.ndarray
    track_category: np.ndarray
    track_valid: np.ndarray
    track_x: np.ndarray
    track_y: np.ndarray
    track_heading: np.ndarray
    track_length: np.ndarray
    track_width: np.ndarray
    track_vx: np.ndarray
    track_vy: np.ndarray
    light_frame: np.ndarray
    light_connector: np.ndarray
    light_status: np.ndarray
    route_roadblock_ids: np.ndarray
    mission_goal: np.ndarray

    def __len__(self) -> int:
        return len(self.time_us)


_TEXT = ("token", "log_name", SCENARIO_TYPE, "map_name", "planner_name", "observation_kind")


def _plans(history: SimulationHistory, stride: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T, K) x, y, heading of every ``stride``-th pose of each step's trajectory, NaN-padded."""
    kept = [
        (np.asarray(t.x)[::stride], np.asarray(t.y)[::stride], np.asarray(t.heading)[::stride])
        for t in history.trajectories
    ]
    k = max((len(x) for x, _, _ in kept), default=0)
    out = [np.full((len(kept), k), np.nan, FLOAT) for _ in range(3)]
    for i, parts in enumerate(kept):
        for arr, part in zip(out, parts):
            arr[i, : len(part)] = part
    return out[0], out[1], out[2]


def compact_history(history: SimulationHistory, cfg: HistoryConfig) -> StoredHistory:
    """The stored form of ``history`` (see the module docstring for what is kept)."""
    tracks = history.tracks()
    lights = history.traffic_lights
    plan_x, plan_y, plan_heading = _plans(history, cfg.trajectory_stride)
    goal = np.full(3, np.nan) if history.mission_goal is None else np.asarray(history.mission_goal, float)
    f = lambda a: np.asarray(a, FLOAT)  # noqa: E731
    return StoredHistory(
        token=history.meta.token,
        log_name=history.meta.log_name,
        scenario_type=history.meta.scenario_type,
        map_name=history.meta.map_name,
        planner_name=history.planner_name,
        observation_kind=history.observation_kind,
        time_us=np.asarray(history.time_us, np.int64),
        ego_x=f(history.ego.x),
        ego_y=f(history.ego.y),
        ego_heading=f(history.ego.heading),
        ego_vx=f(history.ego.vx),
        plan_x=plan_x,
        plan_y=plan_y,
        plan_heading=plan_heading,
        expert_x=f(history.expert.x),
        expert_y=f(history.expert.y),
        expert_heading=f(history.expert.heading),
        track_token=tracks.track_token.astype(str),
        track_category=tracks.category.astype(np.int8),
        track_valid=tracks.valid,
        track_x=f(tracks.x),
        track_y=f(tracks.y),
        track_heading=f(tracks.heading),
        track_length=f(tracks.length),
        track_width=f(tracks.width),
        track_vx=f(tracks.vx),
        track_vy=f(tracks.vy),
        light_frame=np.repeat(np.arange(len(lights), dtype=np.int32), [len(fr) for fr in lights]),
        light_connector=np.concatenate([np.asarray(fr.lane_connector_id, str) for fr in lights] or [np.zeros(0, str)]),
        light_status=np.concatenate([np.asarray(fr.status, np.int8) for fr in lights] or [np.zeros(0, np.int8)]),
        route_roadblock_ids=np.asarray(history.route_roadblock_ids, str),
        mission_goal=f(goal),
    )


def save_history(path: Path, stored: StoredHistory) -> Path:
    """Write ``stored`` to ``path`` (compressed npz, atomically)."""
    arrays = {f.name: np.asarray(getattr(stored, f.name)) for f in fields(StoredHistory)}
    with atomic_path(Path(path)) as tmp:
        with open(tmp, "wb") as fh:  # a file object: np.savez would append ".npz" to the tmp name
            np.savez_compressed(fh, **arrays)
    return Path(path)


def load_history(path: Path) -> StoredHistory:
    """Read a file written by ``save_history``."""
    with np.load(Path(path), allow_pickle=False) as z:
        values = {f.name: z[f.name] for f in fields(StoredHistory)}
    values.update({k: str(values[k]) for k in _TEXT})
    return StoredHistory(**values)


class HistoryRecorder:
    """``on_history`` for the runner: runs ``inner`` (e.g. the metrics) and writes the compact
    history under ``root`` as the planner ``planner`` (the stage's name, not ``Planner.name``).

    Runs in the simulation worker, so the history never travels between processes.
    """

    def __init__(self, inner: Callable[[SimulationHistory], Any], root: Path, planner: str, cfg: HistoryConfig):
        self.inner, self.root, self.planner, self.cfg = inner, Path(root), planner, cfg

    def __call__(self, history: SimulationHistory) -> Any:
        out = self.inner(history)
        meta = history.meta
        save_history(
            history_path(self.root, self.planner, history.observation_kind, meta.token, meta.scenario_type),
            compact_history(history, self.cfg),
        )
        return out

"""Ego state and agent tracks of one sample, gathered from a log's bulk arrays.

A log is read once (``LogFrames``: the ego at every lidar_pc frame and every box of the log,
grouped by frame); each sample then gathers its window of T = H + 1 + F frames, every ``step``-th
log frame around the current one, with numpy fancy indexing: no per-agent or per-frame Python.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cafe_ad.features.containers import STATE_DIM, AgentCategory, AgentFeatures, StateIndex
from cafe_ad.features.transforms import global_to_local, rotate
from cafe_ad.geometry import wrap_angle
from cafe_ad.nuplan.containers import EgoStates, TrackedObjects
from cafe_ad.nuplan.schema import TrackedObjectType
from cafe_ad.nuplan.vehicle import PACIFICA

# Chrysler Pacifica (metres), from the one shared home.
EGO_WIDTH_M = PACIFICA.width
EGO_LENGTH_M = PACIFICA.length
EGO_WHEELBASE_M = PACIFICA.wheel_base
EGO_REAR_AXLE_TO_CENTER_M = PACIFICA.rear_axle_to_center

# TrackedObjectType -> AgentCategory for the moving agents (others map to -1).
_AGENT_CATEGORY = np.full(len(TrackedObjectType), -1, dtype=np.int8)
_AGENT_CATEGORY[TrackedObjectType.VEHICLE] = AgentCategory.VEHICLE
_AGENT_CATEGORY[TrackedObjectType.PEDESTRIAN] = AgentCategory.PEDESTRIAN
_AGENT_CATEGORY[TrackedObjectType.BICYCLE] = AgentCategory.BICYCLE


@dataclass(frozen=True)
class LogFrames:
    """One log's ego states and boxes, indexed by log frame (lidar_pc order).

    Attributes:
        ego: EgoStates of every frame (length NF).
        row_offsets: (NF + 1,) int64, boxes of frame f are rows [row_offsets[f], row_offsets[f+1]).
        track_id: (NB,) int64 dense track index (0..num_tracks-1) of every box.
        boxes: TrackedObjects of the whole log (``frame`` = log frame index).
        step: log frames per feature frame (2: 20 Hz logs, 10 Hz features).
    """

    ego: EgoStates
    row_offsets: np.ndarray
    track_id: np.ndarray
    boxes: TrackedObjects
    step: int

    @classmethod
    def build(cls, ego: EgoStates, boxes: TrackedObjects, sample_rate_hz: int) -> "LogFrames":
        n = len(ego)
        if n > 1:
            log_dt_s = float(np.median(np.diff(ego.timestamp_us))) * 1e-6
            step = max(1, int(round(1.0 / (sample_rate_hz * log_dt_s))))
        else:
            step = 1
        order = np.argsort(boxes.frame, kind="stable")
        if np.any(order != np.arange(len(order))):
            raise ValueError("tracked objects must be grouped by frame")
        offsets = np.searchsorted(boxes.frame, np.arange(n + 1), side="left").astype(np.int64)
        _, track_id = np.unique(boxes.track_token.astype(str), return_inverse=True)
        return cls(ego, offsets, track_id.astype(np.int64), boxes, step)

    @property
    def num_frames(self) -> int:
        return len(self.ego)

    def window(self, current: int, history: int, future: int) -> tuple[np.ndarray, np.ndarray]:
        """(T,) log frame of every window frame (clipped) and (T,) bool, inside the log."""
        rel = np.arange(-history, future + 1, dtype=np.int64) * self.step
        frames = current + rel
        ok = (frames >= 0) & (frames < self.num_frames)
        return np.clip(frames, 0, self.num_frames - 1), ok

    def rows_of(self, frames: np.ndarray, frame_ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Box rows of the window: (rows, t) with t the window index of each row."""
        start = self.row_offsets[frames]
        count = np.where(frame_ok, self.row_offsets[frames + 1] - start, 0)
        t = np.repeat(np.arange(len(frames)), count)
        first = np.repeat(start - np.concatenate([[0], np.cumsum(count)[:-1]]), count)
        rows = first + np.arange(int(count.sum()))
        return rows, t


def ego_current_state(
    ego: EgoStates, frames: np.ndarray, frame_ok: np.ndarray, history: int, dt_s: float, min_speed_mps: float
) -> np.ndarray:
    """(7,) float64 ``StateIndex`` state at window index ``history`` (the current frame).

    yaw rate = wrap(psi_t - psi_{t-1}) / dt over the previous feature frame; steering =
    atan(yaw_rate * wheelbase / |v|); both 0 when |v| < ``min_speed_mps`` or no previous frame.
    """
    cur, prev = frames[history], frames[history - 1]
    state = np.zeros(STATE_DIM)
    v = float(ego.vx[cur])
    state[StateIndex.V_LONG] = v
    state[StateIndex.A_LONG] = float(ego.ax[cur])
    if abs(v) >= min_speed_mps and frame_ok[history - 1]:
        yaw_rate = float(wrap_angle(ego.heading[cur] - ego.heading[prev])) / dt_s
        state[StateIndex.YAW_RATE] = yaw_rate
        state[StateIndex.STEERING] = np.arctan(yaw_rate * EGO_WHEELBASE_M / abs(v))
    return state


def build_agents(
    log: LogFrames, frames: np.ndarray, frame_ok: np.ndarray, history: int, radius_m: float, max_agents: int
) -> tuple[AgentFeatures, np.ndarray]:
    """Ego (row 0) plus the ``max_agents`` nearest agents, in the current ego frame.

    Returns:
        (features, track_ids): track_ids (N,) int64 dense track index of rows 1..N.
    """
    ego, boxes = log.ego, log.boxes
    cur = frames[history]
    origin, yaw = np.array([ego.x[cur], ego.y[cur]]), float(ego.heading[cur])
    T = len(frames)

    rows, t = log.rows_of(frames, frame_ok)
    cat = _AGENT_CATEGORY[boxes.category[rows]]
    keep = cat >= 0
    rows, t, cat = rows[keep], t[keep], cat[keep]
    tid = log.track_id[rows]

    # Selection: agents present at the current frame, within the radius, nearest first.
    now = t == history
    pos_now = np.stack([boxes.x[rows[now]], boxes.y[rows[now]]], axis=1)
    dist = np.linalg.norm(pos_now - origin, axis=1)
    inside = dist <= radius_m
    cand, cand_dist = tid[now][inside], dist[inside]
    order = np.lexsort((cand, cand_dist))[:max_agents]  # ties broken by track id: deterministic
    chosen = cand[order]
    n = len(chosen)
    slot = np.full(int(log.track_id.max(initial=-1)) + 1, -1, dtype=np.int64)
    slot[chosen] = np.arange(1, n + 1)
    s = slot[tid] if len(tid) else np.zeros(0, np.int64)
    m = s > 0
    r, tt, ss = rows[m], t[m], s[m]

    A = 1 + n
    pos = np.zeros((A, T, 2))
    head = np.zeros((A, T))
    vel = np.zeros((A, T, 2))
    shape = np.zeros((A, T, 2))
    valid = np.zeros((A, T), dtype=bool)
    category = np.zeros(A, dtype=np.int8)
    category[0] = AgentCategory.EGO

    # Ego row: rear axle; velocity is ego-local in the DB, rotate to global first.
    eg = frames
    pos[0] = np.stack([ego.x[eg], ego.y[eg]], axis=1)
    head[0] = ego.heading[eg]
    vel[0] = rotate(np.stack([ego.vx[eg], ego.vy[eg]], axis=1), ego.heading[eg])
    shape[0] = (EGO_WIDTH_M, EGO_LENGTH_M)
    valid[0] = frame_ok

    pos[ss, tt] = np.stack([boxes.x[r], boxes.y[r]], axis=1)
    head[ss, tt] = boxes.heading[r]
    vel[ss, tt] = np.stack([boxes.vx[r], boxes.vy[r]], axis=1)
    shape[ss, tt] = np.stack([boxes.width[r], boxes.length[r]], axis=1)
    valid[ss, tt] = True
    category[ss] = cat[m]

    # Into the ego frame (float64), then zero the invalid frames.
    pos = global_to_local(pos, origin, yaw)
    head = wrap_angle(head - yaw)
    vel = rotate(vel, -yaw)
    pos[~valid], head[~valid], vel[~valid], shape[~valid] = 0.0, 0.0, 0.0, 0.0

    target = agent_targets(pos, head, valid, history)
    feats = AgentFeatures(
        position=pos.astype(np.float32),
        heading=head.astype(np.float32),
        velocity=vel.astype(np.float32),
        shape=shape.astype(np.float32),
        category=category,
        valid_mask=valid,
        target=target.astype(np.float32),
    )
    return feats, chosen


def agent_targets(pos: np.ndarray, head: np.ndarray, valid: np.ndarray, history: int) -> np.ndarray:
    """(A, F, 3) (dx, dy, dpsi) of future frames relative to each agent's own current pose.

    Translation only (ego axes), heading difference wrapped; 0 where the future frame or the
    current frame is invalid.
    """
    fut_ok = valid[:, history + 1 :] & valid[:, history : history + 1]
    d_xy = pos[:, history + 1 :] - pos[:, history : history + 1]
    d_psi = wrap_angle(head[:, history + 1 :] - head[:, history : history + 1])
    out = np.concatenate([d_xy, d_psi[..., None]], axis=-1)
    out[~fut_ok] = 0.0
    return out

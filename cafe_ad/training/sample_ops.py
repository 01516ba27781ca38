"""Edits of one ``FeatureSample`` that the contrastive generator composes (pure numpy).

- ``to_frame``: re-express a sample in another ego frame (a pose given in the current frame):
  every position, vector and heading is transformed, agent targets and the expert's reference-
  line projection are recomputed, and the cost map is resampled; the global origin in ``meta``
  moves with it. Invalid (zero) entries stay zero.
- ``keep_agents`` / ``append_agent``: select or add agent rows, with the causal per-agent rows.

Every array keeps its container dtype (float32 / bool / int8 / int16).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.ndimage import map_coordinates

from cafe_ad.features.agents import agent_targets
from cafe_ad.features.containers import FeatureSample, PoseIndex
from cafe_ad.features.transforms import project_to_polyline, rotate
from cafe_ad.geometry import wrap_angle

XY = slice(0, 2)


def _points(p: np.ndarray, d: np.ndarray, yaw: float, valid: np.ndarray | None = None) -> np.ndarray:
    out = rotate(p - d, -yaw)
    if valid is not None:
        out = out * valid[..., None]
    return out.astype(np.float32)


def _vectors(v: np.ndarray, yaw: float, valid: np.ndarray | None = None) -> np.ndarray:
    out = rotate(v, -yaw)
    if valid is not None:
        out = out * valid[..., None]
    return out.astype(np.float32)


def _headings(h: np.ndarray, yaw: float, valid: np.ndarray | None = None) -> np.ndarray:
    out = wrap_angle(h - yaw)
    if valid is not None:
        out = out * valid
    return out.astype(np.float32)


def _poses(p: np.ndarray, d: np.ndarray, yaw: float) -> np.ndarray:
    """(..., 3) (x, y, heading) poses into the new frame."""
    xy = _points(p[..., XY], d, yaw)
    return np.concatenate([xy, _headings(p[..., PoseIndex.HEADING], yaw)[..., None]], axis=-1)


def expert_projection(sample: FeatureSample, history: int) -> np.ndarray:
    """(R, K, 2) (arc, lateral) of the ego's future positions at the K projection times."""
    lines = sample.reference_lines
    k = lines.future_projection.shape[1]
    future = sample.agents.position.shape[1] - history - 1
    frames = history + (np.arange(1, k + 1) * (future // k))
    ego_xy = sample.agents.position[0, frames].astype(np.float64)
    ok = sample.agents.valid_mask[0, frames]
    if lines.position.shape[0] == 0:
        return np.zeros((0, k, 2), np.float32)
    arc, lat = project_to_polyline(lines.position.astype(np.float64), lines.valid_mask, ego_xy)
    return (np.stack([arc, lat], axis=-1) * ok[None, :, None]).astype(np.float32)


def _cost_map(cost: np.ndarray, d: np.ndarray, yaw: float, resolution_m: float) -> np.ndarray:
    """Resample a (G, G) ego-centred map (row = y, column = x) into the new frame (bilinear)."""
    g = cost.shape[0]
    c = (np.arange(g) + 0.5) * resolution_m - g * resolution_m / 2.0
    x, y = np.meshgrid(c, c)
    old = rotate(np.stack([x, y], axis=-1), yaw) + d  # new-frame pixel centres in the old frame
    col = (old[..., 0] + g * resolution_m / 2.0) / resolution_m - 0.5
    row = (old[..., 1] + g * resolution_m / 2.0) / resolution_m - 0.5
    off_map = float(cost.min())  # outside the old grid: as far off the road as the map knows
    return map_coordinates(cost, [row, col], order=1, mode="constant", cval=off_map).astype(np.float32)


def to_frame(
    sample: FeatureSample, pose: np.ndarray, history: int, cost_map_resolution_m: float | None
) -> FeatureSample:
    """``sample`` in the frame of ``pose`` = (x, y, yaw) given in the sample's current frame."""
    d, yaw = np.asarray(pose[:2], np.float64), float(pose[2])
    a = sample.agents
    valid = a.valid_mask
    pos = _points(a.position, d, yaw, valid)
    head = _headings(a.heading, yaw, valid)
    agents = dataclasses.replace(
        a, position=pos, heading=head, velocity=_vectors(a.velocity, yaw, valid),
        target=agent_targets(pos, head, valid, history).astype(np.float32),
    )  # fmt: skip
    m = sample.map
    map_feats = dataclasses.replace(
        m, point_position=_points(m.point_position, d, yaw), point_vector=_vectors(m.point_vector, yaw),
        point_orientation=_headings(m.point_orientation, yaw), polygon_center=_poses(m.polygon_center, d, yaw),
    )  # fmt: skip
    s = sample.static_objects
    static = dataclasses.replace(s, position=_points(s.position, d, yaw), heading=_headings(s.heading, yaw))
    r = sample.reference_lines
    lines = dataclasses.replace(
        r, position=_points(r.position, d, yaw, r.valid_mask), vector=_vectors(r.vector, yaw, r.valid_mask),
        orientation=_headings(r.orientation, yaw, r.valid_mask),
    )  # fmt: skip
    c = sample.causal
    causal = dataclasses.replace(c, free_path_points=_poses(c.free_path_points, d, yaw))
    meta = sample.meta
    gx, gy = rotate(d, meta.origin_yaw) + np.array([meta.origin_x, meta.origin_y])
    meta = dataclasses.replace(
        meta, origin_x=float(gx), origin_y=float(gy), origin_yaw=float(wrap_angle(meta.origin_yaw + yaw))
    )
    cost = sample.cost_map
    if cost is not None:
        if cost_map_resolution_m is None:
            raise ValueError("a sample with a cost map needs the cache's cost-map resolution")
        cost = _cost_map(cost, d, yaw, cost_map_resolution_m)
    out = dataclasses.replace(
        sample,
        meta=meta,
        agents=agents,
        map=map_feats,
        static_objects=static,
        reference_lines=lines,
        causal=causal,
        cost_map=cost,
    )
    lines = dataclasses.replace(lines, future_projection=expert_projection(out, history))
    return dataclasses.replace(out, reference_lines=lines)


def keep_agents(sample: FeatureSample, keep: np.ndarray) -> FeatureSample:
    """Only the agent rows where ``keep`` (A,) bool is True (the ego row must be kept)."""
    if not keep[0]:
        raise ValueError("the ego row cannot be removed")
    a, c = sample.agents, sample.causal
    agents = dataclasses.replace(a, **{f.name: getattr(a, f.name)[keep] for f in dataclasses.fields(a)})
    causal = dataclasses.replace(
        c, leading_agent_mask=c.leading_agent_mask[keep], leading_distance=c.leading_distance[keep],
        interaction_label=c.interaction_label[keep],
    )  # fmt: skip
    return dataclasses.replace(sample, agents=agents, causal=causal)


def append_agent(sample: FeatureSample, row: dict[str, np.ndarray], leading_distance: float) -> FeatureSample:
    """Add one agent row (``row``: every ``AgentFeatures`` field without its agent axis); it is
    marked as a leading agent at ``leading_distance`` with interaction label 0."""
    a, c = sample.agents, sample.causal
    agents = dataclasses.replace(a, **{
        f.name: np.concatenate([getattr(a, f.name), row[f.name][None].astype(getattr(a, f.name).dtype)])
        for f in dataclasses.fields(a)
    })  # fmt: skip
    causal = dataclasses.replace(
        c, leading_agent_mask=np.append(c.leading_agent_mask, True),
        leading_distance=np.append(c.leading_distance, np.float32(leading_distance)),
        interaction_label=np.append(c.interaction_label, np.int16(0)),
    )  # fmt: skip
    return dataclasses.replace(sample, agents=agents, causal=causal)

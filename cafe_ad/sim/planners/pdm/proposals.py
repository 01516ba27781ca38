"""PDM-Closed's proposals: lateral offsets of the centreline x IDM target speeds (tuplan
``PDMGenerator`` / ``BatchIDMPolicy``).

Proposal p follows path ``path_index[p]`` (centreline shifted by ``lateral_offsets_m``) with the
rear axle on it and targets ``speed_fractions x speed limit``. Leads: forecast objects and red
lights inside the path's corridor (built once per path: the path from ego's progress to + max
target x output horizon, buffered by half the ego width) whose projected centroid progress is
ahead of the proposal; gap = polygon distance from the ego box; lead speed = the object's velocity
along the ego heading (0 for lights). The lead is refreshed every ``lead_refresh_steps``; with
``first_step_lead_at_origin`` the first step sees tuplan's zero-initialised lead (gap s0, speed 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from cafe_ad.geometry import box_corners, corner_polygons
from cafe_ad.idm import idm_step
from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.sim.planners.config import PdmConfig
from cafe_ad.sim.planners.path import PathArray
from cafe_ad.sim.planners.pdm.forecast import Forecast


@dataclass(frozen=True)
class LeadIndex:
    """Corridor hits per path: object k (flat index into ``polygons``) at map m with progress s.

    Attributes:
        polygons: (K*N + R,) shapely: forecast boxes (map-major) then the red lights.
        speed_xy: (K*N + R, 2) float64 global velocity (0 for lights).
        hits: per path, (map (H,), flat object (H,), centroid progress (H,)) arrays; a red light
            is listed at every map.
    """

    polygons: np.ndarray
    speed_xy: np.ndarray
    hits: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]


@dataclass(frozen=True)
class ProposalSet:
    """P proposals unrolled over T + 1 states at ``dt``.

    Attributes:
        paths: the L proposal paths. path_index: (P,) int64. target_speed: (P,) m/s.
        progress, velocity, accel: (P, T + 1) float64 along the proposal's path.
        x, y, heading: (P, T + 1) rear-axle poses. time_s: (T + 1,).
        free_gap: (P,) m of path left ahead of the start (no-lead gap at progress = start).
        start_progress: (P,) the ego's progress on each path at t = 0.
    """

    paths: tuple[PathArray, ...]
    path_index: np.ndarray
    target_speed: np.ndarray
    progress: np.ndarray
    velocity: np.ndarray
    accel: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    time_s: np.ndarray
    free_gap: np.ndarray
    start_progress: np.ndarray

    def __len__(self) -> int:
        return int(self.path_index.shape[0])


def proposal_paths(
    centerline: PathArray, rear_xy: np.ndarray, max_speed: float, cfg: PdmConfig
) -> tuple[tuple[PathArray, ...], float]:
    """The offset paths over the part of the centreline the proposals can reach, and the
    centreline length left ahead of ego."""
    p0 = float(centerline.project(rear_xy[None])[0])
    reach = max_speed * cfg.output_horizon_s + PACIFICA.length
    window = centerline.window(max(p0 - PACIFICA.length, 0.0), min(p0 + reach, centerline.length))
    return tuple(window.offset(o) for o in cfg.lateral_offsets_m), centerline.length - p0


def build_lead_index(paths: tuple[PathArray, ...], start: np.ndarray, forecast: Forecast, look_m: float) -> LeadIndex:
    """Objects touching each path's corridor [start, start + look_m], with their progress."""
    k, n = len(forecast.time_s), forecast.num_objects
    boxes = forecast.polygons().reshape(-1) if n else np.zeros(0, dtype=object)
    lights = forecast.red_light_polygons
    polygons = np.concatenate([boxes, lights]).astype(object)
    speed = np.concatenate(
        [np.stack([forecast.vx.reshape(-1), forecast.vy.reshape(-1)], axis=1), np.zeros((len(lights), 2))]
    )
    hits = []
    tree = shapely.STRtree(polygons)
    for path, s0 in zip(paths, start):
        corridor = path.corridor(float(s0), float(s0) + look_m, PACIFICA.half_width)
        obj = np.sort(tree.query(corridor, predicate="intersects"))
        prog = path.project(shapely.get_coordinates(shapely.centroid(polygons[obj]))) if len(obj) else np.zeros(0)
        is_box = obj < k * n
        m = np.where(is_box, obj // max(n, 1), -1)
        # red lights hold at every map: repeat them once per map
        lm = np.repeat(np.arange(k), int((~is_box).sum()))
        lo = np.tile(obj[~is_box], k)
        lp = np.tile(prog[~is_box], k)
        hits.append(
            (np.concatenate([m[is_box], lm]), np.concatenate([obj[is_box], lo]), np.concatenate([prog[is_box], lp]))
        )
    return LeadIndex(polygons, speed, tuple(hits))


def ego_boxes(x: np.ndarray, y: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """(...) shapely ego footprints at rear-axle poses."""
    return corner_polygons(box_corners(x, y, heading, PACIFICA.front_length, PACIFICA.rear_length, PACIFICA.half_width))


@dataclass(frozen=True)
class _ProposalHits:
    """The lead index's hits of every proposal's path, concatenated (H total): hit h belongs to
    path ``path[h]`` and is object ``obj[h]`` at map ``map[h]`` with centroid progress ``progress[h]``."""

    path: np.ndarray
    map: np.ndarray
    obj: np.ndarray
    progress: np.ndarray

    @classmethod
    def of(cls, index: LeadIndex) -> "_ProposalHits":
        parts = [(np.full(len(m), k), m, o, s) for k, (m, o, s) in enumerate(index.hits)]
        return cls(*(np.concatenate([p[i] for p in parts]) if parts else np.zeros(0) for i in range(4)))


def find_leads(
    index: LeadIndex,
    path_index: np.ndarray,
    progress: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    heading: np.ndarray,
    map_idx: int,
    free_gap: np.ndarray,
    hits: "_ProposalHits | None" = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(gap, lead speed) per proposal at map ``map_idx``; no lead -> (free_gap, 0).

    ``hits`` (``_ProposalHits.of(index)``) may be passed to skip rebuilding it at every call.
    """
    gap, lead_v = free_gap.copy(), np.zeros_like(progress)
    hits = _ProposalHits.of(index) if hits is None else hits
    # (P, H) pairs proposal x hit of its own path at this map ahead of it; row-major nonzero keeps
    # the order of a per-proposal loop (proposal, then hit order)
    ahead = (
        (hits.path[None, :] == path_index[:, None])
        & (hits.map == map_idx)[None, :]
        & (hits.progress[None, :] > progress[:, None])
    )
    rows, cols = np.nonzero(ahead)
    if len(rows) == 0:
        return gap, lead_v
    objs = hits.obj[cols].astype(np.int64)
    # one footprint per proposal, shared by its pairs (shapely distance broadcasts)
    dist = shapely.distance(ego_boxes(x, y, heading)[rows], index.polygons[objs])
    order = np.lexsort((dist, rows))
    first = order[np.r_[True, rows[order][1:] != rows[order][:-1]]]
    r, j = rows[first], objs[first]
    gap[r] = dist[first]
    h = heading[r]
    lead_v[r] = index.speed_xy[j, 0] * np.cos(h) + index.speed_xy[j, 1] * np.sin(h)
    return gap, lead_v


def unroll(
    props_paths: tuple[PathArray, ...],
    path_index: np.ndarray,
    target: np.ndarray,
    progress0: np.ndarray,
    v0: np.ndarray,
    index: LeadIndex,
    forecast: Forecast,
    free_gap0: np.ndarray,
    start_step: int,
    n_steps: int,
    cfg: PdmConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IDM over ``n_steps`` from absolute step ``start_step``; returns progress, v, accel (P, n+1)."""
    P = len(path_index)
    prog = np.empty((P, n_steps + 1))
    vel = np.empty((P, n_steps + 1))
    acc = np.zeros((P, n_steps + 1))
    prog[:, 0], vel[:, 0] = progress0, v0
    gap, lead_v = free_gap0.copy(), np.zeros(P)
    quirk = cfg.first_step_lead_at_origin
    hits, stack = _ProposalHits.of(index), _PathStack.of(props_paths)
    steps = start_step + np.arange(n_steps)
    maps = forecast.map_index(steps, cfg.dt_s)  # every step's map at once (same values as per step)
    refresh = (steps - 1) % cfg.lead_refresh_steps == 0 if quirk else steps % cfg.lead_refresh_steps == 0
    law = cfg.idm.law()
    for i in range(n_steps):
        if quirk and steps[i] == 0:
            gap, lead_v = np.full(P, cfg.idm.min_gap_m), np.zeros(P)
        elif refresh[i] or i == 0:
            x, y, h = stack.poses(path_index, prog[:, i])
            free = free_gap0 - (prog[:, i] - progress0)
            gap, lead_v = find_leads(index, path_index, prog[:, i], x, y, h, int(maps[i]), free, hits)
        prog[:, i + 1], vel[:, i + 1], acc[:, i] = idm_step(prog[:, i], vel[:, i], target, gap, lead_v, cfg.dt_s, law)
    acc[:, -1] = acc[:, -2] if n_steps else 0.0
    return prog, vel, acc


@dataclass(frozen=True)
class _PathStack:
    """L paths padded to one (L, N) table so one call interpolates every proposal on its own path.

    Attributes:
        s: (L, N) arc lengths, padded with +inf. x, y, heading: (L, N) vertices (0-padded, never read).
        n: (L,) vertex counts. length: (L,) path lengths.
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    n: np.ndarray
    length: np.ndarray

    @classmethod
    def of(cls, paths: tuple[PathArray, ...]) -> "_PathStack":
        n = np.array([len(p.s) for p in paths])
        table = np.zeros((4, len(paths), int(n.max())))
        table[0] = np.inf  # padding sorts after every progress
        for k, p in enumerate(paths):  # L = 3 paths
            table[:, k, : n[k]] = p.s, p.xy[:, 0], p.xy[:, 1], p.heading
        return cls(*table, n, np.array([p.length for p in paths]))

    def poses(self, path_index: np.ndarray, progress: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``paths[path_index[r]].interpolate(progress[r])`` for every row r of (P,) or (P, T)
        ``progress``: the same arithmetic (``searchsorted(side='right')`` is the count of
        vertices <= p), so the same values."""
        k = path_index.reshape((-1,) + (1,) * (progress.ndim - 1))
        p = np.minimum(np.maximum(progress, 0.0), self.length[k])
        s = self.s[k]  # (P, 1..., N)
        count = (s <= p[..., None]).sum(-1)
        seg = np.minimum(np.maximum(count - 1, 0), self.n[k] - 2)
        s0, s1 = (
            np.take_along_axis(s, seg[..., None], -1)[..., 0],
            np.take_along_axis(s, seg[..., None] + 1, -1)[..., 0],
        )
        t = (p - s0) / (s1 - s0)
        take = lambda a, i: a[k, i]  # noqa: E731
        x0, y0 = take(self.x, seg), take(self.y, seg)
        return x0 + t * (take(self.x, seg + 1) - x0), y0 + t * (take(self.y, seg + 1) - y0), take(self.heading, seg)


def _poses(
    paths: tuple[PathArray, ...], path_index: np.ndarray, progress: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rear-axle poses (same shape as ``progress``, rows = proposals) on each proposal's path."""
    return _PathStack.of(paths).poses(path_index, progress)


def generate_proposals(
    centerline: PathArray, rear_xy: np.ndarray, speed: float, speed_limit: float, forecast: Forecast, cfg: PdmConfig
) -> tuple[ProposalSet, LeadIndex]:
    """The 3 x 5 proposals unrolled over ``proposal_horizon_s`` (and their lead index, for
    ``extend_proposal``)."""
    targets = np.asarray(cfg.speed_fractions) * speed_limit
    max_speed = max(float(targets.max()), speed)
    paths, remaining = proposal_paths(centerline, rear_xy, max_speed, cfg)
    starts = np.array([float(p.project(rear_xy[None])[0]) for p in paths])
    index = build_lead_index(paths, starts, forecast, float(targets.max()) * cfg.output_horizon_s)
    L, S = len(paths), len(targets)
    path_index = np.repeat(np.arange(L), S)
    target = np.tile(targets, L)
    start = starts[path_index]
    free = np.full(L * S, remaining)
    prog, vel, acc = unroll(
        paths, path_index, target, start, np.full(L * S, speed), index, forecast, free, 0, cfg.proposal_steps, cfg
    )
    x, y, h = _poses(paths, path_index, prog)
    t = np.arange(cfg.proposal_steps + 1) * cfg.dt_s
    return ProposalSet(paths, path_index, target, prog, vel, acc, x, y, h, t, free, start), index


def extend_proposal(
    props: ProposalSet, p: int, index: LeadIndex, forecast: Forecast, cfg: PdmConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Proposal ``p`` re-unrolled from the end of the scored horizon to ``output_horizon_s``.

    Returns time_s, x, y, heading, velocity over the full output horizon (output_steps + 1,).
    """
    sel = np.array([p])
    s0 = cfg.proposal_steps
    extra = cfg.output_steps - s0
    free = props.free_gap[sel] - (props.progress[sel, -1] - props.start_progress[sel])
    prog, vel, _ = unroll(
        props.paths,
        props.path_index[sel],
        props.target_speed[sel],
        props.progress[sel, -1],
        props.velocity[sel, -1],
        index,
        forecast,
        free,
        s0,
        extra,
        cfg,
    )
    progress = np.concatenate([props.progress[p], prog[0, 1:]])
    velocity = np.concatenate([props.velocity[p], vel[0, 1:]])
    x, y, h = props.paths[props.path_index[p]].interpolate(progress)
    return np.arange(cfg.output_steps + 1) * cfg.dt_s, x, y, h, velocity

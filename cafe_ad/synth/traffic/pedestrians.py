"""Pedestrians: walking along the curb of outer lanes, and crossing at crosswalks with gap acceptance.

A crossing pedestrian waits at the curb until no vehicle would reach the crosswalk within
``crossing_gap_s`` (or could not stop before it), then walks across; while anyone is on a
crosswalk, every lane through it carries a standing obstacle for vehicles (they yield).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from cafe_ad.synth.config import PedestrianTrafficConfig
from cafe_ad.synth.roadnet import RoadNetwork
from cafe_ad.synth.traffic.lanegeom import NONE, LaneTable
from cafe_ad.synth.traffic.vehicles import Fleet, path_offsets

CURB_STEP_M = 1.0  # waiting position: this far beyond the crosswalk's end, on the pavement


class PedState:
    WALKING = 0  # along a curb
    WAITING = 1  # at a crosswalk end
    CROSSING = 2


@dataclass(frozen=True)
class Crosswalks:
    """Crosswalk geometry: ``a``/``b`` (W, 2) waiting points at both ends, ``polygon`` (W,);
    lane crossings ``pair_cw``/``pair_lane``/``pair_s0`` (Q,): crosswalk, lane index, arclength
    where the lane's centerline enters the crosswalk."""

    a: np.ndarray
    b: np.ndarray
    polygons: np.ndarray
    pair_cw: np.ndarray
    pair_lane: np.ndarray
    pair_s0: np.ndarray

    @classmethod
    def from_network(cls, net: RoadNetwork, table: LaneTable) -> "Crosswalks":
        polys = [a.polygon for a in net.areas.get("crosswalk", [])]
        a_pts, b_pts, pc, pl, ps = [], [], [], [], []
        lines = np.array([shapely.LineString(table.centerline(i)) for i in range(table.num_lanes)], dtype=object)
        tree = shapely.STRtree(lines)
        for w, poly in enumerate(polys):
            ring = np.asarray(shapely.minimum_rotated_rectangle(poly).exterior.coords)[:4]
            e = ring[[1, 2, 3, 0]] - ring
            long_i = int(np.argmax(np.hypot(e[:, 0], e[:, 1])))
            short_mid = [
                0.5 * (ring[(long_i + 1) % 4] + ring[(long_i + 2) % 4]),
                0.5 * (ring[long_i] + ring[(long_i + 3) % 4]),
            ]
            axis = short_mid[1] - short_mid[0]
            axis /= np.linalg.norm(axis)
            a_pts.append(short_mid[0] - CURB_STEP_M * axis)
            b_pts.append(short_mid[1] + CURB_STEP_M * axis)
            for li in tree.query(poly, predicate="intersects"):
                cl = table.centerline(int(li))
                inside = shapely.contains_xy(poly, cl[:, 0], cl[:, 1])
                if inside.any():
                    d = np.hypot(*np.diff(cl, axis=0).T)
                    s = np.concatenate([[0.0], np.cumsum(d)])
                    pc.append(w), pl.append(int(li)), ps.append(float(s[np.argmax(inside)]))
        return cls(
            np.array(a_pts).reshape(-1, 2),
            np.array(b_pts).reshape(-1, 2),
            np.array(polys, dtype=object),
            np.array(pc, np.int64),
            np.array(pl, np.int64),
            np.array(ps),
        )


@dataclass
class Pedestrians:
    """Struct of arrays over a capacity: active, track, state (PedState), speed m/s; walking
    pedestrians: lane index, s, direction (+1/-1), lat m; crossing ones: crosswalk, u in [0, 1]
    from ``start`` to ``end`` (W, 2 points copied per pedestrian)."""

    active: np.ndarray
    track: np.ndarray
    state: np.ndarray
    speed: np.ndarray
    lane: np.ndarray
    s: np.ndarray
    direction: np.ndarray
    lat: np.ndarray
    cw: np.ndarray
    u: np.ndarray
    start: np.ndarray
    end: np.ndarray

    @classmethod
    def empty(cls, capacity: int) -> "Pedestrians":
        z = np.zeros(capacity)
        return cls(
            np.zeros(capacity, bool),
            np.full(capacity, NONE, np.int64),
            np.zeros(capacity, np.int8),
            z.copy(),
            np.full(capacity, NONE, np.int64),
            z.copy(),
            np.ones(capacity),
            z.copy(),
            np.full(capacity, NONE, np.int64),
            z.copy(),
            np.zeros((capacity, 2)),
            np.zeros((capacity, 2)),
        )

    def free_rows(self, n: int) -> np.ndarray:
        return np.flatnonzero(~self.active)[:n]

    def poses(self, table: LaneTable) -> tuple[np.ndarray, ...]:
        """(x, y, heading, vx, vy) of every row (meaningless where inactive)."""
        walk = self.state == PedState.WALKING
        lane = np.where(walk & self.active, self.lane, 0)
        x, y, h = table.pose(lane, self.s, self.lat)
        h = np.where(self.direction < 0, h + np.pi, h)
        d = self.end - self.start
        cx, cy = self.start[:, 0] + self.u * d[:, 0], self.start[:, 1] + self.u * d[:, 1]
        ch = np.arctan2(d[:, 1], d[:, 0])
        moving = np.where(self.state == PedState.WAITING, 0.0, self.speed)
        x, y, h = np.where(walk, x, cx), np.where(walk, y, cy), np.angle(np.exp(1j * np.where(walk, h, ch)))
        return x, y, h, moving * np.cos(h), moving * np.sin(h)


def crosswalk_obstacles(peds: Pedestrians, cws: Crosswalks) -> tuple[np.ndarray, np.ndarray]:
    """(lanes, s) standing obstacles in front of every crosswalk someone is crossing."""
    busy = np.zeros(len(cws.a), bool)
    crossing = peds.active & (peds.state == PedState.CROSSING)
    busy[peds.cw[crossing]] = True
    keep = busy[cws.pair_cw] if len(cws.pair_cw) else np.zeros(0, bool)
    return cws.pair_lane[keep], cws.pair_s0[keep]


def crosswalk_clear(
    fleet: Fleet,
    table: LaneTable,
    cws: Crosswalks,
    cfg: PedestrianTrafficConfig,
    comfort_decel: float,
    waiting: np.ndarray,
) -> np.ndarray:
    """(W,) bool: no vehicle arrives at the crosswalk within the gap time, or is on it.
    Only crosswalks in ``waiting`` (indices where someone waits) are evaluated; others are clear."""
    clear = np.ones(len(cws.a), bool)
    act = np.flatnonzero(fleet.active)
    pairs = np.flatnonzero(np.isin(cws.pair_cw, waiting))
    if not len(act) or not len(pairs):
        return clear
    off = path_offsets(table, fleet.path[act])
    pair_lane, pair_s0, pair_cw = cws.pair_lane[pairs], cws.pair_s0[pairs], cws.pair_cw[pairs]
    hit = fleet.path[act][:, :, None] == pair_lane[None, None, :]
    front = (
        off[:, :, None] + pair_s0[None, None, :] - fleet.s[act][:, None, None] - 0.5 * fleet.length[act][:, None, None]
    )
    v = fleet.v[act][:, None, None]
    on_it = hit & (front < 0) & (front > -fleet.length[act][:, None, None] - 6.0)
    arriving = hit & (front >= 0) & ((front < v * cfg.crossing_gap_s) | (front < v * v / (2 * comfort_decel) + 2.0))
    bad = (on_it | arriving).any(axis=(0, 1))
    clear[np.unique(pair_cw[bad])] = False
    return clear


def step_pedestrians(peds: Pedestrians, table: LaneTable, clear: np.ndarray, dt: float) -> None:
    """Walk, wait and cross; rows that finished crossing or left their lane are deactivated."""
    act = peds.active
    walk = act & (peds.state == PedState.WALKING)
    peds.s[walk] += peds.direction[walk] * peds.speed[walk] * dt
    off_lane = walk & ((peds.s < 0) | (peds.s > table.length[np.maximum(peds.lane, 0)]))
    go = act & (peds.state == PedState.WAITING) & clear[np.maximum(peds.cw, 0)]
    peds.state[go] = PedState.CROSSING
    cross = act & (peds.state == PedState.CROSSING)
    length = np.maximum(np.hypot(*(peds.end - peds.start).T), 1e-3)
    peds.u[cross] += peds.speed[cross] * dt / length[cross]
    done = cross & (peds.u >= 1.0)
    peds.active[off_lane | done] = False

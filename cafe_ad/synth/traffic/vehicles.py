"""Vehicles and cyclists on lanes: IDM car following, lights, stop signs, right of way, lane changes.

A ``Fleet`` is struct-of-arrays over a fixed capacity; row 0 is the ego (its longitudinal command
comes from the same obstacle logic, its motion from ``cafe_ad.synth.expert``). Each row drives a
lane *path* (K upcoming lane indices of ``LaneTable``); an obstacle is whatever is nearest ahead
on the path: another road user (bumper to bumper), the stop line of a connector not granted to
it, or a crosswalk with a pedestrian on it. Intersections are arbitrated by reservation: a vehicle
asks for its next connector when it gets near; it is granted if no vehicle holds a conflicting
connector (crossing, merging or diverging paths), signals and stop signs permitting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cafe_ad.idm import desired_gap
from cafe_ad.synth.config import IdmConfig, IntersectionConfig, VehicleConfig
from cafe_ad.synth.recording import LightStatus
from cafe_ad.synth.roadnet import Control
from cafe_ad.synth.traffic.idm import FREE_ROAD_GAP_M, integrate_speed
from cafe_ad.synth.traffic.lanegeom import NONE, LaneTable, turn_choice

PATH_DEPTH = 4  # lanes of look-ahead per vehicle: lane, connector, lane, connector
EGO = 0  # row of the ego
_REQUEST_SCALE = 1.5  # a connector is requested within this multiple of the IDM desired gap


QUINTIC_PEAK_SLOPE = 15.0 / 8.0  # max d quintic / dx (at x = 1/2)


def quintic(x: np.ndarray) -> np.ndarray:
    """Smooth 0->1 ramp with zero velocity and acceleration at both ends (x clipped to [0, 1])."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


def quintic_rate(x: np.ndarray) -> np.ndarray:
    """d quintic / dx."""
    x = np.clip(x, 0.0, 1.0)
    return 30.0 * x * x * (1.0 - x) ** 2


@dataclass
class Fleet:
    """Road users on lanes (row 0 = ego). All arrays (M,) unless noted; lane values are indices.

    active, track (recording track index, -1 ego), is_bike, length/width/height m, path (M, K),
    s m (box centre along path[:, 0]), v m/s, a m/s², v_factor (x speed limit), edge_lat m
    (cyclists' constant offset to the curb), lc_left s / lc_total s / lc_d0 m (lane change in
    progress: remaining time, duration, initial lateral offset), aux_lane (origin lane while
    changing), lc_cooldown s, grant (connector granted, NONE), prev_conn (connector just left,
    held until clear), stop_clock s (time stopped at a stop sign), IDM params per row.
    """

    active: np.ndarray
    track: np.ndarray
    is_bike: np.ndarray
    length: np.ndarray
    width: np.ndarray
    height: np.ndarray
    path: np.ndarray
    s: np.ndarray
    v: np.ndarray
    a: np.ndarray
    v_factor: np.ndarray
    edge_lat: np.ndarray
    lc_left: np.ndarray
    lc_total: np.ndarray
    lc_d0: np.ndarray
    aux_lane: np.ndarray
    lc_cooldown: np.ndarray
    grant: np.ndarray
    prev_conn: np.ndarray
    stop_clock: np.ndarray
    max_accel: np.ndarray
    comfort_decel: np.ndarray
    min_gap: np.ndarray
    headway: np.ndarray
    max_decel: np.ndarray

    @classmethod
    def empty(cls, capacity: int) -> "Fleet":
        f, i = np.zeros(capacity), np.full(capacity, NONE, np.int64)
        return cls(
            active=np.zeros(capacity, bool),
            track=i.copy(),
            is_bike=np.zeros(capacity, bool),
            length=f.copy(),
            width=f.copy(),
            height=f.copy(),
            path=np.full((capacity, PATH_DEPTH), NONE, np.int64),
            s=f.copy(),
            v=f.copy(),
            a=f.copy(),
            v_factor=np.ones(capacity),
            edge_lat=f.copy(),
            lc_left=f.copy(),
            lc_total=np.ones(capacity),
            lc_d0=f.copy(),
            aux_lane=i.copy(),
            lc_cooldown=f.copy(),
            grant=i.copy(),
            prev_conn=i.copy(),
            stop_clock=f.copy(),
            max_accel=np.ones(capacity),
            comfort_decel=np.ones(capacity),
            min_gap=np.ones(capacity),
            headway=np.ones(capacity),
            max_decel=np.ones(capacity),
        )

    def set_idm(self, rows: np.ndarray, idm: IdmConfig) -> None:
        self.max_accel[rows], self.comfort_decel[rows] = idm.max_accel, idm.comfort_decel
        self.min_gap[rows], self.headway[rows], self.max_decel[rows] = idm.min_gap_m, idm.time_headway_s, idm.max_decel

    def free_rows(self, n: int) -> np.ndarray:
        free = np.flatnonzero(~self.active)
        return free[free != EGO][:n]

    def lateral(self) -> np.ndarray:
        """(M,) m, current offset left of the lane centerline (cyclist edge + lane-change offset)."""
        x = 1.0 - self.lc_left / self.lc_total
        return self.edge_lat + np.where(self.lc_left > 0, self.lc_d0 * (1.0 - quintic(x)), 0.0)

    def lateral_rate(self) -> np.ndarray:
        x = 1.0 - self.lc_left / self.lc_total
        return np.where(self.lc_left > 0, -self.lc_d0 * quintic_rate(x) / self.lc_total, 0.0)


@dataclass(frozen=True)
class Obstacles:
    """Per-row result of the obstacle search: ``gap`` m (bumper to obstacle), ``v_lead`` m/s,
    ``lead_row`` (fleet row of a vehicle lead, NONE otherwise)."""

    gap: np.ndarray
    v_lead: np.ndarray
    lead_row: np.ndarray


def path_offsets(table: LaneTable, path: np.ndarray) -> np.ndarray:
    """(M, K) distance from the start of path[:, 0] to the start of path[:, k] (inf past a NONE)."""
    lengths = np.where(path != NONE, table.length[np.maximum(path, 0)], np.inf)
    off = np.zeros(path.shape)
    off[:, 1:] = np.cumsum(lengths[:, :-1], axis=1)
    return off


def occupancy(fleet: Fleet, table: LaneTable) -> tuple[np.ndarray, ...]:
    """Rows (lane, s, half length, v, owner) of every active road user, plus a second row on
    the origin lane of every lane change in progress."""
    act = np.flatnonzero(fleet.active)
    lc = act[(fleet.lc_left[act] > 0) & (fleet.aux_lane[act] != NONE)]
    lane = np.concatenate([fleet.path[act, 0], fleet.aux_lane[lc]])
    ratio = table.length[fleet.aux_lane[lc]] / np.maximum(table.length[fleet.path[lc, 0]], 1e-6)
    s = np.concatenate([fleet.s[act], fleet.s[lc] * ratio])
    half = 0.5 * fleet.length[np.concatenate([act, lc])]
    v = fleet.v[np.concatenate([act, lc])]
    return lane, s, half, v, np.concatenate([act, lc])


def find_obstacles(
    fleet: Fleet, table: LaneTable, stop_rows: np.ndarray, stop_lane: np.ndarray, stop_s: np.ndarray
) -> Obstacles:
    """Nearest obstacle ahead of every row along its path (inf/free road where none).

    ``stop_lane``/``stop_s`` (B,) are extra standing obstacles at (lane, s) that apply to the
    rows in ``stop_rows`` (B,) (NONE = to every row): stop lines, occupied crosswalks.
    """
    m = len(fleet.active)
    off = path_offsets(table, fleet.path)
    aux_ratio = table.length[np.maximum(fleet.aux_lane, 0)] / np.maximum(
        table.length[np.maximum(fleet.path[:, 0], 0)], 1e-6
    )
    in_lc = (fleet.lc_left > 0) & (fleet.aux_lane != NONE)
    lanes = np.concatenate([fleet.path, np.where(in_lc, fleet.aux_lane, NONE)[:, None]], axis=1)
    offs = np.concatenate([off, np.where(in_lc, fleet.s - fleet.s * aux_ratio, np.inf)[:, None]], axis=1)
    r_lane, r_s, r_half, r_v, r_owner = occupancy(fleet, table)
    dist = offs[:, :, None] + r_s[None, None, :] - fleet.s[:, None, None]
    ok = (
        (lanes[:, :, None] == r_lane[None, None, :])
        & (dist > 0)
        & (r_owner[None, None, :] != np.arange(m)[:, None, None])
    )
    gap = np.where(ok, dist - 0.5 * fleet.length[:, None, None] - r_half[None, None, :], np.inf).reshape(m, -1)
    best = np.argmin(gap, axis=1) if gap.shape[1] else np.zeros(m, np.int64)
    veh_gap = gap[np.arange(m), best] if gap.shape[1] else np.full(m, np.inf)
    n_r = len(r_lane)
    lead_row = np.where(np.isfinite(veh_gap), r_owner[best % max(n_r, 1)] if n_r else NONE, NONE)
    v_lead = np.where(np.isfinite(veh_gap), r_v[best % max(n_r, 1)] if n_r else 0.0, 0.0)
    # standing obstacles
    sdist = offs[:, :, None] + stop_s[None, None, :] - fleet.s[:, None, None] - 0.5 * fleet.length[:, None, None]
    applies = (stop_rows[None, None, :] == NONE) | (stop_rows[None, None, :] == np.arange(m)[:, None, None])
    sok = (lanes[:, :, None] == stop_lane[None, None, :]) & applies & (sdist > -0.5)
    stop_gap = np.where(sok, sdist, np.inf).reshape(m, -1).min(axis=1) if len(stop_lane) else np.full(m, np.inf)
    use_stop = stop_gap < veh_gap
    gap_out = np.minimum(veh_gap, stop_gap)
    return Obstacles(
        np.where(np.isfinite(gap_out), gap_out, FREE_ROAD_GAP_M),
        np.where(use_stop, 0.0, v_lead),
        np.where(use_stop, NONE, lead_row),
    )


def desired_speed(fleet: Fleet, table: LaneTable, speed_scale: np.ndarray, comfort_decel: float) -> np.ndarray:
    """(M,) m/s: factor x speed limit, anticipating a lower limit on the next lane kinematically."""
    cur = fleet.path[:, 0]
    nxt = fleet.path[:, 1]
    lim = table.speed_limit[np.maximum(cur, 0)]
    to_next = np.maximum(table.length[np.maximum(cur, 0)] - fleet.s, 0.0)
    nxt_lim = np.where(nxt != NONE, table.speed_limit[np.maximum(nxt, 0)], lim)
    anticip = np.sqrt(nxt_lim**2 + 2.0 * comfort_decel * to_next)
    return fleet.v_factor * speed_scale * np.minimum(lim, anticip)


class RightOfWay:
    """Connector reservations at intersections (signals, all-way stops, uncontrolled)."""

    def __init__(self, table: LaneTable, cfg: IntersectionConfig, conflict_distance_m: float):
        self.table, self.cfg = table, cfg
        # [a, b]: a car on a and one on b must not be in the junction together; long_conflicts[a, b]:
        # the same for a long vehicle on a and a car on b (a bus's swept path is wider)
        self.conflicts = table.sibling_or_crossing(conflict_distance_m) | table.swept_conflicts(cfg.conflict_box_m)
        self.long_conflicts = self.conflicts | table.swept_conflicts(cfg.conflict_long_box_m, cfg.conflict_box_m)
        self.long_length_m = cfg.conflict_box_m[0]

    def stop_lines(self, fleet: Fleet, lane_status: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Grant what can be granted; return standing obstacles (rows, lanes, s) at the connectors
        that active rows must not enter yet. ``lane_status`` (L,) LightStatus or NONE per lane."""
        t, cfg = self.table, self.cfg
        act = np.flatnonzero(fleet.active)
        off = path_offsets(t, fleet.path[act])
        is_conn = (fleet.path[act] != NONE) & t.is_connector[np.maximum(fleet.path[act], 0)]
        is_conn[:, 0] = False
        has = is_conn.any(axis=1)
        k = np.argmax(is_conn, axis=1)
        rows, conn = act[has], fleet.path[act[has], k[has]]
        entry_gap = off[has, k[has]] - fleet.s[rows] - 0.5 * fleet.length[rows] - cfg.stop_margin_m
        # a grant is revoked while someone stands between its holder and the entry (a vehicle
        # that changed lanes in front of it): the holder would block its own leader otherwise
        holds = (fleet.grant[rows] == conn) & (entry_gap > 0)
        if holds.any():
            first, _ = self._queue_head(fleet, rows[holds], k[has][holds], off[has][holds])
            fleet.grant[rows[holds][~first]] = NONE
        need = fleet.grant[rows] != conn
        # stop-sign clock: stopped close to the line
        ctrl = t.control[conn]
        # waiting clock of every control (stop signs need a full stop; the rest use it for priority)
        at_line = (entry_gap < cfg.stop_window_m) & (fleet.v[rows] < cfg.stop_speed_mps)
        fleet.stop_clock[rows] = np.where(
            at_line & need, fleet.stop_clock[rows] + dt, np.where(need, fleet.stop_clock[rows], 0.0)
        )
        v = fleet.v[rows]
        # towards the stopped line: v - 0 = v >= 0, so no floor (and the world's recorded floats)
        s_star = desired_gap(
            v, 0.0, fleet.min_gap[rows], fleet.headway[rows], fleet.max_accel[rows], fleet.comfort_decel[rows], False
        )
        near = entry_gap < _REQUEST_SCALE * s_star + cfg.request_distance_m
        status = lane_status[conn]
        can_stop = entry_gap > v * v / (2.0 * fleet.comfort_decel[rows])
        light_ok = (status == NONE) | (status == LightStatus.GREEN) | ((status == LightStatus.YELLOW) & ~can_stop)
        stop_ok = (ctrl != Control.STOP_SIGN) | (fleet.stop_clock[rows] >= cfg.stop_wait_s)
        req = need & near & light_ok & stop_ok
        if req.any():
            first, room = self._queue_head(fleet, rows[req], k[has][req], off[has][req])
            req[req] = first & room
            held = self._held(fleet)
            # longest waiting first, then by distance to the line; a request waiting longer than
            # the yield timeout reserves its connector, so a permissive turn is not starved by a
            # stream of conflicting grants
            order = np.lexsort((entry_gap[req], -fleet.stop_clock[rows[req]]))
            r_req, c_req = rows[req][order], conn[req][order]
            starving = fleet.stop_clock[r_req] >= cfg.yield_timeout_s
            is_long = fleet.length > self.long_length_m
            for j, (r, c) in enumerate(zip(r_req, c_req)):
                # only the starving requests of longer waiters (earlier in the order) reserve
                mine = held[:, 0] != r
                others = np.concatenate([held[mine, 1], c_req[:j][starving[:j]]])
                o_rows = np.concatenate([held[mine, 0], r_req[:j][starving[:j]]])
                clash = (self.long_conflicts[c, others] if is_long[r] else self.conflicts[c, others]) | (
                    is_long[o_rows] & self.long_conflicts[others, c]
                )
                if not clash.any():
                    fleet.grant[r] = c
                    held = np.vstack([held, [r, c]])
        blocked = fleet.grant[rows] != conn
        blocked &= near | (status == LightStatus.RED) | (status == LightStatus.YELLOW)
        stop_s = np.maximum(t.length[fleet.path[rows, k[has] - 1]] - cfg.stop_margin_m, 0.0)
        return rows[blocked], fleet.path[rows, k[has] - 1][blocked], stop_s[blocked]

    def _queue_head(
        self, fleet: Fleet, rows: np.ndarray, k: np.ndarray, off: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(first, room), (R,) bool each: ``rows`` may ask for their connector path[:, k]: no road user stands between
        them and the connector's entry (only the head of a queue asks, so a follower's grant can
        never block its own leader), and the lane after the connector has room for them beyond
        any slow vehicle ("don't block the box"). ``off`` (R, K) are their path offsets."""
        t, cfg = self.table, self.cfg
        r_lane, r_s, r_half, r_v, r_owner = occupancy(fleet, t)
        paths = fleet.path[rows]
        # distance of every occupant along each row's path; only the lanes before the connector
        dist = off[:, :, None] + r_s[None, None, :] - fleet.s[rows][:, None, None]
        before = np.arange(paths.shape[1])[None, :] < k[:, None]
        on_path = (paths[:, :, None] == r_lane[None, None, :]) & before[:, :, None]
        ahead = on_path & (dist > 0) & (r_owner[None, None, :] != rows[:, None, None])
        first = ~ahead.any(axis=(1, 2))
        exit_lane = paths[np.arange(len(rows)), np.minimum(k + 1, paths.shape[1] - 1)]
        exit_lane = np.where(k + 1 < paths.shape[1], exit_lane, NONE)
        slow = (r_lane[None, :] == exit_lane[:, None]) & (r_v[None, :] < cfg.box_exit_speed_mps)
        tail = np.where(slow, r_s[None, :] - r_half[None, :], np.inf).min(axis=1)
        room = (exit_lane == NONE) | (tail > fleet.length[rows] + fleet.min_gap[rows])
        return first, room

    def _held(self, fleet: Fleet) -> np.ndarray:
        """(H, 2) (row, connector) pairs currently held: occupied, granted or just left."""
        act = np.flatnonzero(fleet.active)
        parts = []
        for lanes in (fleet.path[act, 0], fleet.grant[act], fleet.prev_conn[act]):
            keep = (lanes != NONE) & self.table.is_connector[np.maximum(lanes, 0)]
            parts.append(np.stack([act[keep], lanes[keep]], axis=1))
        return np.concatenate(parts).astype(np.int64)


def advance(
    fleet: Fleet, table: LaneTable, rows: np.ndarray, ds: np.ndarray, rng: np.random.Generator, turn_weights: np.ndarray
) -> np.ndarray:
    """Move ``rows`` forward by ``ds`` along their paths, extending paths by random turns.
    Returns the rows that ran off the end of a dead-end path (to be removed)."""
    fleet.s[rows] += ds
    fleet.prev_conn[rows] = np.where(
        (fleet.prev_conn[rows] != NONE) & (fleet.s[rows] > 0.5 * fleet.length[rows] + 1.0), NONE, fleet.prev_conn[rows]
    )
    over = rows[fleet.s[rows] > table.length[fleet.path[rows, 0]]]
    dead = []
    while len(over):
        fleet.s[over] -= table.length[fleet.path[over, 0]]
        left = fleet.path[over, 0]
        ended = fleet.path[over, 1] == NONE
        dead.extend(over[ended].tolist())
        go = over[~ended]
        fleet.prev_conn[go] = np.where(table.is_connector[left[~ended]], left[~ended], fleet.prev_conn[go])
        fleet.path[go, :-1] = fleet.path[go, 1:]
        last = fleet.path[go, -2]
        fleet.path[go, -1] = turn_choice(table, table.succ[np.maximum(last, 0)], turn_weights, rng.random(len(go)))
        fleet.path[go[last == NONE], -1] = NONE
        fleet.grant[go] = np.where(fleet.grant[go] == fleet.path[go, 0], NONE, fleet.grant[go])
        fleet.stop_clock[go] = 0.0
        over = go[fleet.s[go] > table.length[fleet.path[go, 0]]]
    return np.asarray(dead, dtype=np.int64)


def fill_path(table: LaneTable, first: np.ndarray, rng: np.random.Generator, turn_weights: np.ndarray) -> np.ndarray:
    """(n, K) random lane paths starting at lanes ``first``."""
    path = np.full((len(first), PATH_DEPTH), NONE, np.int64)
    path[:, 0] = first
    for k in range(1, PATH_DEPTH):
        prev = path[:, k - 1]
        nxt = turn_choice(table, table.succ[np.maximum(prev, 0)], turn_weights, rng.random(len(first)))
        path[:, k] = np.where(prev == NONE, NONE, nxt)
    return path


def lane_change_gaps_ok(
    fleet: Fleet, table: LaneTable, gap_m: float, cand: np.ndarray, target: np.ndarray, s_t: np.ndarray
) -> np.ndarray:
    """(C,) bool: rows ``cand`` may move to lanes ``target`` at arclength ``s_t`` (box centre):
    a bumper gap of ``gap_m`` plus one second of the mover's speed to everyone ahead in the target
    lane, and room for everyone behind to brake comfortably for the (slower) mover."""
    r_lane, r_s, r_half, r_v, r_owner = occupancy(fleet, table)
    d = r_s[None, :] - s_t[:, None]
    same = (r_lane[None, :] == target[:, None]) & (r_owner[None, :] != cand[:, None])
    need = 0.5 * fleet.length[cand][:, None] + r_half[None, :] + gap_m
    front_ok = (d <= 0) | (d > need + fleet.v[cand][:, None])
    # the follower in the target lane must be able to brake comfortably for the slower lane changer
    closing = np.maximum(r_v[None, :] - fleet.v[cand][:, None], 0.0)
    brake = closing**2 / (2.0 * fleet.comfort_decel[r_owner][None, :])
    back_ok = (d > 0) | (-d > need + 1.5 * r_v[None, :] + brake)
    return ~(same & ~(front_ok & back_ok)).any(axis=1)


def lane_change_time(width_m: np.ndarray, v: np.ndarray, shortest_s: float, max_heading_rad: float) -> np.ndarray:
    """Duration (s) of lane changes by ``width_m`` at speeds ``v``: ``shortest_s``, or longer where
    the quintic offset's steepest slope, 15/8 width / (v T), would cross the lanes more steeply than
    ``max_heading_rad``."""
    need = QUINTIC_PEAK_SLOPE * np.asarray(width_m) / (np.maximum(v, 0.1) * np.tan(max_heading_rad))
    return np.maximum(shortest_s, need)


def start_lane_changes(
    fleet: Fleet,
    table: LaneTable,
    cfg: VehicleConfig,
    obstacles: Obstacles,
    rng: np.random.Generator,
    dt: float,
    turn_weights: np.ndarray,
) -> None:
    """Discretionary (random rate) and blocked-lead lane changes with gap acceptance, vectorized."""
    act = np.flatnonzero(fleet.active)
    act = act[act != EGO]
    lane = fleet.path[act, 0]
    remaining = table.length[lane] - fleet.s[act]
    # only while driving (no sideways slide out of a standing queue), never steeper than the bound,
    # done before the lane ends (a lane change carried into a junction would leave its connector)
    duration = lane_change_time(
        2.0 * table.half_width[lane], fleet.v[act], cfg.lane_change_duration_s, cfg.lane_change_max_heading_rad
    )
    eligible = (
        (~fleet.is_bike[act])
        & (fleet.lc_left[act] <= 0)
        & (fleet.lc_cooldown[act] <= 0)
        & ~table.is_connector[lane]
        & (fleet.v[act] >= cfg.lane_change_min_speed_mps)
        & (remaining > fleet.v[act] * duration + cfg.lane_change_gap_m)
    )
    lead = obstacles.lead_row[act]
    blocked = (lead != NONE) & (obstacles.gap[act] < cfg.lane_change_gap_m) & (obstacles.v_lead[act] < 0.5)
    want = eligible & (
        (rng.random(len(act)) < cfg.lane_change_rate_per_s * dt) | (blocked & (rng.random(len(act)) < dt))
    )
    cand, duration = act[want], duration[want]
    if not len(cand):
        return
    left, right = table.left[fleet.path[cand, 0]], table.right[fleet.path[cand, 0]]
    pick_left = np.where((left != NONE) & (right != NONE), rng.random(len(cand)) < 0.5, left != NONE)
    target = np.where(pick_left, left, right)
    ok = target != NONE
    cand, target, pick_left, duration = cand[ok], target[ok], pick_left[ok], duration[ok]
    if not len(cand):
        return
    s_t = fleet.s[cand] * table.length[target] / table.length[fleet.path[cand, 0]]
    go = lane_change_gaps_ok(fleet, table, cfg.lane_change_gap_m, cand, target, s_t)
    cand, target, pick_left, s_t, duration = cand[go], target[go], pick_left[go], s_t[go], duration[go]
    fleet.aux_lane[cand] = fleet.path[cand, 0]
    half = table.half_width
    fleet.lc_d0[cand] = np.where(pick_left, -1.0, 1.0) * (half[fleet.path[cand, 0]] + half[target])
    fleet.path[cand] = fill_path(table, target, rng, turn_weights)
    fleet.s[cand] = s_t
    fleet.lc_total[cand] = duration
    fleet.lc_left[cand] = duration
    fleet.lc_cooldown[cand] = 3.0 * duration
    fleet.grant[cand] = NONE


def step_fleet(
    fleet: Fleet, table: LaneTable, accel: np.ndarray, dt: float, rng: np.random.Generator, turn_weights: np.ndarray
) -> np.ndarray:
    """Integrate every active non-ego row by ``accel``; returns rows to remove (dead ends)."""
    rows = np.flatnonzero(fleet.active)
    rows = rows[rows != EGO]
    fleet.a[rows] = accel[rows]
    v_new, ds = integrate_speed(fleet.v[rows], accel[rows], dt)
    fleet.v[rows] = v_new
    fleet.lc_left[rows] = np.maximum(fleet.lc_left[rows] - dt, 0.0)
    fleet.lc_cooldown[rows] = np.maximum(fleet.lc_cooldown[rows] - dt, 0.0)
    fleet.aux_lane[rows] = np.where(fleet.lc_left[rows] > 0, fleet.aux_lane[rows], NONE)
    return advance(fleet, table, rows, ds, rng, turn_weights)

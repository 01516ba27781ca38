"""The expert ego: IDM longitudinal control, path tracking on the route with a kinematic bicycle.

The obstacle the IDM reacts to (lead vehicle, red light, stop line, crossing pedestrian, a
pick-up stop) is found by the fleet logic (the ego is row 0 of ``Fleet``); this module turns the
commanded acceleration into a human-like motion: reaction delay when pulling away, a jerk limit,
low-pass noise, a steering-rate limit, and smooth lateral offsets (lane changes, pulling over to
the curb). The pose is the rear axle, as nuPlan's ego_pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cafe_ad.geometry import wrap_angle
from cafe_ad.synth.config import ExpertConfig
from cafe_ad.synth.recording import Pacifica
from cafe_ad.synth.tracking import curvature_command, vertex_curvature, vertex_headings
from cafe_ad.synth.traffic.lanegeom import NONE, LaneTable, turn_choice
from cafe_ad.synth.traffic.vehicles import PATH_DEPTH, lane_change_time, quintic

STOPPED_MPS = 0.05  # below this the ego counts as standing (reaction delay applies)
STANDING_OBSTACLE_MPS = 0.3  # an obstacle slower than this is one to stop behind (a lead about to stand)
_PROJECTION_WINDOW_M = 30.0  # search the route this far around the last projection


def firm_stop(
    a_idm: float, v: float, gap: float, v_obstacle: float, min_gap_m: float, finish_speed_mps: float
) -> float:
    """Below ``finish_speed_mps``, braking for a standing obstacle, the constant deceleration
    that stops the ego exactly ``min_gap_m`` before it (in place of the IDM's command).

    The IDM's approach to its standstill gap is exponential (speed proportional to the room
    left), so its braking fades to 0 and its ego crept the last metre of every stop at
    < 0.35 m/s^2; a driver brakes on at a steady rate to a standstill. Once engaged the rate stays
    (it is the kinematic one). An obstacle stands when slower than ``STANDING_OBSTACLE_MPS``.
    """
    room = gap - min_gap_m
    if a_idm >= 0.0 or v <= 0.0 or v >= finish_speed_mps or room <= 0.0 or v_obstacle > STANDING_OBSTACLE_MPS:
        return a_idm
    return -v * v / (2.0 * room)


@dataclass
class Route:
    """The ego's lane path as one polyline: ``lanes`` (indices, in order), vertices ``pts``,
    cumulative arclength ``cum`` and the lane of each vertex ``vlane``; ``lane_start`` (route s
    where each route lane begins)."""

    lanes: list[int] = field(default_factory=list)
    lane_start: list[float] = field(default_factory=list)
    pts: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    cum: np.ndarray = field(default_factory=lambda: np.zeros(0))
    vlane: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    _shape: tuple[np.ndarray, np.ndarray] | None = None  # (heading, curvature) per vertex, built on demand
    _breaks: list[int] = field(default_factory=list)  # first vertex of each piece not joined to the one before

    @property
    def length(self) -> float:
        return float(self.cum[-1]) if len(self.cum) else 0.0

    def append(self, table: LaneTable, lane: int) -> None:
        cl = table.centerline(lane)
        if len(self.pts):
            joined = np.hypot(*(cl[0] - self.pts[-1])) < 1e-6
            cl = cl[1:] if joined else cl
            d = np.hypot(*np.diff(np.vstack([self.pts[-1:], cl]), axis=0).T)
            if not joined:
                # a lane change: the sideways jump to the neighbour lane's start is no route length,
                # so route s - lane_start stays the lane's own arclength (what the fleet is told)
                d[0] = 0.0
                self._breaks.append(len(self.pts))
            new_cum = self.length + np.cumsum(d)
        else:
            d = np.hypot(*np.diff(cl, axis=0).T)
            new_cum = np.concatenate([[0.0], np.cumsum(d)])
        self.lane_start.append(self.length if len(self.pts) else 0.0)
        self.lanes.append(lane)
        self.pts = np.vstack([self.pts, cl])
        self.cum = np.concatenate([self.cum, new_cum])
        self.vlane = np.concatenate([self.vlane, np.full(len(cl), lane, np.int64)])
        self._shape = None

    def curve_speed(self, s: float, max_lat_accel: float, decel: float, horizon_m: float) -> float:
        """The highest speed at ``s`` from which every curve of the next ``horizon_m`` is reached at
        a lateral acceleration of at most ``max_lat_accel`` (braking at ``decel`` before it)."""
        self.shape_at(s)
        _, k = self._shape
        ahead = (self.cum >= s) & (self.cum <= s + horizon_m)
        if not ahead.any():
            return float("inf")
        v_curve = np.sqrt(max_lat_accel / np.maximum(np.abs(k[ahead]), 1e-6))
        return float(np.sqrt(v_curve**2 + 2.0 * decel * (self.cum[ahead] - s)).min())

    def shape_at(self, s: float) -> tuple[float, float]:
        """(heading rad, curvature 1/m) of the route at arclength ``s``."""
        if self._shape is None:  # per joined piece (no heading spike across a lane-change jump)
            cuts = [0, *self._breaks, len(self.pts)]
            h = [vertex_headings(self.pts[a:b]) for a, b in zip(cuts[:-1], cuts[1:])]
            k = [vertex_curvature(hh, self.cum[a:b]) for hh, a, b in zip(h, cuts[:-1], cuts[1:])]
            self._shape = (np.concatenate(h), np.concatenate(k))
        h, k = self._shape
        s = float(np.clip(s, 0.0, self.length))
        return float(np.interp(s, self.cum, h)), float(np.interp(s, self.cum, k))

    def point(self, s: float) -> np.ndarray:
        s = float(np.clip(s, 0.0, self.length))
        return np.array([np.interp(s, self.cum, self.pts[:, 0]), np.interp(s, self.cum, self.pts[:, 1])])

    def project(self, xy: np.ndarray, s_hint: float) -> tuple[float, float, int]:
        """(s, signed lateral (+left), route lane position) of ``xy`` near route arclength ``s_hint``."""
        lo = max(int(np.searchsorted(self.cum, s_hint - _PROJECTION_WINDOW_M)) - 1, 0)
        hi = min(int(np.searchsorted(self.cum, s_hint + _PROJECTION_WINDOW_M)) + 1, len(self.cum) - 1)
        a, b = self.pts[lo:hi], self.pts[lo + 1 : hi + 1]
        ab = b - a
        l2 = np.maximum((ab**2).sum(1), 1e-12)
        t = np.clip(((xy - a) * ab).sum(1) / l2, 0.0, 1.0)
        foot = a + t[:, None] * ab
        d = np.hypot(*(xy - foot).T)
        # never onto the sideways jump into a lane-change target (no route length, not a path): an
        # ego beside the target lane's start stands on it and read no offset at all
        d = np.where(self.cum[lo + 1 : hi + 1] - self.cum[lo:hi] > 0.0, d, np.inf)
        i = int(np.argmin(d))
        cross = ab[i, 0] * (xy[1] - a[i, 1]) - ab[i, 1] * (xy[0] - a[i, 0])
        s = float(self.cum[lo + i] + t[i] * (self.cum[lo + i + 1] - self.cum[lo + i]))  # 0 across a jump
        pos = int(np.searchsorted(np.asarray(self.lane_start), s, side="right") - 1)
        return s, float(cross / np.sqrt(l2[i])), pos


@dataclass
class ExpertState:
    """Ego motion state: rear-axle pose, speed m/s, acceleration m/s², steering angle rad,
    yaw rate rad/s, route arclength of the rear axle, lateral offset plan (lane change / curb)."""

    x: float
    y: float
    heading: float
    v: float
    a: float = 0.0
    steer: float = 0.0
    yaw_rate: float = 0.0
    s: float = 0.0
    noise: float = 0.0
    standing_s: float = 0.0
    offset_from: float = 0.0
    offset_to: float = 0.0
    offset_t: float = 0.0
    offset_total: float = 1.0


class Expert:
    """Drives the ego along its route; ``command`` and ``step`` are called once per frame."""

    def __init__(
        self, table: LaneTable, cfg: ExpertConfig, rng: np.random.Generator, start_lane: int, turn_weights: np.ndarray
    ):
        self.table, self.cfg, self.rng = table, cfg, rng
        self.turn_weights = turn_weights
        self.lane_bonus: np.ndarray | None = None  # (L,) route-choice multiplier per lane, or None
        self.route = Route()
        self.route.append(table, start_lane)
        self.extend()
        x, y = self.route.pts[0]
        d = self.route.pts[1] - self.route.pts[0]
        self.state = ExpertState(x=float(x), y=float(y), heading=float(np.arctan2(d[1], d[0])), v=0.0)
        self.reaction = float(rng.uniform(*cfg.reaction_s))
        self.lane_pos = 0
        self.lc_origin = NONE  # lane left by the lane change in progress (the fleet's aux_lane)
        self.lc_left = 0.0  # s of that lane change still to go
        self.lc_total = cfg.lane_change_duration_s  # s the lane change in progress (or the last) takes
        self.lc_cooldown = 0.0  # s until the next discretionary lane change may start

    # -- route -------------------------------------------------------------------------------
    def extend(self) -> None:
        """Append random successor lanes until the route reaches route_horizon_m ahead; a lane
        whose ``lane_bonus`` is > 1 (arterials while cruising) is that much more likely."""
        while self.route.length - self.state_s() < self.cfg.route_horizon_m:
            last = self.route.lanes[-1]
            succ = self.table.succ[last]
            w = self.turn_weights
            if self.lane_bonus is not None and (succ != NONE).sum() > 1:
                ok = succ != NONE
                p = np.where(ok, w[self.table.turn[np.maximum(succ, 0)]] * self.lane_bonus[np.maximum(succ, 0)], 0.0)
                nxt = int(succ[self.rng.choice(len(succ), p=p / p.sum())]) if p.sum() > 0 else NONE
            else:
                nxt = turn_choice(self.table, succ[None, :], w, self.rng.random(1))[0]
            if nxt == NONE:
                break
            self.route.append(self.table, int(nxt))

    def replan_position(self) -> int:
        """The first route position after the ego's current lane and its next connector: the
        route may be changed from there on without touching a connector the ego may hold."""
        q = self.lane_pos + 1
        while q < len(self.route.lanes) - 1 and self.table.is_connector[self.route.lanes[q]]:
            q += 1
        return min(q, len(self.route.lanes) - 1)

    def reroute(self, q: int, lanes: list[int] | None = None) -> None:
        """Keep the route up to position ``q`` (included), then drive ``lanes`` (a successor path
        starting at route lane ``q``, which it repeats) or random successors (``extend``)."""
        keep = self.route.lanes[: q + 1]
        self.route = Route()
        for lane in keep + list(lanes[1:] if lanes else []):
            self.route.append(self.table, lane)
        self.extend()

    def state_s(self) -> float:
        return self.state.s if hasattr(self, "state") else 0.0

    def lane(self) -> int:
        return self.route.lanes[self.lane_pos]

    def path(self) -> np.ndarray:
        """(K,) the fleet path of the ego: its route lanes from the current one."""
        p = np.full(PATH_DEPTH, NONE, np.int64)
        ahead = self.route.lanes[self.lane_pos : self.lane_pos + PATH_DEPTH]
        p[: len(ahead)] = ahead
        return p

    def center_s_on_lane(self) -> float:
        """Arclength of the box centre along the current lane (the fleet's ``s``)."""
        return self.state.s + Pacifica.REAR_AXLE_TO_CENTER - self.route.lane_start[self.lane_pos]

    def distance_to_lane_end(self) -> float:
        return self.route.lane_start[self.lane_pos] + self.table.length[self.lane()] - self.state.s

    def lane_change_time(self, width_m: float) -> float:
        """Duration (s) of a lane change by ``width_m`` at the current speed: the shortest
        (``lane_change_duration_s``), or longer where the quintic offset's steepest slope,
        15/8 width / (v T), would exceed ``lane_change_max_heading_rad``."""
        cfg = self.cfg
        return float(
            lane_change_time(
                np.array(width_m), np.array(self.state.v), cfg.lane_change_duration_s, cfg.lane_change_max_heading_rad
            )
        )

    def change_lane(self, target: int) -> None:
        """Re-route from the neighbour lane ``target``; the lateral offset decays over the lane-change time."""
        self.lc_origin = self.lane()
        self.lc_cooldown = self.cfg.lane_change_cooldown_s
        keep = self.route.lanes[: self.lane_pos]
        old = self.route
        self.route = Route()
        for lane in keep:
            self.route.append(self.table, lane)
        self.route.append(self.table, target)
        self.lane_pos = len(keep)
        self.extend()
        # the offset to the target lane from its own centerline: the route's projection can snap to
        # the sideways jump into the target lane near its start (an offset of -1.0 m for a real -3.5 m
        # once saturated the steering into a growing weave across the road)
        along = self.state.s - old.lane_start[min(self.lane_pos, len(old.lane_start) - 1)]
        alone = Route()
        alone.append(self.table, target)
        s_lane, lat, _ = alone.project(np.array([self.state.x, self.state.y]), along)
        self.state.s = self.route.lane_start[self.lane_pos] + s_lane
        self.lc_total = self.lc_left = self.lane_change_time(abs(lat))
        self.set_offset(0.0, self.lc_total, start=lat)

    def set_offset(self, target: float, duration: float, start: float | None = None) -> None:
        """Blend the lateral offset from its current value (or ``start``) to ``target`` over ``duration`` s."""
        cur = self.offset() if start is None else start
        st = self.state
        st.offset_from, st.offset_to, st.offset_t, st.offset_total = cur, target, 0.0, max(duration, 1e-3)

    def offset(self) -> float:
        st = self.state
        return st.offset_from + (st.offset_to - st.offset_from) * float(
            quintic(np.array(st.offset_t / st.offset_total))
        )

    # -- control -----------------------------------------------------------------------------
    def command(self, a_idm: float, dt: float) -> float:
        """Human-like acceleration from the IDM command: reaction delay, noise, jerk limit."""
        cfg, st = self.cfg, self.state
        if st.v < STOPPED_MPS:
            st.standing_s += dt
            if a_idm > 0 and st.standing_s < self.reaction:
                a_idm = 0.0
        else:
            if st.standing_s > 0:
                self.reaction = float(self.rng.uniform(*cfg.reaction_s))
            st.standing_s = 0.0
        # Ornstein-Uhlenbeck noise: correlated over accel_noise_tau_s, std accel_noise_std
        k = dt / cfg.accel_noise_tau_s
        st.noise += -k * st.noise + cfg.accel_noise_std * np.sqrt(2 * k) * self.rng.standard_normal()
        target = a_idm + (st.noise if st.v > 1.0 and a_idm > -cfg.idm.comfort_decel else 0.0)
        # jerk limit, except when braking harder is needed (safety first)
        da = np.clip(target - st.a, -cfg.max_jerk * dt, cfg.max_jerk * dt)
        a = st.a + da if target > -cfg.idm.comfort_decel else min(st.a + da, target)
        return float(np.clip(a, -cfg.idm.max_decel, cfg.idm.max_accel))

    def step(self, a: float, dt: float) -> None:
        """Integrate speed and the kinematic bicycle (rear axle) under the path-tracking law
        (``tracking``: curvature feedforward, critically damped feedback on the offset line)."""
        cfg, st = self.cfg, self.state
        v_new = max(st.v + a * dt, 0.0)
        st.a = (v_new - st.v) / dt
        v_mid = 0.5 * (st.v + v_new)
        _, lat, _ = self.route.project(np.array([st.x, st.y]), st.s)
        path_heading, kappa_ref = self.route.shape_at(st.s)
        settle = max(cfg.track_settle_min_m, cfg.track_settle_s * v_mid)
        kappa = curvature_command(lat - self.offset(), wrap_angle(st.heading - path_heading), kappa_ref, settle)
        steer = float(np.clip(np.arctan(Pacifica.WHEEL_BASE * kappa), -cfg.max_steer_rad, cfg.max_steer_rad))
        st.steer += float(np.clip(steer - st.steer, -cfg.max_steer_rate * dt, cfg.max_steer_rate * dt))
        st.yaw_rate = v_mid * np.tan(st.steer) / Pacifica.WHEEL_BASE
        h_mid = st.heading + 0.5 * st.yaw_rate * dt
        st.x += v_mid * np.cos(h_mid) * dt
        st.y += v_mid * np.sin(h_mid) * dt
        st.heading = float(np.angle(np.exp(1j * (st.heading + st.yaw_rate * dt))))
        st.v = v_new
        st.offset_t = min(st.offset_t + dt, st.offset_total)
        self.lc_left, self.lc_cooldown = max(self.lc_left - dt, 0.0), max(self.lc_cooldown - dt, 0.0)
        if self.lc_left <= 0.0:
            self.lc_origin = NONE
        st.s, _, self.lane_pos = self.route.project(np.array([st.x, st.y]), st.s)
        self.extend()

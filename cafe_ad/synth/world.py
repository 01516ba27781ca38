"""Step the whole world at 20 Hz around the expert ego and record it as a ``Recording``.

Agents live only near the ego (``spawn_radius_m``): vehicles and cyclists are spawned on lanes in
range and removed when they fall out of it, curb objects are created the first time a lane comes
into range, pedestrians walk the curbs and cross at crosswalks. Every frame is vectorized over
agents; only rare events (spawns, grants, episode set-ups) loop in Python.
"""

from __future__ import annotations

import numpy as np

from cafe_ad.constants import US_PER_S
from cafe_ad.synth.config import WorldSimConfig
from cafe_ad.synth.episodes import EPISODE_NAMES, Episode, EpisodeKind, schedule
from cafe_ad.synth.expert import Expert, firm_stop
from cafe_ad.synth.lights import SignalTable
from cafe_ad.synth.recording import (
    DT_S,
    NO_LANE,
    AgentTracks,
    Category,
    EgoTrack,
    Pacifica,
    Recording,
    Scenes,
    SignalStates,
)
from cafe_ad.synth.roadnet import RoadNetwork
from cafe_ad.synth.scene_routes import extend_route
from cafe_ad.synth.traffic.idm import idm_accel
from cafe_ad.synth.traffic.lanegeom import NONE, LaneTable, arterial_lanes, nearest_lane_path
from cafe_ad.synth.traffic.pedestrians import (
    Crosswalks,
    Pedestrians,
    PedState,
    crosswalk_clear,
    crosswalk_obstacles,
    step_pedestrians,
)
from cafe_ad.synth.traffic.statics import StaticStore, construction_zone, curb_objects
from cafe_ad.synth.traffic.vehicles import (
    EGO,
    PATH_DEPTH,
    Fleet,
    RightOfWay,
    desired_speed,
    fill_path,
    find_obstacles,
    lane_change_gaps_ok,
    start_lane_changes,
    step_fleet,
)

PED_CAPACITY = 64


class TownContext:
    """Per-town precomputation shared by every log of a town (lane table, signals, crosswalks)."""

    def __init__(self, net: RoadNetwork, cfg: WorldSimConfig):
        self.net = net
        self.table = LaneTable.from_network(net)
        self.signals = SignalTable.from_network(net)
        self.signal_lane = (
            self.table.index_of(self.signals.connector_ids)
            if len(self.signals.connector_ids)
            else np.zeros(0, np.int64)
        )
        self.crosswalks = Crosswalks.from_network(net, self.table)
        ic = cfg.traffic.intersections
        self.right_of_way = RightOfWay(self.table, ic, ic.conflict_distance_m)
        pudo = net.areas.get("pudo", [])
        self.pudo = [a.polygon for a in pudo]
        self.pudo_lane, self.pudo_range = pudo_lane_ranges(self.table, self.pudo)
        self.arterial = arterial_lanes(self.table)


def pudo_lane_ranges(table: LaneTable, polygons: list) -> tuple[np.ndarray, np.ndarray]:
    """(L,) bool lanes (not connectors) whose centerline runs through a PUDO polygon, and (L, 2)
    the arclength range (m) of the centerline inside it (NaN elsewhere)."""
    import shapely

    mask, rng = np.zeros(table.num_lanes, bool), np.full((table.num_lanes, 2), np.nan)
    if not polygons:
        return mask, rng
    inside = np.zeros(len(table.pts), bool)
    for poly in polygons:
        inside |= shapely.contains_xy(poly, table.pts[:, 0], table.pts[:, 1])
    for lane in np.flatnonzero(~table.is_connector):
        sl = slice(table.first[lane], table.last[lane] + 1)
        hit = np.flatnonzero(inside[sl])
        if len(hit) > 1:
            s = table.key[sl] - table.base[lane]
            mask[lane], rng[lane] = True, (s[hit[0]], s[hit[-1]])
    return mask, rng


class World:
    """One drive: ``run()`` simulates ``duration_s`` seconds and returns the Recording."""

    def __init__(
        self,
        ctx: TownContext,
        cfg: WorldSimConfig,
        rng: np.random.Generator,
        duration_s: float,
        log_name: str,
        vehicle_name: str,
        start_time_us: int,
    ):
        self.ctx, self.cfg, self.rng = ctx, cfg, rng
        self.table = ctx.table
        tc = cfg.traffic
        self.n_frames = int(round(duration_s / DT_S))
        self.meta = (log_name, vehicle_name, start_time_us)
        self.turn_w = np.asarray(tc.vehicles.turn_weights, dtype=np.float64)
        self.fleet = Fleet.empty(tc.max_vehicles + 1)
        self.fleet.set_idm(np.arange(1, tc.max_vehicles + 1), tc.idm)
        self.fleet.set_idm(np.array([EGO]), cfg.expert.idm)
        self.peds = Pedestrians.empty(PED_CAPACITY)
        self.statics = StaticStore()
        self.visited = np.zeros(self.table.num_lanes, bool)
        self.light_t0 = float(rng.uniform(*tc.signal_clock_start_s))
        start = self._start_lane()
        self.expert = Expert(self.table, cfg.expert, rng, start, np.asarray(cfg.expert.turn_weights, np.float64))
        f = self.fleet
        f.active[EGO], f.length[EGO], f.width[EGO], f.height[EGO] = (
            True,
            Pacifica.LENGTH,
            Pacifica.WIDTH,
            Pacifica.HEIGHT,
        )
        self.episodes = schedule(cfg.episodes, duration_s, rng)
        self.episode: Episode = self.episodes[0]
        self.ep_index = -1
        self.pudo_stop: tuple[int, float] | None = None  # (route lane position, lane s)
        self.pudo_wait = 0.0
        self.stop_events: list[tuple[int, int, float, float]] = []  # (frame, kind, x, y): dwell starts
        self.frame = 0
        self.dwelling = False
        self.bus_pending = False  # a long_vehicle episode waits for a gap to place its bus
        self.stop_kind = EpisodeKind.WAITING
        self.n_tracks = 0
        self.meta_rows: list[tuple] = []  # (category, w, l, h, parked, long, static) per track
        self.frames: list[tuple] = []

    # -- set-up ------------------------------------------------------------------------------
    def _start_lane(self) -> int:
        t = self.table
        ok = np.flatnonzero(~t.is_connector & (t.length > self.cfg.expert.start_lane_min_length_m))
        return int(self.rng.choice(ok if len(ok) else np.flatnonzero(~t.is_connector)))

    def _new_tracks(self, n: int, category, w, l, h, parked, long_, static) -> np.ndarray:
        ids = np.arange(self.n_tracks, self.n_tracks + n, dtype=np.int64)
        self.n_tracks += n
        for row in zip(
            np.broadcast_to(category, n),
            np.broadcast_to(w, n),
            np.broadcast_to(l, n),
            np.broadcast_to(h, n),
            np.broadcast_to(parked, n),
            np.broadcast_to(long_, n),
            np.broadcast_to(static, n),
        ):
            self.meta_rows.append(row)
        return ids

    def spawn_vehicles(
        self,
        lanes: np.ndarray,
        s: np.ndarray,
        long_: np.ndarray,
        bike: np.ndarray,
        v_factor: np.ndarray,
        paths: np.ndarray | None = None,
    ) -> int:
        """Add road users at (lane, s), with a speed safe for the gap ahead; skip where full (the
        number added is returned). ``paths`` (n, PATH_DEPTH), starting with ``lanes``, replaces
        their random lane paths."""
        tc, f = self.cfg.traffic, self.fleet
        rows = f.free_rows(len(lanes))
        n = len(rows)
        lanes, s, long_, bike, v_factor = lanes[:n], s[:n], long_[:n], bike[:n], v_factor[:n]
        if paths is None:
            paths = fill_path(self.table, lanes, self.rng, self.turn_w)
        paths = paths[:n]
        vc, cc = tc.vehicles, tc.cyclists
        length = np.where(long_, self.rng.uniform(*vc.long_length_m, n), self.rng.uniform(*vc.car_length_m, n))
        length = np.where(bike, cc.size_m[1], length)
        width = np.where(long_, vc.long_width_m, np.where(bike, cc.size_m[0], self.rng.uniform(*vc.car_width_m, n)))
        height = np.where(long_, vc.long_height_m, np.where(bike, cc.size_m[2], self.rng.uniform(*vc.car_height_m, n)))
        # reject spawns that would stand in anyone's way: a road user (the ego included) whose centre
        # lies in the new vehicle's lane corridor closer than the two half lengths plus the gap, on
        # whatever lane it is (one that just entered the next connector still reaches back)
        act = np.flatnonzero(f.active)
        ox, oy, _ = self.table.pose(f.path[act, 0], f.s[act], f.lateral()[act])
        ox[act == EGO], oy[act == EGO] = self._ego_center()
        o_half = 0.5 * f.length[act]
        x, y, h = self.table.pose(lanes, s)
        # ... nor past the point where it could still stand before a junction's entry
        succ = self.table.succ[lanes]
        ends_at_junction = ((succ != NONE) & self.table.is_connector[np.maximum(succ, 0)]).any(axis=1)
        room = self.table.length[lanes] - tc.intersections.stop_margin_m - tc.idm.min_gap_m - (s + 0.5 * length)
        keep = ~ends_at_junction | (room > 0.0)
        for i in np.flatnonzero(keep):
            dx, dy = ox - x[i], oy - y[i]
            lon = np.abs(dx * np.cos(h[i]) + dy * np.sin(h[i]))
            lat = np.abs(-dx * np.sin(h[i]) + dy * np.cos(h[i]))
            near = (lat < self.table.half_width[lanes[i]]) & (
                lon - o_half - 0.5 * length[i] < tc.vehicles.lane_change_gap_m
            )
            if near.any():
                keep[i] = False
                continue
            ox, oy, o_half = np.append(ox, x[i]), np.append(oy, y[i]), np.append(o_half, 0.5 * length[i])
        rows, lanes, paths, s, length, width, height = (
            rows[keep],
            lanes[keep],
            paths[keep],
            s[keep],
            length[keep],
            width[keep],
            height[keep],
        )
        long_, bike, v_factor = long_[keep], bike[keep], v_factor[keep]
        if not len(rows):
            return 0
        f.active[rows], f.is_bike[rows] = True, bike
        f.length[rows], f.width[rows], f.height[rows] = length, width, height
        f.path[rows] = paths
        f.s[rows], f.a[rows] = s, 0.0
        f.v_factor[rows] = v_factor
        f.edge_lat[rows] = np.where(bike, self.table.curb_sign * cc.edge_offset_m, 0.0)
        f.lc_left[rows], f.aux_lane[rows], f.grant[rows], f.prev_conn[rows] = 0.0, NONE, NONE, NONE
        f.stop_clock[rows], f.lc_cooldown[rows] = 0.0, 0.0
        # a new vehicle holds no connector grant yet: it must be able to stop before the next one's
        # entry (a vehicle spawned at speed just before a red light ran it into the crossing traffic)
        nxt = f.path[rows, 1]
        at_conn = (nxt != NONE) & self.table.is_connector[np.maximum(nxt, 0)]
        stop_s = np.maximum(self.table.length[lanes] - tc.intersections.stop_margin_m, 0.0)
        obs = find_obstacles(f, self.table, rows[at_conn], lanes[at_conn], stop_s[at_conn])
        v0 = np.sqrt(np.maximum(obs.gap[rows] - tc.idm.min_gap_m, 0.0) * tc.idm.comfort_decel)
        f.v[rows] = np.minimum(v0, v_factor * self.table.speed_limit[lanes] * self.episode.cfg.traffic_speed_factor)
        f.track[rows] = self._new_tracks(
            len(rows), np.where(bike, Category.BICYCLE, Category.VEHICLE), width, length, height, False, long_, False
        )
        return len(rows)

    def _ego_center(self) -> tuple[float, float]:
        st, c = self.expert.state, Pacifica.REAR_AXLE_TO_CENTER
        return st.x + c * np.cos(st.heading), st.y + c * np.sin(st.heading)

    def populate(self, first: bool) -> None:
        """Top up vehicles, curb objects and walking pedestrians on lanes near the ego."""
        tc, ep, t, rng = self.cfg.traffic, self.episode.cfg, self.table, self.rng
        ego = np.array([self.expert.state.x, self.expert.state.y])
        near = t.near_lanes(ego, tc.spawn_radius_m)
        for lane in near[~self.visited[near]]:
            if t.is_outer[lane]:
                batch = curb_objects(t, int(lane), rng, tc.vehicles, tc.statics, tc.parked_per_100m * ep.parked_factor)
                n = len(batch.x)
                if n:
                    first_track = self.n_tracks
                    self._new_tracks(
                        n, batch.category, batch.width, batch.length, batch.height, batch.is_parked, False, True
                    )
                    self.statics.add(batch, first_track)
        self.visited[near] = True
        lanes = near[~t.is_connector[near]]
        if not len(lanes):
            return
        count = np.bincount(self.fleet.path[self.fleet.active, 0], minlength=t.num_lanes)[lanes]
        want = rng.poisson(tc.vehicles_per_100m * ep.traffic_factor * t.length[lanes] / 100.0)
        deficit = np.clip(want - count, 0, None)
        lane_rep = np.repeat(lanes, deficit)
        if len(lane_rep):
            s = rng.uniform(0, 1, len(lane_rep)) * t.length[lane_rep]
            x, y, _ = t.pose(lane_rep, s)
            far = np.hypot(x - ego[0], y - ego[1])
            ok = (far < tc.spawn_radius_m) & (first | (far > tc.spawn_min_distance_m))
            lane_rep, s = lane_rep[ok], s[ok]
            n = len(lane_rep)
            bike = (rng.random(n) < tc.cyclists.fraction) & t.is_outer[lane_rep]
            long_ = (rng.random(n) < tc.vehicles.long_fraction) & ~bike
            vf = np.where(
                bike,
                rng.uniform(*tc.cyclists.speed_mps, n) / np.maximum(t.speed_limit[lane_rep], 1.0),
                rng.uniform(*tc.vehicles.speed_factor, n),
            )
            self.spawn_vehicles(lane_rep, s, long_, bike, vf)
        self._spawn_walkers(lanes[t.is_outer[lanes]], ep.pedestrian_factor)
        self._spawn_crossers(ego, ep.pedestrian_factor)

    def _spawn_walkers(self, outer: np.ndarray, factor: float) -> None:
        pc, p, t, rng = self.cfg.traffic.pedestrians, self.peds, self.table, self.rng
        walking = p.active & (p.state == PedState.WALKING)
        have = np.bincount(p.lane[walking], minlength=t.num_lanes)[outer] if len(outer) else np.zeros(0, np.int64)
        want = rng.poisson(pc.walkway_per_100m * factor * t.length[outer] / 100.0) if len(outer) else have
        lanes = np.repeat(outer, np.clip(want - have, 0, None))
        rows = p.free_rows(len(lanes))
        lanes = lanes[: len(rows)]
        if not len(rows):
            return
        n = len(rows)
        p.active[rows], p.state[rows] = True, PedState.WALKING
        p.lane[rows], p.s[rows] = lanes, rng.uniform(0, 1, n) * t.length[lanes]
        p.direction[rows] = np.where(rng.random(n) < 0.5, 1.0, -1.0)
        p.lat[rows] = t.curb_sign * (t.half_width[lanes] + pc.curb_offset_m + rng.uniform(0, 1.0, n))
        p.speed[rows] = rng.uniform(*pc.speed_mps, n)
        w, l, h = pc.size_m
        p.track[rows] = self._new_tracks(n, Category.PEDESTRIAN, w, l, h, False, False, False)

    def _spawn_crossers(self, ego: np.ndarray, factor: float, force_cw: int | None = None, count: int = 1) -> None:
        pc, p, cw, rng = self.cfg.traffic.pedestrians, self.peds, self.ctx.crosswalks, self.rng
        if not len(cw.a):
            return
        if force_cw is None:
            mid = 0.5 * (cw.a + cw.b)
            near = np.flatnonzero(np.hypot(*(mid - ego).T) < self.cfg.traffic.spawn_radius_m)
            near = near[rng.random(len(near)) < pc.crossing_rate_per_s * factor * self.cfg.traffic.spawn_interval_s]
        else:
            near = np.full(count, force_cw)
        rows = p.free_rows(len(near))
        near = near[: len(rows)]
        n = len(rows)
        if not n:
            return
        flip = rng.random(n) < 0.5
        p.active[rows], p.state[rows], p.cw[rows], p.u[rows] = True, PedState.WAITING, near, 0.0
        p.start[rows] = np.where(flip[:, None], cw.b[near], cw.a[near])
        p.end[rows] = np.where(flip[:, None], cw.a[near], cw.b[near])
        p.speed[rows] = rng.uniform(*pc.speed_mps, n)
        p.lane[rows] = NONE
        w, l, h = pc.size_m
        p.track[rows] = self._new_tracks(n, Category.PEDESTRIAN, w, l, h, False, False, False)

    # -- episodes ----------------------------------------------------------------------------
    def _route_point_ahead(self, need_outer: bool) -> tuple[int, float] | None:
        """(route lane position, lane s) of a point ``expert.script_ahead_m`` ahead on a (outer) lane."""
        ex, t = self.expert, self.table
        lo, hi = self.cfg.expert.script_ahead_m
        after, before = self.cfg.expert.script_lane_margins_m
        target = ex.state.s + self.rng.uniform(lo, hi)
        for pos in range(ex.lane_pos, len(ex.route.lanes)):
            lane = ex.route.lanes[pos]
            start = ex.route.lane_start[pos]
            end = start + t.length[lane]
            if t.is_connector[lane] or (need_outer and not t.is_outer[lane]) or end < ex.state.s + lo:
                continue
            s = min(max(target, start + after, ex.state.s + lo), end - before)
            if s > start:
                return pos, s - start
        return None

    def _set_stop(self, kind: EpisodeKind, stop: tuple[int, float] | None, dwell_s: tuple[float, float]) -> None:
        if stop is None:
            return  # none in reach (an earlier stop not reached yet stays)
        self.pudo_stop, self.stop_kind, self.dwelling = stop, kind, False
        self.pudo_wait = float(self.rng.uniform(*dwell_s))

    def _pudo_stop_ahead(self) -> tuple[int, float] | None:
        """(route position, lane s) of a stop inside the nearest PUDO zone ahead; the route is
        changed to reach it (None when no zone lies within the search distance)."""
        ex, t, ctx, cfg = self.expert, self.table, self.ctx, self.cfg.expert
        half = 0.5 * Pacifica.LENGTH
        q = ex.replan_position()
        found = None
        for pos in range(ex.lane_pos, q + 1):  # a zone on the lanes already committed to
            lane = ex.route.lanes[pos]
            if (
                ctx.pudo_lane[lane]
                and ex.route.lane_start[pos] + ctx.pudo_range[lane, 1] > ex.state.s + cfg.pudo_min_ahead_m
            ):
                found = pos
                break
        if found is None:
            path = nearest_lane_path(t, ex.route.lanes[q], ctx.pudo_lane, cfg.pudo_search_m)
            if path is None:
                return None
            ex.reroute(q, path)
            found = q + len(path) - 1
        lane = ex.route.lanes[found]
        s0, s1 = ctx.pudo_range[lane]
        gap = self.cfg.expert.idm.min_gap_m  # the IDM stops its bumper this far before the stop point
        lo = max(s0 + half + gap + 1.0, ex.state.s + cfg.pudo_min_ahead_m - ex.route.lane_start[found])
        hi = s1 + gap - half - 1.0
        if hi <= lo:
            return None
        # the stop point is where the box front would touch; the centre comes to rest ``gap`` before it
        return found, float(self.rng.uniform(lo, hi)) - half

    def start_episode(self, ep: Episode) -> None:
        self.episode = ep
        k, ex, t, rng = ep.kind, self.expert, self.table, self.rng
        lo, hi = self.cfg.expert.speed_factor
        self.fleet.v_factor[EGO] = rng.uniform(lo, hi)
        ex.lane_bonus = None
        self.bus_pending = k == EpisodeKind.LONG_VEHICLE  # placed at the next spawn time with a gap for it
        if k in (EpisodeKind.CRUISE, EpisodeKind.PICKUP_DROPOFF):  # seek the arterials (fast; PUDO zones)
            ex.lane_bonus = np.where(self.ctx.arterial, self.cfg.expert.cruise_arterial_bonus, 1.0)
            if self.pudo_stop is None:  # a pending stop keeps its route
                ex.reroute(ex.replan_position())
        if k == EpisodeKind.PICKUP_DROPOFF:
            self._set_stop(k, self._pudo_stop_ahead(), self.cfg.expert.pudo_dwell_s)
        elif k == EpisodeKind.WAITING:
            self._set_stop(k, self._route_point_ahead(need_outer=True), self.cfg.expert.waiting_dwell_s)
        elif k == EpisodeKind.CONSTRUCTION:
            pt = self._route_point_ahead(need_outer=True)
            if pt:
                batch = construction_zone(t, ex.route.lanes[pt[0]], pt[1], rng, self.cfg.traffic.statics)
                first = self.n_tracks
                self._new_tracks(
                    len(batch.x), batch.category, batch.width, batch.length, batch.height, False, False, True
                )
                self.statics.add(batch, first)
        elif k == EpisodeKind.CROSSING_PEDESTRIANS:
            cw = self.ctx.crosswalks
            ahead = set(ex.route.lanes[ex.lane_pos + 1 : ex.lane_pos + 6])
            hits = [int(c) for c, l in zip(cw.pair_cw, cw.pair_lane) if int(l) in ahead]
            if hits:
                self._spawn_crossers(np.zeros(2), 1.0, force_cw=hits[0], count=int(rng.integers(1, 4)))
        elif k == EpisodeKind.LANE_CHANGE:
            self._ego_lane_change(forced=True)

    def _spawn_scripted_long(self) -> bool:
        """The long_vehicle episode's bus at a route point ahead, crawling along the ego's route
        (so the ego stays behind it), then its own way; False when none is in reach or it does not
        fit there (a queue)."""
        ex = self.expert
        pt = self._route_point_ahead(need_outer=False)
        if pt is None:
            return False
        route = ex.route.lanes[pt[0] : pt[0] + PATH_DEPTH]
        tail = fill_path(self.table, np.array(route[-1:], np.int64), self.rng, self.turn_w)[0]
        path = np.concatenate([np.array(route[:-1], np.int64), tail])[None, :PATH_DEPTH]
        added = self.spawn_vehicles(
            path[:, 0],
            np.array([pt[1]]),
            np.array([True]),
            np.array([False]),
            np.array([self.cfg.traffic.vehicles.scripted_long_speed_factor]),
            path,
        )
        return added > 0

    def _ego_lane_change(self, forced: bool = False) -> None:
        """Start a lane change of the ego to a neighbour lane: at the lane_change episode's start
        (``forced``) or at random (``expert.lane_change_rate_per_s``), when the lane is long enough
        ahead, the ego drives, has no stop to make, and the target lane's gaps are accepted by the
        background's rule (``vehicles.lane_change_gaps_ok``)."""
        ex, t, cfg, f = self.expert, self.table, self.cfg.expert, self.fleet
        lane = ex.lane()
        if ex.lc_left > 0 or t.is_connector[lane] or self.pudo_stop is not None:
            return
        if not forced and self.episode.kind == EpisodeKind.LONG_VEHICLE:
            return  # the episode is following the bus: no overtaking it
        if not forced and (
            ex.lc_cooldown > 0
            or ex.state.v < cfg.lane_change_min_speed_mps
            or self.rng.random() >= cfg.lane_change_rate_per_s * DT_S
        ):
            return
        if ex.state.s - ex.route.lane_start[ex.lane_pos] < cfg.lane_change_min_lane_s_m:
            return  # beside the target lane's very start the ego would track the lane it came from
        sides = [int(n) for n in (t.left[lane], t.right[lane]) if n != NONE]
        gap = self.cfg.traffic.vehicles.lane_change_gap_m
        if (
            not sides
            or ex.distance_to_lane_end()
            < ex.state.v * ex.lane_change_time(2.0 * float(t.half_width[lane])) + gap + Pacifica.LENGTH
        ):
            return
        target = sides[int(self.rng.integers(len(sides)))]
        s_t = f.s[EGO] * t.length[target] / t.length[lane]
        if lane_change_gaps_ok(f, t, gap, np.array([EGO]), np.array([target]), np.array([s_t]))[0]:
            ex.change_lane(target)

    # -- stepping ----------------------------------------------------------------------------
    def _ego_stop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ego's own standing obstacle: its pick-up / waiting stop point, if any."""
        ex = self.expert
        if self.pudo_stop is None:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
        pos, s = self.pudo_stop
        if pos < ex.lane_pos or pos >= len(ex.route.lanes):
            self.pudo_stop = None
            return self._ego_stop()
        remaining = ex.route.lane_start[pos] + s - ex.state.s
        cfg = self.cfg.expert
        if remaining < cfg.pullover_start_m and ex.state.offset_to == 0.0 and ex.state.v > 0.5:
            ex.set_offset(self.table.curb_sign * cfg.pudo_offset_m, cfg.pullover_s)
        if ex.state.v < 0.05 and remaining < cfg.stop_reached_m:
            if not self.dwelling:
                self.dwelling = True
                c = Pacifica.REAR_AXLE_TO_CENTER
                self.stop_events.append(
                    (
                        self.frame,
                        int(self.stop_kind),
                        ex.state.x + c * np.cos(ex.state.heading),
                        ex.state.y + c * np.sin(ex.state.heading),
                    )
                )
            self.pudo_wait -= DT_S
            if self.pudo_wait <= 0:
                self.pudo_stop = None
                ex.set_offset(0.0, cfg.pullover_s)
                return self._ego_stop()
        return np.array([EGO]), np.array([ex.route.lanes[pos]]), np.array([s + 0.5 * Pacifica.LENGTH])

    def _ego_reservations(self, prev_lane: int) -> None:
        """Keep the ego's connector bookkeeping as ``vehicles.advance`` does for the fleet: a grant
        ends once the connector is left behind, the connector just left is held until the ego's
        box has cleared it (a stale grant would block the traffic around it forever)."""
        f, t = self.fleet, self.table
        if f.grant[EGO] != NONE and f.grant[EGO] not in f.path[EGO]:
            f.grant[EGO] = NONE
        if prev_lane != NONE and prev_lane != f.path[EGO, 0] and t.is_connector[prev_lane]:
            f.prev_conn[EGO] = prev_lane
        if f.prev_conn[EGO] != NONE and f.s[EGO] > 0.5 * f.length[EGO] + 1.0 and not t.is_connector[f.path[EGO, 0]]:
            f.prev_conn[EGO] = NONE

    def step(self, i: int) -> None:
        tc, f, t, ex = self.cfg.traffic, self.fleet, self.table, self.expert
        time_s = i * DT_S
        self.frame = i
        while self.ep_index + 1 < len(self.episodes) and self.episodes[self.ep_index + 1].start_s <= time_s:
            self.ep_index += 1
            self.start_episode(self.episodes[self.ep_index])
        # ego row from the expert
        prev_lane = f.path[EGO, 0]
        f.path[EGO], f.s[EGO], f.v[EGO] = ex.path(), ex.center_s_on_lane(), ex.state.v
        # a lane change in progress occupies the lane left too (followers there keep seeing the ego)
        f.aux_lane[EGO], f.lc_left[EGO], f.lc_total[EGO] = ex.lc_origin, ex.lc_left, ex.lc_total
        self._ego_reservations(prev_lane)
        if i % max(int(round(tc.spawn_interval_s / DT_S)), 1) == 0:
            self.populate(first=i == 0)
            if self.bus_pending:
                self.bus_pending = not self._spawn_scripted_long()
        status = self.ctx.signals.status(self.light_t0 + time_s)
        lane_status = np.full(t.num_lanes, NONE, np.int64)
        lane_status[self.ctx.signal_lane] = status
        rows, lanes, ss = self.ctx.right_of_way.stop_lines(f, lane_status, DT_S)
        cl, cs = crosswalk_obstacles(self.peds, self.ctx.crosswalks)
        if (
            self.episode.kind == EpisodeKind.PICKUP_DROPOFF
            and self.pudo_stop is None
            and not self.dwelling
            and i % max(int(round(self.cfg.expert.pudo_retry_s / DT_S)), 1) == 0
        ):
            self._set_stop(EpisodeKind.PICKUP_DROPOFF, self._pudo_stop_ahead(), self.cfg.expert.pudo_dwell_s)
        er, el, es = self._ego_stop()
        obs = find_obstacles(
            f,
            t,
            np.concatenate([rows, np.full(len(cl), NONE), er]),
            np.concatenate([lanes, cl, el]),
            np.concatenate([ss, cs, es]),
        )
        scale = np.full(len(f.active), self.episode.cfg.traffic_speed_factor)
        scale[EGO] = 1.0
        v_des = desired_speed(f, t, scale, tc.idm.comfort_decel)
        ec = self.cfg.expert
        v_des[EGO] = min(
            v_des[EGO], ex.route.curve_speed(ex.state.s, ec.max_lat_accel, ec.idm.comfort_decel, ec.curve_horizon_m)
        )
        acc = idm_accel(
            f.v,
            v_des,
            obs.gap,
            obs.v_lead,
            max_accel=f.max_accel,
            comfort_decel=f.comfort_decel,
            min_gap=f.min_gap,
            headway=f.headway,
            delta=tc.idm.delta,
            max_decel=f.max_decel,
        )
        start_lane_changes(f, t, tc.vehicles, obs, self.rng, DT_S, self.turn_w)
        self._ego_lane_change()
        dead = step_fleet(f, t, acc, DT_S, self.rng, self.turn_w)
        f.active[dead] = False
        a_ego = firm_stop(
            float(acc[EGO]),
            ex.state.v,
            float(obs.gap[EGO]),
            float(obs.v_lead[EGO]),
            float(f.min_gap[EGO]),
            ec.stop_finish_speed_mps,
        )
        a = ex.command(a_ego, DT_S)
        ex.step(a, DT_S)
        # remove what fell out of range
        act = np.flatnonzero(f.active)
        act = act[act != EGO]
        x, y, _ = t.pose(f.path[act, 0], f.s[act])
        far = np.hypot(x - ex.state.x, y - ex.state.y) > tc.despawn_radius_factor * tc.spawn_radius_m
        f.active[act[far]] = False
        pd = self.peds
        waiting = np.unique(pd.cw[pd.active & (pd.state == PedState.WAITING)])
        clear = crosswalk_clear(f, t, self.ctx.crosswalks, tc.pedestrians, tc.idm.comfort_decel, waiting)
        step_pedestrians(self.peds, t, clear, DT_S)
        self.record(i)

    def record(self, i: int) -> None:
        f, t, ex, R = self.fleet, self.table, self.expert, self.cfg.traffic.spawn_radius_m
        st = ex.state
        act = np.flatnonzero(f.active)
        act = act[act != EGO]
        x, y, h = t.pose(f.path[act, 0], f.s[act], f.lateral()[act])
        h = h + np.arctan2(f.lateral_rate()[act], np.maximum(f.v[act], 0.5))
        v = f.v[act]
        p = self.peds
        pr = np.flatnonzero(p.active)
        px, py, ph, pvx, pvy = (a[pr] for a in p.poses(t))
        sb, stracks = self.statics.all()
        parts_track = [f.track[act], p.track[pr], stracks]
        xs, ys = np.concatenate([x, px, sb.x]), np.concatenate([y, py, sb.y])
        near = np.hypot(xs - st.x, ys - st.y) < R
        rec = (
            np.concatenate(parts_track)[near],
            xs[near],
            ys[near],
            np.concatenate([h, ph, sb.heading])[near],
            np.concatenate([v * np.cos(h), pvx, np.zeros(len(sb.x))])[near],
            np.concatenate([v * np.sin(h), pvy, np.zeros(len(sb.x))])[near],
            np.concatenate([t.ids[f.path[act, 0]], np.full(len(pr) + len(sb.x), NO_LANE)])[near],
        )
        sig = self.ctx.signals
        seen = np.hypot(sig.xy[:, 0] - st.x, sig.xy[:, 1] - st.y) < R
        ego = (
            st.x,
            st.y,
            st.heading,
            st.v,
            st.a,
            st.v * st.yaw_rate,
            st.yaw_rate,
            int(t.ids[ex.lane()]),
            self.episode.kind,
        )
        self.frames.append((ego, rec, seen))

    def run(self) -> Recording:
        for i in range(self.n_frames):
            self.step(i)
        return self._build()

    def _build(self) -> Recording:
        log_name, vehicle, t0 = self.meta
        T, N = self.n_frames, self.n_tracks
        ego = np.array([fr[0] for fr in self.frames], dtype=np.float64).reshape(T, 9)
        ts = t0 + np.arange(T, dtype=np.int64) * (US_PER_S // 20)
        ego_track = EgoTrack(
            ts,
            ego[:, 0],
            ego[:, 1],
            ego[:, 2],
            ego[:, 3],
            np.zeros(T),
            ego[:, 4],
            ego[:, 5],
            ego[:, 6],
            ego[:, 7].astype(np.int64),
            self.table.ids[np.asarray(self.expert.route.lanes, np.int64)],
        )
        meta = np.array(self.meta_rows, dtype=np.float64).reshape(N, 7)
        valid = np.zeros((T, N), bool)
        arrays = {k: np.zeros((T, N)) for k in ("x", "y", "heading", "vx", "vy")}
        lane = np.full((T, N), NO_LANE, np.int64)
        for i, (_, rec, _) in enumerate(self.frames):
            tr = rec[0]
            valid[i, tr] = True
            for k, col in zip(("x", "y", "heading", "vx", "vy"), rec[1:6]):
                arrays[k][i, tr] = col
            lane[i, tr] = rec[6]
        arrays["heading"] = np.angle(np.exp(1j * arrays["heading"]))
        agents = AgentTracks(
            meta[:, 0].astype(np.int8),
            meta[:, 1],
            meta[:, 2],
            meta[:, 3],
            meta[:, 4].astype(bool),
            meta[:, 5].astype(bool),
            meta[:, 6].astype(bool),
            valid,
            arrays["x"],
            arrays["y"],
            arrays["heading"],
            arrays["vx"],
            arrays["vy"],
            lane,
        )
        sig = self.ctx.signals
        status = (
            np.stack([sig.status(self.light_t0 + i * DT_S) for i in range(T)])
            if T
            else np.zeros((0, len(sig.cycle)), np.int8)
        )
        seen = np.array([fr[2] for fr in self.frames], bool).reshape(T, len(sig.cycle))
        lights = SignalStates(sig.connector_ids, status.astype(np.int8), seen)
        scenes = make_scenes(T, self.cfg.scene_duration_s, ego_track, self.table)
        return Recording(
            log_name,
            self.ctx.net.location,
            vehicle,
            self.ctx.net.epsg,
            ego_track,
            agents,
            lights,
            scenes,
            ego[:, 8].astype(np.int16),
            EPISODE_NAMES,
        )


def pudo_stops_inside(world: "World") -> tuple[int, int]:
    """(stops of pickup_dropoff episodes whose ego box centre lies in a PUDO polygon, all such stops)."""
    import shapely

    stops = [(x, y) for _, k, x, y in world.stop_events if k == EpisodeKind.PICKUP_DROPOFF]
    if not stops or not world.ctx.pudo:
        return 0, len(stops)
    xy = np.array(stops)
    inside = np.zeros(len(xy), bool)
    for poly in world.ctx.pudo:
        inside |= shapely.contains_xy(poly, xy[:, 0], xy[:, 1])
    return int(inside.sum()), len(stops)


def make_scenes(n_frames: int, scene_duration_s: float, ego: EgoTrack, table: LaneTable) -> Scenes:
    """Contiguous scenes of ``scene_duration_s`` (the remainder joins the last); each scene's route
    is the roadblocks the ego drives through from its start to the end of the next scene, at least
    two (``extend_route``: the devkit's planners refuse fewer)."""
    per = max(int(round(scene_duration_s / DT_S)), 1)
    n = max(n_frames // per, 1)
    start = np.arange(n, dtype=np.int64) * per
    stop = np.append(start[1:], n_frames).astype(np.int64)
    rb_of = dict(zip(table.ids.tolist(), table.roadblock.tolist()))
    blocks = []
    for s0, s1 in zip(start, np.append(stop[1:], n_frames)):
        lanes = [int(l) for l in ego.lane_id[s0:s1] if int(l) != NO_LANE and int(l) in rb_of]
        seq = [rb_of[l] for l in lanes]
        out = [b for j, b in enumerate(seq) if j == 0 or b != seq[j - 1]]
        blocks.append(extend_route(tuple(dict.fromkeys(out)), lanes[-1] if lanes else None, ego.route_lane_ids, table))
    return Scenes(start, stop, stop - 1, tuple(blocks))

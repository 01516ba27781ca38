"""Traffic: IDM, lights, right of way, pedestrians, and no collisions in a simulated town."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cafe_ad.synth.config import load_synth_config
from cafe_ad.synth.lights import plan_status
from cafe_ad.synth.recording import DT_S, Category, LightStatus
from cafe_ad.synth.roadnet import Control, SignalPlan
from cafe_ad.synth.traffic.idm import idm_accel, integrate_speed
from cafe_ad.synth.traffic.lanegeom import NONE, LaneTable
from cafe_ad.synth.traffic.pedestrians import (
    Crosswalks,
    Pedestrians,
    PedState,
    crosswalk_clear,
    crosswalk_obstacles,
    step_pedestrians,
)
from cafe_ad.synth.traffic.vehicles import EGO, Fleet, RightOfWay, fill_path, find_obstacles, step_fleet
from tests.synth._toynet import toy_network

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


@pytest.fixture(scope="module")
def cfg():
    return load_synth_config(PARAMS)


def _idm(cfg, v, v_des, gap, v_lead):
    i = cfg.traffic.idm
    return idm_accel(
        v,
        v_des,
        gap,
        v_lead,
        max_accel=i.max_accel,
        comfort_decel=i.comfort_decel,
        min_gap=i.min_gap_m,
        headway=i.time_headway_s,
        delta=i.delta,
        max_decel=i.max_decel,
    )


@settings(max_examples=25, deadline=None)
@given(v0=st.floats(0.0, 16.0), gap0=st.floats(20.0, 120.0))
def test_idm_stops_behind_stopped_lead(v0, gap0):
    cfg = load_synth_config(PARAMS)
    idm = cfg.traffic.idm
    # Only starts from which a stop is physically possible at the emergency bound count.
    assume(gap0 > v0**2 / (2.0 * idm.max_decel) + idm.min_gap_m)
    v, gap = np.array([v0]), np.array([gap0])
    for _ in range(int(60 / DT_S)):
        a = _idm(cfg, v, 13.0, gap, 0.0)
        v, ds = integrate_speed(v, a, DT_S)
        gap = gap - ds
    assert v[0] < 0.05
    assert gap[0] > 0.5 * cfg.traffic.idm.min_gap_m  # stopped short of the lead, never into it


def test_lights_cycle_green_yellow_red():
    t = np.arange(0.0, 120.0, 0.5)
    s = plan_status(t, 60.0, 10.0, 25.0, 3.0)
    phase = (t - 10.0) % 60.0
    assert (s[phase < 25.0] == LightStatus.GREEN).all()
    assert (s[(phase >= 25.0) & (phase < 28.0)] == LightStatus.YELLOW).all()
    assert (s[phase >= 28.0] == LightStatus.RED).all()
    changes = s[np.flatnonzero(np.diff(s)) + 1]
    order = {
        LightStatus.GREEN: LightStatus.YELLOW,
        LightStatus.YELLOW: LightStatus.RED,
        LightStatus.RED: LightStatus.GREEN,
    }
    prev = s[np.flatnonzero(np.diff(s))]
    assert all(order[LightStatus(p)] == c for p, c in zip(prev, changes))


def _one_vehicle(table, cfg, lane_fid=1, s=20.0, v=12.0):
    f = Fleet.empty(4)
    f.set_idm(np.arange(4), cfg.traffic.idm)
    r = 1
    f.active[r], f.length[r], f.width[r] = True, 4.8, 1.9
    f.path[r] = fill_path(table, table.index_of([lane_fid]), np.random.default_rng(0), np.ones(4))
    f.s[r], f.v[r], f.v_factor[r] = s, v, 1.0
    return f, r


def _drive(f, table, cfg, net_status, seconds, row_of_way, peds=None, cws=None):
    rng = np.random.default_rng(0)
    for _ in range(int(seconds / DT_S)):
        rows, lanes, ss = row_of_way.stop_lines(f, net_status, DT_S)
        cl = cs = np.zeros(0)
        if peds is not None:
            cl, cs = crosswalk_obstacles(peds, cws)
        obs = find_obstacles(
            f,
            table,
            np.concatenate([rows, np.full(len(cl), NONE)]).astype(np.int64),
            np.concatenate([lanes, cl]).astype(np.int64),
            np.concatenate([ss, cs]),
        )
        acc = _idm(cfg, f.v, f.v_factor * table.speed_limit[f.path[:, 0]], obs.gap, obs.v_lead)
        step_fleet(f, table, acc, DT_S, rng, np.ones(4))
        if peds is not None:
            waiting = np.unique(peds.cw[peds.active & (peds.state == PedState.WAITING)])
            step_pedestrians(
                peds,
                table,
                crosswalk_clear(f, table, cws, cfg.traffic.pedestrians, cfg.traffic.idm.comfort_decel, waiting),
                DT_S,
            )


def test_vehicle_stops_at_red_light_and_goes_on_green(cfg):
    net = toy_network(Control.TRAFFIC_LIGHT, SignalPlan(60.0, (0.0,), (20.0,), 3.0))
    table = LaneTable.from_network(net)
    row = RightOfWay(table, cfg.traffic.intersections, cfg.traffic.intersections.conflict_distance_m)
    f, r = _one_vehicle(table, cfg)
    f.active[EGO] = False
    red = np.full(table.num_lanes, NONE, np.int64)
    red[table.index_of([3])] = LightStatus.RED
    _drive(f, table, cfg, red, 30.0, row)
    front = f.s[r] + 0.5 * f.length[r]
    assert table.ids[f.path[r, 0]] == 1 and f.v[r] < 0.05
    assert 140.0 < front <= 150.0  # stopped before the stop line at the lane end
    green = red.copy()
    green[table.index_of([3])] = LightStatus.GREEN
    _drive(f, table, cfg, green, 10.0, row)
    assert table.ids[f.path[r, 0]] in (3, 2) and f.v[r] > 2.0


def test_all_way_stop_requires_a_full_stop(cfg):
    net = toy_network(Control.STOP_SIGN)
    table = LaneTable.from_network(net)
    row = RightOfWay(table, cfg.traffic.intersections, cfg.traffic.intersections.conflict_distance_m)
    f, r = _one_vehicle(table, cfg, s=60.0)
    f.active[EGO] = False
    none = np.full(table.num_lanes, NONE, np.int64)
    speeds_at_line = []
    for _ in range(int(25 / DT_S)):
        _drive(f, table, cfg, none, DT_S, row)
        front = f.s[r] + 0.5 * f.length[r]
        if table.ids[f.path[r, 0]] == 1 and front > 145.0:
            speeds_at_line.append(f.v[r])
    assert min(speeds_at_line) < cfg.traffic.intersections.stop_speed_mps
    assert table.ids[f.path[r, 0]] in (3, 2)  # and then it went


def test_pedestrian_crosses_and_vehicle_yields(cfg):
    net = toy_network(Control.NONE, crosswalk_x=260.0)
    table = LaneTable.from_network(net)
    cws = Crosswalks.from_network(net, table)
    assert len(cws.pair_cw) == 1
    row = RightOfWay(table, cfg.traffic.intersections, cfg.traffic.intersections.conflict_distance_m)
    f, r = _one_vehicle(table, cfg, lane_fid=2, s=30.0, v=10.0)  # 60 m before the crosswalk on lane 2
    f.active[EGO] = False
    peds = Pedestrians.empty(2)
    peds.active[0], peds.state[0], peds.cw[0], peds.speed[0] = True, PedState.WAITING, 0, 1.2
    peds.start[0], peds.end[0] = cws.a[0], cws.b[0]
    gaps = []
    for _ in range(int(30 / DT_S)):
        _drive(f, table, cfg, np.full(table.num_lanes, NONE, np.int64), DT_S, row, peds, cws)
        crossing = peds.active[0] and peds.state[0] == PedState.CROSSING
        x, y, *_ = peds.poses(table)
        if crossing and abs(y[0]) < 2.0:  # pedestrian in the vehicle's lane
            gaps.append(cws.pair_s0[0] - (f.s[r] + 0.5 * f.length[r]))
    assert gaps, "the pedestrian never crossed the lane"
    assert min(gaps) > 0.0  # the vehicle stayed before the crosswalk while the pedestrian was on the lane
    assert not peds.active[0]  # reached the other side
    assert f.v[r] > 1.0  # and the vehicle drove on


def _boxes(x, y, h, w, l):
    c, s = np.cos(h), np.sin(h)
    dx = np.array([1, 1, -1, -1]) * 0.5
    dy = np.array([1, -1, -1, 1]) * 0.5
    px = x[:, None] + c[:, None] * dx * l[:, None] - s[:, None] * dy * w[:, None]
    py = y[:, None] + s[:, None] * dx * l[:, None] + c[:, None] * dy * w[:, None]
    return shapely.polygons(np.stack([px, py], -1))


@pytest.fixture(scope="module")
def recording(cfg):
    from cafe_ad.synth.town import build_town
    from cafe_ad.synth.world import TownContext, World

    net = build_town("us-nv-las-vegas-strip", cfg.seed, cfg.town)
    sim = dataclasses.replace(cfg.sim())
    return World(TownContext(net, sim), sim, np.random.default_rng(7), 40.0, "t", "veh-01", 0).run(), net


def test_no_collisions_among_vehicles(recording):
    rec, _ = recording
    ag = rec.agents
    moving = (ag.category == Category.VEHICLE) & ~ag.is_parked
    parked = ag.is_parked
    from cafe_ad.synth.recording import Pacifica

    for i in range(0, rec.num_frames, 5):
        idx = np.flatnonzero(ag.valid[i] & (moving | parked))
        boxes = _boxes(ag.x[i, idx], ag.y[i, idx], ag.heading[i, idx], ag.width[idx] * 0.9, ag.length[idx] * 0.9)
        c = rec.ego.center_xy()[i]
        ego = _boxes(
            c[:1],
            c[1:],
            rec.ego.heading[i : i + 1],
            np.array([Pacifica.WIDTH * 0.9]),
            np.array([Pacifica.LENGTH * 0.9]),
        )
        allb = np.concatenate([boxes, ego])
        tree = shapely.STRtree(allb)
        a, b = tree.query(allb, predicate="intersects")
        pairs = {(min(p, q), max(p, q)) for p, q in zip(a, b) if p != q}
        assert not pairs, f"frame {i}: overlapping boxes {pairs}"


def test_pedestrians_cross_only_at_crosswalks(recording):
    rec, net = recording
    ag = rec.agents
    peds = np.flatnonzero(ag.category == Category.PEDESTRIAN)
    road = shapely.union_all([shapely.buffer(shapely.LineString(l.centerline), 1.0) for l in net.lanes.values()])
    cw = shapely.union_all([a.polygon for a in net.areas.get("crosswalk", [])]).buffer(1.5)
    t, n = np.nonzero(ag.valid[:, peds])
    pts = shapely.points(ag.x[t, peds[n]], ag.y[t, peds[n]])
    on_road = shapely.intersects(road, pts)
    assert len(pts) > 0
    assert shapely.intersects(cw, pts[on_road]).all()  # on a driving lane only inside a crosswalk

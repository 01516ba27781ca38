"""Scenario taggers: tags are plausible against the states they describe.

Hand-made drives on a tiny hand-made RoadNetwork: a two-lane road heading east (lane 1 left,
lane 2 right, x 0..200), a signalised junction (x 200..230) with a straight connector 10 and a
left connector 11 from lane 2 / lane 1, an exit lane 3, a crosswalk past the junction, a
pickup/drop-off zone along lane 2 and a traffic-light stop line at the end of lane 2.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cafe_ad.config import ParamsError
from cafe_ad.synth.recording import (
    DT_S,
    FRAME_RATE_HZ,
    NO_AGENT,
    AgentTracks,
    Category,
    EgoTrack,
    Pacifica,
    Recording,
    Scenes,
    SignalStates,
)
from cafe_ad.synth.roadnet import Area, Control, Intersection, Lane, RoadNetwork, Turn
from cafe_ad.synth.taggers import (
    ALL_TYPES,
    build_map_index,
    load_tagger_config,
    tag_drive,
    tag_histogram,
    type_masks,
)
from cafe_ad.synth.taggers.emit import emission_frames, interval_frames

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
CFG = load_tagger_config(PARAMS)
HALF = 1.75  # m, half lane width of the test road


def _lane(
    lid, pts, *, conn=False, left=None, right=None, succ=(), pred=(), turn=Turn.STRAIGHT, isect=None, stop=None, rb=None
):
    pts = np.asarray(pts, float)
    d = np.gradient(pts, axis=0)
    n = np.stack([-d[:, 1], d[:, 0]], 1) / np.hypot(d[:, 0], d[:, 1])[:, None]
    return Lane(
        lid,
        conn,
        pts,
        pts + HALF * n,
        pts - HALF * n,
        15.0,
        lid if rb is None else rb,
        0,
        left,
        right,
        tuple(succ),
        tuple(pred),
        turn,
        isect,
        stop,
        0 if stop else None,
    )


def _box(x0, x1, y0, y1):
    return shapely.box(x0, y0, x1, y1)


def make_net() -> RoadNetwork:
    xs = np.linspace(0, 200, 41)
    arc = np.linspace(0, np.pi / 2, 20)
    lanes = [
        _lane(1, np.c_[xs, np.full_like(xs, HALF)], right=2, succ=(11,)),
        _lane(2, np.c_[xs, np.full_like(xs, -HALF)], left=1, succ=(10,), rb=1),  # lane 1's neighbour: one road
        _lane(
            10, np.c_[np.linspace(200, 230, 7), np.full(7, -HALF)], conn=True, succ=(3,), pred=(2,), isect=100, stop=50
        ),
        _lane(
            11,
            np.c_[200 + 15 * np.sin(arc), HALF + 15 * (1 - np.cos(arc))],
            conn=True,
            pred=(1,),
            turn=Turn.LEFT,
            isect=100,
            stop=50,
        ),
        _lane(3, np.c_[np.linspace(230, 400, 35), np.full(35, -HALF)], pred=(10,)),
    ]
    areas = {
        "crosswalk": [Area(60, _box(232, 236, -2 * HALF, 2 * HALF), "crosswalk")],
        "pudo": [Area(70, _box(100, 130, -2 * HALF, 0), "pudo")],
        "stop_line": [Area(50, _box(199.5, 200, -2 * HALF, 2 * HALF), "stop_line", stop_type=2)],
    }
    isect = Intersection(100, _box(200, 230, -2 * HALF, 20), Control.TRAFFIC_LIGHT)
    return RoadNetwork(
        "us-nv-las-vegas-strip",
        32611,
        False,
        {ln.id: ln for ln in lanes},
        {rb: tuple(ln.id for ln in lanes if ln.roadblock_id == rb) for rb in {ln.roadblock_id for ln in lanes}},
        {},
        {100: isect},
        areas,
    )


NET = make_net()
INDEX = build_map_index(NET, CFG.lead.lane_path_depth)


def ego_track(x, y=None, heading=None, v=None, ax=None, lane=2, ay=None, yaw_rate=None) -> EgoTrack:
    """Ego arrays; missing kinematics are derived from the positions."""
    x = np.asarray(x, float)
    T = len(x)
    y = np.full(T, -HALF) if y is None else np.asarray(y, float)
    heading = np.zeros(T) if heading is None else np.asarray(heading, float)
    v = np.gradient(x, DT_S) if v is None else np.broadcast_to(np.asarray(v, float), (T,)).copy()
    ax = np.gradient(v, DT_S) if ax is None else np.broadcast_to(np.asarray(ax, float), (T,)).copy()
    z = np.zeros(T)
    return EgoTrack(
        np.arange(T, dtype=np.int64) * 50_000,
        x,
        y,
        heading,
        v,
        z.copy(),
        ax,
        z.copy() if ay is None else ay,
        z.copy() if yaw_rate is None else yaw_rate,
        np.broadcast_to(np.asarray(lane, np.int64), (T,)).copy(),
        np.array([2, 10, 3]),
    )


def agents(T: int, specs: list[dict]) -> AgentTracks:
    """Tracks from dicts: category, length, x, y (scalars or (T,)), optional vx, lane, valid."""
    N = len(specs)

    def col(key, default):
        if not N:
            return np.zeros((T, 0))
        return np.stack([np.broadcast_to(np.asarray(s.get(key, default), float), (T,)) for s in specs], 1)

    length = np.array([s.get("length", 4.5) for s in specs], float)
    cat = np.array([s.get("category", Category.VEHICLE) for s in specs], np.int8)
    valid = col("valid", 1.0).astype(bool)
    return AgentTracks(
        cat,
        np.full(N, 1.9),
        length,
        np.full(N, 1.6),
        np.zeros(N, bool),
        length > 8,
        cat >= Category.TRAFFIC_CONE,
        valid,
        col("x", 0.0),
        col("y", -HALF),
        col("heading", 0.0),
        col("vx", 0.0),
        col("vy", 0.0),
        col("lane", 2).astype(np.int64),
    )


def recording(ego: EgoTrack, ag: AgentTracks) -> Recording:
    T = len(ego.x)
    scenes = Scenes(np.array([0]), np.array([T]), np.array([T - 1]), ((2,),))
    return Recording(
        "log",
        NET.location,
        "veh-01",
        NET.epsg,
        ego,
        ag,
        SignalStates(np.array([10, 11]), np.zeros((T, 2), np.int8)),
        scenes,
        np.zeros(T, np.int16),
        ("test",),
    )


def frames_of(tags, name):
    return np.array([f for f, t in zip(tags.frame, tags.type) if t == name], np.int64)


def agents_of(tags, name):
    return np.array([a for a, t in zip(tags.agent, tags.type) if t == name], np.int64)


def test_constant_cruise_is_high_speed_and_never_stationary():
    T = 10 * FRAME_RATE_HZ
    rec = recording(ego_track(12.0 * DT_S * np.arange(T)), agents(T, []))
    tags = tag_drive(rec, INDEX, CFG)
    hs = frames_of(tags, "high_magnitude_speed")
    assert len(hs) == int(np.ceil(T / interval_frames(CFG.emit, "high_magnitude_speed")))
    assert hs[0] == 0
    assert len(frames_of(tags, "stationary")) == 0
    assert len(frames_of(tags, "medium_magnitude_speed")) == 0


def test_crawl_is_low_magnitude_speed():
    T = 6 * FRAME_RATE_HZ
    tags = tag_drive(recording(ego_track(50 + 0.8 * DT_S * np.arange(T)), agents(T, [])), INDEX, CFG)
    assert len(frames_of(tags, "low_magnitude_speed")) > 0
    for other in ("stationary", "medium_magnitude_speed", "high_magnitude_speed"):
        assert len(frames_of(tags, other)) == 0


def test_stop_behind_lead_names_the_lead():
    T = 4 * FRAME_RATE_HZ
    t = np.arange(T) * DT_S
    v = np.maximum(2.0 - 1.0 * t, 0.0)  # decelerating at -1 m/s² to a stop at t = 2 s
    ax = np.where(v > 0, -1.0, 0.0)
    x = 40 + np.concatenate([[0], np.cumsum(v[:-1] * DT_S)])
    lead_x = x[-1] + Pacifica.FRONT_LENGTH + 4.0 + 2.25  # 4 m bumper gap at the stop
    far = {"x": 150.0, "lane": 2}
    rec = recording(ego_track(x, v=v, ax=ax), agents(T, [far, {"x": lead_x, "lane": 2}]))
    tags = tag_drive(rec, INDEX, CFG)
    f = frames_of(tags, "stopping_with_lead")
    assert len(f) == 1 and v[f[0]] < 0.3 and ax[f[0]] < -0.6
    assert agents_of(tags, "stopping_with_lead").tolist() == [1]


@pytest.mark.parametrize("n_vehicles,expected", [(7, True), (6, False)])
def test_stationary_in_traffic_needs_more_than_six_vehicles(n_vehicles, expected):
    T = 3 * FRAME_RATE_HZ
    ring = np.linspace(0, 2 * np.pi, n_vehicles, endpoint=False)
    cx = 60 + Pacifica.REAR_AXLE_TO_CENTER
    specs = [{"x": cx + 7.0 * np.cos(a), "y": -HALF + 5.0 * np.sin(a), "lane": -1} for a in ring]
    rec = recording(ego_track(np.full(T, 60.0)), agents(T, specs))
    tags = tag_drive(rec, INDEX, CFG)
    assert (len(frames_of(tags, "stationary_in_traffic")) > 0) is expected
    assert len(frames_of(tags, "stationary")) > 0


@pytest.mark.parametrize("length,expected", [(12.0, True), (5.0, False)])
def test_behind_long_vehicle(length, expected):
    T = 3 * FRAME_RATE_HZ
    x = 20 + 5.0 * DT_S * np.arange(T)
    lead_x = x + Pacifica.FRONT_LENGTH + 6.0 + length / 2
    rec = recording(ego_track(x), agents(T, [{"x": lead_x, "vx": 5.0, "length": length}]))
    tags = tag_drive(rec, INDEX, CFG)
    assert (len(frames_of(tags, "behind_long_vehicle")) > 0) is expected
    if expected:
        assert set(agents_of(tags, "behind_long_vehicle").tolist()) == {0}


def test_following_lane_with_moving_lead():
    T = 4 * FRAME_RATE_HZ
    x = 20 + 8.0 * DT_S * np.arange(T)
    lead = {"x": x + Pacifica.FRONT_LENGTH + 5.0 + 2.25, "vx": 8.0}
    tags = tag_drive(recording(ego_track(x), agents(T, [lead])), INDEX, CFG)
    assert set(agents_of(tags, "following_lane_with_lead").tolist()) == {0}
    assert len(frames_of(tags, "following_lane_without_lead")) == 0


def test_lane_change_tagged_once_at_its_start_with_direction():
    T = 8 * FRAME_RATE_HZ
    x = 10 + 10.0 * DT_S * np.arange(T)
    s = np.clip((np.arange(T) - 40) / 80.0, 0, 1)  # right lane -> left lane over 4 s
    y = -HALF + 2 * HALF * (3 * s**2 - 2 * s**3)
    lane = np.where(y < 0, 2, 1)
    tags = tag_drive(recording(ego_track(x, y=y, lane=lane), agents(T, [])), INDEX, CFG)
    f = frames_of(tags, "changing_lane")
    assert len(f) == 1 and 40 < f[0] < 80 and lane[f[0]] == 2
    assert frames_of(tags, "changing_lane_to_left").tolist() == f.tolist()
    assert len(frames_of(tags, "changing_lane_to_right")) == 0


def test_junction_traversal_and_stop_line():
    T = 6 * FRAME_RATE_HZ
    x = 170 + 10.0 * DT_S * np.arange(T)
    lane = np.where(x < 200, 2, np.where(x < 230, 10, 3))
    tags = tag_drive(recording(ego_track(x, lane=lane), agents(T, [])), INDEX, CFG)
    f = frames_of(tags, "starting_straight_traffic_light_intersection_traversal")
    assert len(f) == 1 and lane[f[0]] == 10 and lane[f[0] - 1] == 2
    assert len(frames_of(tags, "starting_left_turn")) == 0
    on = frames_of(tags, "traversing_traffic_light_intersection")
    assert len(on) > 0 and np.all(x[on] + Pacifica.FRONT_LENGTH > 200) and np.all(x[on] - Pacifica.REAR_LENGTH < 230)
    assert len(frames_of(tags, "traversing_crosswalk")) > 0


def test_left_turn_start():
    T = 3 * FRAME_RATE_HZ
    arc = np.linspace(0, np.pi / 2 * 0.8, T)
    x, y = 200 + 15 * np.sin(arc), HALF + 15 * (1 - np.cos(arc))
    tags = tag_drive(recording(ego_track(x, y=y, heading=arc, v=6.0, ax=0.0, lane=11), agents(T, [])), INDEX, CFG)
    assert frames_of(tags, "starting_left_turn").tolist() == [0]
    assert frames_of(tags, "starting_protected_cross_turn").tolist() == [0]


@pytest.mark.parametrize("with_lead", [False, True])
def test_stationary_at_traffic_light(with_lead):
    T = 3 * FRAME_RATE_HZ
    x0 = 200 - Pacifica.FRONT_LENGTH - (8.0 if with_lead else 1.0)
    specs = [{"x": x0 + Pacifica.FRONT_LENGTH + 3.0 + 2.25}] if with_lead else []
    tags = tag_drive(recording(ego_track(np.full(T, x0)), agents(T, specs)), INDEX, CFG)
    hit = frames_of(tags, "stationary_at_traffic_light_with_lead")
    miss = frames_of(tags, "stationary_at_traffic_light_without_lead")
    assert (len(hit) > 0, len(miss) > 0) == (with_lead, not with_lead)
    if with_lead:
        assert set(agents_of(tags, "stationary_at_traffic_light_with_lead").tolist()) == {0}


def test_traversing_pickup_dropoff_only_while_moving():
    T = 8 * FRAME_RATE_HZ
    x = np.minimum(95 + 5.0 * DT_S * np.arange(T), 115.0)  # drives in, then stops in the zone
    tags = tag_drive(recording(ego_track(x), agents(T, [])), INDEX, CFG)
    tr, on = frames_of(tags, "traversing_pickup_dropoff"), frames_of(tags, "on_pickup_dropoff")
    v = np.gradient(x, DT_S)
    assert len(tr) > 0 and np.all(v[tr] > 0.3)
    assert len(on) > 0 and np.any(v[on] < 0.3)  # on_ keeps tagging while the ego stands in the zone


def test_waiting_for_pedestrian_on_crosswalk():
    T = 3 * FRAME_RATE_HZ
    x = 225 + 1.0 * DT_S * np.arange(T)
    ped = {
        "category": Category.PEDESTRIAN,
        "length": 0.6,
        "x": 234.0,
        "y": 3.0 - 1.2 * DT_S * np.arange(T),
        "vy": -1.2,
        "heading": -np.pi / 2,
        "lane": -1,
    }
    tags = tag_drive(recording(ego_track(x, lane=10), agents(T, [ped])), INDEX, CFG)
    assert set(agents_of(tags, "waiting_for_pedestrian_to_cross").tolist()) == {0}
    assert set(agents_of(tags, "near_pedestrian_on_crosswalk").tolist()) == {0}


def test_emission_interval_and_rising_edge():
    mask = np.zeros(200, bool)
    mask[10:100] = True
    mask[105:150] = True  # starts 5 frames after the last tag of the first run would allow
    f = emission_frames(mask, 20, rising_edge=False)
    assert f.tolist() == [10, 30, 50, 70, 90, 110, 130]
    assert emission_frames(mask, 20, rising_edge=True).tolist() == [10, 105]
    assert emission_frames(np.zeros(5, bool), 3, False).tolist() == []


def test_unknown_type_in_params_is_rejected(tmp_path):
    # rename the first per-type interval key 'stationary:' whatever its value
    text, n = re.subn(r"(?m)^(\s+)stationary:(\s)", r"\1stationery:\2", PARAMS.read_text(), count=1)
    assert n == 1
    bad = tmp_path / "params.yaml"
    bad.write_text(text)
    with pytest.raises(ParamsError, match="stationery"):
        load_tagger_config(bad)


def test_histogram_counts_rows():
    T = 10 * FRAME_RATE_HZ
    tags = tag_drive(recording(ego_track(12.0 * DT_S * np.arange(T)), agents(T, [])), INDEX, CFG)
    hist = tag_histogram(tags)
    assert sum(hist.values()) == len(tags)
    assert list(hist.values()) == sorted(hist.values(), reverse=True)
    assert set(hist) <= set(ALL_TYPES)


@st.composite
def random_drive(draw):
    T = draw(st.integers(40, 240))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    knots = rng.uniform(0, 14, size=5) * (rng.random(5) > 0.3)
    v = np.interp(np.linspace(0, 4, T), np.arange(5), knots)
    x = 5 + np.concatenate([[0], np.cumsum(v[:-1] * DT_S)])
    N = int(rng.integers(0, 12))
    specs = []
    for _ in range(N):
        cat = int(rng.choice([Category.VEHICLE, Category.PEDESTRIAN, Category.BICYCLE, Category.TRAFFIC_CONE]))
        vx = float(rng.uniform(0, 10)) if cat != Category.TRAFFIC_CONE else 0.0
        specs.append(
            {
                "category": cat,
                "length": float(rng.choice([0.6, 4.5, 12.0])),
                "x": x + rng.uniform(-15, 20) + vx * DT_S * np.arange(T),
                "y": rng.uniform(-5, 5),
                "vx": vx,
                "lane": int(rng.choice([1, 2, -1])),
                "valid": rng.random(T) > 0.2,
            }
        )
    return recording(ego_track(x, v=v), agents(T, specs))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rec=random_drive())
def test_every_tag_holds_at_its_frame(rec):
    tags = tag_drive(rec, INDEX, CFG)
    m, v, ax = CFG.motion, rec.ego.speed, rec.ego.ax
    ag = rec.agents
    for f, name, a in zip(tags.frame, tags.type, tags.agent):
        if name == "high_magnitude_speed":
            assert v[f] > m.high_speed_min and abs(ax[f]) < m.low_accel
        elif name == "stationary":
            assert v[f] < m.stationary_speed
        elif name == "low_magnitude_speed":
            assert m.low_speed_min < v[f] < m.low_speed_max
        if a != NO_AGENT:
            assert 0 <= a < ag.num_tracks and ag.valid[f, a]
            gap = ag.x[f, a] - rec.ego.x[f] - Pacifica.FRONT_LENGTH - ag.length[a] / 2  # road runs east
            if name == "stopping_with_lead":
                assert 0 <= gap < CFG.lead.stop_gap and v[f] < m.stop_speed
            if name == "behind_long_vehicle":
                assert ag.length[a] > 8 and 3 < gap < 10 and abs(ag.y[f, a] - rec.ego.y[f]) < 0.5
    masks = type_masks(rec, INDEX, CFG)
    for name in set(tags.type):
        f = frames_of(tags, name)
        assert np.all(masks[name].mask[f])
        assert np.all(np.diff(f) >= interval_frames(CFG.emit, name))
        if name in CFG.emit.rising_edge_types:
            assert np.all((f == 0) | ~masks[name].mask[np.maximum(f - 1, 0)])


def test_chunking_does_not_change_tags():
    rng = np.random.default_rng(3)
    T = 300
    x = 5 + 9.5 * DT_S * np.arange(T)
    specs = [{"x": x + rng.uniform(5, 20), "vx": 9.5, "lane": 2} for _ in range(5)]
    rec = recording(ego_track(x), agents(T, specs))
    small = replace(CFG, emit=replace(CFG.emit, chunk_frames=37))
    a, b = tag_drive(rec, INDEX, CFG), tag_drive(rec, INDEX, small)
    assert a.type == b.type and np.array_equal(a.frame, b.frame) and np.array_equal(a.agent, b.agent)


def test_town_drive_tags_match_the_map():
    """On a built town: starting_* tags sit on a connector of that turn; on_intersection boxes meet one."""
    from cafe_ad.synth.town import build_town

    net = build_town("us-nv-las-vegas-strip", 1)
    rng = np.random.default_rng(1)
    lid = min(i for i, ln in net.lanes.items() if not ln.is_connector)
    pts, ids = [], []
    for _ in range(40):  # a chain of successor lanes
        ln = net.lanes[lid]
        pts.append(ln.centerline[:-1])
        ids.append(np.full(len(ln.centerline) - 1, lid))
        if not ln.successors:
            break
        lid = int(rng.choice(ln.successors))
    poly, lane_of = np.concatenate(pts), np.concatenate(ids)
    arc = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))])
    T = 90 * FRAME_RATE_HZ
    s = np.minimum(8.0 * DT_S * np.arange(T), arc[-1] - 1)
    k = np.clip(np.searchsorted(arc, s, side="right") - 1, 0, len(poly) - 2)
    d = poly[k + 1] - poly[k]
    ego = ego_track(
        np.interp(s, arc, poly[:, 0]),
        y=np.interp(s, arc, poly[:, 1]),
        heading=np.arctan2(d[:, 1], d[:, 0]),
        v=8.0,
        ax=0.0,
        lane=lane_of[k],
    )
    tags = tag_drive(recording(ego, agents(T, [])), net, CFG)
    turns = {"starting_left_turn": Turn.LEFT, "starting_right_turn": Turn.RIGHT}
    assert any(t.startswith("starting_") for t in tags.type)
    from cafe_ad.synth.taggers.geometry import ego_footprints

    boxes = ego_footprints(ego.x, ego.y, ego.heading)
    for f, name in zip(tags.frame, tags.type):
        lane = net.lanes.get(int(ego.lane_id[f]))
        if name.startswith("starting_"):
            assert lane is not None and lane.is_connector
            if name in turns:
                assert lane.turn == turns[name]
        if name == "on_intersection":
            assert any(boxes[f].intersects(i.polygon) for i in net.intersections.values())


def test_summary_of_a_histogram():
    from cafe_ad.synth.taggers.report import CHALLENGE_TYPES, DOMINANT_TYPES, STATIC_TYPES, summarize

    assert set(CHALLENGE_TYPES + DOMINANT_TYPES + STATIC_TYPES) <= set(ALL_TYPES)
    s = summarize({"stationary": 6, "high_magnitude_speed": 3, "changing_lane": 1}, top_k=2)
    assert s.total == 10 and s.static_share == pytest.approx(0.6)
    assert s.top == (("stationary", 6), ("high_magnitude_speed", 3))
    assert s.challenge_counts["changing_lane"] == 1 and s.challenge_counts["stopping_with_lead"] == 0
    assert s.dominant_above_mean == ("stationary",)  # mean 10/3: high_magnitude_speed (3) is below


def test_a_bend_of_the_road_is_no_turn():
    """A connector whose road has no other way on (a ring-road corner) is a bend: it carries no
    starting_*_turn, and the lateral acceleration of driving it is high_lateral_acceleration."""
    arc = np.linspace(0, np.pi / 2, 20)
    xs = np.linspace(0, 200, 41)
    radius = 15.0
    lanes = [
        _lane(1, np.c_[xs, np.zeros_like(xs)], succ=(11,)),
        _lane(
            11,
            np.c_[200 + radius * np.sin(arc), radius * (1 - np.cos(arc))],
            conn=True,
            pred=(1,),
            succ=(2,),
            turn=Turn.LEFT,
            isect=100,
        ),
        _lane(2, np.c_[np.full(20, 200 + radius), radius + np.linspace(0, 100, 20)], pred=(11,)),
    ]
    net = RoadNetwork(
        "us-nv-las-vegas-strip",
        32611,
        False,
        {ln.id: ln for ln in lanes},
        {ln.id: (ln.id,) for ln in lanes},
        {},
        {100: Intersection(100, _box(200, 200 + radius + 2, -3, radius), Control.NONE)},
        {},
    )
    idx = build_map_index(net, CFG.lead.lane_path_depth)
    assert idx.bend[11] and not idx.bend[1]
    assert not INDEX.bend[11]  # the test road's left turn: that road also goes straight on
    T = 3 * FRAME_RATE_HZ
    th = np.linspace(0, np.pi / 2 * 0.8, T)
    v = 5.0  # a_lat = v^2 / R = 1.67 m/s^2, yaw rate v / R = 0.33 rad/s
    turning = dict(heading=th, v=v, ax=0.0, lane=11, ay=np.full(T, v * v / radius), yaw_rate=np.full(T, v / radius))
    ego = ego_track(200 + radius * np.sin(th), y=radius * (1 - np.cos(th)), **turning)
    tags = tag_drive(recording(ego, agents(T, [])), idx, CFG)
    assert len(frames_of(tags, "starting_left_turn")) == 0
    assert len(frames_of(tags, "starting_low_speed_turn")) == 0
    assert len(frames_of(tags, "high_lateral_acceleration")) > 0
    # the same motion on a real junction's left turn is a turn, not high_lateral_acceleration
    ego2 = ego_track(200 + radius * np.sin(th), y=HALF + radius * (1 - np.cos(th)), **turning)
    tags2 = tag_drive(recording(ego2, agents(T, [])), INDEX, CFG)
    assert len(frames_of(tags2, "starting_left_turn")) == 1
    assert len(frames_of(tags2, "high_lateral_acceleration")) == 0

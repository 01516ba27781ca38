"""The reader gives nuplan-devkit 1.2.2's answers on the devkit-written fixture DB.

The fixture lives in ``shared/fixtures`` beside the checkout (never copied into the project);
the tests skip when it is absent. Its tokens are 4 bytes long, not 8.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cafe_ad.nuplan.log_reader import LogDB
from cafe_ad.nuplan.scenario import ScenarioConfig, window_tokens
from cafe_ad.nuplan.schema import TrackedObjectType, TrafficLightStatusType

FIXTURES = Path(__file__).resolve().parents[3] / "shared" / "fixtures"
DB = FIXTURES / "devkit-minimal.db"
EXPECTED = FIXTURES / "devkit-minimal.expected.json"
WINDOW_KEY = "window_tokens_at_first_tag_-3s_+12s_every_2nd"
WINDOW = ScenarioConfig(duration_s=15.0, offset_s=-3.0, subsample_ratio=0.5)  # the key's window

pytestmark = pytest.mark.skipif(not (DB.exists() and EXPECTED.exists()), reason=f"no devkit fixture in {FIXTURES}")


@pytest.fixture(scope="module")
def expected() -> dict:
    return json.loads(EXPECTED.read_text())


@pytest.fixture(scope="module")
def db():
    with LogDB(DB) as handle:
        yield handle


@pytest.fixture(scope="module")
def first_tag(expected: dict) -> str:
    return expected["ego_state_at_first_tag"]["token"]


def _rows(rows) -> list[dict]:
    return [
        {"token": t, "timestamp": int(ts), "map_name": m, "scenario_type": s}
        for t, ts, m, s in zip(rows.token, rows.timestamp_us, rows.map_name, rows.scenario_type)
    ]


def test_tags(db: LogDB, expected: dict) -> None:
    assert db.tags() == [tuple(t) for t in expected["tags"]]


def test_scenario_listing_all(db: LogDB, expected: dict) -> None:
    rows = _rows(db.scenarios())
    assert len(rows) == expected["scenarios_all_count"]
    assert rows[:3] == expected["scenarios_all_first"]
    assert rows[-3:] == expected["scenarios_all_last"]


def test_scenario_listing_tagged(db: LogDB, expected: dict) -> None:
    types = sorted({t for t, _ in expected["tags"]})
    assert _rows(db.scenarios(types=types)) == expected["scenarios_tagged"]


def test_ego_state(db: LogDB, expected: dict, first_tag: str) -> None:
    want = expected["ego_state_at_first_tag"]
    ego = db.ego_state(first_tag)
    assert len(ego) == 1 and ego.token[0] == want["token"]
    assert int(ego.timestamp_us[0]) == want["time_us"]
    got = {
        "rear_axle_x": ego.x,
        "rear_axle_y": ego.y,
        "heading": ego.heading,
        "vx": ego.vx,
        "vy": ego.vy,
        "ax": ego.ax,
        "ay": ego.ay,
    }
    for key, value in got.items():
        assert value[0] == pytest.approx(want[key], abs=1e-12), key


def test_tracked_objects(db: LogDB, expected: dict, first_tag: str) -> None:
    objs = db.tracked_objects(first_tag)
    got = [
        {
            "type": TrackedObjectType(int(c)).name,
            "token": t,
            "track_token": tr,
            "x": x,
            "y": y,
            "heading": h,
            "width": w,
            "length": l,
            "vx": vx,
            "vy": vy,
        }
        for c, t, tr, x, y, h, w, l, vx, vy in zip(
            objs.category,
            objs.token,
            objs.track_token,
            objs.x,
            objs.y,
            objs.heading,
            objs.width,
            objs.length,
            objs.vx,
            objs.vy,
        )
    ]
    assert got == expected["tracked_objects_at_first_tag"]
    assert set(objs.frame.tolist()) == {0} and set(objs.lidar_pc_token) == {first_tag}


def test_traffic_lights(db: LogDB, expected: dict, first_tag: str) -> None:
    lights = db.traffic_lights(first_tag)
    got = [
        {"lane_connector_id": int(i), "status": TrafficLightStatusType(int(s)).name}
        for i, s in zip(lights.lane_connector_id, lights.status)
    ]
    assert got == expected["traffic_lights_at_first_tag"]


def test_route_and_map(db: LogDB, expected: dict, first_tag: str) -> None:
    assert db.roadblock_ids(first_tag) == expected["roadblock_ids_at_first_tag"]
    assert db.map_name == expected["map_name_at_first_tag"]


def test_window_tokens(db: LogDB, expected: dict, first_tag: str) -> None:
    want = expected[WINDOW_KEY]
    assert db.window_tokens(first_tag, WINDOW.duration_s, WINDOW.offset_s, WINDOW.subsample_ratio) == want
    ego = db.ego_poses_all()
    anchor = int(ego.timestamp_us[np.flatnonzero(ego.token == first_tag)[0]])
    assert window_tokens(ego.token, ego.timestamp_us, anchor, WINDOW) == want


def test_bulk_reads_agree_with_per_token_reads(db: LogDB, first_tag: str) -> None:
    ego = db.ego_poses_all()
    assert np.all(np.diff(ego.timestamp_us) > 0)
    i = int(np.flatnonzero(ego.token == first_tag)[0])
    one = db.ego_state(first_tag)
    assert (ego.x[i], ego.heading[i]) == (one.x[0], one.heading[0])
    tokens = [str(ego.token[i + k]) for k in (0, 1, 5)]
    bulk = db.tracked_objects_for(tokens)
    for k, tok in enumerate(tokens):
        single = db.tracked_objects(tok)
        assert bulk.token[bulk.frame == k].tolist() == single.token.tolist()
    lights = db.traffic_lights_for(tokens)
    assert lights.frame.tolist() == sorted(lights.frame.tolist()) and set(lights.frame.tolist()) == {0, 1, 2}
    tags = db.all_tags()
    assert sorted(zip(tags.type, tags.lidar_pc_token)) == sorted(db.tags())

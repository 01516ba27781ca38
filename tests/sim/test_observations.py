"""Reactive (IDM agents) and non-reactive observations on a small world (tests/sim/world.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cafe_ad.nuplan.tokens import derive_tokens
from cafe_ad.sim.controller import TwoStageController
from cafe_ad.sim.observations import IDMObservation, LogObservation
from cafe_ad.sim.planners.log_replay import LogReplayPlanner
from cafe_ad.sim.scenario import SimScenario
from cafe_ad.sim.simulator import simulate
from tests.sim import world

N = 400  # 20 s at 20 Hz
ANCHOR = 80  # window: frames 20 .. 320
EGO_X = 130.0  # parked on lane 3, past the junction
Y1, Y2 = 0.5 * world.W, 1.5 * world.W  # lanes 1 / 3 and 2 / 4
LEAD, FOLLOWER, GREEN_CAR, OFF_MAP, OVERLAP, LATE, BIKE, PED, CONE = range(9)
CONE_X = 140.0


def _spec() -> world.LogSpec:
    z = np.zeros(N)
    tracks = [
        world.moving(N, 70.0, Y1, 4.0),  # lead: stops at the red connector 10
        world.moving(N, 40.0, Y1, 8.0),  # follower: must stop behind the lead
        world.moving(N, 45.0, Y2, 6.0),  # through the green connector 11, then the cone
        world.moving(N, 60.0, -30.0, 5.0),  # off the map: dropped
        world.moving(N, 42.0, Y1, 8.0),  # overlaps the follower when snapped: dropped
        world.moving(N, 200.0, Y2, 5.0, start=ANCHOR + 40),  # appears later: never spawned
        world.moving(N, 155.0, Y2, 4.0, category="bicycle", length=1.8, width=0.6),  # dropped in CLS-R
        world.moving(N, 150.0, -3.0, 1.0, category="pedestrian", length=0.5, width=0.5),  # replayed
        world.moving(N, CONE_X, Y2, 0.0, category="traffic_cone", length=0.3, width=0.3),  # replayed
    ]
    return world.LogSpec(np.full(N, EGO_X), np.full(N, Y1), z, z, z, tracks, {10: "red", 11: "green"})


def _tok(k: int) -> str:
    return derive_tokens("reactive", "track", range(9))[k]


@pytest.fixture(scope="module")
def scenario(tmp_path_factory, map_api, scenario_cfg, sim_cfg):
    path = tmp_path_factory.mktemp("logs") / "reactive.db"
    tokens = world.write_log(path, _spec())
    return SimScenario.from_log(
        path, tokens[ANCHOR], map_api, scenario_cfg, sim_cfg.history_buffer_duration_s, "unknown"
    )


@pytest.fixture(scope="module")
def reactive(scenario, sim_cfg):
    planner = LogReplayPlanner(scenario, sim_cfg.log_replay)  # the ego stays parked
    return simulate(
        scenario,
        planner,
        IDMObservation(scenario, sim_cfg.idm_agents),
        TwoStageController(sim_cfg.lqr, sim_cfg.bicycle),
    )


def _agent(reactive, k: int):
    tracks = reactive.tracks()
    col = tracks.track_token.tolist().index(_tok(k))
    front = tracks.x[:, col] + 0.5 * tracks.length[:, col] - world.OX
    rear = tracks.x[:, col] - 0.5 * tracks.length[:, col] - world.OX
    return front, rear, np.hypot(tracks.vx[:, col], tracks.vy[:, col]), tracks.y[:, col] - world.OY


def test_spawned_and_dropped(scenario, reactive):
    tracks = reactive.tracks()
    seen = set(tracks.track_token.tolist())
    assert {_tok(k) for k in (LEAD, FOLLOWER, GREEN_CAR, PED, CONE)} <= seen
    assert tracks.valid[:, [tracks.track_token.tolist().index(_tok(k)) for k in (LEAD, FOLLOWER, GREEN_CAR)]].all()
    # off-map and overlapping vehicles are dropped, bicycles vanish, and a vehicle appearing later
    # (it is in the log at the last frame) is never spawned
    assert _tok(LATE) in scenario.observations[-1].track_token.tolist()
    assert not {_tok(k) for k in (OFF_MAP, OVERLAP, LATE, BIKE)} & seen
    logged = set(np.concatenate([o.track_token for o in scenario.observations]).tolist())
    assert {_tok(k) for k in range(9)} == logged


def test_agent_stops_at_red_light(reactive):
    front, _, speed, _ = _agent(reactive, LEAD)
    # connector 10 is RED: it never joins the route, so the lead stops about s0 before the lane end
    assert front.max() < world.XA
    assert speed[-1] < 0.05 and front[-1] > world.XA - 3.0


def test_follower_stops_behind_stopped_agent(reactive):
    _, lead_rear, lead_speed, _ = _agent(reactive, LEAD)
    front, _, speed, _ = _agent(reactive, FOLLOWER)
    gap = lead_rear - front
    assert np.all(gap > 0.0), "the follower never touches the lead"
    assert lead_speed[-1] < 0.05 and speed[-1] < 0.05 and gap[-1] < 3.0


def test_green_connector_is_taken_and_static_objects_stop_agents(reactive):
    front, _, speed, y = _agent(reactive, GREEN_CAR)
    assert front.max() > world.XB and np.allclose(y, Y2)  # through connector 11 onto lane 4
    assert front.max() < CONE_X - 0.15 and speed[-1] < 0.3 * speed.max()  # slowing down behind the cone


def test_open_loop_objects_replayed_unchanged(scenario, reactive):
    for i, obs in enumerate(reactive.observations):
        logged = scenario.observations[i]
        for tok in (_tok(PED), _tok(CONE)):
            a, b = np.flatnonzero(obs.track_token == tok), np.flatnonzero(logged.track_token == tok)
            assert len(a) == len(b) == 1
            for name in ("x", "y", "heading", "length", "width", "vx", "vy"):
                assert getattr(obs, name)[a[0]] == getattr(logged, name)[b[0]]


def test_nonreactive_replays_the_log(scenario):
    obs = LogObservation(scenario)
    for i in range(3):
        assert obs.observation() is scenario.observations[i]
        obs.update(i, i + 1, scenario.expert[i], 0.1)
    assert len(scenario.observations[0]) == 8  # every track but the late vehicle


def test_far_agents_are_removed(scenario, sim_cfg):
    obs = IDMObservation(scenario, replace(sim_cfg.idm_agents, radius_m=75.0))
    obs.update(0, 1, scenario.expert[0], 0.1)
    # ego centre at x 131.5: lead 61 m, follower 91 m, green car 86 m away
    assert set(obs.agents) == {_tok(LEAD)}

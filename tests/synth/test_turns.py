"""The expert turns: its routes through junctions take every turn kind, and on each kind of
connector the recorded rear axle stays on the connector's centreline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely

from cafe_ad.synth.config import load_synth_config
from cafe_ad.synth.expert import Expert
from cafe_ad.synth.recording import DT_S
from cafe_ad.synth.roadnet import Turn
from cafe_ad.synth.traffic.lanegeom import NONE

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
# |rear axle - connector centreline| on a connector: the tracking law's bound, right turns entered at
# 8 m/s included (steering-rate limited; pure pursuit with a
# 4 m+ lookahead cut the connectors by 0.3-0.4 m, enough to leave the lane on a curve)
CONNECTOR_TOLERANCE_M = 0.25
SPEED_GAIN_PER_S = 0.8  # speed command of the test driver: a = gain x (target - v)
APPROACH_M = 40.0  # the lane before the connector is at least this long (the ego arrives settled)


@pytest.fixture(scope="module")
def town():
    from cafe_ad.synth.town import build_town
    from cafe_ad.synth.traffic.lanegeom import LaneTable

    cfg = load_synth_config(PARAMS)
    net = build_town("us-ma-boston", cfg.seed, cfg.town)
    return LaneTable.from_network(net), cfg


def _connectors_of(table, turn: Turn) -> list[tuple[int, int]]:
    """(lane before, connector) pairs of one turn kind, the lane at least APPROACH_M long."""
    out = []
    for lane in np.flatnonzero(~table.is_connector & (table.length > APPROACH_M)):
        for c in table.succ[lane]:
            if c != NONE and table.turn[c] == turn:
                out.append((int(lane), int(c)))
    return out


def _anticipated_speed(table, ex: Expert, decel: float) -> float:
    """The speed limit, braking comfortably ahead of a lower limit on the next route lane (as the IDM's
    desired speed)."""
    lim = table.speed_limit[ex.lane()]
    nxt = ex.route.lanes[min(ex.lane_pos + 1, len(ex.route.lanes) - 1)]
    return float(min(lim, np.sqrt(table.speed_limit[nxt] ** 2 + 2.0 * decel * max(ex.distance_to_lane_end(), 0.0))))


def test_routes_through_junctions_take_each_turn_kind(town):
    table, cfg = town
    weights = np.asarray(cfg.expert.turn_weights, np.float64)
    counts = np.zeros(len(Turn), np.int64)
    starts = np.flatnonzero(~table.is_connector)
    for k, lane in enumerate(starts[:: max(len(starts) // 40, 1)]):
        ex = Expert(table, cfg.expert, np.random.default_rng(k), int(lane), weights)
        conn = [c for c in ex.route.lanes if table.is_connector[c]]
        counts += np.bincount(table.turn[conn], minlength=len(Turn))
    assert (counts[[Turn.STRAIGHT, Turn.LEFT, Turn.RIGHT]] > 0).all(), counts
    # the ego turns at a good share of its junctions (a city drive, not a straight corridor)
    assert (counts[Turn.LEFT] + counts[Turn.RIGHT]) / counts.sum() > 0.25, counts


@pytest.mark.parametrize("turn", [Turn.STRAIGHT, Turn.LEFT, Turn.RIGHT])
def test_expert_follows_the_connector_centreline(town, turn):
    table, cfg = town
    pairs = _connectors_of(table, turn)
    assert pairs, f"no {turn.name} connector in the town"
    rng = np.random.default_rng(int(turn))
    worst = []
    for lane, conn in [pairs[i] for i in rng.choice(len(pairs), min(4, len(pairs)), replace=False)]:
        ex = Expert(table, cfg.expert, np.random.default_rng(0), lane, np.asarray(cfg.expert.turn_weights))
        ex.reroute(0, [lane, conn])
        line = shapely.LineString(table.centerline(conn))
        on_conn, d = False, []
        for _ in range(int(60.0 / DT_S)):
            target = _anticipated_speed(table, ex, cfg.expert.idm.comfort_decel)
            ex.step(ex.command(SPEED_GAIN_PER_S * (target - ex.state.v), DT_S), DT_S)
            if ex.lane() == conn:
                on_conn = True
                d.append(shapely.distance(shapely.Point(ex.state.x, ex.state.y), line))
            elif on_conn:
                break
        assert on_conn and len(d) > 5, "the ego never drove the connector"
        worst.append(max(d))
    assert max(worst) < CONNECTOR_TOLERANCE_M, worst

"""The expert's room on the map: the drivable area reaches ``gutter_m`` beyond the outer lane
boundaries (road segments and junctions, curb to curb as nuPlan's road surfaces), and a recorded
drive with turns and lane changes keeps every ego corner inside it.

Why it matters: log replay runs the logged expert through nuPlan's LQR tracker, which starts at
steering 0 and lags a turn by up to ~0.6 m; with the drivable area ending at the outer lane
boundary that lag alone failed drivable_area_compliance (tolerance 0.3 m) on half of the
Test14-hard scenarios of the default root.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.synth.config import load_synth_config
from cafe_ad.synth.episodes import Episode, EpisodeKind, kind_configs
from cafe_ad.synth.recording import Pacifica
from cafe_ad.synth.roadnet import Turn
from cafe_ad.synth.town import SITES, build_town
from cafe_ad.synth.town.to_map import network_to_map

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
EDGE_EPS_M = 0.05  # probe this far inside the gutter's outer edge
END_SKIP_M = 1.5  # ... away from a lane's ends (a mouth's corner is the curb's corner)
DRIVE_S = 120.0


@pytest.fixture(scope="module")
def cfg():
    return load_synth_config(PARAMS)


@pytest.fixture(scope="module", params=["us-ma-boston", "us-nv-las-vegas-strip"])
def town(request, cfg):
    net = build_town(request.param, cfg.seed, cfg.town)
    return net, MapAPI(network_to_map(net, SITES[request.param].map.version))


def _outward(boundary: np.ndarray, centerline: np.ndarray, d: float) -> np.ndarray:
    """Points of ``boundary`` moved ``d`` further away from the centerline (nearest vertex)."""
    near = centerline[np.argmin(np.hypot(*(boundary[:, None] - centerline[None]).transpose(2, 0, 1)), axis=1)]
    u = boundary - near
    return boundary + d * u / np.maximum(np.hypot(*u.T), 1e-9)[:, None]


def _inner(pts: np.ndarray) -> np.ndarray:
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    return pts[(s > END_SKIP_M) & (s < s[-1] - END_SKIP_M)]


def test_gutter_beyond_curb_lanes_is_drivable(town, cfg):
    net, api = town
    g = cfg.town.gutter_m - EDGE_EPS_M
    assert g > 0
    probes = []
    for lane in net.lanes.values():
        if lane.is_connector:
            continue
        if lane.right_neighbor is None:  # the curb side (right-hand traffic towns: the right boundary)
            probes.append(_inner(_outward(lane.right_boundary, lane.centerline, g)))
    pts = np.concatenate(probes)
    inside = api.in_drivable_area(pts) | api.is_in_lane_or_connector(pts)
    assert inside.mean() > 0.99, inside.mean()  # the curb lanes of right-hand towns; left-hand ones by side


@pytest.mark.parametrize("turn", [Turn.LEFT, Turn.RIGHT, Turn.STRAIGHT])
def test_gutter_around_connectors_is_drivable(town, cfg, turn):
    net, api = town
    g = cfg.town.gutter_m - EDGE_EPS_M
    pts = [
        _inner(_outward(b, c.centerline, g))
        for c in net.lanes.values()
        if c.is_connector and c.turn == turn
        for b in (c.left_boundary, c.right_boundary)
    ]
    pts = np.concatenate(pts)
    inside = api.in_drivable_area(pts) | api.is_in_lane_or_connector(pts)
    assert inside.all(), f"{(~inside).sum()} of {len(pts)} probes {cfg.town.gutter_m} m outside {turn.name} connectors"


def _corners(rec) -> np.ndarray:
    c = rec.ego.center_xy()
    h = rec.ego.heading
    hl, hw = 0.5 * Pacifica.LENGTH, 0.5 * Pacifica.WIDTH
    u, n = np.stack([np.cos(h), np.sin(h)], -1), np.stack([-np.sin(h), np.cos(h)], -1)
    return np.stack([c + a * hl * u + b * hw * n for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1))], 1)


def test_recorded_drive_keeps_every_corner_on_the_road(cfg):
    """Urban drives in Boston (tight blocks) that turn left and right and change lanes: no ego
    corner ever leaves the lanes, junctions and road surfaces."""
    from cafe_ad.synth.traffic.lanegeom import NONE
    from cafe_ad.synth.world import TownContext, World

    net = build_town("us-ma-boston", cfg.seed, cfg.town)
    api = MapAPI(network_to_map(net, SITES["us-ma-boston"].map.version))
    eager = dataclasses.replace(cfg.expert, lane_change_rate_per_s=0.5)
    sim = dataclasses.replace(cfg.sim(), expert=eager)
    ctx = TownContext(net, sim)
    t = ctx.table
    driven: set[int] = set()
    lane_changes = 0
    for seed in (2, 3, 4):  # together they take every manoeuvre (which drive takes which is the seed's)
        world = World(ctx, sim, np.random.default_rng(seed), DRIVE_S, "t", "veh-01", 0)
        world.episodes = [Episode(EpisodeKind.URBAN, 0.0, DRIVE_S, kind_configs(cfg.episodes)[EpisodeKind.URBAN])]
        rec = world.run()
        lanes = t.index_of(rec.ego.lane_id)
        driven |= set(t.turn[np.unique(lanes[t.is_connector[lanes]])].tolist())
        moves = np.flatnonzero(lanes[1:] != lanes[:-1])
        lane_changes += sum(
            lanes[i + 1] in (t.left[lanes[i]], t.right[lanes[i]])
            for i in moves
            if t.left[lanes[i]] != NONE or t.right[lanes[i]] != NONE
        )
        pts = _corners(rec).reshape(-1, 2)
        inside = api.in_drivable_area(pts) | api.is_in_lane_or_connector(pts)
        assert inside.all(), f"seed {seed}: {(~inside).sum()} ego corners off the road"
    assert {Turn.LEFT, Turn.RIGHT} <= driven, driven
    assert lane_changes, "no lane change"

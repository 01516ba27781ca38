"""time_to_collision_within_bound on constructed approaches with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.sim.metrics import compute_metrics
from cafe_ad.sim.metrics.context import MetricContext
from cafe_ad.sim.metrics.ttc import candidate_rows, time_to_collision
from tests.sim.metric_fixtures import LANE1_Y, VEHICLE, metrics_config, network, scenario, straight_ego, tracks


@pytest.fixture(scope="module")
def api():
    return network()


@pytest.fixture(scope="module")
def cfg():
    return metrics_config()


def _ttc(api, cfg, ego, rows):
    ctx = MetricContext(scenario(ego, tracks(rows)), api, cfg)
    cand = candidate_rows(
        ctx.ego,
        ctx.tracks,
        ctx.collisions,
        ctx.lanes.in_common_or_connected,
        ctx.lanes.rear_axle_in_intersection,
        cfg.collisions,
    )
    return time_to_collision(ctx.ego, ctx.tracks, cand, ctx.collisions.at_fault_frames, cfg.ttc), ctx


@pytest.mark.parametrize("ahead_m, lo, hi, score", [(10.0, 0.5, 0.6, 0.0), (50.0, np.inf, np.inf, 1.0)])
def test_stopped_car_ahead(api, cfg, ahead_m, lo, hi, score):
    ego = straight_ego(5.0, 10.0, 6)
    rows = [(0, "s", VEHICLE, 5.0 + ahead_m, LANE1_Y, 0.0, 0.0)]  # centre-to-centre distance
    ttc, ctx = _ttc(api, cfg, ego, rows)
    assert lo - 1e-9 <= ttc[0] <= hi + 1e-9
    assert compute_metrics(ctx.trace, api, cfg)["time_to_collision_within_bound"].score == score


def test_gap_closed_in_one_second_passes(api, cfg):
    # 10 m/s towards a stopped car: bumper gap 9.6 m -> first overlap at t = 1.0 s > 0.95
    ego = straight_ego(5.0, 10.0, 2)
    rows = [(0, "s", VEHICLE, 5.0 + 5.176 / 2 + 4.5 / 2 + 9.95, LANE1_Y, 0.0, 0.0)]
    ttc, _ = _ttc(api, cfg, ego, rows)
    assert ttc[0] == pytest.approx(1.0)


def test_tracks_behind_and_stopped_ego_are_ignored(api, cfg):
    ego = straight_ego(30.0, 10.0, 2)
    behind = [(0, "b", VEHICLE, 20.0, LANE1_Y, 0.0, 20.0)]  # fast car 10 m behind: not a candidate
    ttc, _ = _ttc(api, cfg, ego, behind)
    assert np.isinf(ttc).all()
    stopped = straight_ego(5.0, 0.0, 2)
    ttc, _ = _ttc(api, cfg, stopped, [(0, "s", VEHICLE, 12.0, LANE1_Y, np.pi, 10.0)])
    assert np.isinf(ttc[0])


def test_projection_uses_track_speed_along_its_heading(api, cfg):
    # a car 20 m ahead driving away at the ego's speed never closes the gap; head-on it does
    ego = straight_ego(5.0, 10.0, 2)
    away, _ = _ttc(api, cfg, ego, [(0, "a", VEHICLE, 25.0, LANE1_Y, 0.0, 10.0)])
    head_on, _ = _ttc(api, cfg, ego, [(0, "h", VEHICLE, 25.0, LANE1_Y, np.pi, 10.0)])
    assert np.isinf(away[0])
    gap = 20.0 - 5.176 / 2 - 4.5 / 2
    assert head_on[0] == pytest.approx(np.ceil(gap / 20.0 * 10 - 1e-9) / 10)

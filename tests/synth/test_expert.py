"""The expert ego: stays in its lane, human-like accelerations and jerk, stops for red lights."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from cafe_ad.synth.config import load_synth_config
from cafe_ad.synth.episodes import EpisodeKind
from cafe_ad.synth.recording import DT_S

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"
LATERAL_BOUND_M = 0.6  # |rear axle - lane centerline| outside lane changes / pull-overs
ACCEL_BOUND = 3.0  # m/s^2, longitudinal and lateral (comfortable human driving)


@pytest.fixture(scope="module")
def drive():
    from cafe_ad.synth.town import build_town
    from cafe_ad.synth.world import TownContext, World

    cfg = load_synth_config(PARAMS)
    # lane keeping: no discretionary lane changes here (test_behaviour drives those)
    cfg = dataclasses.replace(cfg, expert=dataclasses.replace(cfg.expert, lane_change_rate_per_s=0.0))
    net = build_town("us-ma-boston", cfg.seed, cfg.town)
    ctx = TownContext(net, cfg.sim())
    return World(ctx, cfg.sim(), np.random.default_rng(3), 90.0, "t", "veh-01", 0).run(), net, cfg


def test_expert_stays_in_lane(drive):
    rec, net, _ = drive
    e = rec.ego
    proj = net.project(np.stack([e.x, e.y], 1), 5.0)
    steady = ~np.isin(rec.episode, [EpisodeKind.LANE_CHANGE, EpisodeKind.PICKUP_DROPOFF, EpisodeKind.WAITING])
    err = np.abs(proj.lateral)[steady & proj.valid]
    assert proj.valid.mean() > 0.99
    assert np.percentile(err, 99) < LATERAL_BOUND_M


def test_expert_accelerations_and_jerk_are_human_like(drive):
    rec, _, cfg = drive
    e = rec.ego
    assert np.abs(e.ax).max() <= cfg.expert.idm.max_decel + 1e-9
    assert np.percentile(np.abs(e.ax), 99) < ACCEL_BOUND
    assert np.percentile(np.abs(e.ay), 99) < ACCEL_BOUND
    jerk = np.diff(e.ax) / DT_S
    assert np.percentile(np.abs(jerk), 99) <= cfg.expert.max_jerk + 1e-6
    assert e.speed.max() < 1.2 * max(l.speed_limit_mps for l in drive[1].lanes.values())


def test_expert_moves_and_records_consistent_kinematics(drive):
    rec, _, _ = drive
    e = rec.ego
    assert np.hypot(np.diff(e.x), np.diff(e.y)).sum() > 50.0  # it actually drives
    # positions integrate the recorded speed and heading (rear axle, no side slip)
    step = np.hypot(np.diff(e.x), np.diff(e.y))
    assert np.allclose(step, 0.5 * (e.vx[1:] + e.vx[:-1]) * DT_S, atol=0.02)
    assert np.all(np.diff(e.timestamp_us) == 50_000)


def test_firm_stop_is_the_kinematic_deceleration_to_the_standstill_gap():
    from cafe_ad.synth.expert import STANDING_OBSTACLE_MPS, firm_stop

    s0, finish = 2.5, 1.5
    # below the finish speed, braking for a standing obstacle: v^2 / (2 room), whatever the IDM says
    assert firm_stop(-0.2, 1.0, s0 + 0.5, 0.0, s0, finish) == pytest.approx(-1.0)
    assert firm_stop(-3.0, 1.0, s0 + 0.5, 0.0, s0, finish) == pytest.approx(-1.0)
    # otherwise the IDM's command stands
    assert firm_stop(0.4, 1.0, s0 + 0.5, 0.0, s0, finish) == 0.4  # not braking
    assert firm_stop(-0.2, 2.0, s0 + 0.5, 0.0, s0, finish) == -0.2  # still fast
    assert firm_stop(-0.2, 1.0, s0 + 0.5, STANDING_OBSTACLE_MPS + 0.1, s0, finish) == -0.2  # obstacle moves
    assert firm_stop(-0.2, 1.0, s0 - 0.1, 0.0, s0, finish) == -0.2  # already inside the gap
    assert firm_stop(-0.2, 0.0, s0 + 0.5, 0.0, s0, finish) == -0.2  # standing
    # followed step by step, the rate stays constant and the ego stops at the standstill gap
    v, gap, dt, rates = 1.2, s0 + 1.2, 0.01, []
    while v > 0.0:
        a = firm_stop(-0.1, v, gap, 0.0, s0, finish)
        rates.append(a)
        gap -= v * dt + 0.5 * a * dt * dt
        v = max(v + a * dt, 0.0)
    assert gap == pytest.approx(s0, abs=0.02)
    assert np.ptp(rates[:-2]) < 0.05 and rates[0] == pytest.approx(-0.6)

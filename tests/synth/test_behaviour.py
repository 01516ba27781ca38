"""Scripted episodes behave like a human driver: PUDO stops inside PUDO zones, cruising reaches
arterial speeds, and the ego never overlaps another road user's box."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from cafe_ad.synth.config import load_synth_config
from cafe_ad.synth.episodes import Episode, EpisodeKind, kind_configs
from cafe_ad.synth.recording import DT_S

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / "params.yaml"
HIGH_SPEED_MPS = 9.0  # nuPlan's high_magnitude_speed bound [C]
DURATION_S = 80.0


def _bench():
    spec = importlib.util.spec_from_file_location("bench_dist", ROOT / "benchmarks" / "bench_synth_distribution.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def town():
    from cafe_ad.synth.town import build_town
    from cafe_ad.synth.world import TownContext

    cfg = load_synth_config(PARAMS)
    return TownContext(build_town("us-nv-las-vegas-strip", cfg.seed, cfg.town), cfg.sim()), cfg


def _lane_before_pudo(ctx) -> int:
    """A lane two hops (lane -> connector -> PUDO lane) before a PUDO zone."""
    t = ctx.table
    for lane in np.flatnonzero(~t.is_connector):
        for conn in t.succ[lane][t.succ[lane] >= 0]:
            nxt = t.succ[conn][t.succ[conn] >= 0]
            if ctx.pudo_lane[nxt].any():
                return int(lane)
    raise AssertionError("the town has no PUDO zone")


def _drive(town, kind: EpisodeKind, seed: int, start_lane: int | None = None):
    from cafe_ad.synth.expert import Expert
    from cafe_ad.synth.world import World

    ctx, cfg = town
    world = World(ctx, cfg.sim(), np.random.default_rng(seed), DURATION_S, "t", "veh-01", 0)
    if start_lane is not None:
        world.expert = Expert(ctx.table, cfg.expert, world.rng, start_lane, world.turn_w)
    world.episodes = [Episode(kind, 0.0, DURATION_S, kind_configs(cfg.episodes)[kind])]
    return world, world.run()


@pytest.mark.parametrize("seed", [1, 2])
def test_pickup_stop_lies_inside_a_pudo_polygon(town, seed):
    from cafe_ad.synth.world import pudo_stops_inside

    world, rec = _drive(town, EpisodeKind.PICKUP_DROPOFF, seed, _lane_before_pudo(town[0]))
    inside, total = pudo_stops_inside(world)
    assert total >= 1, "the ego never reached its pickup stop"
    assert inside == total
    # it stood there: a run of standstill frames at the stop
    f0 = world.stop_events[0][0]
    assert (rec.ego.speed[f0 : f0 + int(5.0 / DT_S)] < 0.3).all()


def test_cruise_exceeds_high_speed_on_an_arterial(town):
    ctx, _ = town
    t = ctx.table
    start = int(np.flatnonzero(ctx.arterial & ~t.is_connector & (t.length > 90.0))[0])
    _, rec = _drive(town, EpisodeKind.CRUISE, 5, start)
    lane_idx = t.index_of(rec.ego.lane_id)
    on_arterial = ctx.arterial[lane_idx] & ~t.is_connector[lane_idx]
    assert on_arterial.mean() > 0.5  # cruising keeps to the arterials
    assert rec.ego.speed[on_arterial].max() > HIGH_SPEED_MPS


def test_box_overlap_detects_overlap_and_separation():
    b = _bench()
    one = np.zeros(1)
    a = b.box_corners(one, one, one, np.full(1, 4.0), np.full(1, 2.0))
    near = b.box_corners(one + 3.5, one, one + 0.3, np.full(1, 4.0), np.full(1, 2.0))
    far = b.box_corners(one + 5.0, one, one, np.full(1, 4.0), np.full(1, 2.0))
    assert b.boxes_overlap(a, near)[0] and not b.boxes_overlap(a, far)[0]


@pytest.mark.parametrize("kind", [EpisodeKind.CONGESTION, EpisodeKind.URBAN])
def test_ego_never_overlaps_an_agent(town, kind):
    _, rec = _drive(town, kind, 7)
    assert sum(_bench().ego_collisions(rec).values()) == 0


def test_ego_changes_lanes_into_a_free_gap_and_ends_centred(town):
    import dataclasses

    from cafe_ad.synth.expert import Expert
    from cafe_ad.synth.world import World

    ctx, cfg = town
    t = ctx.table
    eager = dataclasses.replace(
        cfg.expert, lane_change_rate_per_s=1.0, lane_change_cooldown_s=8.0, lane_change_min_speed_mps=6.0
    )
    sim = dataclasses.replace(cfg.sim(), expert=eager)
    start = int(np.flatnonzero(ctx.arterial & ~t.is_connector & (t.left >= 0) & (t.length > 90.0))[0])
    # which lane changes the ego drives on out of (rather than slowing behind traffic) depends on
    # the traffic the seed draws: a few drives give some
    checked = 0
    for seed in (4, 5, 6):
        world = World(ctx, sim, np.random.default_rng(seed), DURATION_S, "t", "veh-01", 0)
        world.expert = Expert(t, eager, world.rng, start, np.asarray(eager.turn_weights))
        world.episodes = [Episode(EpisodeKind.URBAN, 0.0, DURATION_S, kind_configs(cfg.episodes)[EpisodeKind.URBAN])]
        rec = world.run()
        lane = t.index_of(rec.ego.lane_id)
        moves = np.flatnonzero(lane[1:] != lane[:-1])
        sideways = [i for i in moves if lane[i + 1] in (t.left[lane[i]], t.right[lane[i]])]
        assert sideways, f"seed {seed}: the ego never changed lanes"
        assert sum(_bench().ego_collisions(rec).values()) == 0
        # a second after the lane-change time the rear axle is back on the new lane's centreline,
        # when the ego kept driving (it moves sideways only while it rolls)
        proj = ctx.net.project(np.stack([rec.ego.x, rec.ego.y], 1), 5.0)
        for i in sideways:
            # the lane change lasts longer at low speed (never steeper than lane_change_max_heading_rad)
            width = 2.0 * t.half_width[lane[i + 1]]
            need = 15.0 / 8.0 * width / (rec.ego.speed[i] * np.tan(cfg.expert.lane_change_max_heading_rad))
            settle = int((max(cfg.expert.lane_change_duration_s, need) + 1.0) / DT_S)
            if (
                i + settle < len(lane)
                and lane[i + settle] == lane[i + 1]
                and rec.ego.speed[i : i + settle].min() > cfg.expert.lane_change_min_speed_mps
            ):
                checked += 1
                # never steeper than the bound (the quintic's slope, the tracking adds little); the
                # change is timed at its starting speed, so slowing during it steepens it by v0 / v
                dh = np.abs(np.angle(np.exp(1j * (rec.ego.heading[i : i + settle] - proj.heading[i : i + settle]))))
                v = rec.ego.speed[i : i + settle]
                bound = np.tan(cfg.expert.lane_change_max_heading_rad) * rec.ego.speed[i] / v
                assert (np.tan(dh) < bound + 0.03).all(), (seed, i, dh.max())
                assert abs(proj.lateral[i + settle]) < 0.3, (seed, i, proj.lateral[i + settle])
    assert checked, "no lane change was driven out of"


def _tag_counts(town, kind: EpisodeKind, seeds) -> tuple[dict[str, int], list]:
    from cafe_ad.synth.taggers import tag_drive
    from cafe_ad.synth.taggers.emit import tag_histogram

    ctx, cfg = town
    total: dict[str, int] = {}
    recs = []
    for seed in seeds:
        _, rec = _drive(town, kind, seed)
        recs.append(rec)
        for name, n in tag_histogram(tag_drive(rec, ctx.net, cfg.tags)).items():
            total[name] = total.get(name, 0) + n
    return total, recs


def test_long_vehicle_episode_puts_the_ego_behind_the_bus(town):
    """The bus crawls along the ego's route and the ego does not overtake it: behind_long_vehicle
    (3-10 m behind a vehicle longer than 8 m, same lane [C]) is tagged."""
    counts, _ = _tag_counts(town, EpisodeKind.LONG_VEHICLE, (1, 3))
    assert counts.get("behind_long_vehicle", 0) > 0, counts


def test_stops_end_at_a_firm_deceleration(town):
    """The last of a stop is braked at a steady rate (expert.stop_finish_speed_mps), not crept at the
    IDM's vanishing one: stopping_with_lead (a < -0.6 at v < 0.3, lead within 6 m [C]) occurs."""
    counts, recs = _tag_counts(town, EpisodeKind.RED_LIGHT_QUEUE, (1, 3))
    assert counts.get("stopping_with_lead", 0) > 0, counts
    ends = []
    for rec in recs:
        v = rec.ego.speed
        ends.append(rec.ego.ax[(v > 0.02) & (v < 0.3) & (np.r_[np.diff(v), 0.0] < 0.0)])
    # the IDM alone ended its stops at a median -0.19 m/s^2 on these drives
    assert np.median(np.concatenate(ends)) < -0.4

"""Scenario-tagger throughput: frames tagged per second (prints figures; no targets asserted).

A ``DURATION_S`` drive at 20 Hz through a synthetic Las Vegas town (``build_town``): the ego
follows a chain of successor lanes with a stop-and-go speed profile; ``N_TRACKS`` tracks
(vehicles, pedestrians, bicycles, cones) ride along the same path at random offsets, each
observed for a random window. Times the map index build, the per-frame context + predicates
(``type_masks``) and the whole ``tag_drive`` (with emission).
"""

from __future__ import annotations

import time

import numpy as np

from cafe_ad.synth.recording import (
    DT_S,
    FRAME_RATE_HZ,
    AgentTracks,
    Category,
    EgoTrack,
    Recording,
    Scenes,
    SignalStates,
)
from cafe_ad.synth.taggers import build_map_index, load_tagger_config, tag_drive, tag_histogram, type_masks
from cafe_ad.synth.town import build_town

DURATION_S, N_TRACKS, SEED, REPEATS = 600.0, 300, 0, 3
LOCATION = "us-nv-las-vegas-strip"


def lane_chain(net, rng, length_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(P, 2) polyline along successor lanes and (P,) lane id of each vertex."""
    lid = int(rng.choice([i for i, ln in net.lanes.items() if not ln.is_connector]))
    pts, ids, total = [], [], 0.0
    while total < length_m:
        ln = net.lanes[lid]
        pts.append(ln.centerline[:-1])
        ids.append(np.full(len(ln.centerline) - 1, lid))
        total += ln.length
        succ = [s for s in ln.successors if s in net.lanes]
        if not succ:
            break
        lid = int(rng.choice(succ))
    return np.concatenate(pts), np.concatenate(ids)


def make_drive(net, rng) -> Recording:
    T = int(DURATION_S * FRAME_RATE_HZ)
    knots = rng.uniform(0, 14, size=40) * (rng.random(40) > 0.25)
    v = np.interp(np.linspace(0, 39, T), np.arange(40), knots)
    s = np.concatenate([[0], np.cumsum(v[:-1] * DT_S)])
    poly, ids = lane_chain(net, rng, s[-1] + 50)
    seg = np.hypot(*np.diff(poly, axis=0).T)
    arc = np.concatenate([[0], np.cumsum(seg)])
    s = np.minimum(s, arc[-1] - 1)
    x, y = np.interp(s, arc, poly[:, 0]), np.interp(s, arc, poly[:, 1])
    k = np.clip(np.searchsorted(arc, s, side="right") - 1, 0, len(seg) - 1)
    d = np.diff(poly, axis=0)[k]
    heading = np.arctan2(d[:, 1], d[:, 0])
    ax = np.gradient(v, DT_S)
    yaw = np.gradient(np.unwrap(heading), DT_S)
    z = np.zeros(T)
    ego = EgoTrack(
        np.arange(T, dtype=np.int64) * 50_000,
        x,
        y,
        heading,
        v,
        z,
        ax,
        v * yaw,
        yaw,
        ids[k].astype(np.int64),
        np.unique(ids),
    )

    cat = rng.choice(
        [Category.VEHICLE, Category.PEDESTRIAN, Category.BICYCLE, Category.TRAFFIC_CONE],
        size=N_TRACKS,
        p=[0.6, 0.25, 0.05, 0.1],
    ).astype(np.int8)
    length = np.where(cat == Category.VEHICLE, rng.choice([4.5, 12.0], N_TRACKS, p=[0.9, 0.1]), 0.7)
    off = rng.uniform(-30, 30, N_TRACKS)
    sa = np.clip(
        s[:, None] + off[None, :] + rng.uniform(-2, 2, N_TRACKS) * np.arange(T)[:, None] * DT_S, 0, arc[-1] - 1
    )
    lat = rng.choice([0.0, 3.5, -3.5, 6.0], N_TRACKS)
    ka = np.clip(np.searchsorted(arc, sa, side="right") - 1, 0, len(seg) - 1)
    da = np.diff(poly, axis=0)[ka]
    h = np.arctan2(da[..., 1], da[..., 0])
    axy = np.stack([np.interp(sa, arc, poly[:, 0]), np.interp(sa, arc, poly[:, 1])], -1)
    ax_, ay_ = axy[..., 0] - lat * np.sin(h), axy[..., 1] + lat * np.cos(h)
    spd = np.gradient(sa, DT_S, axis=0)
    start = rng.integers(0, T, N_TRACKS)
    life = rng.integers(200, 4000, N_TRACKS)
    frames = np.arange(T)[:, None]
    valid = (frames >= start) & (frames < start + life)
    lane = np.where((lat == 0) & (cat != Category.PEDESTRIAN), ids[ka], -1).astype(np.int64)
    agents = AgentTracks(
        cat,
        np.full(N_TRACKS, 1.9),
        length,
        np.full(N_TRACKS, 1.6),
        np.zeros(N_TRACKS, bool),
        length > 8,
        cat == Category.TRAFFIC_CONE,
        valid,
        ax_,
        ay_,
        h,
        spd * np.cos(h),
        spd * np.sin(h),
        lane,
    )
    scenes = Scenes(np.array([0]), np.array([T]), np.array([T - 1]), ((0,),))
    return Recording(
        "bench",
        LOCATION,
        "veh-01",
        net.epsg,
        ego,
        agents,
        SignalStates(np.zeros(0, np.int64), np.zeros((T, 0), np.int8)),
        scenes,
        np.zeros(T, np.int16),
        ("bench",),
    )


def main() -> None:
    cfg = load_tagger_config()
    rng = np.random.default_rng(SEED)
    net = build_town(LOCATION, SEED)
    t0 = time.perf_counter()
    idx = build_map_index(net, cfg.lead.lane_path_depth)
    t_index = time.perf_counter() - t0
    rec = make_drive(net, rng)
    T = rec.num_frames
    best_masks = best_tags = np.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        type_masks(rec, idx, cfg)
        best_masks = min(best_masks, time.perf_counter() - t0)
        t0 = time.perf_counter()
        tags = tag_drive(rec, idx, cfg)
        best_tags = min(best_tags, time.perf_counter() - t0)
    print(f"town {LOCATION}: {len(net.lanes)} lanes/connectors; map index build {t_index * 1e3:.0f} ms")
    print(f"drive: {T} frames ({DURATION_S:.0f} s at 20 Hz), {N_TRACKS} tracks, {int(rec.agents.valid.sum())} boxes")
    print(f"type_masks: {best_masks:.3f} s  -> {T / best_masks:,.0f} frames/s  (best of {REPEATS})")
    print(
        f"tag_drive : {best_tags:.3f} s  -> {T / best_tags:,.0f} frames/s  ({len(tags)} tags, "
        f"{len(tag_histogram(tags))} types)"
    )


if __name__ == "__main__":
    main()

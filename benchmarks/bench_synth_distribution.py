"""How nuPlan-like is the default synthetic world? Generates the default profile (``synth`` of
params.yaml) into a temporary root and prints the scenario-type distribution and ego behaviour:

  tags total, static share, the types above the mean count (and which of CAFE-AD's 8 dominant
  types are among them), the 14 challenge types' shares, the top-15 types, ego speed percentiles
  (overall and in cruise episodes), the longest standstill (overall and outside the deliberate
  pickup/waiting stops), PUDO stops inside a PUDO polygon, and ego-agent box overlaps.

    .venv/bin/python benchmarks/bench_synth_distribution.py [--logs 12] [--seed S] [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing as mp
import tempfile
import time
from pathlib import Path

import numpy as np

PARAMS = Path(__file__).resolve().parents[1] / "params.yaml"
TOP_K = 15
SPEED_PERCENTILES = (50, 75, 90, 95, 99)


def box_corners(
    cx: np.ndarray, cy: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray
) -> np.ndarray:
    """(..., 4, 2) corners of oriented boxes centred at (cx, cy)."""
    c, s = np.cos(heading)[..., None], np.sin(heading)[..., None]
    lon = np.array([0.5, 0.5, -0.5, -0.5]) * np.asarray(length)[..., None]
    lat = np.array([0.5, -0.5, -0.5, 0.5]) * np.asarray(width)[..., None]
    return np.stack([cx[..., None] + c * lon - s * lat, cy[..., None] + s * lon + c * lat], axis=-1)


def boxes_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(P,) bool: oriented boxes a[p] and b[p] ((P, 4, 2) corners) overlap (separating-axis test)."""
    sep = np.zeros(len(a), bool)
    for box in (a, b):
        for k in (0, 1):  # the two edge normals of each box
            edge = box[:, k + 1] - box[:, k]
            axis = np.stack([-edge[:, 1], edge[:, 0]], axis=1)
            pa = np.einsum("pcd,pd->pc", a, axis)
            pb = np.einsum("pcd,pd->pc", b, axis)
            sep |= (pa.max(1) < pb.min(1)) | (pb.max(1) < pa.min(1))
    return ~sep


def ego_collisions(rec) -> dict[str, int]:
    """Frames x agents whose box overlaps the ego box, per agent category name (over a Recording)."""
    from cafe_ad.synth.recording import CATEGORY_NAMES, Pacifica

    e, ag = rec.ego, rec.agents
    cxy = e.center_xy()
    dist = np.hypot(ag.x - cxy[:, :1], ag.y - cxy[:, 1:])
    reach = 0.5 * np.hypot(Pacifica.LENGTH, Pacifica.WIDTH) + 0.5 * np.hypot(ag.length, ag.width)[None, :]
    fr, tr = np.nonzero(ag.valid & (dist < reach))
    out = {name: 0 for name in CATEGORY_NAMES}
    if not len(fr):
        return out
    ego_box = box_corners(
        cxy[fr, 0], cxy[fr, 1], e.heading[fr], np.full(len(fr), Pacifica.LENGTH), np.full(len(fr), Pacifica.WIDTH)
    )
    ag_box = box_corners(ag.x[fr, tr], ag.y[fr, tr], ag.heading[fr, tr], ag.length[tr], ag.width[tr])
    hit = boxes_overlap(ego_box, ag_box)
    for c, n in zip(*np.unique(ag.category[tr[hit]], return_counts=True)):
        out[CATEGORY_NAMES[int(c)]] += int(n)
    return out


def longest_run_s(mask: np.ndarray) -> float:
    """Longest run of True in a (T,) mask, seconds."""
    from cafe_ad.synth.recording import DT_S
    from cafe_ad.synth.taggers.emit import runs

    s, e = runs(mask)
    return float((e - s).max() * DT_S) if len(s) else 0.0


def _one(args) -> dict:
    from cafe_ad.synth import generator as g
    from cafe_ad.synth.episodes import EpisodeKind
    from cafe_ad.synth.taggers import tag_drive
    from cafe_ad.synth.world import World, pudo_stops_inside

    cfg, plan, root = args
    ctx, index = g._town(plan.location, cfg.seed, cfg.town, cfg.sim(), cfg.tags.lead.lane_path_depth)
    world = World(
        ctx, cfg.sim(), np.random.default_rng(plan.seed), cfg.log_duration_s, plan.name, plan.vehicle, plan.start_us
    )
    rec = world.run()
    tags = tag_drive(rec, index, cfg.tags)  # the same steps as generator.simulate
    g.write_recording(g.log_path(Path(root), cfg, plan), rec, tags, plan.date, cfg.naming.lidar_offset_us)
    hist: dict[str, int] = {}
    for t in tags.type:
        hist[t] = hist.get(t, 0) + 1
    v = rec.ego.speed
    deliberate = np.isin(rec.episode, (EpisodeKind.PICKUP_DROPOFF, EpisodeKind.WAITING))
    still = v < cfg.tags.motion.stationary_speed
    inside, total = pudo_stops_inside(world)
    return {
        "name": plan.name,
        "location": plan.location,
        "hist": hist,
        "speed": v,
        "cruise": rec.episode == EpisodeKind.CRUISE,
        "still_s": longest_run_s(still),
        "still_undeliberate_s": longest_run_s(still & ~deliberate),
        "collisions": ego_collisions(rec),
        "pudo_inside": inside,
        "pudo_stops": total,
    }


def main() -> None:
    from cafe_ad.scenarios.stats import count_types
    from cafe_ad.synth import generator as g
    from cafe_ad.synth.config import load_synth_config
    from cafe_ad.synth.taggers.report import CHALLENGE_TYPES, DOMINANT_TYPES, summarize

    ap = argparse.ArgumentParser()
    ap.add_argument("--logs", type=int, default=None)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args()
    cfg = load_synth_config(PARAMS)
    cfg = dataclasses.replace(cfg, **{k: v for k, v in (("logs", a.logs), ("seed", a.seed)) if v is not None})
    plans = g.plan_logs(cfg)
    t0 = time.time()
    with tempfile.TemporaryDirectory() as root:
        jobs = [(cfg, p, root) for p in plans]
        for p in jobs:
            g.log_path(Path(root), cfg, p[1]).parent.mkdir(parents=True, exist_ok=True)
        workers = a.workers or cfg.workers
        if workers > 1:
            with mp.get_context("spawn").Pool(workers) as pool:
                res = pool.map(_one, jobs)
        else:
            res = list(map(_one, jobs))
    wall = time.time() - t0
    hist: dict[str, int] = {}
    for r in res:
        for k, n in r["hist"].items():
            hist[k] = hist.get(k, 0) + n
    sm = summarize(hist, TOP_K)
    tc = count_types(np.repeat(np.array(list(hist), dtype=object), list(hist.values())))
    above = [(t, int(c)) for t, c, d in zip(tc.types, tc.counts, tc.dominant) if d]
    ch_total = sum(sm.challenge_counts.values()) or 1
    speed = np.concatenate([r["speed"] for r in res])
    cruise = np.concatenate([r["speed"][r["cruise"]] for r in res])
    coll: dict[str, int] = {}
    for r in res:
        for k, n in r["collisions"].items():
            coll[k] = coll.get(k, 0) + n
    out = {
        "logs": len(plans),
        "log_seconds": round(len(speed) * 0.05, 1),
        "wall_s": round(wall, 1),
        "tags_total": sm.total,
        "types_present": len(hist),
        "mean_count_per_type": round(tc.mean, 1),
        "static_share": round(sm.static_share, 3),
        "above_mean": above,
        "dominant_above_mean": f"{len(sm.dominant_above_mean)}/{len(DOMINANT_TYPES)} {list(sm.dominant_above_mean)}",
        "non_dominant_above_mean": [t for t, _ in above if t not in DOMINANT_TYPES],
        "challenge_total": sum(sm.challenge_counts.values()),
        "challenge_shares": {
            t: f"{sm.challenge_counts[t]} ({100 * sm.challenge_counts[t] / ch_total:.1f}%)"
            for t in sorted(CHALLENGE_TYPES, key=lambda t: -sm.challenge_counts[t])
        },
        "top": [f"{t} {n} ({1000 * n / max(sm.total, 1):.0f}/1000)" for t, n in sm.top],
        "ego_speed_pct": {p: round(float(np.percentile(speed, p)), 2) for p in SPEED_PERCENTILES},
        "ego_speed_max": round(float(speed.max()), 2),
        "cruise_speed_pct": {p: round(float(np.percentile(cruise, p)), 2) for p in SPEED_PERCENTILES}
        if len(cruise)
        else {},
        "share_frames_over_9mps": round(float((speed > 9.0).mean()), 3),
        "longest_standstill_s": max(r["still_s"] for r in res),
        "longest_standstill_outside_pudo_waiting_s": max(r["still_undeliberate_s"] for r in res),
        "pudo_stops_inside_polygon": f"{sum(r['pudo_inside'] for r in res)}/{sum(r['pudo_stops'] for r in res)}",
        "ego_collisions": coll,
        "ego_collision_count": sum(coll.values()),
    }
    for k, v in out.items():
        print(f"{k}: {json.dumps(v)}")


if __name__ == "__main__":
    main()

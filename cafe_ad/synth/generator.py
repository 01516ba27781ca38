"""Synthetic nuPlan root: maps of the four towns and one log DB per simulated drive.

Logs are generated and written one at a time (never all in memory), optionally in parallel
processes; each log has its own seed derived from the root seed and its index, so a log's bytes
do not depend on the number of workers or on which logs already exist. Every DB is written
under a temporary name and renamed when complete (``LogWriter``), so a rerun skips the logs that
exist and regenerates the rest; ``COMPLETE.json`` is written last.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Optional

import numpy as np

from cafe_ad.execution import ExecutorConfig, run_tasks, unchecked_local
from cafe_ad.io import write_json
from cafe_ad.nuplan.log_writer import LogWriter, yaw_to_quaternion
from cafe_ad.nuplan.tokens import derive_tokens
from cafe_ad.outputs import TASK_LEDGER_FILE
from cafe_ad.synth.config import SynthConfig
from cafe_ad.synth.recording import CATEGORY_NAMES, DT_S, LIGHT_STATUS_NAMES, NO_AGENT, Pacifica, Recording, Tags

LOCATIONS = ("us-nv-las-vegas-strip", "us-pa-pittsburgh-hazelwood", "us-ma-boston", "sg-one-north")
LOGS_SUBDIR = Path("nuplan-v1.1") / "splits"
COMPLETE_MARKER = "COMPLETE.json"
MAPS_VERSION = "nuplan-maps-v1.0"
LIDAR_MODEL = "synthetic-merged"  # lidar.model of the one MergedPointCloud sensor
LIDAR_TRANSLATION = [1.5, 0.0, 1.9]  # m, roof-top sensor relative to the rear axle (illustrative)
LIDAR_ROTATION = [1.0, 0.0, 0.0, 0.0]


@dataclass(frozen=True)
class LogPlan:
    """What one log will be: its index, name, location, vehicle, start time and seed."""

    index: int
    name: str
    location: str
    vehicle: str
    date: str
    start_us: int
    seed: int


def location_sequence(weights: dict[str, float], n: int) -> list[str]:
    """Locations for n logs by smooth weighted round robin: deterministic, every location
    appears in proportion to its weight, the heaviest first."""
    names = sorted(weights, key=lambda k: (-weights[k], k))
    w = np.array([weights[k] for k in names], dtype=np.float64)
    credit, out = np.zeros(len(names)), []
    for _ in range(n):
        credit += w
        i = int(np.argmax(credit))
        credit[i] -= w.sum()
        out.append(names[i])
    return out


def plan_logs(cfg: SynthConfig) -> list[LogPlan]:
    """The name, location and seed of every log, nuPlan style: 'YYYY.MM.DD.HH.MM.SS_veh-NN_SSSSS_EEEEE'."""
    locs = location_sequence(cfg.naming.location_weights, cfg.logs)
    day0 = dt.datetime.strptime(cfg.naming.start_date, "%Y.%m.%d")
    plans = []
    for k in range(cfg.logs):
        seed = int(np.random.SeedSequence([cfg.seed, k]).generate_state(1)[0])
        rng = np.random.default_rng(seed)
        start = day0 + dt.timedelta(days=k, seconds=int(rng.integers(7 * 3600, 20 * 3600)))
        seg0 = int(rng.integers(0, 5000))
        seg1 = seg0 + int(round(cfg.log_duration_s * 2.5))  # nuPlan segment counters run at ~2.5 per s
        veh = f"veh-{cfg.naming.vehicles[k % len(cfg.naming.vehicles)]:02d}"
        name = f"{start:%Y.%m.%d.%H.%M.%S}_{veh}_{seg0:05d}_{seg1:05d}"
        start_us = int(start.replace(tzinfo=dt.timezone.utc).timestamp()) * 1_000_000
        plans.append(LogPlan(k, name, locs[k], veh, f"{start:%Y-%m-%d}", start_us, seed))
    return plans


@lru_cache(maxsize=4)
def _network(location: str, seed: int, town_cfg):
    from cafe_ad.synth.town import build_town

    return build_town(location, seed, town_cfg)


@lru_cache(maxsize=4)
def _town(location: str, seed: int, town_cfg, sim_cfg, lane_path_depth: int):
    """(TownContext, tagger MapIndex), cached per process and town."""
    from cafe_ad.synth.taggers import build_map_index
    from cafe_ad.synth.world import TownContext

    net = _network(location, seed, town_cfg)
    return TownContext(net, sim_cfg), build_map_index(net, lane_path_depth)


def simulate(cfg: SynthConfig, plan: LogPlan) -> tuple[Recording, Tags]:
    """Simulate and tag one log."""
    from cafe_ad.synth.taggers import tag_drive
    from cafe_ad.synth.world import World

    ctx, index = _town(plan.location, cfg.seed, cfg.town, cfg.sim(), cfg.tags.lead.lane_path_depth)
    world = World(
        ctx, cfg.sim(), np.random.default_rng(plan.seed), cfg.log_duration_s, plan.name, plan.vehicle, plan.start_us
    )
    rec = world.run()
    return rec, tag_drive(rec, index, cfg.tags)


def write_recording(path: Path, rec: Recording, tags: Tags, date: str, lidar_offset_us: int) -> None:
    """Write one Recording (and its tags) as a nuPlan log DB, atomically."""
    name, T = rec.log_name, rec.num_frames
    tok = lambda table, n: derive_tokens(name, table, range(n))  # noqa: E731
    log_token, lidar_token = tok("log", 1)[0], tok("lidar", 1)[0]
    cat_tokens = tok("category", len(CATEGORY_NAMES))
    ego_tok, pc_tok = tok("ego_pose", T), tok("lidar_pc", T)
    sc = rec.scenes
    scene_tok = tok("scene", sc.num_scenes)
    e = rec.ego
    with LogWriter(path) as w:
        w.write_log(
            token=log_token,
            vehicle_name=rec.vehicle_name,
            date=date,
            timestamp=int(e.timestamp_us[0]),
            logfile=name,
            location=rec.location,
            map_version=rec.location,
        )
        w.write_lidar(
            token=lidar_token,
            log_token=log_token,
            model=LIDAR_MODEL,
            translation=LIDAR_TRANSLATION,
            rotation=LIDAR_ROTATION,
        )
        w.write_categories(dict(zip(CATEGORY_NAMES, cat_tokens)))
        w.write_scenes(
            token=scene_tok,
            log_token=log_token,
            name=[f"scene-{i:04d}" for i in range(sc.num_scenes)],
            goal_ego_pose_token=[ego_tok[int(g)] for g in sc.goal_frame],
            roadblock_ids=[[str(b) for b in rb] or ["0"] for rb in sc.roadblock_ids],
        )
        qw, qx, qy, qz = yaw_to_quaternion(e.heading)
        zero = np.zeros(T)
        w.write_ego_poses(
            token=ego_tok,
            timestamp=e.timestamp_us - lidar_offset_us,
            x=e.x,
            y=e.y,
            z=zero,
            qw=qw,
            qx=qx,
            qy=qy,
            qz=qz,
            vx=e.vx,
            vy=e.vy,
            vz=zero,
            acceleration_x=e.ax,
            acceleration_y=e.ay,
            acceleration_z=zero,
            angular_rate_x=zero,
            angular_rate_y=zero,
            angular_rate_z=e.yaw_rate,
            epsg=rec.epsg,
            log_token=log_token,
        )
        scene_of = sc.scene_of_frame(T)
        w.write_lidar_pcs(
            token=pc_tok,
            next_token=pc_tok[1:] + [None],
            prev_token=[None] + pc_tok[:-1],
            ego_pose_token=ego_tok,
            lidar_token=lidar_token,
            scene_token=[scene_tok[int(s)] for s in scene_of],
            filename=[f"{name}/MergedPointCloud/{t}.pcd" for t in pc_tok],
            timestamp=e.timestamp_us,
        )
        _write_agents(w, rec, pc_tok, tok)
        _write_lights(w, rec, pc_tok, tok)
        track_tok = tok("track", rec.agents.num_tracks)
        w.write_scenario_tags(
            token=tok("scenario_tag", len(tags)),
            lidar_pc_token=[pc_tok[int(f)] for f in tags.frame],
            type=list(tags.type),
            agent_track_token=[track_tok[int(a)] if a != NO_AGENT else None for a in tags.agent],
        )


def _write_agents(w: LogWriter, rec: Recording, pc_tok: list[str], tok) -> None:
    ag = rec.agents
    n = ag.num_tracks
    cat_tokens = tok("category", len(CATEGORY_NAMES))
    track_tok = tok("track", n)
    w.write_tracks(
        token=track_tok,
        category_token=[cat_tokens[int(c)] for c in ag.category],
        width=ag.width,
        length=ag.length,
        height=ag.height,
    )
    # boxes in track-major order, so next/prev along a track are neighbours
    tr, fr = np.nonzero(ag.valid.T)
    box_tok = tok("lidar_box", len(tr))
    same_next = np.append(tr[1:] == tr[:-1], False)
    same_prev = np.insert(tr[1:] == tr[:-1], 0, False)
    nxt = [box_tok[i + 1] if same_next[i] else None for i in range(len(tr))]
    prv = [box_tok[i - 1] if same_prev[i] else None for i in range(len(tr))]
    z = 0.5 * ag.height[tr]
    w.write_lidar_boxes(
        token=box_tok,
        lidar_pc_token=[pc_tok[int(f)] for f in fr],
        track_token=[track_tok[int(t)] for t in tr],
        next_token=nxt,
        prev_token=prv,
        x=ag.x[fr, tr],
        y=ag.y[fr, tr],
        z=z,
        width=ag.width[tr],
        length=ag.length[tr],
        height=ag.height[tr],
        vx=ag.vx[fr, tr],
        vy=ag.vy[fr, tr],
        vz=np.zeros(len(tr)),
        yaw=ag.heading[fr, tr],
        confidence=np.ones(len(tr)),
    )


def _write_lights(w: LogWriter, rec: Recording, pc_tok: list[str], tok) -> None:
    li = rec.lights
    seen = li.observed if li.observed is not None else np.ones(li.status.shape, bool)
    fr, c = np.nonzero(seen)
    w.write_traffic_lights(
        token=tok("traffic_light_status", len(fr)),
        lidar_pc_token=[pc_tok[int(f)] for f in fr],
        lane_connector_id=li.connector_ids[c],
        status=[LIGHT_STATUS_NAMES[int(s)] for s in li.status[fr, c]],
    )


def _generate_one(args: tuple[SynthConfig, LogPlan, str]) -> tuple[str, int, dict[str, int]]:
    cfg, plan, path = args
    rec, tags = simulate(cfg, plan)
    write_recording(Path(path), rec, tags, plan.date, cfg.naming.lidar_offset_us)
    hist: dict[str, int] = {}
    for t in tags.type:
        hist[t] = hist.get(t, 0) + 1
    return plan.name, rec.num_frames, hist


def log_path(root: Path, cfg: SynthConfig, plan: LogPlan) -> Path:
    return Path(root) / LOGS_SUBDIR / cfg.split / f"{plan.name}.db"


def write_maps(root: Path, cfg: SynthConfig) -> None:
    """maps/: all four towns (the devkit opens all four), skipped if already complete."""
    from cafe_ad.nuplan.map_io import json_path, write_map_root
    from cafe_ad.synth.town.to_map import network_to_map

    map_root = Path(root) / "maps"
    if json_path(map_root, MAPS_VERSION).exists():
        return
    maps = (network_to_map(_network(loc, cfg.seed, cfg.town), MAPS_VERSION) for loc in LOCATIONS)
    write_map_root(map_root, maps, MAPS_VERSION)


def generate(
    root: Path,
    cfg: SynthConfig,
    workers: Optional[int] = None,
    progress: bool = True,
    executor: Optional[ExecutorConfig] = None,
) -> dict:
    """Write the whole root (resuming), return a summary: logs written/skipped, frames, tag histogram.

    The logs are tasks of ``executor`` (None: ``cafe_ad.execution.unchecked_local``). A log that
    fails after its retries is not written (a rerun writes it), is named in the failure ledger
    ``<root>/task_failures.json``, and keeps the root's completion marker away; past the
    executor's failure share TaskFailuresError is raised.
    """
    root = Path(root)
    (root / COMPLETE_MARKER).unlink(missing_ok=True)
    write_maps(root, cfg)
    plans = plan_logs(cfg)
    todo = [p for p in plans if not log_path(root, cfg, p).exists()]
    skipped = len(plans) - len(todo)
    jobs = [(cfg, p, str(log_path(root, cfg, p))) for p in todo]
    n_workers = max(1, min(workers or cfg.workers, len(jobs) or 1))
    hist: dict[str, int] = {}
    frames = 0
    outcome = run_tasks(
        _generate_one,
        jobs,
        executor or unchecked_local(),
        n_workers,
        "synth logs",
        keys=[p.name for p in todo],
        ledger=root / TASK_LEDGER_FILE,
        progress=progress,
        unit="log",
        fresh_workers=True,  # spawned and recycled: a long run's workers do not gather memory
    )
    for res in outcome.results:
        if res is None:
            continue
        _, n, h = res
        frames += n
        for k, v in h.items():
            hist[k] = hist.get(k, 0) + v
    summary = {
        "logs": len(plans),
        "written": len(jobs) - len(outcome.failures),
        "failed": [f.key for f in outcome.failures],
        "skipped_existing": skipped,
        "frames_written": frames,
        "seconds_written": frames * DT_S,
        "tag_histogram": dict(sorted(hist.items())),
        "ego_geometry": {"length": Pacifica.LENGTH, "width": Pacifica.WIDTH},
    }
    if outcome.failures:
        return summary
    write_json(root / COMPLETE_MARKER, {"logs": [p.name for p in plans], "split": cfg.split, "seed": cfg.seed})
    return summary

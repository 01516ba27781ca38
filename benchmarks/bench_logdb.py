"""Log-DB throughput: the writer on a 60 s log with 40 agents per frame, and the reader's bulk calls.

Run: ``.venv/bin/python benchmarks/bench_logdb.py [--seconds 60] [--agents 40] [--lights 8] [--repeat 3]``.
Prints rows/s (CPU time, best of ``--repeat``) per call, and the writer's seconds of log per
CPU-second (the generator's budget is >= 20 s of log per CPU-second in total).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from cafe_ad.nuplan.log_reader import LogDB
from cafe_ad.nuplan.log_writer import LogWriter, yaw_to_quaternion
from cafe_ad.nuplan.schema import CATEGORY_NAMES
from cafe_ad.nuplan.tokens import derive_tokens

FRAME_HZ = 20  # lidar_pc rate
SCENE_S = 7.5  # shorter than nuPlan's ~20 s so a 60 s log has 8 scenes, 4 of them valid for scenarios()
TAGS_PER_FRAME = 2


def _cpu(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def build_inputs(seconds: float, agents: int, lights: int, seed: int = 0) -> dict:
    """Every column of the log, as numpy arrays and hex tokens (the generator's side of the work)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FRAME_HZ)
    nb, nl, nt = n * agents, n * lights, n * TAGS_PER_FRAME
    n_scenes = max(1, int(np.ceil(seconds / SCENE_S)))
    tok = lambda table, k: np.array(derive_tokens("bench", table, range(k)), dtype=object)  # noqa: E731
    frames = tok("lidar_pc", n)
    return {
        "n": n,
        "frames": frames,
        "poses": tok("ego_pose", n),
        "scenes": tok("scene", n_scenes),
        "frame_scene": np.minimum(np.arange(n) // int(SCENE_S * FRAME_HZ), n_scenes - 1),
        "ts": 1_600_000_000_000_000 + 50_000 * np.arange(n, dtype=np.int64),
        "ego": rng.normal(size=(12, n)),
        "yaw": rng.uniform(-np.pi, np.pi, n),
        "tracks": tok("track", agents),
        "boxes": tok("lidar_box", nb),
        "box_frame": np.repeat(np.arange(n), agents),
        "box_vals": rng.normal(size=(11, nb)),
        "lights": tok("tl", nl),
        "light_frame": np.repeat(np.arange(n), lights),
        "light_status": rng.choice(["green", "yellow", "red"], nl),
        "tags": tok("tag", nt),
        "tag_frame": np.repeat(np.arange(n), TAGS_PER_FRAME),
        "tag_type": rng.choice(["stationary", "following_lane_with_lead", "near_multiple_vehicles"], nt),
        "cats": dict(zip(CATEGORY_NAMES, derive_tokens("bench", "category", range(len(CATEGORY_NAMES))))),
    }


def write(path: Path, d: dict) -> None:
    n, e = d["n"], d["ego"]
    qw, qx, qy, qz = yaw_to_quaternion(d["yaw"])
    b = d["box_vals"]
    with LogWriter(path) as w:
        w.write_log(
            token="00" * 8,
            vehicle_name="bench",
            date="2021-01-01",
            timestamp=int(d["ts"][0]),
            logfile="bench",
            location="las_vegas",
            map_version="us-nv-las-vegas-strip",
        )
        w.write_lidar(token="01" * 8, log_token="00" * 8, model="bench", translation=[0, 0, 0], rotation=[1, 0, 0, 0])
        w.write_categories(d["cats"])
        k = len(d["scenes"])
        w.write_scenes(
            token=d["scenes"],
            log_token="00" * 8,
            name=[f"scene-{i:03d}" for i in range(k)],
            goal_ego_pose_token=[None] * k,
            roadblock_ids=[["1", "2"]] * k,
        )
        w.write_ego_poses(
            token=d["poses"],
            timestamp=d["ts"],
            x=e[0],
            y=e[1],
            z=e[2],
            qw=qw,
            qx=qx,
            qy=qy,
            qz=qz,
            vx=e[3],
            vy=e[4],
            vz=e[5],
            acceleration_x=e[6],
            acceleration_y=e[7],
            acceleration_z=e[8],
            angular_rate_x=e[9],
            angular_rate_y=e[10],
            angular_rate_z=e[11],
            epsg=32611,
            log_token="00" * 8,
        )
        f = d["frames"]
        w.write_lidar_pcs(
            token=f,
            next_token=[*f[1:], None],
            prev_token=[None, *f[:-1]],
            ego_pose_token=d["poses"],
            lidar_token="01" * 8,
            scene_token=d["scenes"][d["frame_scene"]],
            filename=[f"pc_{i}.pcd" for i in range(n)],
            timestamp=d["ts"],
        )
        na = len(d["tracks"])
        w.write_tracks(
            token=d["tracks"],
            category_token=[d["cats"]["vehicle"]] * na,
            width=np.ones(na),
            length=np.ones(na),
            height=np.ones(na),
        )
        nb = len(d["boxes"])
        w.write_lidar_boxes(
            token=d["boxes"],
            lidar_pc_token=f[d["box_frame"]],
            track_token=np.tile(d["tracks"], n),
            next_token=[None] * nb,
            prev_token=[None] * nb,
            x=b[0],
            y=b[1],
            z=b[2],
            width=b[3],
            length=b[4],
            height=b[5],
            vx=b[6],
            vy=b[7],
            vz=b[8],
            yaw=b[9],
            confidence=b[10],
        )
        w.write_traffic_lights(
            token=d["lights"],
            lidar_pc_token=f[d["light_frame"]],
            lane_connector_id=np.arange(len(d["lights"])) % 50,
            status=d["light_status"],
        )
        w.write_scenario_tags(
            token=d["tags"],
            lidar_pc_token=f[d["tag_frame"]],
            type=d["tag_type"],
            agent_track_token=[None] * len(d["tags"]),
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--agents", type=int, default=40)
    ap.add_argument("--lights", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    t_in, d = _cpu(lambda: build_inputs(args.seconds, args.agents, args.lights), 1)
    rows = d["n"] * 2 + len(d["boxes"]) + len(d["lights"]) + len(d["tags"])
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.db"
        t_w, _ = _cpu(lambda: write(path, d), args.repeat)
        print(
            f"log: {args.seconds:.0f} s, {d['n']} frames, {len(d['boxes'])} boxes, {len(d['lights'])} lights, "
            f"{len(d['tags'])} tags; file {path.stat().st_size / 1e6:.1f} MB"
        )
        print(f"inputs (tokens + arrays, generator side): {t_in:.3f} s CPU")
        print(f"write: {t_w:.3f} s CPU = {rows / t_w:,.0f} rows/s = {args.seconds / t_w:.0f} s of log per CPU-second")
        with LogDB(path) as db:
            t_open, _ = _cpu(lambda: LogDB(path).close(), args.repeat)
            print(f"open + validate: {t_open * 1e3:.2f} ms CPU")
            t, ego = _cpu(db.ego_poses_all, args.repeat)
            print(f"ego_poses_all: {t:.4f} s CPU, {len(ego) / t:,.0f} rows/s")
            toks = list(ego.token)
            t, objs = _cpu(lambda: db.tracked_objects_for(toks), args.repeat)
            print(f"tracked_objects_for (all {len(toks)} frames): {t:.4f} s CPU, {len(objs) / t:,.0f} rows/s")
            window = toks[: 15 * FRAME_HZ + 1 : 2]
            t, objs_w = _cpu(lambda: db.tracked_objects_for(window), args.repeat)
            print(
                f"tracked_objects_for (15 s window, {len(window)} frames): {t * 1e3:.2f} ms CPU, "
                f"{len(objs_w) / t:,.0f} rows/s"
            )
            t, tl = _cpu(lambda: db.traffic_lights_for(toks), args.repeat)
            print(f"traffic_lights_for (all frames): {t:.4f} s CPU, {len(tl) / t:,.0f} rows/s")
            t, sc = _cpu(db.scenarios, args.repeat)
            print(f"scenarios(): {t:.4f} s CPU, {len(sc) / t:,.0f} rows/s ({len(sc)} rows)")
            types = sorted(set(d["tag_type"]))
            t, sc = _cpu(lambda: db.scenarios(types=types), args.repeat)
            print(f"scenarios(types=all {len(types)}): {t:.4f} s CPU, {len(sc) / t:,.0f} rows/s ({len(sc)} rows)")
            t, tags = _cpu(db.all_tags, args.repeat)
            print(f"all_tags(): {t:.4f} s CPU, {len(tags.type) / t:,.0f} rows/s")
            t, _ = _cpu(db.scenes, args.repeat)
            print(f"scenes(): {t * 1e3:.2f} ms CPU")


if __name__ == "__main__":
    main()

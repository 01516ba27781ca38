"""The log generator: a small root opens with the log reader, is deterministic and resumes."""

from __future__ import annotations

import dataclasses
import hashlib
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from cafe_ad.synth.config import load_synth_config
from cafe_ad.synth.generator import COMPLETE_MARKER, generate, location_sequence, log_path, plan_logs

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


def _cfg(**kw):
    cfg = load_synth_config(PARAMS)
    return dataclasses.replace(cfg, **{"logs": 2, "log_duration_s": 60.0, "workers": 1, **kw})


def _digest(root: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(root.rglob("*.db"))}


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth")
    generate(out, _cfg(), progress=False)
    return out


def test_log_names_and_locations_follow_nuplan():
    plans = plan_logs(_cfg(logs=8))
    import re

    assert all(re.fullmatch(r"\d{4}\.\d{2}\.\d{2}\.\d{2}\.\d{2}\.\d{2}_veh-\d{2}_\d{5}_\d{5}", p.name) for p in plans)
    seq = location_sequence({"a": 0.55, "b": 0.15, "c": 0.15, "d": 0.15}, 20)
    assert seq.count("a") == 11 and {seq.count(k) for k in "bcd"} == {3}


def test_root_opens_with_log_reader(root):
    from cafe_ad.nuplan.log_reader import LogDB
    from cafe_ad.nuplan.map_io import open_map_root

    assert (root / COMPLETE_MARKER).exists()
    assert len(open_map_root(root / "maps")) == 4
    dbs = sorted(root.rglob("*.db"))
    assert len(dbs) == 2
    for db in dbs:
        with LogDB(db) as log:
            poses = log.ego_poses_all()
            assert log.map_name == log.log.location
            assert len(log.scenes()) == 3
        con = sqlite3.connect(db)
        n_pc = con.execute("SELECT COUNT(*) FROM lidar_pc").fetchone()[0]
        assert n_pc == 1200
        dt = con.execute(
            "SELECT MIN(lp.timestamp - ep.timestamp), MAX(lp.timestamp - ep.timestamp) FROM lidar_pc lp "
            "JOIN ego_pose ep ON ep.token = lp.ego_pose_token"
        ).fetchone()
        assert dt[0] == dt[1] and dt[0] > 0  # close but not equal
        broken = con.execute(
            "SELECT COUNT(*) FROM lidar_box a JOIN lidar_box b ON a.next_token = b.token "
            "WHERE a.track_token != b.track_token"
        ).fetchone()[0]
        assert broken == 0
        assert con.execute("SELECT COUNT(*) FROM lidar_box").fetchone()[0] > 0
        con.close()
        assert len(poses.x) == 1200


def test_every_scene_route_has_two_roadblocks(root):
    """The devkit's IDM planner asserts a route of >= 2 roadblocks; every synthetic scene has one,
    made of roadblocks of the log's map."""
    from cafe_ad.nuplan.log_reader import LogDB
    from cafe_ad.nuplan.map_io import load_map

    for db in sorted(root.rglob("*.db")):
        with LogDB(db) as log:
            api = load_map(root / "maps", log.map_name)
            routes = [list(s.roadblock_ids) for s in log.scenes()]
        assert routes and all(len(r) >= 2 for r in routes), routes
        known = set(api.roadblock_ids) | set(api.roadblock_connector_ids)
        assert all(set(r) <= known for r in routes), routes


def test_reader_heading_matches_simulation():
    from cafe_ad.nuplan.log_reader import LogDB
    from cafe_ad.synth.generator import simulate, write_recording

    cfg = _cfg(log_duration_s=20.0)
    plan = plan_logs(cfg)[0]
    rec, tags = simulate(cfg, plan)
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"{plan.name}.db"
        write_recording(path, rec, tags, plan.date, cfg.naming.lidar_offset_us)
        with LogDB(path) as log:
            poses = log.ego_poses_all()
    heading = np.asarray(poses.heading)
    assert np.allclose(np.angle(np.exp(1j * (heading - rec.ego.heading))), 0.0, atol=1e-9)
    assert np.allclose(np.asarray(poses.x), rec.ego.x) and np.allclose(np.asarray(poses.y), rec.ego.y)


def test_same_seed_same_bytes_and_different_seed_differs(root, tmp_path):
    generate(tmp_path / "again", _cfg(), progress=False)
    assert _digest(tmp_path / "again") == _digest(root)
    generate(tmp_path / "other", _cfg(seed=12345, logs=1, log_duration_s=20.0), progress=False)
    assert set(_digest(tmp_path / "other").values()).isdisjoint(_digest(root).values())


def test_killed_run_resumes(root, tmp_path):
    import shutil

    out = tmp_path / "resume"
    shutil.copytree(root, out)
    cfg = _cfg()
    victim = log_path(out, cfg, plan_logs(cfg)[1])
    victim.unlink()
    (out / COMPLETE_MARKER).unlink()
    victim.with_name(f".{victim.name}.123.tmp").write_bytes(b"partial")  # what a kill leaves behind
    summary = generate(out, cfg, progress=False)
    assert summary["written"] == 1 and summary["skipped_existing"] == 1
    assert _digest(out) == _digest(root)

"""Paper-scale dry run on synthetic data: the data paths at the paper's sizes, timed stage by stage.

    .venv/bin/python benchmarks/scale_dry_run.py --workdir /tmp/scale [--executors local ray]
        [--ray-stages extract cache] [--train-steps 5] [--mine-types T [T ...]] [--logs N] [--redo]

In a copy of the checkout (<workdir>/repo) with ``cafe-ad params --profile scale`` applied, it runs
the pipeline's own stage scripts, each in a fresh process: synth, extract, split, cache, a few
optimiser steps of ``train --variant cafe`` at the paper's size, and ``mine`` with the paper's
N = 100, K = 20. With ``ray`` in --executors, extract and cache run again on a local Ray (2 CPUs)
over the same root and their outputs are compared byte for byte with the local ones.

Figures per stage: wall seconds, CPU seconds (user + sys of the stage's process tree; a Ray run's
workers are not its children, so only its wall time counts) and peak RSS (the largest single
process). They go to <workdir>/scale_figures.json as each stage ends, so a rerun resumes after the
last finished stage (--redo starts over), and are printed with the projection to nuPlan's 1M
training samples. Sizes: profiles/scale.yaml; --logs and --mine-types shrink them for a quick try.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cafe_ad import outputs  # noqa: E402
from cafe_ad.config import apply_profile  # noqa: E402

NUPLAN_CACHE_SAMPLES = 1_000_000  # nuPlan's training set as users cache it
USERS_CACHE_GB = 380.0  # what users report for a PlanTF cache of 1M samples
CHALLENGE_TYPES = 14  # Test14's challenge types (mine.types)


def _run_stage(repo: Path, args: list[str], env: dict, log_name: str | None = None) -> dict:
    """Run ``python pipeline/<stage>.py ...`` in ``repo``; wall, CPU and peak RSS of its tree
    (its output in ``logs/<log_name or stage>.log``)."""
    t0 = time.perf_counter()
    log = (repo / "logs").joinpath(f"{log_name or args[0]}.log")
    log.parent.mkdir(exist_ok=True)
    with log.open("a") as fh:
        proc = subprocess.Popen(
            [sys.executable, f"pipeline/{args[0]}.py", *args[1:]],
            cwd=repo,
            env=env,
            stdout=fh,
            stderr=subprocess.STDOUT,
        )
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(args)} failed (exit {os.waitstatus_to_exitcode(status)}): see {log}")
    return {
        "wall_s": round(wall, 1),
        "cpu_s": round(usage.ru_utime + usage.ru_stime, 1),
        "peak_rss_mib": round(usage.ru_maxrss / 1024, 1),
    }


def open_workdir(workdir: Path, figures_name: str, redo: bool) -> tuple[Path, dict]:
    """The work folder's figures file and what it recorded (``redo``: drop both it and the copy)."""
    workdir.mkdir(parents=True, exist_ok=True)
    fig_path = workdir / figures_name
    if redo:
        shutil.rmtree(workdir / "repo", ignore_errors=True)
        fig_path.unlink(missing_ok=True)
    return fig_path, json.loads(fig_path.read_text()) if fig_path.exists() else {}


def stage_env(repo: Path) -> dict:
    """The stage scripts' environment: the copy's code, the synthetic world (no nuPlan root)."""
    env = {**os.environ, "PYTHONPATH": str(repo)}
    for var in ("NUPLAN_DATA_ROOT", "NUPLAN_MAPS_ROOT", "NUPLAN_DB_FILES"):
        env.pop(var, None)
    return env


def _digest(paths: list[Path]) -> str:
    """One hash over the bytes of every file under ``paths`` (relative names included)."""
    h = hashlib.sha256()
    for root in paths:
        files = sorted(p for p in ([root] if root.is_file() else root.rglob("*")) if p.is_file())
        for f in files:
            if f.name == "task_failures.json":
                continue
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def _overlay(repo: Path, name: str, text: str) -> None:
    """Apply a one-off profile (a YAML overlay of params.yaml) in the copy."""
    (repo / "profiles" / f"{name}.yaml").write_text(text)
    apply_profile(repo / "params.yaml", name, repo / "profiles")


NOT_COPIED = ("data/", "reports/")  # a run makes its own; the checkout's reports are the default's


def _copy_project(dest: Path) -> None:
    """The checkout's files (tracked and untracked, not ignored), without data/ and reports/ (a
    copied report of the default would stand in the run's report folder as if the run had made it)."""
    names = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split("\n")
    for rel in names:
        if rel and (REPO / rel).is_file() and not rel.startswith(NOT_COPIED):
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, dest / rel)


CODE = ("cafe_ad", "pipeline", "notebooks")  # what a copy runs, made the checkout's before every run


def refresh_code(repo: Path) -> None:
    """The copy's code made the checkout's working tree again. A driver resumes a copy made on an
    earlier day; without this its remaining steps would run that day's code (a study world once
    came out of a copy whose synthetic world differed from the commit's in one log)."""
    for name in CODE:
        shutil.rmtree(repo / name, ignore_errors=True)
        shutil.copytree(REPO / name, repo / name, ignore=shutil.ignore_patterns("__pycache__"))


def work_commit() -> str:
    """The checkout's short commit, ``+changes`` when its code (CODE) differs from it: what the
    refreshed copy runs, recorded with every step."""
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--", *CODE], cwd=REPO, capture_output=True, text=True)
    return out.stdout.strip() + ("+changes" if dirty.stdout.strip() else "")


def _prepare(workdir: Path, args) -> Path:
    repo = workdir / "repo"
    if (repo / "params.yaml").exists():
        refresh_code(repo)
    else:
        _copy_project(repo)
        _overlay(repo, "scale", (REPO / "profiles" / "scale.yaml").read_text())
        extra = []
        if args.logs:
            extra.append(f"synth:\n  logs: {args.logs}\n")
        extra.append(f"train:\n  limit_train_batches: {args.train_steps}\n")
        if args.mine_types:
            extra.append("mine:\n  types: [" + ", ".join(args.mine_types) + "]\n")
        _overlay(repo, "_dry_run", "".join(extra))
    return repo


def _figures_of(repo: Path, stage: str) -> dict:
    """What each stage produced, read from its own outputs."""
    if stage == "extract":
        stats = json.loads((repo / "reports/scenario_stats.json").read_text())
        return {
            "items": stats["num_scenarios"],
            "tokens": stats["num_tokens"],
            "logs": stats["logs_read"],
            "scenarios_digest": stats.get("scenarios_digest"),
        }
    if stage == "split":
        rep = json.loads((repo / "reports/split.json").read_text())
        return {
            "items": rep["num_candidates"],
            "train": rep["num_train"],
            "val": rep["num_val"],
            "test": rep["num_test"],
        }
    if stage == "cache":
        s = outputs.CacheSummary.read(repo / "data/cache")
        return {
            "items": s.samples_built,
            "failed": s.samples_failed,
            "shard_bytes": s.shard_bytes,
            "bytes_per_sample": round(s.bytes_per_sample, 1),
        }
    if stage == "mine":
        rep = json.loads((repo / "reports/mine.json").read_text())
        return {
            "items": rep["num_pool"],
            "hard": rep["num_hard"],
            "random": rep["num_random"],
            "pool_failed": rep["pool_failed"],
            "absent_types": rep["absent_types"],
            "short_types": {k: v for k, v in rep.items() if k.startswith("short_types")},
        }
    if stage == "synth":
        dbs = list((repo / "data/nuplan").rglob("*.db"))
        return {"items": len(dbs), "bytes": sum(p.stat().st_size for p in dbs)}
    if stage == "train":
        rep = json.loads((repo / "reports/train/cafe.json").read_text())
        return {
            "items": rep["steps"],
            "parameters": rep["parameters"],
            "fit_wall_s": round(rep["wall_s"], 1),
            "fit_s_per_step": round(rep["wall_s"] / max(rep["steps"], 1), 2),
        }
    return {}


LOCAL_KEPT = ".local"  # suffix of a local output set aside while its Ray rerun writes the same path


def restore_set_aside(repo: Path, outs: list[str]) -> None:
    """Put back local outputs that an interrupted Ray rerun left set aside (the process killed
    before its ``finally``): what stands at the path then is the rerun's partial output."""
    for rel in outs:
        kept = repo / f"{rel}{LOCAL_KEPT}"
        if kept.exists():
            shutil.rmtree(repo / rel, ignore_errors=True)
            shutil.move(kept, repo / rel)


RAY_STAGES = {"extract": ["data/scenarios"], "cache": ["data/cache"]}  # rerun on ray: their outputs compared


def _ray_rerun(repo: Path, stage: str, env: dict, record: dict) -> dict:
    """Rerun ``stage`` with executor.kind = ray over the same inputs; compare its outputs."""
    outs = RAY_STAGES[stage]
    restore_set_aside(repo, outs)
    for rel in outs:
        shutil.move(repo / rel, repo / f"{rel}{LOCAL_KEPT}")
    _overlay(repo, "_ray", "executor:\n  kind: ray\n  num_cpus: 2\n")
    try:
        fig = _run_stage(repo, [stage], env)
    finally:
        _overlay(repo, "_local", "executor:\n  kind: local\n")
    same = _digest([repo / r for r in outs]) == _digest([repo / f"{r}{LOCAL_KEPT}" for r in outs])
    restore_set_aside(repo, outs)
    return {**fig, "cpu_s": None, "outputs_identical_to_local": same}


def _projection(fig: dict) -> dict:
    cache, synth, mine = fig.get("cache/local"), fig.get("synth/local"), fig.get("mine/local")
    out = {}
    if cache:
        cpu_per_sample = cache["cpu_s"] / cache["items"]
        out["cache_cpu_s_per_sample"] = round(cpu_per_sample, 4)
        out["cache_1m_core_hours"] = round(cpu_per_sample * NUPLAN_CACHE_SAMPLES / 3600, 1)
        out["cache_1m_gb"] = round(cache["bytes_per_sample"] * NUPLAN_CACHE_SAMPLES / 1e9, 1)
        out["users_report_gb"] = USERS_CACHE_GB
    if mine and mine["items"]:
        per_sim = mine["cpu_s"] / mine["items"]
        out["mine_cpu_s_per_pool_scenario"] = round(per_sim, 2)
        out["mine_14x100_core_hours"] = round(per_sim * CHALLENGE_TYPES * 100 / 3600, 2)
    if synth and fig.get("extract/local"):
        out["synth_cpu_s_per_tagged_scenario"] = round(synth["cpu_s"] / fig["extract/local"]["items"], 4)
    return out


def _print(fig: dict) -> None:
    print(f"\n{'stage':9s} {'executor':8s} {'wall s':>8s} {'CPU s':>8s} {'peak MiB':>9s} {'items':>8s} {'items/s':>8s}")
    for key, f in fig.items():
        if "/" not in key:
            continue
        stage, kind = key.split("/")
        items = f.get("items") if isinstance(f.get("items"), int) else None
        rate = f"{items / f['wall_s']:8.1f}" if items else f"{'':8s}"
        cpu = f"{f['cpu_s']:8.1f}" if f.get("cpu_s") is not None else f"{'-':>8s}"
        print(
            f"{stage:9s} {kind:8s} {f['wall_s']:8.1f} {cpu} {f['peak_rss_mib']:9.1f} {items or '':>8} {rate}"
            + (
                ""
                if "outputs_identical_to_local" not in f
                else f"  same bytes as local: {f['outputs_identical_to_local']}"
            )
        )
    print("\n" + json.dumps({k: v for k, v in fig.items() if "/" not in k}, indent=1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--executors", nargs="+", default=["local", "ray"], choices=["local", "ray"])
    ap.add_argument("--ray-stages", nargs="+", default=list(RAY_STAGES), choices=RAY_STAGES, help="stages rerun on ray")
    ap.add_argument("--train-steps", type=int, default=5, help="optimiser steps of the paper-size cafe model")
    ap.add_argument("--mine-types", nargs="+", default=None, help="challenge types mined (default: all 14)")
    ap.add_argument("--logs", type=int, default=None, help="override synth.logs (a quick try)")
    ap.add_argument("--redo", action="store_true", help="start over (drop the recorded figures)")
    args = ap.parse_args()
    fig_path, fig = open_workdir(args.workdir, "scale_figures.json", args.redo)
    repo = _prepare(args.workdir, args)
    env = stage_env(repo)
    plan = [
        ("synth", []),
        ("extract", []),
        ("split", []),
        ("cache", []),
        ("train", ["--variant", "cafe"]),
        ("mine", []),
    ]
    for stage, extra in plan:
        key = f"{stage}/local"
        if key not in fig:
            print(f"scale: {stage} ...", flush=True)
            fig[key] = {**_run_stage(repo, [stage, *extra], env), **_figures_of(repo, stage)}
            fig_path.write_text(json.dumps(fig, indent=1))
        if "ray" in args.executors and stage in args.ray_stages and f"{stage}/ray" not in fig:
            print(f"scale: {stage} on ray ...", flush=True)
            fig[f"{stage}/ray"] = {**_ray_rerun(repo, stage, env, fig), "items": fig[key]["items"]}
            fig_path.write_text(json.dumps(fig, indent=1))
    fig["projection"] = _projection(fig)
    fig_path.write_text(json.dumps(fig, indent=1))
    _print(fig)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Seed-to-seed spread of the headline numbers: the default profile trained and evaluated with
several training seeds on the same data.

    make bench-seeds   (= .venv/bin/python benchmarks/seed_spread.py --seeds 0 1 2 --reuse-workspace)

Not part of ``make bench`` (it retrains every variant once per seed).

A seed sets ``train.seed`` (global RNGs, epoch shuffle, augmentation draws) and
``model.csfi_seed`` (CSFI partner and lambda draws); the world, split, cache and mined splits
stay those of the workspace. Each seed runs ``dvc repro`` in a copy of the checkout that holds the
workspace's upstream outputs, so only training, learned-planner evaluation, analysis and report
rerun. ``--reuse-workspace`` takes the workspace's own results for its seed (when its pipeline is
up to date) instead of recomputing them. Prints per planner the CLS-NR and CLS-R (x100) on both
mined splits: each seed, mean, sample std and range. It needs the workspace pipeline run first
(``make repro``); it takes about as long as the learned stages of one default run per seed.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
UPSTREAM = ("data/nuplan", "data/scenarios", "data/split", "data/cache", "data/mine", "data/eval", "reports")
SPLITS = ("hard", "random")
OBSERVATIONS = (("nonreactive", "NR"), ("reactive", "R"))


def _run(cmd: list[str], cwd: Path) -> str:
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed in {cwd}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc.stdout


def _project_files() -> list[str]:
    out = _run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], REPO).split("\n")
    return [f for f in out if f and (REPO / f).is_file()]


def _learned_planners(repo: Path) -> list[str]:
    doc = yaml.safe_load((repo / "dvc.yaml").read_text())
    return [
        p
        for stage in ("evaluate_learned", "evaluate_ablation", "evaluate_hybrid")
        for p in doc["stages"][stage]["matrix"]["planner"]
    ]


def _seed_of(params: dict) -> tuple[int, int]:
    return int(params["train"]["seed"]), int(params["model"]["csfi_seed"])


def _scores(repo: Path, planners: list[str]) -> dict[tuple[str, str, str], float]:
    """(planner, split, NR/R) -> CLS x 100 from the evaluate reports of the runs this pipeline
    made (its data/eval table exists: a report JSON alone may be left from an older setting of
    ``evaluate.planner_splits`` and is not read)."""
    out = {}
    for planner in planners:
        for split in SPLITS:
            for obs, short in OBSERVATIONS:
                stem = f"{planner}_{obs}_{split}"
                if not (repo / "data" / "eval" / f"{stem}.parquet").exists():
                    continue
                doc = json.loads((repo / "reports" / "eval" / f"{stem}.json").read_text())
                out[(planner, split, short)] = float("nan") if doc["score"] is None else 100.0 * doc["score"]
    return out


def _copy_with_seed(dest: Path, seed: int) -> None:
    for rel in _project_files():
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, dest / rel)
    for rel in UPSTREAM:
        if (REPO / rel).exists():
            shutil.copytree(REPO / rel, dest / rel, dirs_exist_ok=True, copy_function=shutil.copy2)
    params = yaml.safe_load((dest / "params.yaml").read_text())
    params["train"]["seed"] = seed
    params["model"]["csfi_seed"] = seed
    (dest / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    _run(["dvc", "config", "--local", "core.no_scm", "true"], dest)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument(
        "--reuse-workspace",
        action="store_true",
        help="use the workspace's results for its own seed instead of rerunning it",
    )
    args = ap.parse_args()
    if "changed" in _run(["dvc", "status"], REPO) or not (REPO / "reports" / "eval").exists():
        raise SystemExit("bench_seeds: the workspace pipeline is not up to date: run `make repro` first")
    planners = _learned_planners(REPO)
    ws_seed = _seed_of(yaml.safe_load((REPO / "params.yaml").read_text()))
    results: dict[int, dict] = {}
    for seed in args.seeds:
        if args.reuse_workspace and ws_seed == (seed, seed):
            results[seed] = _scores(REPO, planners)
            print(f"seed {seed}: the workspace's results", flush=True)
            continue
        with tempfile.TemporaryDirectory(prefix=f"cafe-seed{seed}-") as tmp:
            dest = Path(tmp) / "repo"
            _copy_with_seed(dest, seed)
            t0 = time.perf_counter()
            _run(["dvc", "repro"], dest)
            results[seed] = _scores(dest, planners)
            print(
                f"seed {seed}: dvc repro (training + learned evaluation) in {time.perf_counter() - t0:.0f} s",
                flush=True,
            )
    seeds = list(results)
    print(f"\nCLS x 100 per training seed ({', '.join(map(str, seeds))}); mean +- sample std [min, max]")
    print(
        f"{'planner':14s} {'split':7s} {'obs':3s} "
        + " ".join(f"{'s' + str(s):>6s}" for s in seeds)
        + "    mean    std   range"
    )
    for key in results[seeds[0]]:
        v = np.array([results[s].get(key, float("nan")) for s in seeds])
        std = v.std(ddof=1) if len(v) > 1 else float("nan")
        print(
            f"{key[0]:14s} {key[1]:7s} {key[2]:3s} "
            + " ".join(f"{x:6.1f}" for x in v)
            + f"  {v.mean():6.1f}  {std:5.1f}  [{v.min():.1f}, {v.max():.1f}]"
        )


if __name__ == "__main__":
    main()

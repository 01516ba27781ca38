"""The study: profiles/study.yaml run start to finish, with several training seeds, timed by stage.

    make study   (= .venv/bin/python benchmarks/study.py --workdir /tmp/cafe-ad-study --seeds 0 1 2)

In a copy of the checkout (<workdir>/repo) with ``cafe-ad params --profile study`` applied, it runs
the pipeline's own stage scripts, each in a fresh process (wall, CPU and peak RSS recorded as in
benchmarks/scale_dry_run.py): synth, extract, split, cache, train pluto and cafe, mine, evaluate
every Table I planner (the profile's runs: CLS-NR), analyze and report. Every further seed trains
pluto and cafe again (``train.seed`` and ``model.csfi_seed`` set to the seed, into
``data/train_seed<S>``) on the same data and evaluates them on Test14-random (CLS-NR) under
``<workdir>/repo/seeds/<S>/``. Figures go to <workdir>/study_figures.json as each step ends, so a
rerun resumes after the last finished step (--redo starts over); before each run the copy's code
is refreshed from the checkout and each step records the commit it ran. With ``--jobs 2`` the trainings
(every seed's, right after the cache) run two at a time: one keeps about one core busy.

It then writes ``reports/study/`` in this checkout: README.md (sizes, the time of every step,
CLS-NR with intervals over scenarios, CAFE-AD - PLUTO per seed and over the seeds, the stationary
set), study_figures.json, scenario_scores.csv (every run's score per scenario, so that two studies
on the same world pair: benchmarks/compare_studies.py), and ``pipeline/``: the seed-0 report the
report stage wrote (its README, figures, metrics JSONs). The data stays in the work folder.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from scale_dry_run import (  # noqa: E402
    _copy_project,
    _figures_of,
    _run_stage,
    open_workdir,
    refresh_code,
    stage_env,
    work_commit,
)

from cafe_ad.analysis.scenario_scores import SCENARIO_SCORES_FILE, scenario_scores  # noqa: E402
from cafe_ad.analysis.study import LEARNED_PLANNERS as LEARNED  # noqa: E402  (the variants every seed trains)
from cafe_ad.analysis.study import StudyInputs, write_study_readme  # noqa: E402
from cafe_ad.config import apply_profile  # noqa: E402
from cafe_ad.stages.params import check_profile_planners  # noqa: E402

SEED_SPLIT = "random"  # the split the further seeds are evaluated on (the goal's Test14-random)
REPORT_COPY = (
    "README.md",
    "analysis",
    "analysis.json",
    "eval",
    "train",
    "mine.json",
    "split.json",
    "scenario_stats.json",
)


def _planners(repo: Path) -> list[str]:
    """The Table I planners, in the report's order (what the seed-0 run evaluates)."""
    params = yaml.safe_load((repo / "params.yaml").read_text())
    return [planner for _, planner in params["report"]["table1"]]


def _seed_reports_dir(seed: int) -> str:
    """Where a further seed's training reports go (relative to the work folder's checkout)."""
    return f"reports/train_seed{seed}"


def _seed_params(repo: Path, seed: int) -> Path:
    """params.yaml with the training seeds and the training outputs of ``seed``."""
    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["train"]["seed"] = seed
    params["model"]["csfi_seed"] = seed
    params["train"]["out_dir"] = f"data/train_seed{seed}"
    params["train"]["reports_dir"] = _seed_reports_dir(seed)
    path = repo / f"params_seed{seed}.yaml"
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path


def _seed_root(repo: Path, seed: int) -> Path:
    """seeds/<S>/: the evaluate stage's out-root for a further seed; its inputs are links to the
    main run's data (the mined splits, the world) and to the seed's own models."""
    root = repo / "seeds" / str(seed)
    (root / "data").mkdir(parents=True, exist_ok=True)
    for name in ("mine", "nuplan", f"train_seed{seed}"):
        link = root / "data" / name
        if not link.exists():
            link.symlink_to((repo / "data" / name).resolve(), target_is_directory=True)
    return root


def _steps(repo: Path, seeds: list[int]) -> list[tuple[str, list[str]]]:
    """Every step, in order: (key, stage script arguments). Every seed's trainings follow the cache,
    next to each other, so that ``--jobs`` can run them side by side."""
    steps = [(s, [s]) for s in ("synth", "extract", "split", "cache")]
    steps += [(f"train@{v}", ["train", "--variant", v]) for v in LEARNED]
    for seed in seeds[1:]:
        params = f"params_seed{seed}.yaml"
        steps += [(f"train@{v}/seed{seed}", ["train", "--variant", v, "--params", params]) for v in LEARNED]
    steps.append(("mine", ["mine"]))
    steps += [(f"evaluate@{p}", ["evaluate", "--planner", p, "--no-progress"]) for p in _planners(repo)]
    steps += [("analyze", ["analyze"]), ("report", ["report"])]
    for seed in seeds[1:]:
        params = f"params_seed{seed}.yaml"
        steps += [
            (
                f"evaluate@{v}/seed{seed}",
                ["evaluate", "--planner", v, "--params", params, "--split", SEED_SPLIT, "--no-progress"]
                + ["--out-root", f"seeds/{seed}"],
            )
            for v in LEARNED
        ]
    return steps


def _batches(steps: list[tuple[str, list[str]]], jobs: int) -> list[list[tuple[str, list[str]]]]:
    """The steps in runs of at most ``jobs`` consecutive trainings (one training keeps about one
    core busy, so two run side by side on 2 cores); every other step alone."""
    out: list[list[tuple[str, list[str]]]] = []
    for step in steps:
        if step[1][0] == "train" and out and out[-1][-1][1][0] == "train" and len(out[-1]) < jobs:
            out[-1].append(step)
        else:
            out.append([step])
    return out


def _prepare(workdir: Path, seeds: list[int], extra: str | None) -> Path:
    repo = workdir / "repo"
    if (repo / "params.yaml").exists():
        refresh_code(repo)  # the profile stays the copy's: a changed profile is a new study (--redo)
    else:
        _copy_project(repo)
        check_profile_planners(repo / "profiles" / "study.yaml")
        apply_profile(repo / "params.yaml", "study", repo / "profiles")
        if extra:  # a quick try: a YAML overlay on the study profile
            (repo / "profiles" / "_study_try.yaml").write_text(Path(extra).read_text())
            apply_profile(repo / "params.yaml", "_study_try", repo / "profiles")
    if int(yaml.safe_load((repo / "params.yaml").read_text())["train"]["seed"]) != seeds[0]:
        raise SystemExit(f"{repo}/params.yaml: train.seed is not the first --seeds value {seeds[0]}")
    return repo


def _publish(repo: Path, fig: dict, seeds: list[int], dest: Path) -> None:
    """reports/study/: the study README, the figures, the seed-0 pipeline report."""
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "pipeline").mkdir(parents=True)
    for name in REPORT_COPY:
        src = repo / "reports" / name
        if src.is_dir():
            shutil.copytree(src, tmp / "pipeline" / name)
        elif src.exists():
            shutil.copy2(src, tmp / "pipeline" / name)
    (tmp / "study_figures.json").write_text(json.dumps(fig, indent=1) + "\n")
    roots = {seeds[0]: repo, **{s: repo / "seeds" / str(s) for s in seeds[1:]}}
    params = yaml.safe_load((repo / "params.yaml").read_text())
    reports = {seeds[0]: repo / params["train"]["reports_dir"], **{s: repo / _seed_reports_dir(s) for s in seeds[1:]}}
    inputs = StudyInputs(repo=repo, seed_roots=roots, seed_split=SEED_SPLIT, figures=fig, train_reports=reports)
    write_study_readme(inputs, tmp / "README.md")
    scenario_scores(roots).to_csv(tmp / SCENARIO_SCORES_FILE, index=False)
    shutil.rmtree(dest, ignore_errors=True)
    tmp.replace(dest)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds (the first: the full run)")
    ap.add_argument("--overlay", default=None, help="a YAML file merged over the study profile (a quick try)")
    ap.add_argument("--publish", type=Path, default=REPO / "reports" / "study", help="where the report goes")
    ap.add_argument("--jobs", type=int, default=1, help="trainings run side by side (2 on 2 cores)")
    ap.add_argument("--redo", action="store_true", help="start over (drop the work folder's repo and figures)")
    args = ap.parse_args()
    fig_path, fig = open_workdir(args.workdir, "study_figures.json", args.redo)
    repo = _prepare(args.workdir, args.seeds, args.overlay)
    env = stage_env(repo)
    for seed in args.seeds[1:]:
        _seed_params(repo, seed)
    commit, lock = work_commit(), threading.Lock()

    def run(key: str, stage_args: list[str], batch: str | None) -> None:
        if "/seed" in key and stage_args[0] == "evaluate":
            _seed_root(repo, int(key.rsplit("seed", 1)[1]))
        print(f"study: {key} ...", flush=True)
        stage = stage_args[0]
        figures = _run_stage(repo, stage_args, env, log_name=key.replace("/", "_").replace("@", "_"))
        figures.update(_figures_of(repo, stage) if stage != "train" else {})
        figures["commit"] = commit
        if batch is not None:  # it shared the cores with the other steps of its batch
            figures["batch"] = batch
        with lock:
            fig[key] = figures
            fig_path.write_text(json.dumps(fig, indent=1))
        print(f"study: {key}: {figures['wall_s']} s", flush=True)

    for batch in _batches([s for s in _steps(repo, args.seeds) if s[0] not in fig], args.jobs):
        with ThreadPoolExecutor(len(batch)) as pool:
            name = batch[0][0] if len(batch) > 1 else None
            for done in [pool.submit(run, key, stage_args, name) for key, stage_args in batch]:
                done.result()
    _publish(repo, fig, args.seeds, args.publish)
    print(f"study: report in {args.publish}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The curation comparison on the study profile: one training split per strategy, pluto and cafe
trained on each, evaluated in closed loop, timed by stage.

    make curation-study   (= .venv/bin/python benchmarks/curation_study.py --workdir /tmp/cafe-ad-curation --jobs 2)

In a copy of the checkout (<workdir>/repo) with ``cafe-ad params --profile study`` and
benchmarks/overlays/curation_study.yaml applied, it runs the pipeline's own stage scripts, each in
a fresh process (wall, CPU and peak RSS as in benchmarks/scale_dry_run.py): synth, extract,
split, cache, mine (the study's world and test sets), curate for every strategy, then the
``train_curated`` and ``evaluate_curated`` items of ``curate.runs`` (``--jobs 2``: two trainings
side by side). With ``--yardstick-seed S`` it also trains the ``uniform`` planners again with
training seed S (``train.seed`` = ``model.csfi_seed`` = S, into ``<curate.runs.root>_seed<S>``)
and evaluates them the same way: the paired difference between two seeds of one split is the
yardstick a strategy's difference to ``uniform`` must pass. Figures go to <workdir>/curation_figures.json as each step ends, so a rerun
resumes after the last finished step. Before each run the copy's code and params.yaml are
refreshed from the checkout (the commit is recorded with every step), so a step that ran
before a code change is not rerun by it: the figures say which commit ran what.

It then writes ``reports/curation-study/``: curation.md (the report stage's page: the splits,
the closed-loop section with its figures), curation_figures.json and scenario_scores.csv
(strategy, planner, observation, split, scenario key, status, score: every curated run's score
per scenario). The data stays in the work folder.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import yaml  # noqa: E402
from scale_dry_run import (  # noqa: E402
    _copy_project,
    _figures_of,
    _run_stage,
    open_workdir,
    refresh_code,
    stage_env,
    work_commit,
)
from study import _batches  # noqa: E402

from cafe_ad import outputs  # noqa: E402
from cafe_ad.analysis.curation_results import BASELINE  # noqa: E402
from cafe_ad.config import apply_profile, load_section  # noqa: E402
from cafe_ad.curation.config import CurateConfig  # noqa: E402
from cafe_ad.sim.evaluation import EVAL_PLANNERS  # noqa: E402

OVERLAY = REPO / "benchmarks" / "overlays" / "curation_study.yaml"
FIGURES = "curation_figures.json"


def _prepare(workdir: Path) -> Path:
    """The copy (made once), its code and params.yaml the checkout's with the profile and overlay."""
    repo = workdir / "repo"
    if not (repo / "params.yaml").exists():
        _copy_project(repo)
    refresh_code(repo)
    shutil.copy2(REPO / "params.yaml", repo / "params.yaml")
    for name in ("study.yaml",):
        shutil.copy2(REPO / "profiles" / name, repo / "profiles" / name)
    apply_profile(repo / "params.yaml", "study", repo / "profiles")
    (repo / "profiles" / "_curation_study.yaml").write_text(OVERLAY.read_text())
    apply_profile(repo / "params.yaml", "_curation_study", repo / "profiles")
    return repo


def _yardstick_params(repo: Path, seed: int, variants: list[str] | None = None) -> str:
    """params_seed<S>.yaml: the training seeds S, uniform alone, its own runs root, ``variants``
    (None: every one of curate.runs) and their planners; its file name."""
    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["train"]["seed"] = params["model"]["csfi_seed"] = seed
    runs = params["curate"]["runs"]
    runs["root"], runs["strategies"] = f"{runs['root']}_seed{seed}", [BASELINE]
    if variants is not None:
        runs["variants"] = list(variants)
        runs["planners"] = [p for p in runs["planners"] if EVAL_PLANNERS[p].variant in variants]
    name = f"params_seed{seed}.yaml"
    (repo / name).write_text(yaml.safe_dump(params, sort_keys=False))
    return name


def _steps(
    cfg: CurateConfig, yardstick: str | None = None, yard_cfg: CurateConfig | None = None
) -> list[tuple[str, list[str]]]:
    """Every step, in order: the study's data and test sets, the splits, the trainings (next to
    each other, so that ``--jobs`` runs them side by side), the evaluations; then, with the
    ``yardstick`` params file (its ``curate`` section ``yard_cfg``), uniform's trainings and
    evaluations with the other seed."""
    steps = [(s, [s]) for s in ("synth", "extract", "split", "cache", "mine")]
    steps += [(f"curate@{s}", ["curate", "--strategy", s]) for s in cfg.strategies]
    runs = cfg.runs
    steps += [
        (f"train_curated@{s}-{v}", ["train", "--variant", v, "--curated", s])
        for s in runs.strategies
        for v in runs.variants
    ]
    # one step per test set, every planner's first set first: a set added to the overlay later
    # is one more step per run, and the results of the others stay
    evaluate = ["evaluate", "--no-progress"]
    steps += [
        (f"evaluate_curated@{s}-{p}/{split}", [*evaluate, "--planner", p, "--curated", s, "--split", split])
        for split in runs.splits
        for s in runs.strategies
        for p in runs.planners
    ]
    if yardstick is not None:
        seed = yardstick.removeprefix("params_seed").removesuffix(".yaml")
        extra = ["--curated", BASELINE, "--params", yardstick]
        yard = (yard_cfg or cfg).runs
        steps += [
            (f"train_curated@{BASELINE}-{v}/seed{seed}", ["train", "--variant", v, *extra]) for v in yard.variants
        ]
        steps += [
            (
                f"evaluate_curated@{BASELINE}-{p}/seed{seed}/{split}",
                [*evaluate, "--planner", p, *extra, "--split", split],
            )
            for split in yard.splits
            for p in yard.planners
        ]
    return steps


def _yardstick_lines(repo: Path, cfg: CurateConfig, seed: int) -> list[str]:
    """The seed-to-seed difference of uniform's planners (Markdown), paired over the scenarios."""
    from cafe_ad.analysis.config import AnalyzeConfig
    from cafe_ad.analysis.curation_results import CuratedEvals, RunGrid, read_curated_evals, versus_uniform
    from cafe_ad.sim.metrics.config import failed_as_zero

    r = cfg.runs
    first = read_curated_evals(repo / r.root, [BASELINE], r.planners, repo)
    other = read_curated_evals(repo / f"{r.root}_seed{seed}", [BASELINE], r.planners, repo)
    if BASELINE not in first.tables or BASELINE not in other.tables:
        return []
    label = f"uniform, seed {seed}"
    both = CuratedEvals({BASELINE: first.tables[BASELINE], label: other.tables[BASELINE]}, first.dominant_types)
    p = repo / "params.yaml"
    boot = load_section(AnalyzeConfig, "analyze", p).bootstrap
    versus = versus_uniform(both, RunGrid.of(r), failed_as_zero(p), boot)
    lines = [
        f"## The yardstick: uniform trained with seed {seed} minus seed {_first_seed(repo)}",
        "",
        "The same training split, another training seed (train.seed = model.csfi_seed), paired over "
        "the same scenarios: a strategy's difference to uniform smaller than this one is not "
        "distinguishable from the seed.",
        "",
        f"| planner | group | seed {_first_seed(repo)} | seed {seed} | difference [interval] | n | reading |",
        "|---|---|---:|---:|---|---:|---|",
    ]
    for row in versus.itertuples():
        lines.append(
            f"| {row.planner} | {row.group} | {row.baseline_score:.1f} | {row.compared_score:.1f} | "
            f"{row.difference:+.1f} [{row.low:+.1f}, {row.high:+.1f}] | {row.n} | {row.reading} |"
        )
    return lines + [""]


def _first_seed(repo: Path) -> int:
    """The training seed of the strategies' runs (the copy's params.yaml)."""
    return int(yaml.safe_load((repo / "params.yaml").read_text())["train"]["seed"])


def _world_line(repo: Path) -> str:
    """The world's size and its scenarios digest (recomputed from extract's table, so a world
    extracted before the digest was recorded has one too): equal digests, equal tagged scenarios."""
    import pandas as pd

    from cafe_ad.scenarios.metadata import scenario_digest

    t = pd.read_parquet(repo / outputs.SCENARIOS, columns=["token", "log_name", outputs.SCENARIO_TYPE])
    digest = scenario_digest(t["token"].to_numpy(object), t[outputs.SCENARIO_TYPE].to_numpy(object))
    return f"World: {t['token'].nunique():,} tokens in {t['log_name'].nunique()} logs, scenarios digest `{digest}`."


def _readme(fig: dict, yardstick: list[str], world: str) -> str:
    """README.md of the published folder: what ran, how long each step took, the yardstick."""
    lines = [
        "# The curation comparison on the study world",
        "",
        "Written by `benchmarks/curation_study.py` (`make curation-study`): the study profile with "
        "`benchmarks/overlays/curation_study.yaml`. The splits and the closed-loop results are in "
        "[curation.md](curation.md); every curated run's score per scenario in scenario_scores.csv.",
        "",
        world,
        "",
        "| step | wall s | CPU s | peak RSS MiB | batch (ran side by side) | commit |",
        "|---|---:|---:|---:|---|---|",
    ]
    for key, f in fig.items():
        lines.append(
            f"| {key} | {f['wall_s']} | {f['cpu_s']} | {f['peak_rss_mib']} | {f.get('batch', '-')} | "
            f"{f.get('commit') or 'before the curated runs (code of those stages unchanged)'} |"
        )
    batches: dict[str, float] = {}
    for key, f in fig.items():  # a batch of side-by-side steps counts once, by its longest
        b = f.get("batch", key)
        batches[b] = max(batches.get(b, 0.0), float(f["wall_s"]))
    elapsed = sum(batches.values())
    lines += ["", f"Elapsed: {elapsed:,.0f} s ({elapsed / 60:.1f} min), each batch counted by its longest step."]
    return "\n".join(lines + ["", *yardstick]) + "\n"


def _publish(repo: Path, fig: dict, dest: Path, yardstick_seed: int | None = None) -> None:
    """reports/curation-study/: the report stage's curation page and figures, the step figures, the
    scenario scores of every curated run."""
    import pandas as pd

    from cafe_ad.analysis.scenario_scores import SCENARIO_SCORES_FILE, eval_tables
    from cafe_ad.curation.runs import EVAL_DIR
    from cafe_ad.stages.report import write_curation_page

    write_curation_page(repo, repo / "params.yaml")  # the report stage's page (its README needs Table I's runs)
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    shutil.copy2(repo / outputs.CURATION_REPORT, tmp / "curation.md")
    shutil.copytree(repo / outputs.CURATION_FIGURES_DIR, tmp / outputs.CURATION_FIGURES_DIR.name)
    (tmp / FIGURES).write_text(json.dumps(fig, indent=1) + "\n")
    cfg = load_section(CurateConfig, "curate", repo / "params.yaml")
    yard = [] if yardstick_seed is None else _yardstick_lines(repo, cfg, yardstick_seed)
    (tmp / "README.md").write_text(_readme(fig, yard, _world_line(repo)))
    parts = []
    for s in cfg.runs.strategies:
        for p in cfg.runs.planners:
            for table in eval_tables(repo / cfg.runs.root / s / EVAL_DIR / p).values():
                parts.append(table.assign(strategy=s))
    if parts:
        cols = ["strategy", "planner", "observation", "split", *outputs.SCENARIO_KEY, "status", "score"]
        table = pd.concat(parts, ignore_index=True)[cols]
        table.sort_values(cols[:7], kind="stable").to_csv(tmp / SCENARIO_SCORES_FILE, index=False)
    shutil.rmtree(dest, ignore_errors=True)
    tmp.replace(dest)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--publish", type=Path, default=REPO / "reports" / "curation-study", help="where the report goes")
    ap.add_argument("--jobs", type=int, default=1, help="trainings run side by side (2 on 2 cores)")
    ap.add_argument("--yardstick-seed", type=int, default=None, help="train and evaluate uniform again with this seed")
    ap.add_argument("--yardstick-variants", nargs="+", default=None, help="... these variants only (default: all)")
    ap.add_argument("--until", default=None, help="stop after this step (e.g. mine: the data only)")
    ap.add_argument("--redo", action="store_true", help="start over (drop the work folder's repo and figures)")
    args = ap.parse_args()
    fig_path, fig = open_workdir(args.workdir, FIGURES, args.redo)
    repo = _prepare(args.workdir)
    env = stage_env(repo)
    cfg = load_section(CurateConfig, "curate", repo / "params.yaml")
    yardstick = yard_cfg = None
    if args.yardstick_seed is not None:
        yardstick = _yardstick_params(repo, args.yardstick_seed, args.yardstick_variants)
        yard_cfg = load_section(CurateConfig, "curate", repo / yardstick)
    commit, lock = work_commit(), threading.Lock()

    def run(key: str, stage_args: list[str], batch: str | None) -> None:
        print(f"curation-study: {key} ...", flush=True)
        figures = _run_stage(repo, stage_args, env, log_name=key.replace("/", "_").replace("@", "_"))
        stage = stage_args[0]
        figures.update(_figures_of(repo, stage) if stage in ("synth", "extract", "split", "cache", "mine") else {})
        figures["commit"] = commit
        if batch is not None:  # it shared the cores with the other steps of its batch
            figures["batch"] = batch
        with lock:
            fig[key] = figures
            fig_path.write_text(json.dumps(fig, indent=1))
        print(f"curation-study: {key}: {figures['wall_s']} s", flush=True)

    steps = _steps(cfg, yardstick, yard_cfg)
    if args.until is not None:
        steps = steps[: [k for k, _ in steps].index(args.until) + 1]
    for batch in _batches([s for s in steps if s[0] not in fig], args.jobs):
        with ThreadPoolExecutor(len(batch)) as pool:
            name = batch[0][0] if len(batch) > 1 else None
            for done in [pool.submit(run, key, stage_args, name) for key, stage_args in batch]:
                done.result()
    if args.until is None:
        _publish(repo, fig, args.publish, args.yardstick_seed)
        print(f"curation-study: report in {args.publish}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

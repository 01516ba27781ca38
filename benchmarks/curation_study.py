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
yardstick a strategy's difference to ``uniform`` must pass; ``--yardstick-strategies`` trains
other strategies with seed S too, and the README says whether each difference to uniform keeps
its sign under both seeds. ``--extra-evals PLANNER:OBSERVATION:SPLIT ...`` evaluates more after
those (post-processing: a variant's ``_hybrid``; CLS-R: ``reactive``) for every run of both seeds
whose variant it needs, on one test set each (time); they join the copy's ``curate.runs`` so the
report covers them. ``--publish-only`` publishes what the finished steps wrote. Figures go to <workdir>/curation_figures.json as each step ends, so a rerun
resumes after the last finished step. Before each run the copy's code and params.yaml are
refreshed from the checkout (the commit is recorded with every step), so a step that ran
before a code change is not rerun by it: the figures say which commit ran what.

It then writes ``reports/curation-study/``: curation.md (the report stage's page: the splits,
the closed-loop section with its figures), curation_figures.json and scenario_scores.csv
(seed, strategy, planner, observation, split, scenario key, status, score: every curated run's
score per scenario, both seeds). The data stays in the work folder.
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

import numpy as np  # noqa: E402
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


def _seed_root(root: str, seed: int) -> str:
    """The runs root of the yardstick seed's trainings and evaluations (beside curate.runs.root)."""
    return f"{root}_seed{seed}"


def _yardstick_params(
    repo: Path, seed: int, variants: list[str] | None = None, strategies: list[str] | None = None
) -> str:
    """params_seed<S>.yaml: the training seeds S, ``strategies`` (None: uniform alone; uniform is
    always among them), its own runs root, ``variants`` (None: every one of curate.runs) and their
    planners; its file name."""
    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["train"]["seed"] = params["model"]["csfi_seed"] = seed
    runs = params["curate"]["runs"]
    chosen = [BASELINE, *(s for s in strategies or [] if s != BASELINE)]
    unknown = sorted(set(chosen) - set(runs["strategies"]))
    if unknown:
        raise SystemExit(f"--yardstick-strategies {unknown}: not among curate.runs.strategies {runs['strategies']}")
    runs["root"], runs["strategies"] = _seed_root(runs["root"], seed), chosen
    if variants is not None:
        runs["variants"] = list(variants)
        runs["planners"] = [p for p in runs["planners"] if EVAL_PLANNERS[p].variant in variants]
    name = f"params_seed{seed}.yaml"
    (repo / name).write_text(yaml.safe_dump(params, sort_keys=False))
    return name


Extra = tuple[str, str, str]  # (planner, observation, split) of one --extra-evals spec


def _extra_evals(specs: list[str] | None, cfg: CurateConfig) -> list[Extra]:
    """The ``--extra-evals`` specs, checked against ``cfg.runs``: a planner whose variant it trains,
    a closed-loop observation model, one of its test sets (SystemExit naming a bad spec)."""
    from cafe_ad.analysis.config import OBSERVATIONS

    runs, extra = cfg.runs, []
    for spec in specs or []:
        parts = spec.split(":")
        if len(parts) != 3:
            raise SystemExit(f"--extra-evals {spec!r}: expected PLANNER:OBSERVATION:SPLIT")
        planner, obs, split = parts
        if planner not in EVAL_PLANNERS or EVAL_PLANNERS[planner].variant not in runs.variants:
            raise SystemExit(
                f"--extra-evals {spec!r}: {planner!r} is not a planner of curate.runs.variants {list(runs.variants)}"
            )
        if obs not in OBSERVATIONS:
            raise SystemExit(f"--extra-evals {spec!r}: observation {obs!r} is not one of {list(OBSERVATIONS)}")
        if split not in runs.splits:
            raise SystemExit(
                f"--extra-evals {spec!r}: test set {split!r} is not in curate.runs.splits {list(runs.splits)}"
            )
        extra.append((planner, obs, split))
    return extra


def _extend_runs(path: Path, extra: list[Extra]) -> None:
    """Add the extra evaluations' planners and observation models to ``curate.runs`` of a params
    file (those of the variants it trains), so the report's run grid (RunGrid.of) covers them (a
    run not evaluated is left out)."""
    params = yaml.safe_load(path.read_text())
    runs = params["curate"]["runs"]
    mine = [(p, o) for p, o, _ in extra if EVAL_PLANNERS[p].variant in runs["variants"]]  # what it trains
    if not mine:
        return
    for key, values in (("planners", [p for p, _ in mine]), ("observations", [o for _, o in mine])):
        runs[key] = [*runs[key], *(v for v in dict.fromkeys(values) if v not in runs[key])]
    path.write_text(yaml.safe_dump(params, sort_keys=False))


def _steps(
    cfg: CurateConfig,
    yardstick: str | None = None,
    yard_cfg: CurateConfig | None = None,
    extra: list[Extra] | None = None,
) -> list[tuple[str, list[str]]]:
    """Every step, in order: the study's data and test sets, the splits, every training (next to
    each other, so that ``--jobs`` runs them side by side; with the ``yardstick`` params file, its
    ``curate`` section ``yard_cfg``, the other seed's after the first's), then the evaluations,
    one step per run and test set, in curate.runs.splits order, every run of both seeds on a set
    before the next set (a set added later is one more step per run, the others' results stay);
    then each ``extra`` evaluation for every run of both seeds that trains its variant, keyed
    ``.../<split>/<observation>``. Every step names its observation models: the copy's
    ``curate.runs`` also lists the extras' (``_extend_runs``)."""
    steps = [(s, [s]) for s in ("synth", "extract", "split", "cache", "mine")]
    steps += [(f"curate@{s}", ["curate", "--strategy", s]) for s in cfg.strategies]
    runs = cfg.runs
    # (key suffix, extra stage arguments, the runs): the first seed's, then the yardstick seed's
    passes = [("", [], runs)]
    if yardstick is not None:
        seed = yardstick.removeprefix("params_seed").removesuffix(".yaml")
        passes.append((f"/seed{seed}", ["--params", yardstick], (yard_cfg or cfg).runs))
    for suffix, args, r in passes:
        steps += [
            (f"train_curated@{s}-{v}{suffix}", ["train", "--variant", v, "--curated", s, *args])
            for s in r.strategies
            for v in r.variants
        ]

    def evaluate(planner: str, strategy: str, args: list[str], split: str, observations: tuple[str, ...]):
        return ["evaluate", "--no-progress", "--planner", planner, "--curated", strategy, *args,
                "--split", split, "--observation", *observations]  # fmt: skip

    for split in runs.splits:  # a test set for every run (both seeds) before the next set
        for suffix, args, r in passes:
            steps += [
                (f"evaluate_curated@{s}-{p}{suffix}/{split}", evaluate(p, s, args, split, tuple(r.observations)))
                for s in r.strategies
                for p in r.planners
                if split in r.splits
            ]
    for planner, obs, split in extra or []:
        for suffix, args, r in passes:
            steps += [
                (f"evaluate_curated@{s}-{planner}{suffix}/{split}/{obs}", evaluate(planner, s, args, split, (obs,)))
                for s in r.strategies
                if EVAL_PLANNERS[planner].variant in r.variants
            ]
    return steps


def _yardstick_lines(repo: Path, cfg: CurateConfig, seed: int) -> list[str]:
    """Markdown: the seed-to-seed difference of uniform's planners, paired over the scenarios; and
    when the other seed trained more strategies, each one's difference to uniform under both seeds."""
    from cafe_ad.analysis.config import AnalyzeConfig
    from cafe_ad.analysis.curation_results import CuratedEvals, RunGrid, read_curated_evals, versus_uniform
    from cafe_ad.analysis.paired import OUTSIDE
    from cafe_ad.analysis.study import seed_t_interval
    from cafe_ad.sim.metrics.config import failed_as_zero

    r = cfg.runs
    first = read_curated_evals(repo / r.root, r.strategies, r.planners, repo)
    other = read_curated_evals(repo / _seed_root(r.root, seed), r.strategies, r.planners, repo)
    if BASELINE not in first.tables or BASELINE not in other.tables:
        return []
    label, s0 = f"uniform, seed {seed}", _first_seed(repo)
    both = CuratedEvals({BASELINE: first.tables[BASELINE], label: other.tables[BASELINE]}, first.dominant_types)
    p = repo / "params.yaml"
    boot = load_section(AnalyzeConfig, "analyze", p).bootstrap
    grid, zero = RunGrid.of(r), failed_as_zero(p)
    versus = versus_uniform(both, grid, zero, boot)
    lines = [
        f"## The yardstick: uniform trained with seed {seed} minus seed {s0}",
        "",
        "The same training split, another training seed (train.seed = model.csfi_seed), paired over "
        "the same scenarios: a strategy's difference to uniform smaller than this one is not "
        "distinguishable from the seed.",
        "",
        f"| planner | observation | test set | group | seed {s0} | seed {seed} | difference [interval] | n | reading |",
        "|---|---|---|---|---:|---:|---|---:|---|",
    ]
    for row in versus.itertuples():
        lines.append(
            f"| {row.planner} | {row.observation} | {row.split} | {row.group} | {row.baseline_score:.1f} | "
            f"{row.compared_score:.1f} | "
            f"{row.difference:+.1f} [{row.low:+.1f}, {row.high:+.1f}] | {row.n} | {row.reading} |"
        )
    if len(other.strategies) < 2:
        return lines + [""]
    keys = ["strategy", "planner", "split", "observation", "group"]
    per_seed = versus_uniform(first, grid, zero, boot).merge(
        versus_uniform(other, grid, zero, boot), on=keys, suffixes=("_0", "_1")
    )
    lines += [
        "",
        f"## Each strategy minus uniform, under seed {s0} and seed {seed}",
        "",
        "Each seed's strategy paired with the same seed's uniform over the same scenarios. A "
        "difference counts only where both seeds put it outside their intervals with the same sign; "
        "two seeds cannot give the spread over seeds, only whether the sign survives a change of seed "
        f"(the mean's Student-t interval over the two seeds, {boot.confidence:.0%}, 1 degree of freedom, says how "
        "little they pin it down).",
        "",
        f"| strategy | planner | observation | test set | group | seed {s0} [interval] | seed {seed} [interval] | "
        "mean [t interval over seeds] | reading |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in per_seed.itertuples():
        a, b = (row.difference_0, row.low_0, row.high_0), (row.difference_1, row.low_1, row.high_1)
        survives = row.reading_0 == row.reading_1 == OUTSIDE and a[0] * b[0] > 0
        reading = "same sign, both outside: survives the seed" if survives else "not on both seeds"
        lo, hi = seed_t_interval(np.array([a[0], b[0]]), boot.confidence)
        lines.append(
            f"| {row.strategy} | {row.planner} | {row.observation} | {row.split} | {row.group} | "
            f"{a[0]:+.1f} [{a[1]:+.1f}, {a[2]:+.1f}] | "
            f"{b[0]:+.1f} [{b[1]:+.1f}, {b[2]:+.1f}] | {(a[0] + b[0]) / 2:+.1f} [{lo:+.1f}, {hi:+.1f}] | {reading} |"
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
    roots = {_first_seed(repo): cfg.runs.root}
    if yardstick_seed is not None:
        roots[yardstick_seed] = _seed_root(cfg.runs.root, yardstick_seed)
    parts = []
    for seed, runs_root in roots.items():
        for s in cfg.runs.strategies:
            for p in cfg.runs.planners:
                for table in eval_tables(repo / runs_root / s / EVAL_DIR / p).values():
                    parts.append(table.assign(seed=seed, strategy=s))
    if parts:
        cols = ["seed", "strategy", "planner", "observation", "split", *outputs.SCENARIO_KEY, "status", "score"]
        table = pd.concat(parts, ignore_index=True)[cols]
        table.sort_values(cols[:8], kind="stable").to_csv(tmp / SCENARIO_SCORES_FILE, index=False)
    shutil.rmtree(dest, ignore_errors=True)
    tmp.replace(dest)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workdir", type=Path, required=True)
    ap.add_argument("--publish", type=Path, default=REPO / "reports" / "curation-study", help="where the report goes")
    ap.add_argument("--jobs", type=int, default=1, help="trainings run side by side (2 on 2 cores)")
    ap.add_argument("--yardstick-seed", type=int, default=None, help="train and evaluate uniform again with this seed")
    ap.add_argument("--yardstick-variants", nargs="+", default=None, help="... these variants only (default: all)")
    ap.add_argument(
        "--yardstick-strategies", nargs="+", default=None, help="... and these strategies with it (default: uniform)"
    )
    ap.add_argument(
        "--extra-evals",
        nargs="+",
        default=None,
        metavar="PLANNER:OBSERVATION:SPLIT",
        help="after the others, evaluate these for every run that trains the planner's variant "
        "(e.g. pluto_hybrid:nonreactive:random pluto:reactive:random)",
    )
    ap.add_argument("--until", default=None, help="stop after this step (e.g. mine: the data only)")
    ap.add_argument("--redo", action="store_true", help="start over (drop the work folder's repo and figures)")
    ap.add_argument("--publish-only", action="store_true", help="run no step: publish what the finished steps wrote")
    args = ap.parse_args()
    fig_path, fig = open_workdir(args.workdir, FIGURES, args.redo)
    repo = _prepare(args.workdir)
    env = stage_env(repo)
    cfg = load_section(CurateConfig, "curate", repo / "params.yaml")
    yardstick = yard_cfg = None
    if args.yardstick_seed is not None:
        yardstick = _yardstick_params(repo, args.yardstick_seed, args.yardstick_variants, args.yardstick_strategies)
        yard_cfg = load_section(CurateConfig, "curate", repo / yardstick)
    extra = _extra_evals(args.extra_evals, cfg)
    for name in ("params.yaml", yardstick):  # after the base runs were read: the report covers the extras
        if name is not None:
            _extend_runs(repo / name, extra)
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

    steps = _steps(cfg, yardstick, yard_cfg, extra)
    if args.until is not None:
        steps = steps[: [k for k, _ in steps].index(args.until) + 1]
    todo = [] if args.publish_only else [s for s in steps if s[0] not in fig]
    for batch in _batches(todo, args.jobs):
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

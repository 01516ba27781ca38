"""reports/study/README.md: what the study (benchmarks/study.py on profiles/study.yaml) measured.

Read from the study's own outputs: its figures (the time of every step), the split and mine
reports (sizes), the evaluate tables of the first seed (CLS-NR of every Table I planner with its
interval over scenarios), the further seeds' tables (CAFE-AD - PLUTO per seed and over the seeds)
and the stationary set. Every sentence about a difference is derived from its interval.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd
import yaml
from scipy import stats

from cafe_ad.analysis.config import AnalyzeConfig
from cafe_ad.analysis.paired import OUTSIDE, SEED_MEAN, paired_differences, score_intervals, seed_differences
from cafe_ad.analysis.scenario_scores import eval_tables
from cafe_ad.analysis.tables import PERCENT, run_stem
from cafe_ad.config import load_section
from cafe_ad.outputs import STATIONARY
from cafe_ad.sim.metrics.config import failed_as_zero

NR = "nonreactive"
PROGRESS, COLLISIONS = "ego_is_making_progress", "no_ego_at_fault_collisions"
LEARNED_PLANNERS = ("pluto", "cafe")  # without post-processing: what the stationary target is about
# The study's targets (the issue that asked for it): wall time, PLUTO's score, stationary progress, seeds
TARGET_WALL_MIN, TARGET_PLUTO, TARGET_PROGRESS, TARGET_SEEDS = 150, 60.0, 0.8, 3


@dataclass(frozen=True)
class StudyInputs:
    """Where the study's outputs lie.

    Attributes:
        repo: the work folder's checkout (params.yaml, data/, reports/ of the first seed).
        seed_roots: training seed -> the folder whose data/eval holds its runs (the first seed: repo).
        seed_split: the mined split every seed is evaluated on.
        figures: step -> {wall_s, cpu_s, peak_rss_mib, ...} (benchmarks/study.py).
        train_reports: training seed -> the folder of its ``<variant>.json`` training reports.
    """

    repo: Path
    seed_roots: Mapping[int, Path]
    seed_split: str
    figures: Mapping[str, Mapping]
    train_reports: Mapping[int, Path]


def _ci(est: float, low: float, high: float) -> str:
    return "n/a" if np.isnan(est) else f"{est:.1f} [{low:.1f}, {high:.1f}]"


def study_wall_s(figures: Mapping[str, Mapping]) -> float:
    """Elapsed seconds of the whole study: steps that ran side by side (the same ``batch``,
    benchmarks/study.py --jobs) count once, by the longest of them."""
    longest: dict[str, float] = {}
    for key, f in figures.items():
        batch = f.get("batch", key)
        longest[batch] = max(longest.get(batch, 0.0), f["wall_s"])
    return sum(longest.values())


def _steps_table(figures: Mapping[str, Mapping]) -> list[str]:
    lines = ["| step | wall s | CPU s | peak RSS MiB |", "|---|---:|---:|---:|"]
    for key, f in figures.items():
        beside = f" (beside the other steps of batch {f['batch']})" if "batch" in f else ""
        lines.append(f"| {key}{beside} | {f['wall_s']:,.1f} | {f['cpu_s']:,.1f} | {f['peak_rss_mib']:,.0f} |")
    wall = study_wall_s(figures)
    cpu = sum(f["cpu_s"] for f in figures.values())
    lines.append(f"| **all** (elapsed) | **{wall:,.0f}** ({wall / 60:.1f} min) | {cpu:,.0f} | |")
    return lines


def _stationary_rates(table: pd.DataFrame) -> tuple[int, float, float, float]:
    """Of a stationary-set run's finished simulations: count, mean making-progress, share without
    an at-fault collision, CLS-NR x100."""
    ok = table[table["status"] == "ok"]
    return len(ok), ok[PROGRESS].mean(), (ok[COLLISIONS] == 1.0).mean(), PERCENT * ok["score"].mean()


def _stationary(tables: Mapping[str, pd.DataFrame], planners: list[tuple[str, str]]) -> list[str]:
    lines = ["| planner | n | making progress | no at-fault collision | CLS-NR |", "|---|---:|---:|---:|---:|"]
    for label, planner in planners:
        t = tables.get(run_stem(planner, NR, STATIONARY))
        if t is not None:
            n, progress, clean, score = _stationary_rates(t)
            lines.append(f"| {label} | {n} | {progress:.2f} | {clean:.2f} | {score:.1f} |")
    return lines


OPEN_LOOP = (  # (column, key of the training report's "val", format)
    ("ADE@8s m", "ade_8s", "{:.2f}"),
    ("minADE m", "min_ade", "{:.2f}"),
    ("mode accuracy", "mode_accuracy", "{:.2f}"),
    ("mode CE", "mode_ce", "{:.2f}"),
    ("target-mode entropy", "target_mode_entropy", "{:.2f}"),
)


def _open_loop(train_reports: Mapping[int, Path]) -> list[str]:
    """The open-loop validation of every trained model (reports/train*/<variant>.json)."""
    rows = [
        "| seed | variant | val samples | " + " | ".join(c for c, _, _ in OPEN_LOOP) + " |",
        "|---|---|---:|" + "---:|" * len(OPEN_LOOP),
    ]
    for seed, folder in sorted(train_reports.items()):
        for variant in LEARNED_PLANNERS:
            path = folder / f"{variant}.json"
            if not path.exists():
                rows.append(f"| {seed} | {variant} | not run |" + " |" * len(OPEN_LOOP))
                continue
            val = json.loads(path.read_text()).get("val", {})
            cells = [fmt.format(val[key]) if key in val else "not recorded" for _, key, fmt in OPEN_LOOP]
            rows.append(f"| {seed} | {variant} | {int(val.get('samples', 0))} | " + " | ".join(cells) + " |")
    return rows


def seed_t_interval(differences: np.ndarray, confidence: float) -> tuple[float, float]:
    """Student-t interval of the mean difference over training seeds (k - 1 degrees of freedom):
    what a new training seed's difference is expected around, the seed noise included."""
    k = len(differences)
    half = stats.t.ppf((1 + confidence) / 2, k - 1) * differences.std(ddof=1) / np.sqrt(k)
    return float(differences.mean() - half), float(differences.mean() + half)


def _seed_reading(per_seed: pd.DataFrame, pooled: pd.Series, confidence: float) -> str:
    """What the seed table says, in words: a difference counts only when it holds across seeds."""
    pooled_text = (
        f"The seed-averaged scores differ by {pooled['difference']:+.1f} [{pooled['low']:.1f}, {pooled['high']:.1f}] "
        "over scenarios, an interval that does not hold the seed noise."
    )
    if len(per_seed) < 2:
        return pooled_text + " One seed: nothing can be said of the spread over training seeds."
    d = per_seed["difference"].to_numpy(np.float64)
    lo, hi = seed_t_interval(d, confidence)
    above = int(((per_seed["reading"] == OUTSIDE) & (per_seed["difference"] > 0)).sum())
    below = int(((per_seed["reading"] == OUTSIDE) & (per_seed["difference"] < 0)).sum())
    seeds = f"{len(d)} seeds: CAFE-AD above PLUTO outside the scenario interval in {above} of them, below it in {below}"
    t_text = f"the {confidence:.0%} t interval of the difference over the seeds is [{lo:.1f}, {hi:.1f}]"
    if lo > 0 or hi < 0:
        side = "above" if lo > 0 else "below"
        return f"{pooled_text} Over {seeds}; {t_text}, outside 0: CAFE-AD is {side} PLUTO here, seeds included."
    return (
        f"{pooled_text} Over {seeds}; {t_text}, which holds 0: the spread over training seeds is larger than "
        "the difference, and this table does not say which of CAFE-AD and PLUTO is better."
    )


def study_markdown(inp: StudyInputs) -> str:
    params_path = inp.repo / "params.yaml"
    params = yaml.safe_load(params_path.read_text())
    boot = load_section(AnalyzeConfig, "analyze", params_path).bootstrap
    zero = failed_as_zero(params_path)
    split_rep = json.loads((inp.repo / "reports" / "split.json").read_text())
    mine_rep = json.loads((inp.repo / "reports" / "mine.json").read_text())
    world = json.loads((inp.repo / "reports" / "scenario_stats.json").read_text()).get(
        "scenarios_digest", "not recorded"
    )
    planners = [(label, p) for label, p in params["report"]["table1"]]
    first = min(inp.seed_roots)
    tables = eval_tables(inp.seed_roots[first])
    train = params["train"]
    steps = train["optim"]["epochs"] * (train["limit_train_batches"] or 0)
    out = [
        "# The study (profiles/study.yaml)",
        "",
        "Generated by `make study` (benchmarks/study.py); the seed-0 pipeline report it ran is in",
        "[pipeline/README.md](pipeline/README.md). Scores are CLS-NR x 100, intervals the "
        f"{boot.confidence:.0%} percentile bootstrap over scenarios ({boot.resamples} resamples).",
        "",
        "## What was run",
        "",
        f"- World: {split_rep['num_candidates']:,} tokens in {split_rep['num_logs']} logs; split "
        f"{split_rep['num_train']:,} train / {split_rep['num_val']:,} val / {split_rep['num_test']:,} test tokens; "
        f"scenarios digest `{world}` (extract's: equal digests, equal tagged scenarios).",
        f"- Test14-hard {mine_rep['num_hard']} scenarios, Test14-random {mine_rep['num_random']}, stationary set "
        f"{mine_rep['num_stationary']} (K = {mine_rep['keep_per_type']} per type from a pool of "
        f"N = {mine_rep['pool_per_type']}; absent types: {mine_rep['absent_types']}, types short of K: "
        f"{mine_rep['short_types_hard']}).",
        f"- Training: pluto and cafe, {steps} optimiser steps of {train['batch_size']} anchors each "
        f"(seeds {', '.join(str(s) for s in sorted(inp.seed_roots))}), trajectories regressed in the "
        f"`{params['model']['trajectory_frame']}` frame (`model.trajectory_frame`); every seed on the same "
        "world, split and sets.",
        "",
        "## Time of every step (this machine, 2 cores)",
        "",
        *_steps_table(inp.figures),
        "",
        f"## CLS-NR, seed {first}",
        "",
        "| planner | Test14-hard | Test14-random |",
        "|---|---:|---:|",
    ]
    iv = score_intervals(tables, planners, ["hard", "random"], [NR], zero, boot)
    for label, _ in planners:
        cells = []
        for split in ("hard", "random"):
            r = iv[(iv["planner"] == label) & (iv["split"] == split)]
            cells.append(
                "not run" if r.empty else f"{_ci(*r.iloc[0][['estimate', 'low', 'high']])} (n={r.iloc[0]['n']})"
            )
        out.append(f"| {label} | {' | '.join(cells)} |")
    diffs = paired_differences(
        tables, [tuple(p) for p in params["report"]["pairs"]], ["hard", "random"], [NR], zero, boot
    )
    out += ["", "Paired differences, seed 0 (compared - baseline, the same scenarios):", ""]
    for r in diffs.itertuples():
        out.append(
            f"- {r.compared} - {r.baseline}, Test14-{r.split}: {_ci(r.difference, r.low, r.high)} over {r.n}: {r.reading}."
        )
    runs = {}
    for seed, root in inp.seed_roots.items():
        t = tables if seed == first else eval_tables(root)
        a, b = t.get(run_stem("pluto", NR, inp.seed_split)), t.get(run_stem("cafe", NR, inp.seed_split))
        if a is not None and b is not None:
            runs[seed] = (a, b)
    sd = seed_differences(runs, zero, boot)
    out += [
        "",
        f"## CAFE-AD - PLUTO over the training seeds (without post-processing, Test14-{inp.seed_split}, CLS-NR)",
        "",
        "| seed | PLUTO | CAFE-AD | CAFE-AD - PLUTO [interval] | n | reading |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for r in sd.itertuples():
        out.append(
            f"| {r.seed} | {r.baseline_score:.1f} | {r.compared_score:.1f} | {_ci(r.difference, r.low, r.high)} "
            f"| {r.n} | {r.reading} |"
        )
    per_seed = sd[sd["seed"] != SEED_MEAN]
    if len(per_seed) > 1:
        out += [
            "",
            f"Over {len(per_seed)} seeds: PLUTO {per_seed['baseline_score'].mean():.1f} +- "
            f"{per_seed['baseline_score'].std(ddof=1):.1f}, CAFE-AD {per_seed['compared_score'].mean():.1f} +- "
            f"{per_seed['compared_score'].std(ddof=1):.1f} (mean +- sample std over seeds); the difference "
            f"{per_seed['difference'].mean():+.1f} +- {per_seed['difference'].std(ddof=1):.1f}.",
        ]
    if not sd.empty:
        out += ["", _seed_reading(per_seed, sd.iloc[-1], boot.confidence)]
    out += [
        "",
        "## Open-loop validation (the fixed val sample, every trained model)",
        "",
        "ADE@8s of the chosen candidate and minADE over all candidates; the mode choice against its "
        "training target (r*, m*): a mode CE near the entropy of the target modes means the classifier "
        "learned the mode prior, not the scene.",
        "",
        *_open_loop(inp.train_reports),
        "",
        f"## The stationary set (seed {first}, CLS-NR): does the ego move off?",
        "",
        *_stationary(tables, planners),
        "",
        "Per-type Test14 scores of the challenge types (seed 0): "
        "[pipeline/analysis/per_type_score.png](pipeline/analysis/per_type_score.png).",
        "",
        "## Against the study's targets",
        "",
        *_targets(inp, iv, planners, tables, len(runs)),
        "",
    ]
    return "\n".join(out)


def _targets(
    inp: StudyInputs, iv: pd.DataFrame, planners: list[tuple[str, str]], tables: Mapping[str, pd.DataFrame], seeds: int
) -> list[str]:
    """One line per target, met or not, with the figure it is judged on."""
    wall_min = study_wall_s(inp.figures) / 60

    def met(ok: bool) -> str:
        return "met" if ok else "**not met**"

    pluto_label = next((label for label, planner in planners if planner == "pluto"), None)
    rnd = iv[(iv["planner"] == pluto_label) & (iv["split"] == "random")]
    pluto = float(rnd.iloc[0]["estimate"]) if not rnd.empty else float("nan")
    lines = [
        f"- start to finish in at most {TARGET_WALL_MIN} minutes on 2 cores: {wall_min:.0f} min, {met(wall_min <= TARGET_WALL_MIN)}.",
        f"- PLUTO w/o post-processing CLS-NR >= {TARGET_PLUTO} on Test14-random: {pluto:.1f}, {met(pluto >= TARGET_PLUTO)}.",
    ]
    for planner in LEARNED_PLANNERS:
        t = tables.get(run_stem(planner, NR, STATIONARY))
        if t is None:
            continue
        _, progress, clean, _ = _stationary_rates(t)
        lines.append(
            f"- {planner} on the stationary set: making progress {progress:.2f} (target >= {TARGET_PROGRESS}), "
            f"no at-fault collision in {clean:.0%} of the scenarios (target: all): "
            f"{met(progress >= TARGET_PROGRESS and clean == 1.0)}."
        )
    lines.append(
        f"- CAFE-AD vs PLUTO over >= {TARGET_SEEDS} seeds with paired intervals: {seeds} seeds, {met(seeds >= TARGET_SEEDS)}."
    )
    return lines


def write_study_readme(inp: StudyInputs, path: Path) -> None:
    path.write_text(study_markdown(inp))

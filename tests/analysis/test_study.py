"""reports/study/README.md from the study's outputs: every Table I planner's CLS-NR with its
interval (a run it did not make says so), CAFE-AD - PLUTO per seed and seed-averaged with the
reading its interval gives, the stationary set's progress, the time of every step."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from cafe_ad.analysis.study import StudyInputs, study_markdown, study_wall_s
from cafe_ad.config import apply_profile
from cafe_ad.outputs import STATIONARY
from tests.analysis.builders import eval_table, token

REPO = Path(__file__).resolve().parents[2]
BASE = {token(i): s for i, s in enumerate([0.2, 0.9, 0.5, 0.0, 1.0, 0.4])}
UP = {k: min(v + 0.2, 1.0) for k, v in BASE.items()}
FIGURES = {
    "synth": {"wall_s": 600.0, "cpu_s": 1100.0, "peak_rss_mib": 2000.0},
    "mine": {"wall_s": 60.0, "cpu_s": 100.0, "peak_rss_mib": 300.0},
}


def _write(root, tables):
    (root / "data" / "eval").mkdir(parents=True, exist_ok=True)
    for stem, table in tables.items():
        table.to_parquet(root / "data" / "eval" / f"{stem}.parquet")


def _study(tmp_path, seed1_compared=UP):
    repo = tmp_path / "repo"
    (repo / "reports").mkdir(parents=True)
    (repo / "params.yaml").write_text((REPO / "params.yaml").read_text())
    apply_profile(repo / "params.yaml", "study", REPO / "profiles")
    (repo / "reports" / "split.json").write_text(
        json.dumps({"num_candidates": 25000, "num_logs": 34, "num_train": 21000, "num_val": 800, "num_test": 3200})
    )
    mine = {"num_hard": 6, "num_random": 6, "num_stationary": 3, "keep_per_type": 10, "pool_per_type": 15}
    mine.update(absent_types=[], short_types_hard={})
    (repo / "reports" / "mine.json").write_text(json.dumps(mine))
    (repo / "reports" / "scenario_stats.json").write_text(json.dumps({"scenarios_digest": "0123456789abcdef"}))
    still = {token(i): 0.0 for i in range(3)}
    _write(
        repo,
        {
            "pluto_nonreactive_hard": eval_table("pluto", BASE),
            "cafe_nonreactive_hard": eval_table("cafe", BASE),
            "pluto_nonreactive_random": eval_table("pluto", BASE, split="random"),
            "cafe_nonreactive_random": eval_table("cafe", UP, split="random"),
            f"pluto_nonreactive_{STATIONARY}": eval_table("pluto", still, making=still, split=STATIONARY),
        },
    )
    seed1 = tmp_path / "seed1"
    _write(
        seed1,
        {
            "pluto_nonreactive_random": eval_table("pluto", BASE, split="random"),
            "cafe_nonreactive_random": eval_table("cafe", seed1_compared, split="random"),
        },
    )
    train0, train1 = repo / "reports" / "train", repo / "reports" / "train_seed1"
    train0.mkdir()
    val = {"samples": 512, "ade_8s": 5.44, "min_ade": 1.83, "mode_accuracy": 0.49, "mode_ce": 1.34}
    (train0 / "pluto.json").write_text(json.dumps({"val": {**val, "target_mode_entropy": 1.66}}))
    (train0 / "cafe.json").write_text(json.dumps({"val": val}))  # an older report: no entropy
    return StudyInputs(
        repo=repo, seed_roots={0: repo, 1: seed1}, seed_split="random", figures=FIGURES,
        train_reports={0: train0, 1: train1},
    )  # fmt: skip


def test_study_readme_reads_every_number_from_the_outputs(tmp_path):
    text = study_markdown(_study(tmp_path))
    lines = text.splitlines()
    pluto = next(line for line in lines if line.startswith("| PLUTO w/o post."))
    assert "50.0 [" in pluto and "(n=6)" in pluto  # mean of BASE x 100 on both splits
    assert next(line for line in lines if line.startswith("| IDM")).count("not run") == 2
    seed_table = lines[lines.index(next(x for x in lines if x.startswith("## CAFE-AD - PLUTO"))) :]
    seed_table = seed_table[: seed_table.index(next(x for x in seed_table if x.startswith("## Open-loop")))]
    rows = [line for line in seed_table if line.startswith("| 0 |") or line.startswith("| 1 |")]
    assert len(rows) == 2 and all("interval excludes 0" in r for r in rows)
    assert "| mean over seeds |" in text
    assert "over the seeds is [15.0, 15.0], outside 0: CAFE-AD is above PLUTO here, seeds included." in text
    assert "Over 2 seeds: PLUTO 50.0 +- 0.0" in text
    stationary = next(line for line in lines if line.startswith("| PLUTO w/o post. | 3 |"))
    assert "| 0.00 |" in stationary  # it never moved off
    assert "**660** (11.0 min)" in text
    assert "trajectories regressed in the `reference_line` frame" in text  # the study profile's frame
    assert "scenarios digest `0123456789abcdef`" in text  # extract's, to tell two studies' worlds apart
    assert "cafe - pluto, Test14-hard: 0.0 [0.0, 0.0] over 6: interval holds 0." in text


def test_a_study_with_one_seed_has_no_spread_line(tmp_path):
    inp = _study(tmp_path)
    text = study_markdown(dataclasses.replace(inp, seed_roots={0: inp.repo}))
    assert "Over " not in text and "| 0 |" in text


def test_targets_say_met_or_not_met_with_their_figure(tmp_path):
    text = study_markdown(_study(tmp_path))
    assert "start to finish in at most 150 minutes on 2 cores: 11 min, met." in text
    assert "PLUTO w/o post-processing CLS-NR >= 60.0 on Test14-random: 50.0, **not met**." in text
    assert "pluto on the stationary set: making progress 0.00" in text
    assert "2 seeds, **not met**." in text


def test_seeds_that_disagree_are_read_as_no_difference(tmp_path):
    down = {k: max(v - 0.2, 0.0) for k, v in BASE.items()}
    text = study_markdown(_study(tmp_path, seed1_compared=down))
    assert "above PLUTO outside the scenario interval in 1 of them, below it in 1" in text
    assert "which holds 0: the spread over training seeds is larger than the difference" in text


def test_seed_t_interval_is_students():
    from cafe_ad.analysis.study import seed_t_interval

    lo, hi = seed_t_interval(np.array([1.0, 2.0, 3.0]), 0.95)
    assert (lo, hi) == pytest.approx((2 - 4.302653 / np.sqrt(3), 2 + 4.302653 / np.sqrt(3)), rel=1e-6)


def test_the_open_loop_table_reads_every_training_report_and_says_what_is_missing(tmp_path):
    text = study_markdown(_study(tmp_path))
    assert "| 0 | pluto | 512 | 5.44 | 1.83 | 0.49 | 1.34 | 1.66 |" in text
    assert "| 0 | cafe | 512 | 5.44 | 1.83 | 0.49 | 1.34 | not recorded |" in text
    assert "| 1 | pluto | not run |" in text and "| 1 | cafe | not run |" in text


def test_study_wall_counts_side_by_side_steps_once():
    figures = {
        "cache": {"wall_s": 10.0},
        "train@pluto": {"wall_s": 100.0, "batch": "train@pluto"},
        "train@cafe": {"wall_s": 120.0, "batch": "train@pluto"},
        "mine": {"wall_s": 5.0},
    }
    assert study_wall_s(figures) == 135.0

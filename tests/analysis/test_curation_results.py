"""The curated planners' closed-loop results on constructed evaluation tables: scores per group
with their intervals, the paired difference to uniform and its reading, scores per type, and the
report section with its figures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cafe_ad import outputs
from cafe_ad.analysis.config import BootstrapConfig
from cafe_ad.analysis.curation_closed_loop import closed_loop_section, figure_paths
from cafe_ad.analysis.curation_results import (
    DOMINANT,
    RARE,
    RunGrid,
    group_scores,
    read_curated_evals,
    type_scores,
    versus_uniform,
)
from cafe_ad.analysis.paired import INSIDE, OUTSIDE
from cafe_ad.curation.manifest import Manifest
from cafe_ad.curation.runs import EVAL_DIR
from tests.analysis.builders import DOMINANT as DOMINANT_TYPES
from tests.analysis.builders import TYPES, eval_table, token

CFG = BootstrapConfig(seed=0, resamples=500, confidence=0.95)
RUN = RunGrid(("pluto",), ("random",), ("nonreactive",))
ORDER = sorted(TYPES)  # eval_table's type of token(100 * k + j) is ORDER[k]
RNG = np.random.default_rng(3)
UNIFORM = {token(100 * k + j): float(RNG.uniform(0.2, 0.8)) for k in range(len(TYPES)) for j in range(6)}


def _dedup(tok: str) -> float:
    """uniform's score, +0.1 on the rare types' scenarios"""
    rare = ORDER[int(tok, 16) // 100] not in DOMINANT_TYPES
    return UNIFORM[tok] + (0.1 if rare else 0.0)


def _write(root, runs_root):
    (root / outputs.DOMINANT_TYPES).parent.mkdir(parents=True)
    (root / outputs.DOMINANT_TYPES).write_text(json.dumps({"dominant_types": list(DOMINANT_TYPES)}))
    for strategy, scores in (("uniform", UNIFORM), ("dedup", {t: _dedup(t) for t in UNIFORM})):
        folder = runs_root / strategy / EVAL_DIR / "pluto" / "data" / "eval"
        folder.mkdir(parents=True)
        eval_table("pluto", scores, split="random").to_parquet(folder / "pluto_nonreactive_random.parquet")
    return read_curated_evals(runs_root, ["uniform", "dedup", "balanced"], ["pluto"], root)


def test_groups_differences_and_types(tmp_path):
    evals = _write(tmp_path, tmp_path / "runs")
    assert evals.strategies == ["uniform", "dedup"]  # balanced has no evaluation
    assert evals.dominant_types == frozenset(DOMINANT_TYPES)
    groups = group_scores(evals, RUN, False, CFG).set_index(["strategy", "group"])
    rare_tokens = [t for t in UNIFORM if ORDER[int(t, 16) // 100] not in DOMINANT_TYPES]
    assert groups.loc[("uniform", "all"), "estimate"] == pytest.approx(100 * np.mean(list(UNIFORM.values())))
    assert groups.loc[("uniform", RARE), "n"] == len(rare_tokens) == 12
    assert groups.loc[("dedup", RARE), "estimate"] == pytest.approx(100 * np.mean([_dedup(t) for t in rare_tokens]))
    for _, row in groups.iterrows():
        assert row["low"] <= row["estimate"] <= row["high"]
    versus = versus_uniform(evals, RUN, False, CFG).set_index("group")
    assert list(versus["strategy"].unique()) == ["dedup"]  # uniform is not paired with itself
    assert versus.loc[RARE, "difference"] == pytest.approx(10.0)
    assert versus.loc[RARE, "reading"] == OUTSIDE  # the same +0.1 on every pair: a zero-width interval
    assert versus.loc[DOMINANT, "difference"] == pytest.approx(0.0) and versus.loc[DOMINANT, "reading"] == INSIDE
    assert versus.loc["all", "n"] == len(UNIFORM)
    types = type_scores(evals, RUN, False).set_index(["strategy", "scenario_type"])
    assert len(types) == 2 * len(TYPES) and (types["n"] == 6).all()
    rare = ORDER[1]
    assert types.loc[("dedup", rare), "score"] - types.loc[("uniform", rare), "score"] == pytest.approx(10.0)


def test_the_report_section_reads_the_differences_and_draws_the_figures(tmp_path):
    evals = _write(tmp_path, tmp_path / "runs")
    manifests = {
        s: Manifest(
            strategy=s, size=60, candidates=80, counts={t: 10 + i for i, t in enumerate(TYPES)},
            dominant_types=DOMINANT_TYPES, mean_count_per_type=11.5, static_share=0.4,
            static_tag_share=0.45, num_logs=3, seconds=0.1, proxy=None,
        )
        for s in ("uniform", "dedup")
    }  # fmt: skip
    lines = closed_loop_section(evals, manifests, RUN, False, CFG, tmp_path)
    text = "\n".join(lines)
    assert "| dedup | pluto, nonreactive, Test14-random | rare |" in text
    assert "2 of the 3 differences lie outside their intervals: dedup all" in text  # all: +5.0, rare: +10.0
    for path in figure_paths("pluto", "random", "nonreactive"):
        assert (tmp_path / path).stat().st_size > 0 and f"]({path.relative_to('reports')})" in text
    empty = read_curated_evals(tmp_path / "none", ["uniform"], ["pluto"], tmp_path)
    assert "No curated planner was evaluated" in "\n".join(closed_loop_section(empty, {}, RUN, False, CFG, tmp_path))

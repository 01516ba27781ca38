"""``cafe_ad.outputs`` and dvc.yaml declare the same outputs, stage by stage, so the two cannot
drift: every ``outs`` / ``metrics`` / ``plots`` path of every stage (matrix items expanded) is
what the module resolves from params.yaml, and the matrices list the planners and variants the
code knows."""

from __future__ import annotations

import dataclasses
import itertools
import json
import re
from pathlib import Path

import pytest
import yaml

from cafe_ad import outputs
from cafe_ad.model.variants import VARIANTS
from cafe_ad.sim.evaluation import EVAL_PLANNERS, RULE_BASED

REPO = Path(__file__).resolve().parents[1]
PARAMS = REPO / "params.yaml"
DVC = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
ITEM = re.compile(r"\$\{item\.(\w+)\}")
VAR = re.compile(r"^\$\{([\w.]+)\}$")  # a matrix list read from params.yaml, e.g. ${curate.strategies}


def _matrix_values(values):
    """A matrix's items: a literal list, or a list DVC reads from params.yaml (``${a.b}``)."""
    if isinstance(values, list):
        return values
    node = yaml.safe_load(PARAMS.read_text())
    for key in VAR.match(values).group(1).split("."):
        node = node[key]
    return node


def _paths(entries: list) -> set[str]:
    """The paths of an outs / metrics / plots list (plain strings or {path: options})."""
    return {str(Path(next(iter(e)) if isinstance(e, dict) else e)) for e in entries or []}


def _instances() -> list[tuple[str, dict[str, str], set[str]]]:
    """(stage, matrix item, the paths dvc.yaml declares for it)."""
    out = []
    for name, stage in DVC.items():
        declared = set().union(*(_paths(stage.get(k)) for k in ("outs", "metrics", "plots")))
        if "matrix" not in stage:
            out.append((name, {}, declared))
            continue
        keys = list(stage["matrix"])
        for combo in itertools.product(*(_matrix_values(v) for v in stage["matrix"].values())):
            item = dict(zip(keys, combo))
            out.append((name, item, {ITEM.sub(lambda m, item=item: item[m.group(1)], p) for p in declared}))
    return out


@pytest.mark.parametrize(
    ("stage", "item", "declared"),
    _instances(),
    ids=[f"{s}@{'-'.join(i.values())}" if i else s for s, i, _ in _instances()],
)
def test_declared_outputs_match_dvc_yaml(stage, item, declared):
    resolved = {str(p) for p in outputs.stage_outputs(stage, PARAMS, **item)}
    assert resolved == declared, (
        f"{stage} {item}: only in cafe_ad.outputs {sorted(resolved - declared)}, "
        f"only in dvc.yaml {sorted(declared - resolved)}"
    )


def test_every_stage_of_dvc_yaml_is_declared():
    for name in DVC:
        item = {k: _matrix_values(v)[0] for k, v in DVC[name].get("matrix", {}).items()}
        outputs.stage_outputs(name, PARAMS, **item)  # KeyError names an undeclared stage


def test_the_matrices_list_the_planners_and_variants_the_code_knows():
    assert DVC["train"]["matrix"]["variant"] == list(VARIANTS)
    assert DVC["evaluate"]["matrix"]["planner"] == list(RULE_BASED)
    learned = [
        p
        for stage in ("evaluate_learned", "evaluate_ablation", "evaluate_hybrid")
        for p in DVC[stage]["matrix"]["planner"]
    ]
    assert all(EVAL_PLANNERS[n].variant is not None for n in learned)
    assert len(set(learned)) == len(learned)  # each evaluated by one stage
    # the report's tables show only planners the pipeline evaluates
    report = yaml.safe_load(PARAMS.read_text())["report"]
    shown = {name for _, name in report["table1"] + report["table2"]}
    assert shown <= set(RULE_BASED) | set(learned)


def test_the_curate_matrix_is_the_strategies_params_yaml_lists():
    from cafe_ad.config import load_section
    from cafe_ad.curation.config import STRATEGIES, CurateConfig

    assert DVC["curate"]["matrix"]["strategy"] == "${curate.strategies}"
    chosen = load_section(CurateConfig, "curate", PARAMS).strategies
    assert set(chosen) <= set(STRATEGIES) and _matrix_values(DVC["curate"]["matrix"]["strategy"]) == list(chosen)


def test_an_unknown_stage_is_refused():
    with pytest.raises(KeyError, match="no_such_stage"):
        outputs.stage_outputs("no_such_stage", PARAMS)


def test_each_planner_runs_only_what_is_read_of_it():
    """evaluate.planner_splits / planner_observations: the ablation arms run Test14-hard under
    CLS-NR and CLS-R, the hybrids skip the stationary set, the others run everything."""
    from cafe_ad.config import load_section
    from cafe_ad.sim.metrics.config import EvaluateConfig

    cfg = load_section(EvaluateConfig, "evaluate", PARAMS)
    assert outputs.eval_runs(cfg, "apt") == [("nonreactive", "hard"), ("reactive", "hard")]
    assert all(split != "stationary" for _, split in outputs.eval_runs(cfg, "pluto_hybrid"))
    full = outputs.eval_runs(cfg, "pluto")
    assert ("nonreactive", "stationary") in full and ("open_loop", "random") in full
    assert ("reactive", "stationary") not in full  # stationary_observations: nonreactive only


def test_an_unknown_split_in_planner_splits_is_refused(tmp_path):
    from cafe_ad.config import ParamsError, load_section
    from cafe_ad.sim.metrics.config import EvaluateConfig

    raw = yaml.safe_load(PARAMS.read_text())
    raw["evaluate"]["planner_splits"] = {"apt": ["hardest"]}
    bad = tmp_path / "params.yaml"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ParamsError, match="planner_splits.apt.*hardest"):
        load_section(EvaluateConfig, "evaluate", bad)


def test_the_split_and_mine_summaries_read_back_as_their_types(tmp_path):
    split = outputs.SplitReport(10, 3, ("a",), ("b",), 6, 2, 2, 4, outputs.TokenListCheck(5, 4, 1, ("x",)), None, None)
    split.write(tmp_path)
    assert outputs.SplitReport.read(tmp_path) == split
    assert json.loads((tmp_path / outputs.SPLIT_REPORT).read_text())["token_list"]["first_unknown"] == ["x"]
    no_list = dataclasses.replace(split, token_list=None, train_size_requested=6, train_available=9)
    no_list.write(tmp_path)
    assert outputs.SplitReport.read(tmp_path) == no_list
    counts = {"changing_lane": 1}
    mine = outputs.MineReport(
        "pdm_closed",
        "nonreactive",
        "test",
        3,
        1,
        5,
        3,
        1,
        1,
        0,
        {},
        {},
        0,
        counts,
        ("x",),
        counts,
        counts,
        {},
        None,
        0.5,
    )
    mine.write(tmp_path)
    assert outputs.MineReport.read(tmp_path) == mine
    assert outputs.MineReport.read(tmp_path / "absent") is None


def test_a_summary_with_a_missing_key_names_its_file(tmp_path):
    path = tmp_path / outputs.SPLIT_REPORT
    path.parent.mkdir(parents=True)
    path.write_text('{"num_logs": 3}')
    with pytest.raises(ValueError, match="split.json.*missing key"):
        outputs.SplitReport.read(tmp_path)


def test_the_curated_runs_matrices_read_curate_runs():
    assert DVC["train_curated"]["matrix"] == {
        "strategy": "${curate.runs.strategies}",
        "variant": "${curate.runs.variants}",
    }
    assert DVC["evaluate_curated"]["matrix"] == {
        "strategy": "${curate.runs.strategies}",
        "planner": "${curate.runs.planners}",
    }
    runs = yaml.safe_load(PARAMS.read_text())["curate"]["runs"]
    assert {EVAL_PLANNERS[p].variant for p in runs["planners"]} <= set(runs["variants"]) <= set(VARIANTS)

"""The ``curate`` stage on a small nuPlan-format root (extract and split run first): one folder per
strategy, val/test the split stage's own, log-disjoint, deterministic, exports the split stage
reads back, the ``curation`` DuckDB view and reports/curation.md."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml

from cafe_ad import outputs
from cafe_ad.cli import main
from cafe_ad.curation.config import STRATEGIES
from cafe_ad.curation.manifest import Manifest
from cafe_ad.curation.report import NOT_YET, read_manifests, render
from cafe_ad.db import connect
from cafe_ad.scenarios.stats import count_types
from cafe_ad.scenarios.token_files import read_token_list
from tests.support.scenario_logs import write_params, write_tagged_logs

SIZE, CAP, POOL = 20, 4, 5
FILES = (
    outputs.CURATED_SPLIT_FILE,
    outputs.CURATED_CANDIDATES_FILE,
    outputs.CURATION_MANIFEST_FILE,
    outputs.TOKEN_LIST_FILE,
    outputs.SCENARIO_FILTER_FILE,
)


def _cli(*args: str) -> int:
    return main(list(args))


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> tuple[Path, Path]:
    """(out root, params) with extract, split and every strategy's curate run."""
    r = tmp_path_factory.mktemp("curate")
    logs = r / "root/nuplan-v1.1/splits/mini"
    write_tagged_logs(logs, 6)
    p = write_params(
        r / "params.yaml",
        r / "root",
        extract={"workers": 1},
        split={"test_log_fraction": 0.2, "val_log_fraction": 0.2},
        curate={
            "strategies": list(STRATEGIES),
            "size": SIZE,
            "type_cap": CAP,
            "hard": {"proxy_pool": POOL, "workers": 1},
        },
    )
    assert _cli("extract", "--params", str(p), "--out-root", str(r)) == 0
    assert _cli("split", "--params", str(p), "--out-root", str(r)) == 0
    for s in STRATEGIES:
        assert _cli("curate", "--strategy", s, "--params", str(p), "--out-root", str(r)) == 0
    return r, p


def _folder(root: Path, strategy: str) -> Path:
    return root / "data/curate" / strategy


def _manifest(root: Path, strategy: str) -> Manifest:
    path = _folder(root, strategy) / outputs.CURATION_MANIFEST_FILE
    return Manifest.from_json(outputs.read_json(path), str(path))


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_each_strategy_keeps_val_test_and_stays_log_disjoint(root, strategy):
    r, _ = root
    folder = _folder(r, strategy)
    assert sorted(p.name for p in folder.iterdir()) == sorted(FILES)  # no temporary left behind
    split = pd.read_parquet(r / outputs.SPLIT)
    table = pd.read_parquet(folder / outputs.CURATED_SPLIT_FILE)
    assert list(table.columns) == list(outputs.SPLIT_TABLE_COLUMNS)
    key = ["token", "log_name", "scenario_type", "split"]
    for part in ("val", "test"):
        mine, theirs = (t.loc[t["split"] == part, key].reset_index(drop=True) for t in (table, split))
        pd.testing.assert_frame_equal(mine, theirs)
    logs = {p: set(table.loc[table["split"] == p, "log_name"]) for p in ("train", "val", "test")}
    assert logs["train"] and not logs["train"] & (logs["val"] | logs["test"])
    train = table[table["split"] == "train"]
    assert 0 < len(train) <= SIZE and train["token"].is_unique
    # the manifest and the dominant flags follow the mean rule on this split's own training rows
    m = _manifest(r, strategy)
    counts = count_types(train["scenario_type"].to_numpy(dtype=object))
    assert m.size == len(train) == sum(m.counts.values())
    assert set(m.dominant_types) == {t for t, d in zip(counts.types, counts.dominant) if d}
    assert set(train.loc[train["dominant"], "scenario_type"]) == set(m.dominant_types)
    assert m.static_share == pytest.approx((train["scenario_type"] == "stationary").mean())
    assert (m.proxy is not None) == (strategy == "hard")


def test_strategies_choose_what_they_say(root):
    r, _ = root
    capped = _manifest(r, "type_cap")
    assert max(capped.counts.values()) <= CAP
    dedup = _manifest(r, "dedup")
    assert dedup.counts.get("stationary", 0) < _manifest(r, "uniform").counts["stationary"]  # the frozen ego's repeats
    hard = _manifest(r, "hard").proxy
    assert hard.pool == POOL and hard.no_map == POOL and hard.scored == 0  # this root has no maps: nothing simulated


def test_a_seed_gives_the_same_split_and_another_a_different_one(root, tmp_path):
    r, p = root
    before = pd.read_parquet(_folder(r, "balanced") / outputs.CURATED_SPLIT_FILE)
    assert _cli("curate", "--strategy", "balanced", "--params", str(p), "--out-root", str(r)) == 0
    pd.testing.assert_frame_equal(pd.read_parquet(_folder(r, "balanced") / outputs.CURATED_SPLIT_FILE), before)
    doc = yaml.safe_load(p.read_text())
    doc["curate"]["seed"] = 7
    other = tmp_path / "params.yaml"
    other.write_text(yaml.safe_dump(doc))
    for rel in (outputs.SCENARIOS, outputs.LOGS, outputs.SPLIT, outputs.SPLIT_REPORT):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes((r / rel).read_bytes())
    assert _cli("curate", "--strategy", "uniform", "--params", str(other), "--out-root", str(tmp_path)) == 0
    seeded = pd.read_parquet(tmp_path / "data/curate/uniform" / outputs.CURATED_SPLIT_FILE)
    first = pd.read_parquet(_folder(r, "uniform") / outputs.CURATED_SPLIT_FILE)
    assert set(seeded.loc[seeded["split"] == "train", "token"]) != set(first.loc[first["split"] == "train", "token"])


@pytest.mark.parametrize("export", [outputs.TOKEN_LIST_FILE, outputs.SCENARIO_FILTER_FILE])
def test_exports_round_trip_through_split_token_list(root, tmp_path, export):
    r, p = root
    folder = _folder(r, "type_cap")
    table = pd.read_parquet(folder / outputs.CURATED_SPLIT_FILE)
    train = table.loc[table["split"] == "train", "token"].tolist()
    assert read_token_list(folder / export) == train
    doc = yaml.safe_load(p.read_text())
    doc["split"]["token_list"] = str(folder / export)
    listed = tmp_path / "params.yaml"
    listed.write_text(yaml.safe_dump(doc))
    (tmp_path / outputs.SCENARIOS).parent.mkdir(parents=True)
    (tmp_path / outputs.SCENARIOS).write_bytes((r / outputs.SCENARIOS).read_bytes())
    assert _cli("split", "--params", str(listed), "--out-root", str(tmp_path)) == 0
    got = pd.read_parquet(tmp_path / outputs.SPLIT)
    assert sorted(got.loc[got["split"] == "train", "token"]) == sorted(train)
    assert outputs.read_json(tmp_path / outputs.SPLIT_REPORT)["token_list"]["unknown"] == 0


def test_a_strategy_not_listed_in_params_is_refused(root, tmp_path, capsys):
    r, p = root
    doc = yaml.safe_load(p.read_text())
    doc["curate"]["strategies"] = doc["curate"]["runs"]["strategies"] = ["uniform"]
    few = tmp_path / "params.yaml"
    few.write_text(yaml.safe_dump(doc))
    assert _cli("curate", "--strategy", "dedup", "--params", str(few), "--out-root", str(r)) == 1
    assert "not in curate.strategies" in capsys.readouterr().err


def test_a_curated_training_reads_the_splits_tokens_and_its_own_dominant_mask(root, tmp_path):
    from cafe_ad.curation.runs import curated_training, runs_root

    r, p = root
    names = sorted(json.loads((r / outputs.SCENARIO_TYPES).read_text()))
    tokens, dominant = curated_training("dedup", names, p, r)
    table = pd.read_parquet(_folder(r, "dedup") / outputs.CURATED_SPLIT_FILE)
    assert tokens == frozenset(table.loc[table["split"] == "train", "token"])
    assert [n for n, d in zip(names, dominant.tolist()) if d] == sorted(_manifest(r, "dedup").dominant_types)
    assert runs_root("dedup", p) == Path("data/curated_runs/dedup")
    with pytest.raises(ValueError, match="not in curate.runs.strategies"):
        runs_root("balanced", p)
    with pytest.raises(ValueError, match=r"manifest.json: dominant types \['[a-z_]+'\] are not in the split's types"):
        curated_training("dedup", [n for n in names if n not in _manifest(r, "dedup").dominant_types[:1]], p, r)
    with pytest.raises(FileNotFoundError, match=r"data/curate/uniform/split.parquet: not found"):
        curated_training("uniform", names, p, tmp_path)


@pytest.mark.parametrize(
    ("runs", "message"),
    [
        ({"strategies": ["dedup"]}, "must hold 'uniform'"),
        ({"strategies": ["uniform", "hard"]}, r"runs.strategies \['hard'\] are not in strategies"),
        ({"observations": ["sideways"]}, "runs.observations: unknown"),
    ],
)
def test_curate_runs_are_validated(root, tmp_path, runs, message):
    from cafe_ad.config import ParamsError, load_section
    from cafe_ad.curation.config import CurateConfig

    _, p = root
    doc = yaml.safe_load(p.read_text())
    doc["curate"]["strategies"] = ["uniform", "dedup"]
    doc["curate"]["runs"].update(runs)
    bad = tmp_path / "params.yaml"
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises((ValueError, ParamsError), match=message):
        load_section(CurateConfig, "curate", bad)


def test_curation_view(root):
    r, _ = root
    con = connect(r)
    got = con.execute(
        "SELECT strategy, count(*) AS n, sum(in_split::INT) AS chosen FROM curation GROUP BY 1 ORDER BY 1"
    ).fetchall()
    assert [g[0] for g in got] == sorted(STRATEGIES)
    assert len({_manifest(r, s).candidates for s in STRATEGIES}) == 1  # one candidate pool for all
    for strategy, n, chosen in got:
        assert n == _manifest(r, strategy).candidates and chosen == _manifest(r, strategy).size
    rows = con.execute("SELECT token, type FROM curation WHERE strategy = 'dedup' AND in_split ORDER BY token").df()
    table = pd.read_parquet(_folder(r, "dedup") / outputs.CURATED_SPLIT_FILE)
    train = table[table["split"] == "train"].sort_values("token")
    assert rows["token"].tolist() == train["token"].tolist()
    assert rows["type"].tolist() == train["scenario_type"].tolist()


def test_curation_report(root):
    r, _ = root
    manifests = read_manifests(r / "data/curate", [*STRATEGIES])
    text = render(manifests, [])
    assert NOT_YET in text
    for s in STRATEGIES:
        assert f"| {s} | {manifests[s].size} |" in text
    assert "## The hard proxy" in text and "| stationary |" in text
    assert "not run): hard" in render({k: v for k, v in manifests.items() if k != "hard"}, ["hard"])


def test_the_report_stage_writes_reports_curation_md(root, tmp_path):
    r, p = root
    doc = yaml.safe_load(p.read_text())
    doc["notebooks"]["names"] = []  # the notebooks are the e2e test's; here only the curation page
    quick = tmp_path / "params.yaml"
    quick.write_text(yaml.safe_dump(doc))
    assert _cli("report", "--params", str(quick), "--out-root", str(r)) == 0
    text = (r / outputs.CURATION_REPORT).read_text()
    assert NOT_YET in text and all(f"| {s} |" in text for s in STRATEGIES)


def test_curation_notebook_runs_on_the_stage_outputs(root, monkeypatch):
    """notebooks/curation.ipynb executes on the curate outputs: its tables and its figure show,
    and its own check that the view's counts equal every manifest's passes (an error otherwise)."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    from jupyter_client.kernelspec import NoSuchKernel

    from tests.notebook_checks import counts, problems

    r, _ = root
    monkeypatch.setenv("CAFE_AD_ROOT", str(r))
    monkeypatch.delenv("MPLBACKEND", raising=False)
    path = Path(__file__).resolve().parents[2] / "notebooks" / "curation.ipynb"
    nb = nbformat.read(path, as_version=4)
    assert all(not c.outputs for c in nb.cells if c.cell_type == "code")  # stored without outputs
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(r)}})
    try:
        client.execute()
    except NoSuchKernel:
        pytest.skip("no python3 Jupyter kernel is installed")
    assert not problems(nb), problems(nb)
    assert counts(nb) == (1, 2)
    shown = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert f"strategies run: {list(STRATEGIES)}" in shown

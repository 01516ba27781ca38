"""benchmarks/study.py's plan: the first seed runs every stage, each further seed trains pluto and
cafe into its own folder with its own seeds and evaluates them on the seed split, under its own
out-root whose inputs are links to the first seed's data."""

import importlib.util
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def _driver():
    sys.path.insert(0, str(REPO / "benchmarks"))
    spec = importlib.util.spec_from_file_location("study_driver", REPO / "benchmarks" / "study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_plan_runs_the_pipeline_once_and_each_further_seed_its_own_models(tmp_path):
    study = _driver()
    (tmp_path / "params.yaml").write_text((REPO / "params.yaml").read_text())
    steps = dict(study._steps(tmp_path, [0, 1, 2]))
    assert list(steps)[4:10] == [
        "train@pluto",
        "train@cafe",
        "train@pluto/seed1",
        "train@cafe/seed1",
        "train@pluto/seed2",
        "train@cafe/seed2",
    ]
    assert list(steps)[:4] == ["synth", "extract", "split", "cache"] and "report" in steps
    ev = steps["evaluate@cafe/seed2"]
    assert ev[ev.index("--params") + 1] == "params_seed2.yaml" and ev[ev.index("--out-root") + 1] == "seeds/2"
    assert ev[ev.index("--split") + 1] == study.SEED_SPLIT
    table1 = [p for _, p in yaml.safe_load((REPO / "params.yaml").read_text())["report"]["table1"]]
    assert [k.split("@")[1] for k in steps if k.startswith("evaluate@") and "/" not in k] == table1


def test_seed_params_and_root(tmp_path):
    study = _driver()
    (tmp_path / "params.yaml").write_text((REPO / "params.yaml").read_text())
    doc = yaml.safe_load(study._seed_params(tmp_path, 3).read_text())
    assert doc["train"]["seed"] == doc["model"]["csfi_seed"] == 3
    assert doc["train"]["out_dir"] == "data/train_seed3" and doc["train"]["reports_dir"] == "reports/train_seed3"
    for name in ("mine", "nuplan", "train_seed3"):
        (tmp_path / "data" / name).mkdir(parents=True)
    root = study._seed_root(tmp_path, 3)
    assert (root / "data" / "mine").resolve() == (tmp_path / "data" / "mine").resolve()
    assert not (root / "data" / "eval").exists()  # the seed's own results are written there
    assert study._seed_root(tmp_path, 3) == root  # a rerun keeps its links


def test_the_work_folder_gets_the_code_and_params_but_no_data_or_reports_of_the_checkout(tmp_path):
    _driver()  # puts benchmarks/ on the path
    import scale_dry_run

    scale_dry_run._copy_project(tmp_path / "repo")
    copied = {p.relative_to(tmp_path / "repo").as_posix() for p in (tmp_path / "repo").rglob("*") if p.is_file()}
    assert {"params.yaml", "dvc.yaml", "profiles/study.yaml", "cafe_ad/stages/train.py"} <= copied
    assert not any(c.startswith(("reports/", "data/")) for c in copied)


def test_jobs_batch_consecutive_trainings_only(tmp_path):
    study = _driver()
    (tmp_path / "params.yaml").write_text((REPO / "params.yaml").read_text())
    steps = study._steps(tmp_path, [0, 1, 2])
    batches = study._batches(steps, 2)
    assert [[k for k, _ in b] for b in batches[4:7]] == [
        ["train@pluto", "train@cafe"],
        ["train@pluto/seed1", "train@cafe/seed1"],
        ["train@pluto/seed2", "train@cafe/seed2"],
    ]
    assert all(len(b) == 1 for b in batches[:4] + batches[7:])
    assert [s for b in batches for s in b] == steps  # nothing lost or reordered
    assert all(len(b) == 1 for b in study._batches(steps, 1))

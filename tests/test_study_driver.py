"""benchmarks/study.py's plan: the first seed runs every stage, each further seed trains pluto and
cafe into its own folder with its own seeds and evaluates them on the seed split, under its own
out-root whose inputs are links to the first seed's data."""

import importlib.util
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]


def _load(script: str):
    """A benchmarks/ driver loaded as a module (benchmarks/ on the path for its own imports)."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    spec = importlib.util.spec_from_file_location(f"driver_{script}", REPO / "benchmarks" / f"{script}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _driver():
    return _load("study")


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


def test_a_ray_rerun_killed_midway_gets_the_local_outputs_back(tmp_path):
    _driver()  # puts benchmarks/ on the path
    import scale_dry_run

    local, partial = tmp_path / "data/cache.local", tmp_path / "data/cache"
    (local / "shards").mkdir(parents=True)
    (local / "shards/a.parquet").write_bytes(b"local")
    partial.mkdir()
    (partial / "half.parquet").write_bytes(b"ray, unfinished")
    scale_dry_run.restore_set_aside(tmp_path, ["data/cache", "data/scenarios"])
    assert not local.exists()
    assert [p.relative_to(partial).as_posix() for p in partial.rglob("*") if p.is_file()] == ["shards/a.parquet"]
    scale_dry_run.restore_set_aside(tmp_path, ["data/cache"])  # nothing set aside: nothing moves
    assert (partial / "shards/a.parquet").read_bytes() == b"local"


def test_a_resumed_study_runs_the_checkouts_code_and_keeps_its_profile(tmp_path):
    study = _driver()
    repo = study._prepare(tmp_path, [0, 1], None)
    (repo / "cafe_ad" / "stale.py").write_text("")
    params = (repo / "params.yaml").read_text()
    (repo / "params.yaml").write_text(params + "# the copy's own\n")
    study._prepare(tmp_path, [0, 1], None)
    assert not (repo / "cafe_ad" / "stale.py").exists()
    assert (repo / "params.yaml").read_text().endswith("# the copy's own\n")
    assert study.work_commit().split("+")[0]  # the commit each step records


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


def _curation_driver():
    return _load("curation_study")


def test_the_curation_study_trains_and_evaluates_every_run_of_its_overlay(tmp_path):
    """benchmarks/curation_study.py on the study profile with its overlay: the study's data steps,
    every strategy's split, then curate.runs' trainings (side by side with --jobs 2) and evaluations."""
    from cafe_ad.config import load_section
    from cafe_ad.curation.config import CurateConfig

    cur = _curation_driver()
    repo = cur._prepare(tmp_path)
    cfg = load_section(CurateConfig, "curate", repo / "params.yaml")
    overlay = yaml.safe_load(cur.OVERLAY.read_text())["curate"]
    assert list(cfg.strategies) == overlay["strategies"] and cfg.size == overlay["size"]
    assert yaml.safe_load((repo / "params.yaml").read_text())["model"]["trajectory_frame"] == "reference_line"
    steps = cur._steps(cfg)
    keys = [k for k, _ in steps]
    assert keys[:5] == ["synth", "extract", "split", "cache", "mine"]
    trains = [k for k in keys if k.startswith("train_curated@")]
    evals = [k for k in keys if k.startswith("evaluate_curated@")]
    runs = overlay["runs"]
    assert len(trains) == len(runs["strategies"]) * len(runs["variants"])
    assert len(evals) == len(trains) * len(runs["splits"])  # one step per test set
    assert dict(steps)["train_curated@dedup-cafe"] == ["train", "--variant", "cafe", "--curated", "dedup"]
    first, later = runs["splits"][0], runs["splits"][1:]
    assert dict(steps)[f"evaluate_curated@dedup-cafe/{first}"][-6:] == [
        "--curated", "dedup", "--split", first, "--observation", *runs["observations"],
    ]  # fmt: skip
    ends = [k.rsplit("/", 1)[1] for k in evals]
    assert ends == sorted(ends, key=runs["splits"].index)  # every run's first set before the others
    assert later, "the overlay evaluates on more than one test set"
    batches = cur._batches(steps, 2)
    assert all(len(b) == 2 for b in batches if b[0][0].startswith("train_curated@"))
    (tmp_path / "repo" / "cafe_ad" / "stale.py").write_text("")
    cur._prepare(tmp_path)  # a rerun refreshes the copy's code from the checkout
    assert not (tmp_path / "repo" / "cafe_ad" / "stale.py").exists()


def test_the_yardstick_trains_uniform_again_with_another_seed_into_its_own_root(tmp_path):
    cur = _curation_driver()
    repo = cur._prepare(tmp_path)
    name = cur._yardstick_params(repo, 1)
    doc = yaml.safe_load((repo / name).read_text())
    assert doc["train"]["seed"] == doc["model"]["csfi_seed"] == 1
    assert doc["curate"]["runs"]["strategies"] == ["uniform"]
    assert doc["curate"]["runs"]["root"] == "data/curated_runs_seed1"
    from cafe_ad.config import load_section
    from cafe_ad.curation.config import CurateConfig

    main_cfg = load_section(CurateConfig, "curate", repo / "params.yaml")
    steps = dict(cur._steps(main_cfg, name, load_section(CurateConfig, "curate", repo / name)))
    assert steps["train_curated@uniform-cafe/seed1"] == [
        "train", "--variant", "cafe", "--curated", "uniform", "--params", name,
    ]  # fmt: skip
    assert steps["evaluate_curated@uniform-pluto/seed1/random"][-4:] == [
        "--split", "random", "--observation", "nonreactive",
    ]  # fmt: skip
    more = cur._yardstick_params(repo, 3, ["pluto"], ["balanced"])  # uniform comes with any strategy
    assert yaml.safe_load((repo / more).read_text())["curate"]["runs"]["strategies"] == ["uniform", "balanced"]
    with pytest.raises(SystemExit, match="random_pick"):
        cur._yardstick_params(repo, 3, None, ["random_pick"])
    few = cur._yardstick_params(repo, 2, ["pluto"])  # one variant: its planners only
    steps = [k for k, _ in cur._steps(main_cfg, few, load_section(CurateConfig, "curate", repo / few))]
    splits = main_cfg.runs.splits
    kinds = [k.split("@")[0] for k in steps if "_curated@" in k]
    assert kinds == sorted(kinds, key=["train_curated", "evaluate_curated"].index)  # every training first
    assert [k for k in steps if "/seed2" in k] == [
        "train_curated@uniform-pluto/seed2",
        *(f"evaluate_curated@uniform-pluto/seed2/{split}" for split in splits),
    ]


def test_extra_evaluations_follow_every_other_step_for_both_seeds_and_join_the_report_grid(tmp_path):
    from cafe_ad.analysis.curation_results import RunGrid
    from cafe_ad.config import load_section
    from cafe_ad.curation.config import CurateConfig

    cur = _curation_driver()
    repo = cur._prepare(tmp_path)
    main_cfg = load_section(CurateConfig, "curate", repo / "params.yaml")
    name = cur._yardstick_params(repo, 1, ["pluto"], ["dedup"])
    yard_cfg = load_section(CurateConfig, "curate", repo / name)
    extra = cur._extra_evals(["pluto_hybrid:nonreactive:random", "cafe:reactive:random"], main_cfg)
    assert extra == [("pluto_hybrid", "nonreactive", "random"), ("cafe", "reactive", "random")]
    for bad, why in (
        ("pluto_hybrid:random", "PLANNER:OBSERVATION:SPLIT"),
        ("idm:nonreactive:random", "not a planner of curate.runs.variants"),
        ("pluto:open_loop:random", "observation 'open_loop'"),
        ("pluto:reactive:val", "test set 'val'"),
    ):
        with pytest.raises(SystemExit, match=why):
            cur._extra_evals([bad], main_cfg)
    steps = cur._steps(main_cfg, name, yard_cfg, extra)
    keys = [k for k, _ in steps]
    added = [k for k in keys if k.count("/") == 2 + ("/seed1/" in k)]
    assert keys[-len(added) :] == added  # after every other step
    strategies = main_cfg.runs.strategies
    assert added == [
        *(f"evaluate_curated@{s}-pluto_hybrid/random/nonreactive" for s in strategies),
        "evaluate_curated@uniform-pluto_hybrid/seed1/random/nonreactive",
        "evaluate_curated@dedup-pluto_hybrid/seed1/random/nonreactive",
        *(f"evaluate_curated@{s}-cafe/random/reactive" for s in strategies),  # seed 1 trained no cafe
    ]
    assert dict(steps)["evaluate_curated@dedup-pluto_hybrid/seed1/random/nonreactive"][-8:] == [
        "--curated", "dedup", "--params", name, "--split", "random", "--observation", "nonreactive",
    ]  # fmt: skip
    for f in ("params.yaml", name):
        before = load_section(CurateConfig, "curate", repo / f).runs
        cur._extend_runs(repo / f, extra)
        cur._extend_runs(repo / f, extra)  # twice: nothing listed twice
        grid = RunGrid.of(load_section(CurateConfig, "curate", repo / f).runs)
        assert grid.planners == (*before.planners, "pluto_hybrid")
        trains_cafe = "cafe" in before.variants  # the seed-1 file trains pluto alone: cafe's run is not its
        assert grid.observations == (*before.observations, *(["reactive"] if trains_cafe else []))
    base = [k for k, _ in cur._steps(main_cfg, name, yard_cfg)]
    assert keys[: len(base)] == base  # the extras change no earlier step's key


def test_the_yardstick_table_pairs_the_two_seeds_of_uniform(tmp_path):
    import json

    from cafe_ad import outputs
    from cafe_ad.config import load_section
    from cafe_ad.curation.config import CurateConfig
    from tests.analysis.builders import eval_table, token

    cur = _curation_driver()
    repo = cur._prepare(tmp_path)
    cfg = load_section(CurateConfig, "curate", repo / "params.yaml")
    assert cur._yardstick_lines(repo, cfg, 1) == []  # nothing evaluated yet
    (repo / outputs.DOMINANT_TYPES).parent.mkdir(parents=True)
    (repo / outputs.DOMINANT_TYPES).write_text(json.dumps({"dominant_types": ["stationary"]}))
    scores = {token(i): 0.1 * (i % 7) for i in range(20)}

    def evaluated(strategy, shift_seed0, shift_seed1):  # pluto's Test14-random table under both seeds
        for root, shift in ((cfg.runs.root, shift_seed0), (cur._seed_root(cfg.runs.root, 1), shift_seed1)):
            folder = repo / root / strategy / "eval" / "pluto" / "data" / "eval"
            folder.mkdir(parents=True)
            table = eval_table("pluto", {t: s + shift for t, s in scores.items()}, split="random")
            table.to_parquet(folder / "pluto_nonreactive_random.parquet")

    evaluated("uniform", 0.0, 0.05)
    text = "\n".join(cur._yardstick_lines(repo, cfg, 1))
    assert "## The yardstick: uniform trained with seed 1 minus seed 0" in text
    assert (
        "| pluto | nonreactive | random | all | 28.5 | 33.5 | +5.0 [+5.0, +5.0] | 20 | interval excludes 0 |" in text
    )  # mean of 0.1 * (i % 7)
    assert "Each strategy minus uniform" not in text  # the other seed trained uniform alone

    # dedup under both seeds: +10 under seed 0, +10 then -2 under seed 1 (its uniform is 5 higher)
    evaluated("dedup", 0.1, 0.03)
    text = "\n".join(cur._yardstick_lines(repo, cfg, 1))
    assert "## Each strategy minus uniform, under seed 0 and seed 1" in text
    # the mean +4.0, its t interval 4 +- t(0.975, 1) * sd / sqrt(2) = 4 +- 12.706 * 6.0
    assert (
        "| dedup | pluto | nonreactive | random | all | +10.0 [+10.0, +10.0] | -2.0 [-2.0, -2.0] | +4.0 [-72.2, +80.2] | "
        "not on both seeds |" in text
    )

"""Executor overhead: extract, cache and evaluate with ``executor.kind`` local vs ray on a small root.

Synthesizes a small root (the tiny profile with 2 logs) in a temporary folder, then times each
stage's library call with the local engine (a 2-process pool) and with a local Ray of 2 CPUs
(started once, its start-up timed apart: a cluster pays it once, not per stage). Then the same
with one input that raises on every attempt (retried ``executor.max_retries`` times, ledgered,
skipped): inputs per second with and without it. Wall times on a shared machine: upper bounds.

    .venv/bin/python benchmarks/bench_executor.py [--scenarios 8]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")]))  # Ray workers

import pandas as pd  # noqa: E402
from ruamel.yaml import YAML  # noqa: E402

from cafe_ad import outputs  # noqa: E402
from cafe_ad.cli import main as cli  # noqa: E402
from cafe_ad.config import apply_profile, load_section  # noqa: E402
from cafe_ad.execution import load_executor_config  # noqa: E402
from cafe_ad.features.config import FeatureConfig  # noqa: E402
from cafe_ad.nuplan.roots import DataConfig, resolve_roots  # noqa: E402
from cafe_ad.scenarios.config import ExtractConfig  # noqa: E402
from cafe_ad.sim import runner  # noqa: E402
from cafe_ad.sim.evaluation import simulate_table  # noqa: E402
from cafe_ad.stages import cache, extract  # noqa: E402

WORKERS = 2
_FAIL: set = set()  # the inputs the wrapped tasks below fail on (pickled with them for Ray)
_read_one, _run_job, _simulate = extract._read_one, cache.run_job, runner._simulate


def failing_read(context, path):
    if str(path) in _FAIL:
        raise RuntimeError(f"{path}: deliberate failure")
    return _read_one(context, path)


def failing_job(context, job):
    if job.log_name in _FAIL:
        raise RuntimeError(f"{job.log_name}: deliberate failure")
    return _run_job(context, job)


def failing_sim(job, ref):
    if ref.token in _FAIL:
        raise RuntimeError(f"{ref.token}: deliberate failure")
    return _simulate(job, ref)


def _params(root: Path) -> Path:
    params = root / "params.yaml"
    params.write_text((REPO / "params.yaml").read_text())
    apply_profile(params, "tiny", REPO / "profiles")
    rt = YAML()
    doc = rt.load(params.read_text())
    doc["synth"]["logs"], doc["synth"]["log_duration_s"] = 2, 120.0
    doc["scenario"]["duration_s"] = 6.0
    doc["executor"]["max_failure_share"] = 1.0  # the failing runs must go on
    with params.open("w") as fh:
        rt.dump(doc, fh)
    return params


def _stages(params: Path, executor, scenarios: pd.DataFrame, tag: str) -> dict[str, tuple[float, int]]:
    """{stage: (wall seconds, inputs)} of one pass of extract, cache and evaluate."""
    out = {}
    ecfg, data = load_section(ExtractConfig, "extract", params), load_section(DataConfig, "data", params)
    t0 = time.perf_counter()
    extract.run_extract(ecfg, data, Path(f"x-{tag}"), WORKERS, executor)
    out["extract"] = (time.perf_counter() - t0, 2)
    fcfg = dataclasses.replace(load_section(FeatureConfig, "cache", params), out_dir=f"cache-{tag}")
    t0 = time.perf_counter()
    cache.build_cache(fcfg, data, WORKERS, executor)
    out["cache"] = (time.perf_counter() - t0, int(pd.read_parquet(fcfg.split_path)["log_name"].nunique()))
    t0 = time.perf_counter()
    simulate_table(
        scenarios, "idm", "nonreactive", tag, WORKERS, params, False, Path("."), ledger=Path(f"l-{tag}.json")
    )
    out["evaluate"] = (time.perf_counter() - t0, len(scenarios))
    return out


def _table(results: dict) -> None:
    runs = [(kind, pas) for kind in ("local", "ray") for pas in ("1st", "2nd", "fail")]
    key = {"1st": lambda k: k, "2nd": lambda k: (k, "warm"), "fail": lambda k: (k, "fail")}
    print(
        f"\n{'stage':9s} {'inputs':>6s} " + " ".join(f"{k + ' ' + p:>10s}" for k, p in runs) + "   2nd /s: local  ray"
    )
    for stage in ("extract", "cache", "evaluate"):
        n = results["local"][stage][1]
        secs = [results[key[p](k)][stage][0] for k, p in runs]
        rates = [n / results[(k, "warm")][stage][0] for k in ("local", "ray")]
        print(f"{stage:9s} {n:6d} " + " ".join(f"{t:10.2f}" for t in secs) + f"   {rates[0]:12.2f} {rates[1]:4.2f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=int, default=8, help="scenarios simulated per pass (idm, CLS-NR)")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        params = _params(Path(tmp))
        for stage in ("synth", "extract", "split"):
            extra = ["--no-progress"] if stage == "synth" else []
            with contextlib.redirect_stdout(io.StringIO()):  # the stages' own summaries
                assert cli([stage, "--params", str(params), *extra]) == 0, stage
        split = pd.read_parquet(outputs.SPLIT)
        scenarios = split.drop_duplicates("token").head(args.scenarios)[list(outputs.SCENARIO_KEY)]
        base = load_executor_config(params)
        fail_db = resolve_roots(load_section(DataConfig, "data", params)).db_files[0]
        results = {}
        import ray

        for kind in ("local", "ray"):
            executor = dataclasses.replace(base, kind=kind)
            if kind == "ray":
                t0 = time.perf_counter()
                ray.init(num_cpus=WORKERS, include_dashboard=False, logging_level=logging.ERROR)
                print(f"ray.init (local, {WORKERS} CPUs): {time.perf_counter() - t0:.1f} s")
            results[kind] = _stages(params, executor, scenarios, kind)
            results[kind, "warm"] = _stages(params, executor, scenarios, f"{kind}-warm")
            _FAIL.update({str(fail_db), fail_db.stem, scenarios["token"].iloc[0]})  # a log, its cache job, a scenario
            extract._read_one, cache.run_job, runner._simulate = failing_read, failing_job, failing_sim
            results[kind, "fail"] = _stages(params, executor, scenarios, f"{kind}-fail")
            extract._read_one, cache.run_job, runner._simulate = _read_one, _run_job, _simulate
            _FAIL.clear()
        ray.shutdown()
        _table(results)
        print(
            f"(wall seconds on a shared machine: upper bounds; max_retries={base.max_retries}; 1st: a fresh "
            "pool / a fresh Ray's first tasks (worker imports), 2nd: the same again, fail: with one input "
            "that raises on every attempt; /s: inputs settled per second)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

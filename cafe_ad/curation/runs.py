"""Planners trained on a curated split and evaluated in closed loop: where each run lives and
what the training reads of the split.

One root per strategy, ``<curate.runs.root>/<strategy>/``:

- ``train/<variant>/``: the train stage's run folder (checkpoints, ``model.pt``);
- ``reports/<variant>.json`` (and dvclive's ``reports/<variant>/``): its metrics;
- ``eval/<planner>/``: the evaluate stage's outputs under their usual relative paths
  (``data/eval/...``, ``reports/eval/...``, ``data/histories/...``), so every reader of an
  evaluation root (``cafe_ad.analysis.scenario_scores.eval_tables``) reads it as it is.

The training keeps the train stage's everything (steps, seed, validation on the split's val
samples) and changes two things: the training samples are the curated split's training tokens
(``ShardedFeatureDataset(tokens=)``), and CSFI's dominant-type mask is the split's own
(its manifest: the mean rule on the curated counts), as the split stage's mask is for the
uncurated split.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import torch

from cafe_ad import outputs
from cafe_ad.config import DEFAULT_PARAMS, from_mapping, load_value
from cafe_ad.curation.config import CurateRunsConfig
from cafe_ad.curation.manifest import Manifest
from cafe_ad.scenarios.split import Split

TRAIN_DIR = "train"  # these three: the names outputs.stage_outputs declares for the two stages
REPORTS_DIR = "reports"
EVAL_DIR = "eval"


def load_runs_config(params: Path = DEFAULT_PARAMS) -> CurateRunsConfig:
    """``curate.runs`` alone (what the curated stages read of the section; the curate stage
    validates the whole of it, with the runs' strategies among its own)."""
    return from_mapping(
        CurateRunsConfig, load_value(params, "curate.runs", dict), source=str(params), prefix="curate.runs."
    )


def runs_root(strategy: str, params: Path = DEFAULT_PARAMS) -> Path:
    """``<curate.runs.root>/<strategy>``; ValueError when the strategy is not among the runs."""
    runs = load_runs_config(params)
    if strategy not in runs.strategies:
        raise ValueError(f"{params}: strategy {strategy!r} is not in curate.runs.strategies {list(runs.strategies)}")
    return Path(runs.root) / strategy


def eval_root(strategy: str, planner: str, params: Path = DEFAULT_PARAMS) -> Path:
    """The out-root of one curated planner's evaluation."""
    return runs_root(strategy, params) / EVAL_DIR / planner


def curated_training(
    strategy: str, type_names: list[str], params: Path = DEFAULT_PARAMS, root: Path = Path(".")
) -> tuple[frozenset[str], torch.Tensor]:
    """(the curated split's training tokens, its (n_types,) bool dominant mask over ``type_names``
    (the split stage's type ids)). FileNotFoundError / ValueError naming the file."""
    folder = root / outputs.curate_dir(params) / strategy
    table_path, manifest_path = folder / outputs.CURATED_SPLIT_FILE, folder / outputs.CURATION_MANIFEST_FILE
    for p in (table_path, manifest_path):
        if not p.exists():
            raise FileNotFoundError(f"{p}: not found (run `dvc repro curate@{strategy}`)")
    table = pd.read_parquet(table_path, columns=[outputs.TOKEN, "split"])
    tokens = frozenset(table.loc[table["split"] == Split.TRAIN.value, outputs.TOKEN])
    if not tokens:
        raise ValueError(f"{table_path}: no training rows")
    manifest = Manifest.from_json(outputs.read_json(manifest_path), source=str(manifest_path))
    unknown = sorted(set(manifest.dominant_types) - set(type_names))
    if unknown:
        raise ValueError(f"{manifest_path}: dominant types {unknown} are not in the split's types (stale split?)")
    dominant = torch.tensor([name in manifest.dominant_types for name in type_names], dtype=torch.bool)
    return tokens, dominant

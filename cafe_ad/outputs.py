"""Every stage output, declared once: its path, its key columns and its summary's type.

Stages write and read through these names, ``cafe_ad.db`` builds its views over them, the report
and the notebooks find their inputs here; ``stage_outputs`` lists, per DVC stage, what dvc.yaml
must declare (tests/test_outputs.py holds the two together). Paths are relative to the
repository root (a stage's ``--out-root``); those that a params section chooses
(``cache.out_dir``, ``train.out_dir``, ``history.out_dir``, ...) are resolved from the typed
section, never from raw YAML.

This is the ground floor: it imports only ``cafe_ad.config`` and ``cafe_ad.io``; a folder that a
params section chooses is read as that one typed value (``config.load_value``), the section's own
class (higher up) validating the whole section where its stage loads it.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import ClassVar

from cafe_ad.config import DEFAULT_PARAMS, from_mapping, load_value, read_yaml, value_at
from cafe_ad.io import write_json

# --- column names shared by several outputs ---
TOKEN, LOG_NAME, SCENARIO_TYPE, TIMESTAMP_US = "token", "log_name", "scenario_type", "timestamp_us"
SCENARIO_KEY = (TOKEN, LOG_NAME, SCENARIO_TYPE)  # one labelled scenario: what a run table is keyed on
MINED_COLUMNS = (*SCENARIO_KEY, TIMESTAMP_US)  # every mined split file holds at least these

# --- extract ---
# A fanned-out stage's failure ledger (cafe_ad/execution/ledger.py), in its output folder: the
# tasks that failed after their retries. Written only when one did (removed on a clean rerun),
# so it is not a DVC output: a rerun, not a cached copy, is what clears it.
TASK_LEDGER_FILE = "task_failures.json"

SCENARIOS = Path("data/scenarios/scenarios.parquet")  # one row per (token, scenario type)
LOGS = Path("data/scenarios/logs.parquet")  # one row per log database, with an error column
SCENARIO_STATS = Path("reports/scenario_stats.json")  # DVC metrics
LONG_TAIL_PLOT = Path("reports/long_tail.png")  # DVC plot

# --- split ---
SPLIT = Path("data/split/split.parquet")
SPLIT_TABLE_COLUMNS = (TOKEN, LOG_NAME, "map_name", TIMESTAMP_US, SCENARIO_TYPE, "split", "type_id", "dominant")
SCENARIO_TYPES = Path("data/split/scenario_types.json")  # type -> id, sorted by name
DOMINANT_TYPES = Path("data/split/dominant_types.json")  # the paper's above-mean mask
SPLIT_REPORT = Path("reports/split.json")  # DVC metrics: sizes, unknown tokens of the list

# --- curate (under curate.out_dir/<strategy>/: one dvc.yaml matrix item per strategy) ---
CURATED_SPLIT_FILE = "split.parquet"  # SPLIT_TABLE_COLUMNS, val/test rows the split stage's
CURATED_CANDIDATES_FILE = "candidates.parquet"  # CURATION_COLUMNS: every training candidate
CURATION_MANIFEST_FILE = "manifest.json"  # cafe_ad.curation.manifest.Manifest
TOKEN_LIST_FILE = "token_list.txt"  # CAFE-AD's format: one training token a line
SCENARIO_FILTER_FILE = "scenario_filter.yaml"  # a devkit scenario_filter with scenario_tokens
CURATION_COLUMNS = ("strategy", TOKEN, LOG_NAME, SCENARIO_TYPE, "in_split", "proxy_score")
CURATION_REPORT = Path("reports/curation.md")  # the report stage's comparison of the strategies
CURATION_FIGURES_DIR = Path("reports/curation")  # ... and its figures (the curated planners)

# --- cache (under cache.out_dir) ---
CACHE_SUMMARY_FILE = "summary.json"
CACHE_FAILURES_FILE = "failures.parquet"

# --- train (under train.out_dir/<variant>/ and train.reports_dir) ---
MODEL_FILE = "model.pt"  # the exported model (cafe_ad.model.export)

# --- mine ---
MINE_DIR = Path("data/mine")
# the mine stage's splits -> file stems ("stationary": static-type scenarios whose expert moves
# off, for the stationary-progress analysis; not a Test14 split)
MINED_SPLIT_FILES = {"hard": "test14_hard", "random": "test14_random", "stationary": "stationary_moving"}
MINED_SPLITS = tuple(MINED_SPLIT_FILES)
POOL_RESULTS = MINE_DIR / "pool_results.parquet"
MINE_REPORT = Path("reports/mine.json")

# --- evaluate ---
OPEN_LOOP = "open_loop"  # the observation whose ego replays the log (OLS)
OBSERVATIONS = ("nonreactive", "reactive", OPEN_LOOP)
STATIONARY = "stationary"
EVAL_DIR, EVAL_REPORT_DIR = Path("data/eval"), Path("reports/eval")
# dvc.yaml's evaluate stages (matrix over planners): the rule-based planners, the learned ones
# without post-processing (Table I), the APT x CSFI ablation arms, the hybrids
EVALUATE_STAGES = ("evaluate", "evaluate_learned", "evaluate_ablation", "evaluate_hybrid")

# --- analyze and report ---
ANALYSIS_DIR = Path("data/analysis")
ANALYSIS_FIGURES_DIR = Path("reports/analysis")
ANALYSIS_SUMMARY = Path("reports/analysis.json")  # DVC metrics: what was computed, what was missing
README = Path("reports/README.md")
# the analysis tables (data/analysis/<name>.parquet); their rows: cafe_ad/analysis/outputs.py
ANALYSIS_TABLES = (
    "relevance_channels",
    "relevance_jaccard",
    "relevance_stability",
    "pruning_groups",
    "pruning_agents",
    "pruning_map",
    "stationary_progress",
    "long_tail",
    "per_type_scores",
)


def mined_split_path(split: str) -> Path:
    """The file of a mined split (any other name: ``<name>.parquet`` beside them)."""
    return MINE_DIR / f"{MINED_SPLIT_FILES.get(split, split)}.parquet"


def analysis_table_path(name: str) -> Path:
    """``data/analysis/<name>.parquet`` for one of ANALYSIS_TABLES."""
    if name not in ANALYSIS_TABLES:
        raise ValueError(f"unknown analysis table {name!r}; known: {', '.join(ANALYSIS_TABLES)}")
    return ANALYSIS_DIR / f"{name}.parquet"


def analysis_figure_path(name: str) -> Path:
    """``reports/analysis/<name>.png``."""
    return ANALYSIS_FIGURES_DIR / f"{name}.png"


def run_name(planner: str, observation: str, split: str) -> str:
    """The output stem of one evaluate run (the report's tables read the same names)."""
    return f"{planner}_{observation}_{split}"


def eval_table_path(planner: str, observation: str, split: str) -> Path:
    return EVAL_DIR / f"{run_name(planner, observation, split)}.parquet"


def eval_report_path(planner: str, observation: str, split: str) -> Path:
    return EVAL_REPORT_DIR / f"{run_name(planner, observation, split)}.json"


def eval_runs(cfg: "EvalRunSelection", planner: str) -> list[tuple[str, str]]:
    """Every (observation, split) the evaluate stage writes for ``planner`` (``cfg``: the
    ``evaluate`` section's run selection, ``EvaluateConfig`` being one): its splits (``planner_splits``, default all) under its observation
    models (``planner_observations``, default all), the stationary set only under
    ``stationary_observations``."""
    splits = cfg.planner_splits.get(planner, MINED_SPLITS)
    observations = cfg.planner_observations.get(planner, OBSERVATIONS)
    return [
        (obs, split)
        for obs in OBSERVATIONS
        for split in MINED_SPLITS
        if obs in observations and split in splits and (split != STATIONARY or obs in cfg.stationary_observations)
    ]


# --- the directories a params section chooses ---


def _dir(params: Path, dotted: str) -> Path:
    return Path(load_value(params, dotted, str))


def synthetic_root(params: Path = DEFAULT_PARAMS) -> Path:
    return _dir(params, "data.synthetic_root")


def curate_dir(params: Path = DEFAULT_PARAMS) -> Path:
    return _dir(params, "curate.out_dir")


def curated_runs_root(params: Path = DEFAULT_PARAMS) -> Path:
    """``curate.runs.root``: the planners trained on curated splits (cafe_ad/curation/runs.py)."""
    return _dir(params, "curate.runs.root")


def cache_dir(params: Path = DEFAULT_PARAMS) -> Path:
    return _dir(params, "cache.out_dir")


def static_types(params: Path = DEFAULT_PARAMS) -> tuple[str, ...]:
    """``extract.static_types`` alone: what the stages after extract read of its section (a
    stage declares in dvc.yaml exactly what it reads; the extract stage validates the section)."""
    return tuple(load_value(params, "extract.static_types", tuple[str, ...]))


def train_out_dir(params: Path = DEFAULT_PARAMS) -> Path:
    """``train.out_dir`` alone (what the evaluate and analyze stages read of ``train``)."""
    return _dir(params, "train.out_dir")


def train_dirs(params: Path = DEFAULT_PARAMS) -> tuple[Path, Path]:
    """(train.out_dir, train.reports_dir)."""
    return train_out_dir(params), _dir(params, "train.reports_dir")


def model_path(variant: str, params: Path = DEFAULT_PARAMS, out_root: Path = Path(".")) -> Path:
    """``<train.out_dir>/<variant>/model.pt`` (a relative out_dir is taken under ``out_root``)."""
    out_dir = train_out_dir(params)
    return (out_dir if out_dir.is_absolute() else Path(out_root) / out_dir) / variant / MODEL_FILE


def histories_dir(params: Path = DEFAULT_PARAMS) -> Path:
    return _dir(params, "history.out_dir")


def notebooks_dir(params: Path = DEFAULT_PARAMS) -> Path:
    return _dir(params, "notebooks.out_dir")


def browser_dir(params: Path = DEFAULT_PARAMS) -> Path:
    return _dir(params, "browse.out_dir")


@dataclass(frozen=True)
class EvalRunSelection:
    """Which (observation, split) runs each planner gets: the ``evaluate`` section's
    ``stationary_observations``, ``planner_splits`` and ``planner_observations``."""

    stationary_observations: tuple[str, ...]
    planner_splits: dict[str, tuple[str, ...]]
    planner_observations: dict[str, tuple[str, ...]]

    @classmethod
    def from_params(cls, params: Path = DEFAULT_PARAMS) -> "EvalRunSelection":
        raw = read_yaml(params)

        def per_planner(key: str) -> dict[str, tuple[str, ...]]:
            return {k: tuple(v) for k, v in value_at(raw, key, dict[str, tuple[str, ...]], params).items()}

        return cls(
            tuple(value_at(raw, "evaluate.stationary_observations", tuple[str, ...], params)),
            per_planner("evaluate.planner_splits"),
            per_planner("evaluate.planner_observations"),
        )


# --- typed summaries ---


class _JsonSummary:
    """A stage's JSON summary at ``RELATIVE`` under a root folder, written and read as its type."""

    RELATIVE: ClassVar[Path]

    def write(self, root: Path) -> Path:
        path = Path(root) / self.RELATIVE
        write_json(path, asdict(self))
        return path

    @classmethod
    def read(cls, root: Path):
        """The summary under ``root``, None when its stage has not written one."""
        path = Path(root) / cls.RELATIVE
        if not path.exists():
            return None
        return from_mapping(cls, json.loads(path.read_text()), source=str(path))


@dataclass(frozen=True)
class TokenListCheck:
    """The ``split.token_list`` tokens against the metadata: how many were listed and found, and
    the first few unknown ones."""

    listed: int
    found: int
    unknown: int
    first_unknown: tuple[str, ...]


@dataclass(frozen=True)
class SplitReport(_JsonSummary):
    """``reports/split.json`` (DVC metrics): the split's sizes and log assignment.

    Attributes:
        num_candidates: filtered scenarios (one row per token). num_logs: their logs.
        test_logs / val_logs: the held-out logs, sorted. num_train / num_val / num_test: rows
            per split. num_types: scenario types of the split table.
        token_list: the token-list check, None without ``split.token_list``.
        train_size_requested / train_available: the uniform draw's size and pool (None with a
            token list, which fixes the training set).
    """

    RELATIVE: ClassVar[Path] = SPLIT_REPORT

    num_candidates: int
    num_logs: int
    test_logs: tuple[str, ...]
    val_logs: tuple[str, ...]
    num_train: int
    num_val: int
    num_test: int
    num_types: int
    token_list: TokenListCheck | None
    train_size_requested: int | None
    train_available: int | None


@dataclass(frozen=True)
class MineReport(_JsonSummary):
    """``reports/mine.json`` (DVC metrics): how the Test14 and stationary splits were mined.

    Attributes:
        planner / observation: what scored the pool. pool_split / pool_per_type /
            keep_per_type: the mining knobs (the paper's N and K).
        num_candidates / num_pool / num_hard / num_random / num_stationary: sizes.
        logs_without_map: skipped logs per location whose map does not load.
        pool_failed: pool simulations that failed. pool_mean_score / hard_mean_score: mean score
            (failed = 0), None for an empty pool or hard split.
        candidates_per_type / stationary_per_type: counts per type. absent_types: challenge
            types without candidates. short_types_*: types with fewer than asked, and how many.
    """

    RELATIVE: ClassVar[Path] = MINE_REPORT

    planner: str
    observation: str
    pool_split: str
    pool_per_type: int
    keep_per_type: int
    num_candidates: int
    num_pool: int
    num_hard: int
    num_random: int
    num_stationary: int
    logs_without_map: dict[str, int]
    stationary_per_type: dict[str, int]
    pool_failed: int
    candidates_per_type: dict[str, int]
    absent_types: tuple[str, ...]
    short_types_pool: dict[str, int]
    short_types_hard: dict[str, int]
    short_types_random: dict[str, int]
    pool_mean_score: float | None
    hard_mean_score: float | None


@dataclass(frozen=True)
class CacheSummary(_JsonSummary):
    """``<cache.out_dir>/summary.json``: what the cache stage built (DVC tracks it in data/cache;
    ``read`` / ``write`` take the cache folder).

    Attributes:
        samples_requested: split rows asked for. samples_built / samples_failed: their outcome.
        failures_by_reason: failures per first characters of the reason.
        samples_by_split: built samples per split name. shards / shard_bytes: the Parquet
            shards. bytes_per_sample: shard bytes per built sample (0 with none).
    """

    RELATIVE: ClassVar[Path] = Path(CACHE_SUMMARY_FILE)

    samples_requested: int
    samples_built: int
    samples_failed: int
    failures_by_reason: dict[str, int]
    samples_by_split: dict[str, int]
    shards: int
    shard_bytes: int
    bytes_per_sample: float


def read_json(path: Path) -> dict | None:
    """A JSON document of a stage, None when absent (summaries without a type of their own)."""
    path = Path(path)
    return json.loads(path.read_text()) if path.exists() else None


# --- what each DVC stage writes (dvc.yaml's outs + metrics + plots; matrix items as keywords) ---


def stage_outputs(stage: str, params: Path = DEFAULT_PARAMS, **item: str) -> set[Path]:
    """The outputs of one dvc.yaml stage (``variant=`` for train, ``strategy=`` for curate,
    ``planner=`` for the evaluate stages, both for the curated runs); KeyError for a stage this module does not know."""
    if stage == "synth":
        return {synthetic_root(params)}
    if stage == "extract":
        return {SCENARIOS, LOGS, SCENARIO_STATS, LONG_TAIL_PLOT}
    if stage == "split":
        return {SPLIT, SCENARIO_TYPES, DOMINANT_TYPES, SPLIT_REPORT}
    if stage == "curate":
        return {curate_dir(params) / item["strategy"]}
    if stage == "cache":
        return {cache_dir(params)}
    if stage == "train":
        out_dir, reports = train_dirs(params)
        v = item["variant"]
        return {out_dir / v, reports / f"{v}.json", reports / v / "plots" / "metrics"}
    if stage == "train_curated":
        root = curated_runs_root(params) / item["strategy"]
        return {root / "train" / item["variant"], root / "reports" / f"{item['variant']}.json"}
    if stage == "evaluate_curated":
        return {curated_runs_root(params) / item["strategy"] / "eval" / item["planner"]}
    if stage == "mine":
        return {mined_split_path(s) for s in MINED_SPLITS} | {POOL_RESULTS, MINE_REPORT}
    if stage in EVALUATE_STAGES:
        p = item["planner"]
        runs = eval_runs(EvalRunSelection.from_params(params), p)
        return (
            {histories_dir(params) / p}
            | {eval_table_path(p, o, s) for o, s in runs}
            | {eval_report_path(p, o, s) for o, s in runs}
        )
    if stage == "analyze":
        return {ANALYSIS_DIR, ANALYSIS_FIGURES_DIR, ANALYSIS_SUMMARY}
    if stage == "report":
        return {README, CURATION_REPORT, CURATION_FIGURES_DIR, notebooks_dir(params)}
    if stage == "browse":
        return {browser_dir(params)}
    raise KeyError(f"no outputs declared for stage {stage!r}")

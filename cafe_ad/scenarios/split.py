"""Train/val/test split of scenario tokens, scenario-type ids and the dominant-type mask.

Rules (all random choices seeded by ``split.seed``, each from its own sub-stream):

- Labels: the input is filtered with ``apply_filter``, which keeps **one row per token** labelled
  with the devkit's ``MAX(type)`` over the tags allowed by the type filter (what the devkit's
  scenario builder returns with a type filter: its SQL groups by token). A token is one sample.
- Logs: whole logs go to test first, then to val from the logs left, so test, val and train are
  log-disjoint. ``n = round(fraction * logs)``, at least one log when the fraction is > 0, and at
  least one log is always left for train. With ``test_covers_types`` the test logs are a greedy
  cover of the scenario types (every tag of the kept tokens, within the type filter, as the mine
  stage counts Test14 candidates): every type the logs hold reaches test
  when ``test_log_fraction_max`` of the logs can hold them all (``cover.py``). With a token list, only logs holding no listed token
  are eligible for test/val, so the list can be honoured exactly.
- Train: with ``token_list``, exactly the listed tokens (unknown ones are reported, never silently
  dropped; ``train_size`` and ``max_per_type`` do not apply). Otherwise ``max_per_type`` caps each
  type (uniform sample) and ``train_size`` scenarios are drawn uniformly from the train logs.
- val/test: every scenario of their logs, capped by ``val_size``/``test_size`` (uniform sample).
- Type ids: sorted type names over all split rows. Dominant types: TRAIN count strictly above
  the mean train count per type (CAFE-AD's ``above_avg_types``; a tie at the mean is not dominant).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
import pandas as pd

from cafe_ad.outputs import SCENARIO_TYPE, SplitReport, TokenListCheck
from cafe_ad.outputs import SPLIT_TABLE_COLUMNS as SPLIT_COLUMNS  # the split table's columns
from cafe_ad.scenarios.config import SplitConfig
from cafe_ad.scenarios.cover import LogTypeIncidence, greedy_cover
from cafe_ad.scenarios.filter import ScenarioFilter, apply_filter, sample_per_group, sample_uniform
from cafe_ad.scenarios.stats import TypeCounts, count_types
from cafe_ad.scenarios.type_ids import encode, type_ids

REPORT_FIRST_UNKNOWN = 10  # how many unknown list tokens the report names


class Split(str, enum.Enum):
    TRAIN = "train"
    VAL = "val"
    TEST = "test"


class _Stream(enum.IntEnum):
    """Seed sub-streams (the filter uses 1)."""

    LOGS = 2
    TRAIN_CAP = 3
    TRAIN_SAMPLE = 4
    VAL_SAMPLE = 5
    TEST_SAMPLE = 6


@dataclass(frozen=True)
class SplitResult:
    """Everything the split stage writes.

    Attributes:
        table: one row per split scenario, columns SPLIT_COLUMNS, sorted by token.
        type_ids: {type: id} by sorted name.
        dominant: the dominant-type mask document (counts, mean, rule, types, ids).
        report: sizes, log assignment and the token-list check (unknown tokens).
    """

    table: pd.DataFrame
    type_ids: dict[str, int]
    dominant: dict
    report: SplitReport


def _num_logs(fraction: float, total: int) -> int:
    n = int(round(fraction * total))
    return max(n, 1) if fraction > 0 and total >= 2 else n


def assign_logs(
    logs: np.ndarray, eligible: np.ndarray, cfg: SplitConfig, incidence: Optional[LogTypeIncidence] = None
) -> dict[str, Split]:
    """{log: TEST|VAL} for the held-out logs (the rest is train), seeded.

    With ``cfg.test_covers_types`` and an ``incidence`` table, the test logs are a greedy type
    cover of the eligible logs (``cover.greedy_cover``): at least the ``test_log_fraction`` share,
    more (up to ``test_log_fraction_max``) only while each extra log brings a type test lacks.
    Otherwise they are the first of a seeded permutation. Val takes the next logs of that order.
    """
    rng = np.random.default_rng([cfg.seed, _Stream.LOGS])
    pool = rng.permutation(np.sort(eligible))
    n_test = _num_logs(cfg.test_log_fraction, len(logs))
    n_val = _num_logs(cfg.val_log_fraction, len(logs))
    n_test = min(n_test, len(pool), max(len(logs) - 1, 0))
    if cfg.test_covers_types and incidence is not None and len(pool):
        room = max(min(len(pool), len(logs) - 1 - min(n_val, len(pool) - n_test)), n_test)
        n_max = min(max(_num_logs(cfg.test_log_fraction_max, len(logs)), n_test), room)
        rows = pd.Index(incidence.logs).get_indexer(pool)
        picked = greedy_cover(incidence.present[rows], np.arange(len(pool)), n_test, n_max)
        rest = np.setdiff1d(np.arange(len(pool)), picked, assume_unique=True)  # keeps the seeded order
        pool = np.concatenate([pool[picked], pool[rest]])
        n_test = len(picked)
    n_val = min(n_val, len(pool) - n_test, max(len(logs) - 1 - n_test, 0))
    out = {str(log): Split.TEST for log in pool[:n_test]}
    out.update({str(log): Split.VAL for log in pool[n_test : n_test + n_val]})
    return out


def label_types(rows: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, int], TypeCounts]:
    """Type ids and the dominant-type mask of split rows (token, log_name, map_name, timestamp_us,
    scenario_type, split): ids by sorted type name over all rows; dominant = TRAIN count above the
    mean train count per type. Returns (the rows in SPLIT_COLUMNS order, {type: id}, the train
    counts); ``make_split`` and the curated splits (``cafe_ad.curation``) share this rule."""
    out = rows.copy()
    mapping = type_ids(out[SCENARIO_TYPE])
    out["type_id"] = encode(out[SCENARIO_TYPE].to_numpy(dtype=object), mapping)
    counts = count_types(out.loc[out["split"] == Split.TRAIN.value, SCENARIO_TYPE].to_numpy(dtype=object))
    dominant_types = [t for t, d in zip(counts.types, counts.dominant) if d]
    out["dominant"] = out[SCENARIO_TYPE].isin(dominant_types).to_numpy()
    return out.loc[:, list(SPLIT_COLUMNS)].reset_index(drop=True), mapping, counts


def make_split(metadata: pd.DataFrame, cfg: SplitConfig, token_list: Optional[Sequence[str]] = None) -> SplitResult:
    """Split the scenario metadata (columns token, log_name, map_name, timestamp_us, scenario_type)."""
    table = apply_filter(metadata, ScenarioFilter.from_config(cfg.filter), cfg.seed)
    logs = np.unique(table["log_name"].to_numpy().astype(str))
    token = table["token"].to_numpy()
    listed = None
    if token_list is not None:
        listed = pd.unique(pd.Series(list(token_list), dtype=object)).tolist()
        in_list = table["token"].isin(listed).to_numpy()
        eligible = np.setdiff1d(logs, table.loc[in_list, "log_name"].to_numpy().astype(str))
    else:
        eligible = logs
    # every tag of a kept token counts (the mine stage draws Test14 from all tags of the test tokens)
    tagged = metadata[metadata["token"].isin(table["token"])]
    if cfg.filter.scenario_types is not None:
        tagged = tagged[tagged[SCENARIO_TYPE].isin(cfg.filter.scenario_types)]
    incidence = LogTypeIncidence.from_rows(tagged["log_name"].to_numpy(), tagged[SCENARIO_TYPE].to_numpy())
    held = assign_logs(logs, eligible, cfg, incidence)
    split = np.full(len(table), Split.TRAIN.value, dtype=object)
    for part in (Split.TEST, Split.VAL):
        split[table["log_name"].isin([k for k, v in held.items() if v is part]).to_numpy()] = part.value
    is_train_log = split == Split.TRAIN.value

    check, requested, available = None, None, None
    if listed is not None:
        train = is_train_log & in_list
        known = set(token[in_list].tolist())
        unknown = [t for t in listed if t not in known]
        check = TokenListCheck(len(listed), len(known), len(unknown), tuple(unknown[:REPORT_FIRST_UNKNOWN]))
    else:
        train = is_train_log.copy()
        if cfg.max_per_type is not None:
            rng = np.random.default_rng([cfg.seed, _Stream.TRAIN_CAP])
            cap = np.zeros(len(table), bool)
            cap[train] = sample_per_group(table[SCENARIO_TYPE].to_numpy()[train], cfg.max_per_type, rng)
            train = cap
        available = int(train.sum())
        train = sample_uniform(train, cfg.train_size, np.random.default_rng([cfg.seed, _Stream.TRAIN_SAMPLE]))
        requested = cfg.train_size
    val = sample_uniform(split == Split.VAL.value, cfg.val_size, np.random.default_rng([cfg.seed, _Stream.VAL_SAMPLE]))
    test = sample_uniform(
        split == Split.TEST.value, cfg.test_size, np.random.default_rng([cfg.seed, _Stream.TEST_SAMPLE])
    )

    keep = train | val | test
    out = table.loc[keep, ["token", "log_name", "map_name", "timestamp_us", SCENARIO_TYPE]].copy()
    out["split"] = split[keep]
    out, mapping, train_counts = label_types(out)  # the declared schema, in order
    dominant_types = [t for t, d in zip(train_counts.types, train_counts.dominant) if d]

    dominant = {
        "rule": "train count > mean train count per type (types with count > 0)",
        "mean_count_per_type": train_counts.mean,
        "train_counts": dict(zip(train_counts.types, (int(c) for c in train_counts.counts))),
        "dominant_types": sorted(dominant_types),
        "dominant_type_ids": sorted(mapping[t] for t in dominant_types),
    }
    rows = {name: int((out["split"] == name.value).sum()) for name in Split}
    report = SplitReport(
        num_candidates=int(len(table)),
        num_logs=int(len(logs)),
        test_logs=tuple(sorted(k for k, v in held.items() if v is Split.TEST)),
        val_logs=tuple(sorted(k for k, v in held.items() if v is Split.VAL)),
        num_train=rows[Split.TRAIN],
        num_val=rows[Split.VAL],
        num_test=rows[Split.TEST],
        num_types=len(mapping),
        token_list=check,
        train_size_requested=requested,
        train_available=available,
    )
    return SplitResult(out, mapping, dominant, report)

"""Test14-hard and Test14-random on any data (reference §6).

- Candidates: the pool split's scenarios of the 14 challenge types. With ``all_tags`` a token
  counts once for every challenge type it is tagged with (nuPlan's scenario builder yields one
  scenario per (token, tag)); otherwise only for its split-table type. Scenarios of one type in
  one log closer than ``timestamp_threshold_s`` are thinned, keeping the earliest (the devkit's
  ``ScenarioFilter.timestamp_threshold_s``; planTF's Test14 configs use 15 s).
- Pool: up to ``pool_per_type`` candidates per type (uniform, seeded).
- Hard: run the mining planner (PDM-Closed) on the pool and keep the ``keep_per_type``
  lowest-scoring scenarios per type (ties broken by token; a failed simulation scores 0).
- Random: ``keep_per_type`` uniformly drawn candidates per type (seeded, its own stream).
- Stationary (not a Test14 split): up to ``stationary_per_type`` scenarios per static type
  (``extract.static_types``) of the pool split whose expert moves off within the horizon
  (``expert_moves``), for the progress-on-stationary-scenarios analysis (seeded, its own stream).
Types with fewer scenarios than asked are reported, never padded.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from typing import Optional

import numpy as np
import pandas as pd

from cafe_ad.constants import US_PER_S
from cafe_ad.outputs import SCENARIO_TYPE

CHALLENGE_TYPES: tuple[str, ...] = (  # nuplan_challenge_scenarios.yaml
    "starting_left_turn",
    "starting_right_turn",
    "starting_straight_traffic_light_intersection_traversal",
    "stopping_with_lead",
    "high_lateral_acceleration",
    "high_magnitude_speed",
    "low_magnitude_speed",
    "traversing_pickup_dropoff",
    "waiting_for_pedestrian_to_cross",
    "behind_long_vehicle",
    "stationary_in_traffic",
    "near_multiple_vehicles",
    "changing_lane",
    "following_lane_with_lead",
)
KEY = [SCENARIO_TYPE, "token"]  # a scenario: one token under one type


class _Stream(enum.IntEnum):
    """Seed sub-streams."""

    POOL = 1
    RANDOM = 2
    STATIONARY = 3


@dataclass(frozen=True)
class MineConfig:
    """``mine`` section.

    Attributes:
        pool_split: split whose scenarios are mined ('test'). types: the scenario types (the 14).
        all_tags: a token counts for every type it is tagged with (else its split-table type).
        timestamp_threshold_s: min time between two scenarios of one type in one log (None: off).
        pool_per_type: N scenarios simulated per type. keep_per_type: K kept per type.
        stationary_per_type: scenarios per static type in the stationary split (0: none).
        planner: the mining planner. observation: 'nonreactive' or 'reactive'.
        seed: pool and random-split draws. workers: simulation processes.
    """

    pool_split: str
    types: tuple[str, ...]
    all_tags: bool
    timestamp_threshold_s: Optional[float]
    pool_per_type: int
    keep_per_type: int
    stationary_per_type: int
    planner: str
    observation: str
    seed: int
    workers: int

    def validate(self) -> None:
        if not 0 < self.keep_per_type <= self.pool_per_type:
            raise ValueError("need 0 < keep_per_type <= pool_per_type")
        if self.stationary_per_type < 0:
            raise ValueError("stationary_per_type must be >= 0")
        if self.timestamp_threshold_s is not None and self.timestamp_threshold_s < 0:
            raise ValueError("timestamp_threshold_s must be >= 0 or null")
        if len(set(self.types)) != len(self.types):
            raise ValueError("types must be distinct")


def thin_by_timestamp(table: pd.DataFrame, threshold_s: float) -> pd.DataFrame:
    """Per (log_name, scenario_type): keep the earliest scenario, then each one at least
    ``threshold_s`` after the last kept (greedy in time, as the devkit's timestamp filter)."""
    t = table.sort_values(["log_name", SCENARIO_TYPE, "timestamp_us", "token"], kind="stable")
    keep = np.zeros(len(t), dtype=bool)
    ts = t["timestamp_us"].to_numpy(np.int64)
    gap_us = int(round(threshold_s * US_PER_S))
    # groups are small (tags of one type in one log); the greedy rule needs the last kept time
    for rows in t.groupby(["log_name", SCENARIO_TYPE], sort=False).indices.values():
        last = None
        for r in rows:
            if last is None or ts[r] - last >= gap_us:
                keep[r], last = True, ts[r]
    return t[keep].sort_values(KEY, kind="stable").reset_index(drop=True)


def candidates(split_table: pd.DataFrame, tags: Optional[pd.DataFrame], cfg: MineConfig) -> pd.DataFrame:
    """The pool split's scenarios of ``cfg.types``: columns token, log_name, scenario_type, timestamp_us.

    ``split_table``: the split stage's table (token, log_name, scenario_type, split, timestamp_us).
    ``tags``: the extract stage's (token, scenario_type) rows, used with ``all_tags`` (else None).
    """
    cols = ["token", "log_name", SCENARIO_TYPE, "timestamp_us"]
    in_split = split_table[split_table["split"] == cfg.pool_split]
    if cfg.all_tags:
        if tags is None:
            raise ValueError("mine.all_tags needs the extract stage's tag table")
        rows = tags[["token", SCENARIO_TYPE]].merge(in_split[["token", "log_name", "timestamp_us"]], on="token")
    else:
        rows = in_split
    rows = rows.loc[rows[SCENARIO_TYPE].isin(cfg.types), cols].drop_duplicates(KEY)
    if cfg.timestamp_threshold_s:
        return thin_by_timestamp(rows, cfg.timestamp_threshold_s)
    return rows.sort_values(KEY, kind="stable").reset_index(drop=True)


def _draw(table: pd.DataFrame, n: int, seed: int, stream: _Stream) -> pd.DataFrame:
    """Up to n uniformly drawn rows per type (deterministic: sorted by type and token first)."""
    rng = np.random.default_rng([seed, int(stream)])
    pool = table.sort_values(KEY, kind="stable")
    pool = pool.assign(_key=rng.random(len(pool))).sort_values([SCENARIO_TYPE, "_key"], kind="stable")
    return (
        pool.groupby(SCENARIO_TYPE, sort=True)
        .head(n)
        .drop(columns="_key")
        .sort_values(KEY, kind="stable")
        .reset_index(drop=True)
    )


def sample_pool(cands: pd.DataFrame, cfg: MineConfig) -> pd.DataFrame:
    """The mining pool: up to N candidates per challenge type."""
    return _draw(cands, cfg.pool_per_type, cfg.seed, _Stream.POOL)


def random_split(cands: pd.DataFrame, cfg: MineConfig) -> pd.DataFrame:
    """Test14-random: K random candidates per type."""
    return _draw(cands, cfg.keep_per_type, cfg.seed, _Stream.RANDOM)


def stationary_split(
    split_table: pd.DataFrame, tags: pd.DataFrame, static_types: tuple[str, ...], cfg: MineConfig
) -> pd.DataFrame:
    """Up to ``stationary_per_type`` pool-split scenarios per static type whose expert moves off.

    ``tags``: the extract stage's rows with columns token, scenario_type, expert_moves. A token
    counts for every static type it is tagged with; the timestamp thinning applies as for Test14.
    """
    static_cfg = replace(cfg, types=tuple(static_types), all_tags=True)
    cands = candidates(split_table, tags[["token", SCENARIO_TYPE]], static_cfg)
    moves = tags[["token", "expert_moves"]].drop_duplicates("token")
    cands = cands.merge(moves, on="token", how="inner")
    cands = cands[cands["expert_moves"].fillna(False).astype(bool)].drop(columns="expert_moves")
    return _draw(cands, cfg.stationary_per_type, cfg.seed, _Stream.STATIONARY)


def hardest(scored: pd.DataFrame, k: int) -> pd.DataFrame:
    """Per type the k lowest ``score`` rows (NaN = failed counts as 0), ties by token."""
    s = scored.assign(_s=scored["score"].fillna(0.0)).sort_values([SCENARIO_TYPE, "_s", "token"], kind="stable")
    return (
        s.groupby(SCENARIO_TYPE, sort=True)
        .head(k)
        .drop(columns="_s")
        .sort_values(KEY, kind="stable")
        .reset_index(drop=True)
    )


def type_counts(table: pd.DataFrame, types: tuple[str, ...]) -> dict[str, int]:
    """{type: rows} for every type of ``types`` (0 for absent ones)."""
    counts = table[SCENARIO_TYPE].value_counts()
    return {t: int(counts.get(t, 0)) for t in types}


def short_types(table: pd.DataFrame, types: tuple[str, ...], k: int) -> dict[str, int]:
    """{type: available count} for the types with fewer than k rows (0 for absent types)."""
    return {t: n for t, n in type_counts(table, types).items() if n < k}

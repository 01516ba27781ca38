"""Test14-hard and Test14-random on any data (reference §6).

- Pool: for each of the 14 challenge types, up to ``pool_per_type`` scenarios of the pool split
  (uniform, seeded).
- Hard: run the mining planner (PDM-Closed) on the pool and keep the ``keep_per_type``
  lowest-scoring scenarios per type (ties broken by token; a failed simulation scores 0).
- Random: ``keep_per_type`` uniformly drawn scenarios per type (seeded).
Types with fewer scenarios than asked are reported, never padded.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import pandas as pd

CHALLENGE_TYPES: tuple[str, ...] = (  # nuplan_challenge_scenarios.yaml
    "starting_left_turn", "starting_right_turn", "starting_straight_traffic_light_intersection_traversal",
    "stopping_with_lead", "high_lateral_acceleration", "high_magnitude_speed", "low_magnitude_speed",
    "traversing_pickup_dropoff", "waiting_for_pedestrian_to_cross", "behind_long_vehicle",
    "stationary_in_traffic", "near_multiple_vehicles", "changing_lane", "following_lane_with_lead",
)


class _Stream(enum.IntEnum):
    """Seed sub-streams."""

    POOL = 1
    RANDOM = 2


@dataclass(frozen=True)
class MineConfig:
    """``mine`` section.

    Attributes:
        pool_split: split whose scenarios are mined ('test'). types: the scenario types (the 14).
        pool_per_type: N scenarios simulated per type. keep_per_type: K kept per type.
        planner: the mining planner. observation: 'nonreactive' or 'reactive'.
        seed: pool and random-split draws. workers: simulation processes.
    """

    pool_split: str
    types: tuple[str, ...]
    pool_per_type: int
    keep_per_type: int
    planner: str
    observation: str
    seed: int
    workers: int

    def validate(self) -> None:
        if not 0 < self.keep_per_type <= self.pool_per_type:
            raise ValueError("need 0 < keep_per_type <= pool_per_type")


def _draw(table: pd.DataFrame, types: tuple[str, ...], n: int, seed: int, stream: _Stream) -> pd.DataFrame:
    """Up to n uniformly drawn rows per type (deterministic: sorted by token before drawing)."""
    rng = np.random.default_rng([seed, int(stream)])
    pool = table[table["scenario_type"].isin(types)].sort_values(["scenario_type", "token"], kind="stable")
    key = rng.random(len(pool))
    pool = pool.assign(_key=key).sort_values(["scenario_type", "_key"], kind="stable")
    return pool.groupby("scenario_type", sort=True).head(n).drop(columns="_key").sort_values(
        ["scenario_type", "token"], kind="stable").reset_index(drop=True)


def sample_pool(split_table: pd.DataFrame, cfg: MineConfig) -> pd.DataFrame:
    """The mining pool: up to N scenarios per challenge type from the pool split."""
    rows = split_table[split_table["split"] == cfg.pool_split]
    return _draw(rows, cfg.types, cfg.pool_per_type, cfg.seed, _Stream.POOL)


def random_split(split_table: pd.DataFrame, cfg: MineConfig) -> pd.DataFrame:
    """Test14-random: K random scenarios per type from the pool split."""
    rows = split_table[split_table["split"] == cfg.pool_split]
    return _draw(rows, cfg.types, cfg.keep_per_type, cfg.seed, _Stream.RANDOM)


def hardest(scored: pd.DataFrame, k: int) -> pd.DataFrame:
    """Per type the k lowest ``score`` rows (NaN = failed counts as 0), ties by token."""
    s = scored.assign(_s=scored["score"].fillna(0.0)).sort_values(["scenario_type", "_s", "token"], kind="stable")
    return s.groupby("scenario_type", sort=True).head(k).drop(columns="_s").sort_values(
        ["scenario_type", "token"], kind="stable").reset_index(drop=True)


def short_types(table: pd.DataFrame, types: tuple[str, ...], k: int) -> dict[str, int]:
    """{type: available count} for the types with fewer than k rows (0 for absent types)."""
    counts = table["scenario_type"].value_counts()
    return {t: int(counts.get(t, 0)) for t in types if counts.get(t, 0) < k}

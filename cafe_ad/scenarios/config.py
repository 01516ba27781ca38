"""Typed ``extract`` and ``split`` sections of params.yaml (values live in params.yaml only)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional


@dataclass(frozen=True)
class DescriptorConfig:
    """Thresholds of the curation descriptors (``extract.descriptors``).

    Attributes:
        radius_m: objects whose centre is within this distance of the ego box centre are counted.
        lead_corridor_half_width_m: lateral half-width of the straight corridor ahead of the ego
            in which the nearest vehicle is the lead vehicle (ego frame, |y| below this).
        lead_max_gap_m: a vehicle further ahead than this (bumper to bumper) is no lead.
        light_lookahead_m: the route's next signalised connector counts when it starts within
            this arc length ahead along the expert's path.
        intersection_horizon_m: distance to the next intersection is NaN beyond this arc length.
        future_horizon_s: horizon of the "expert moves" flag (the devkit's 8 s planning horizon).
        moving_threshold_m: the expert moves when its displacement over the horizon exceeds this.
    """

    radius_m: float
    lead_corridor_half_width_m: float
    lead_max_gap_m: float
    light_lookahead_m: float
    intersection_horizon_m: float
    future_horizon_s: float
    moving_threshold_m: float

    def validate(self) -> None:
        for name in (
            "radius_m",
            "lead_corridor_half_width_m",
            "lead_max_gap_m",
            "light_lookahead_m",
            "intersection_horizon_m",
            "future_horizon_s",
        ):
            if getattr(self, name) <= 0:
                raise ValueError(f"descriptors.{name} must be > 0")
        if self.moving_threshold_m < 0:
            raise ValueError("descriptors.moving_threshold_m must be >= 0")


@dataclass(frozen=True)
class ExtractConfig:
    """``extract`` section: the metadata / long-tail statistics stage.

    Attributes:
        workers: processes reading logs in parallel (0 = one per CPU core).
        strict: fail on the first unreadable log instead of reporting and skipping it.
        static_types: scenario types counted as "static" in the statistics.
        descriptors: the curation-descriptor thresholds.
    """

    workers: int
    strict: bool
    static_types: tuple[str, ...]
    descriptors: DescriptorConfig

    def validate(self) -> None:
        if self.workers < 0:
            raise ValueError("workers must be >= 0")


@dataclass(frozen=True)
class FilterConfig:
    """``split.filter``: nuPlan-style scenario filter; null = no restriction (see filter.py)."""

    scenario_types: Optional[tuple[str, ...]]
    num_per_type: Optional[int]
    map_names: Optional[tuple[str, ...]]
    scenario_tokens: Optional[tuple[str, ...]]
    log_names: Optional[tuple[str, ...]]


@dataclass(frozen=True)
class SplitConfig:
    """``split`` section: train/val/test split, type ids and the dominant-type mask.

    Attributes:
        seed: seed of every random choice of the split.
        train_size: training scenarios sampled uniformly from the train logs (ignored with a token list).
        token_list: path of a file of training tokens (one 16-hex token per line) or None.
        max_per_type: cap of training scenarios per type, None = no cap.
        test_log_fraction / val_log_fraction: share of the logs assigned whole to test / val.
        test_covers_types: choose the test logs as a greedy cover of the scenario types (every
            type reaches test when the logs allow), not at random.
        test_log_fraction_max: with test_covers_types, the share of logs test may grow to while
            each extra log brings a type test lacks (>= test_log_fraction).
        test_size / val_size: cap of test / val scenarios (uniform sample), None = all of their logs.
        filter: the scenario filter applied before splitting.
    """

    seed: int
    train_size: int
    token_list: Optional[str]
    max_per_type: Optional[int]
    test_log_fraction: float
    val_log_fraction: float
    test_covers_types: bool
    test_log_fraction_max: float
    test_size: Optional[int]
    val_size: Optional[int]
    filter: FilterConfig

    def validate(self) -> None:
        if self.train_size < 0:
            raise ValueError("train_size must be >= 0")
        for name in ("test_log_fraction", "val_log_fraction"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"{name} must be in [0, 1)")
        if not self.test_log_fraction <= self.test_log_fraction_max < 1.0:
            raise ValueError("test_log_fraction_max must be in [test_log_fraction, 1)")
        if self.test_log_fraction + self.val_log_fraction >= 1.0:
            raise ValueError("test_log_fraction + val_log_fraction must be < 1 (train needs logs)")
        for name in ("max_per_type", "test_size", "val_size"):
            value = getattr(self, name)
            if value is not None and value < 0:
                raise ValueError(f"{name} must be >= 0 or null")

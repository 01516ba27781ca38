"""``cache:`` section of params.yaml: the feature builder, the store and the cache stage.

No defaults here: every value and its reason lives in params.yaml.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass


@dataclass(frozen=True)
class ReferenceLineConfig:
    """Route reference lines (PLUTO ``_get_reference_line_feature``).

    Attributes:
        num_points: L, points per line.
        spacing_m: spacing of the output points (PLUTO: every 4th map point, ~1 m).
        max_length_m: DFS depth and the trimmed length ahead of the ego, m.
        max_lanes: most lanes on one DFS path.
        start_radius_m: start lanes are on-route lanes within this distance of the ego.
        start_min_length_m: start lanes shorter than this are skipped.
        start_max_heading_error_rad: start lanes whose heading differs more are skipped.
        prefer_length_ratio: keep only paths longer than this fraction of the longest, if any.
        duplicate_distance_m: a path whose points are all within this of a kept one is dropped.
        max_lines: R cap (most lines kept).
        projection_interval_s: the future projection samples t = k * interval, k = 1..K.
    """

    num_points: int
    spacing_m: float
    max_length_m: float
    max_lanes: int
    start_radius_m: float
    start_min_length_m: float
    start_max_heading_error_rad: float
    prefer_length_ratio: float
    duplicate_distance_m: float
    max_lines: int
    projection_interval_s: float


@dataclass(frozen=True)
class CausalConfig:
    """PLUTO's causal labels.

    Attributes:
        interaction_distance_m: closest future approach below this gives an interaction label.
        free_path_margin_m: free path starts braking distance + margin ahead, ends margin
            before the leader.
        braking_decel_mps2: deceleration that defines the braking distance v^2 / (2 a).
        red_light_lookahead_m: red connectors on the ego path within this arc length count.
    """

    interaction_distance_m: float
    free_path_margin_m: float
    braking_decel_mps2: float
    red_light_lookahead_m: float


@dataclass(frozen=True)
class CostMapConfig:
    """Signed-distance cost map (PLUTO ``cost_maps``).

    Attributes:
        enabled: build it at all.
        size_px: G, pixels per side.
        resolution_m: metres per pixel.
        parked_min_valid_frames: an agent observed at least this many frames ...
        parked_max_displacement_m: ... and moving less than this is carved out as parked.
    """

    enabled: bool
    size_px: int
    resolution_m: float
    parked_min_valid_frames: int
    parked_max_displacement_m: float


@dataclass(frozen=True)
class FeatureConfig:
    """Everything the feature builder, the store and the cache stage read.

    Attributes:
        radius_m: map/agent/static query radius around the ego, m.
        sample_rate_hz: feature frame rate (10 Hz; the logs are 20 Hz).
        history_s / future_s: track window around the current frame.
        max_agents: N, nearest non-ego agents kept.
        points_per_side: P, points per map polygon side.
        min_speed_for_yaw_rate_mps: below this, yaw rate and steering are 0 (PLUTO: 0.2).
        reference_line, causal, cost_map: see their classes.
        split_path: the split stage's Parquet of samples to build.
        splits: which ``split`` values to build (e.g. ['train', 'val', 'test']).
        out_dir: cache folder (shards/, index.parquet, summary.json).
        shard_size: most samples per shard (a log splits into several shards beyond that).
        row_group_size: samples per Parquet row group (the data loader's read unit).
        workers: parallel log processes of the cache stage.
        seed: data-loader shuffle seed.
    """

    radius_m: float
    sample_rate_hz: int
    history_s: float
    future_s: float
    max_agents: int
    points_per_side: int
    min_speed_for_yaw_rate_mps: float
    reference_line: ReferenceLineConfig
    causal: CausalConfig
    cost_map: CostMapConfig
    split_path: str
    splits: tuple[str, ...]
    out_dir: str
    shard_size: int
    row_group_size: int
    workers: int
    seed: int

    @property
    def history_steps(self) -> int:
        """H, history frames before the current one."""
        return int(round(self.history_s * self.sample_rate_hz))

    @property
    def future_steps(self) -> int:
        """F, future frames after the current one."""
        return int(round(self.future_s * self.sample_rate_hz))

    @property
    def num_frames(self) -> int:
        """T = H + 1 + F."""
        return self.history_steps + 1 + self.future_steps

    @property
    def dt_s(self) -> float:
        return 1.0 / self.sample_rate_hz

    @property
    def num_projections(self) -> int:
        """K, future projection samples."""
        return int(round(self.future_s / self.reference_line.projection_interval_s))

    def validate(self) -> None:
        if self.radius_m <= 0 or self.max_agents < 0 or self.points_per_side < 2:
            raise ValueError("radius_m > 0, max_agents >= 0 and points_per_side >= 2 are required")
        if self.sample_rate_hz <= 0 or self.history_steps < 1 or self.future_steps < 1:
            raise ValueError("sample_rate_hz, history_s and future_s must give >= 1 frame each")
        if self.shard_size < 1 or self.row_group_size < 1 or self.workers < 1:
            raise ValueError("shard_size, row_group_size and workers must be >= 1")
        if self.reference_line.num_points < 2 or self.reference_line.spacing_m <= 0:
            raise ValueError("reference_line.num_points >= 2 and spacing_m > 0 are required")
        if self.cost_map.size_px < 1 or self.cost_map.resolution_m <= 0:
            raise ValueError("cost_map.size_px >= 1 and resolution_m > 0 are required")


# where and how the cache stores and serves its samples, not what a sample holds
STORAGE_FIELDS = frozenset({"split_path", "splits", "out_dir", "shard_size", "row_group_size", "workers", "seed"})


def feature_differences(a: FeatureConfig, b: FeatureConfig) -> list[str]:
    """The fields (dotted, nested configs flattened) in which two feature configurations build
    different samples; [] when a model trained on ``a`` can read samples built with ``b``."""

    def flat(d: dict, prefix: str = "") -> dict:
        out = {}
        for k, v in d.items():
            out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
        return out

    fa, fb = flat(dataclasses.asdict(a)), flat(dataclasses.asdict(b))
    return sorted(k for k in fa if k.split(".")[0] not in STORAGE_FIELDS and fa[k] != fb.get(k))

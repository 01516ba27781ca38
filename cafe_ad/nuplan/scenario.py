"""Scenario windows: which frames of a log make up the scenario anchored at a tagged frame.

The devkit (NuPlanScenario / extract_sensor_tokens_as_scenario) takes the lidar_pc timestamp t
of the anchor, start = int(t + offset_s * 1e6), end = int(start + duration_s * 1e6), and keeps
every int(1 / subsample_ratio)-th MergedPointCloud frame with start <= timestamp <= end. The
functions here do the same on the timestamp-sorted arrays of ``LogDB.ego_poses_all()``, for
many anchors at once, and agree with ``LogDB.window_tokens``. With the shipped mapping
([15 s, -3 s], ratio 0.5) and exact 50 ms frame spacing a window has 301 frames in range and
151 after subsampling (150 when the frame times do not fall exactly on start and end).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.constants import US_PER_S


@dataclass(frozen=True)
class ScenarioConfig:
    """``scenario`` section of params.yaml: the devkit's scenario window.

    Attributes:
        duration_s: window length, s.
        offset_s: window start relative to the anchor frame, s (negative = before it).
        subsample_ratio: fraction of the 20 Hz frames kept, in (0, 1]; the step is int(1/ratio).
    """

    duration_s: float
    offset_s: float
    subsample_ratio: float

    def validate(self) -> None:
        if self.duration_s < 0:
            raise ValueError(f"duration_s must be >= 0, got {self.duration_s}")
        if not 0.0 < self.subsample_ratio <= 1.0:
            raise ValueError(f"subsample_ratio must be in (0, 1], got {self.subsample_ratio}")

    @property
    def step(self) -> int:
        """Row step between kept frames, as the devkit computes it."""
        return int(1.0 / self.subsample_ratio)


def load_scenario_config(path: Path = DEFAULT_PARAMS) -> ScenarioConfig:
    """Read the ``scenario`` section of a params file."""
    return load_section(ScenarioConfig, "scenario", path)


def window_bounds(
    timestamps_us: np.ndarray, anchor_us: np.ndarray, cfg: ScenarioConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Row ranges [lo, hi) of the frames inside each anchor's window, before subsampling.

    Args:
        timestamps_us: (T,) int64, frame timestamps sorted ascending (``ego_poses_all().timestamp_us``).
        anchor_us: (A,) int64, anchor frame timestamps.
    Returns:
        lo, hi: (A,) int64 each; window k is ``timestamps_us[lo[k]:hi[k]]``.
    """
    ts = np.asarray(timestamps_us, dtype=np.int64)
    anchor = np.asarray(anchor_us, dtype=np.int64)
    # Same float64 arithmetic and truncation toward zero as the devkit's int(t + offset * 1e6).
    start = np.trunc(anchor.astype(np.float64) + cfg.offset_s * US_PER_S)
    end = np.trunc(start + cfg.duration_s * US_PER_S)
    lo = np.searchsorted(ts, start, side="left").astype(np.int64)
    hi = np.searchsorted(ts, end, side="right").astype(np.int64)
    return lo, np.maximum(hi, lo)


def window_indices(timestamps_us: np.ndarray, anchor_us: int, cfg: ScenarioConfig) -> np.ndarray:
    """(W,) int64 row indices of one anchor's subsampled window into ``timestamps_us``."""
    lo, hi = window_bounds(timestamps_us, np.array([anchor_us]), cfg)
    return np.arange(lo[0], hi[0], cfg.step, dtype=np.int64)


def window_index_matrix(
    timestamps_us: np.ndarray, anchor_us: np.ndarray, cfg: ScenarioConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Subsampled windows of many anchors as a padded matrix.

    Returns:
        index: (A, W) int64 row indices (W = longest window; padding repeats the last valid row,
            or 0 for an empty window). valid: (A, W) bool, False on padding.
    """
    lo, hi = window_bounds(timestamps_us, anchor_us, cfg)
    counts = (hi - lo + cfg.step - 1) // cfg.step  # ceil((hi - lo) / step)
    width = int(counts.max()) if counts.size else 0
    offsets = np.arange(width, dtype=np.int64)[None, :]  # (1, W)
    valid = offsets < counts[:, None]  # (A, W)
    last = lo + np.maximum(counts - 1, 0) * cfg.step
    index = np.where(valid, lo[:, None] + offsets * cfg.step, last[:, None])
    index = np.where(counts[:, None] > 0, index, 0)
    return index, valid


def window_tokens(tokens: np.ndarray, timestamps_us: np.ndarray, anchor_us: int, cfg: ScenarioConfig) -> list[str]:
    """Tokens of one anchor's window, the same list as ``LogDB.window_tokens``."""
    return [str(t) for t in np.asarray(tokens)[window_indices(timestamps_us, anchor_us, cfg)]]

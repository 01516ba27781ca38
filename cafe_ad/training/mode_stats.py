"""The distribution of PLUTO's target modes over a feature-store split.

The planner's classification target is the (reference line r*, longitudinal mode m*) pair of
``assign_modes``: m* = clamp(floor(s / interval), 0, M - 1) with s the expert's arc length along
r* at the end of its future and interval = ``model.reference_line_length_m / model.num_modes``.
When the bins are too wide for the data's speeds most samples share mode 0 and the classifier
learns a standing-still prior, so the training report states the histogram.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import torch

from cafe_ad.features.containers import FeatureBatch
from cafe_ad.features.dataset import ShardedFeatureDataset, collate_samples
from cafe_ad.features.store import FeatureStore
from cafe_ad.model.config import ModelConfig
from cafe_ad.model.decoder import at_least_one_line
from cafe_ad.model.losses import assign_modes, future_state
from cafe_ad.training.metrics import ModeTarget

EGO = 0  # the ego's agent row


@dataclass(frozen=True)
class ModeHistogram:
    """Target-mode counts of a set of samples.

    Attributes:
        counts: (M,) int64, samples whose target mode m* is m.
        without_line: samples without a reference line (no target; left out of L_reg / L_cls).
        mode_interval_m: the bin width, m.
    """

    counts: np.ndarray
    without_line: int
    mode_interval_m: float

    @property
    def samples(self) -> int:
        return int(self.counts.sum()) + self.without_line

    def as_json(self) -> dict:
        """Counts, shares of the samples with a line, and the bin edges (m)."""
        n = max(int(self.counts.sum()), 1)
        return {
            "mode_interval_m": self.mode_interval_m,
            "counts": self.counts.tolist(),
            "shares": [round(float(c) / n, 4) for c in self.counts],
            "without_line": self.without_line,
            "bin_edges_m": [round(self.mode_interval_m * m, 6) for m in range(len(self.counts) + 1)],
        }


def mode_target(batch: FeatureBatch, cfg: ModelConfig) -> ModeTarget:
    """The (r*, m*) target of every sample, as the loss assigns them."""
    _, valid = future_state(batch.agents, cfg.history_frames, cfg.future_steps)
    lines = at_least_one_line(batch.reference_lines)
    return ModeTarget(
        *assign_modes(lines.future_projection, lines.valid_mask, valid[:, EGO], cfg.num_modes, cfg.mode_interval_m)
    )


def target_modes(batch: FeatureBatch, cfg: ModelConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """(B,) int64 target mode m* and (B,) bool "has a reference line", as the loss assigns them."""
    target = mode_target(batch, cfg)
    return target.mode, target.has_line


def target_mode_histogram(
    store: FeatureStore,
    splits: tuple[str, ...],
    cfg: ModelConfig,
    batch_size: int,
    tokens: Optional[frozenset[str]] = None,
) -> ModeHistogram:
    """The histogram over every sample of ``splits`` (of ``tokens`` only, when given; read in store
    order, ``batch_size`` at a time)."""
    counts = np.zeros(cfg.num_modes, dtype=np.int64)
    without = 0
    chunk = []
    samples = iter(ShardedFeatureDataset(store, 0, False, splits=splits, tokens=tokens))
    while True:
        sample = next(samples, None)
        if sample is not None:
            chunk.append(sample)
        if chunk and (sample is None or len(chunk) == batch_size):
            m_star, has_line = target_modes(collate_samples(chunk), cfg)
            counts += np.bincount(m_star[has_line].numpy(), minlength=cfg.num_modes)
            without += int((~has_line).sum())
            chunk = []
        if sample is None:
            return ModeHistogram(counts, without, cfg.mode_interval_m)

"""The target-mode histogram counts every sample once, with the loss's own assignment."""

from __future__ import annotations

import dataclasses

import numpy as np

from cafe_ad.features.dataset import collate_samples
from cafe_ad.features.store import FeatureStore, iter_samples
from cafe_ad.training.mode_stats import target_mode_histogram, target_modes
from tests.support.training import fast_model_config, write_store


def test_histogram_matches_the_per_sample_assignment(tmp_path):
    store: FeatureStore = write_store(tmp_path / "cache", 9, 3)
    cfg = fast_model_config()
    hist = target_mode_histogram(store, ("train",), cfg, batch_size=4)  # 9 = 4 + 4 + 1: a short last batch
    expected = np.zeros(cfg.num_modes, dtype=np.int64)
    without = 0
    for s in (s for s in iter_samples(store) if s.meta.split == "train"):
        m, has = target_modes(collate_samples([s]), cfg)
        if has[0]:
            expected[int(m[0])] += 1
        else:
            without += 1
    assert hist.samples == 9 and hist.without_line == without
    assert np.array_equal(hist.counts, expected)
    doc = hist.as_json()
    assert len(doc["bin_edges_m"]) == cfg.num_modes + 1 and doc["bin_edges_m"][-1] == cfg.reference_line_length_m
    # halving the bin width splits bins: the coarse count of bin k is the fine count of bins 2k, 2k + 1
    # wherever no target is clamped into the last bin
    fine = target_mode_histogram(store, ("train",), dataclasses.replace(cfg, num_modes=2 * cfg.num_modes), 4)
    assert fine.counts.sum() == hist.counts.sum()
    assert np.array_equal(fine.counts[:-2].reshape(-1, 2).sum(1), hist.counts[:-1])

"""The episode schedule: kinds by weight, covering the log, and each kind's min_per_log reached."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cafe_ad.synth.config import load_synth_config
from cafe_ad.synth.episodes import EpisodeKind, kind_configs, required_kinds, schedule

PARAMS = Path(__file__).resolve().parents[2] / "params.yaml"


@pytest.mark.parametrize("seed", range(6))
def test_schedule_covers_the_log_and_holds_the_required_kinds(seed):
    cfg = load_synth_config(PARAMS)
    duration = cfg.log_duration_s
    eps = schedule(cfg.episodes, duration, np.random.default_rng(seed))
    assert eps[0].start_s == 0.0 and eps[-1].end_s == duration
    assert all(a.end_s == pytest.approx(b.start_s) for a, b in zip(eps[:-1], eps[1:]))
    counts = np.bincount([e.kind for e in eps], minlength=len(EpisodeKind))
    need = np.array([c.min_per_log for c in kind_configs(cfg.episodes)])
    assert need.any() and (counts >= need).all(), counts
    assert eps == schedule(cfg.episodes, duration, np.random.default_rng(seed))  # seeded


def test_required_kinds_replace_only_spare_middle_episodes():
    k = EpisodeKind
    kinds = [k.CRUISE, k.URBAN, k.URBAN, k.CONGESTION, k.CRUISE]
    need = np.zeros(len(k), np.int64)
    need[[k.LANE_CHANGE, k.URBAN]] = 1
    out = required_kinds(kinds, need, np.random.default_rng(0))
    assert out[0] == k.CRUISE and out[-1] == k.CRUISE  # first and last kept
    assert out.count(k.LANE_CHANGE) == 1 and out.count(k.URBAN) >= 1
    need[k.WAITING] = 5  # more than fits: as many as there is room for, nothing breaks
    out = required_kinds(kinds, need, np.random.default_rng(0))
    assert out.count(k.URBAN) == 1 and out.count(k.LANE_CHANGE) == 1 and len(out) == len(kinds)

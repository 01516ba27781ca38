"""driving_direction_compliance on constructed backward drives."""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.sim.metrics import compute_metrics
from cafe_ad.sim.metrics.direction import baseline_progress, max_backward_progress
from tests.sim.metric_fixtures import metrics_config, network, scenario, straight_ego


@pytest.fixture(scope="module")
def api():
    return network()


@pytest.mark.parametrize("speed, score", [(7.0, 0.0), (3.0, 0.5), (1.0, 1.0)])
def test_driving_against_traffic(api, speed, score):
    # facing and moving -x in lane 1 for 3 s; the devkit's window sums 11 per-frame deltas (1.1 s)
    ego = straight_ego(45.0, speed, 31, heading=np.pi)
    m = compute_metrics(scenario(ego), api, metrics_config())
    assert m["driving_direction_compliance"].score == score
    assert m["driving_direction_compliance"].details["max_backward_progress_m"] == pytest.approx(1.1 * speed, rel=1e-6)


def test_forward_driving_complies(api):
    m = compute_metrics(scenario(straight_ego(5.0, 10.0, 31)), api, metrics_config())
    assert m["driving_direction_compliance"].score == 1.0


def test_lane_change_resets_progress():
    lanes = ["1", "1", "1", "2", "2", "2", None, "2"]
    arc = np.array([0.0, 1.0, 2.0, 10.0, 11.0, 12.0, 0.0, 14.0])
    # frame 3 changes lane (0) and frame 4 has no start yet (0); the gap keeps the state
    assert baseline_progress(lanes, arc).tolist() == [0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 2.0]
    assert max_backward_progress(np.array([0.0, -1.0, -1.0, 0.5, -3.0]), 2) == pytest.approx(3.5)

"""The ego statistics the devkit reports beside the scores, on constructed drives (hand values)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cafe_ad.sim.metrics import compute_metrics
from tests.nuplan.test_map_api import OX, OY
from tests.sim.metric_fixtures import LANE1_Y, metrics_config, network, scenario, straight_ego

NAMES = ("ego_mean_speed", "ego_lat_jerk", "ego_expert_l2_error", "ego_expert_l2_error_with_yaw")


@pytest.fixture(scope="module")
def api():
    return network()


def test_mean_speed_and_expert_errors(api):
    """5 m/s for 20 frames; the expert drives 1 m to the left with a heading 0.1 rad off:
    l2 error 1 m everywhere, with yaw 1 + 2.5 x 0.1 = 1.25 m (heading_diff_weight 2.5)."""
    ego = straight_ego(10.0, 5.0, 20)
    expert = ego.center_xy - [OX, OY] + [0.0, 1.0]
    v = compute_metrics(scenario(ego, expert_xy=expert, expert_heading=np.full(20, 0.1)), api, metrics_config(), NAMES)
    assert v["ego_mean_speed"].details["mean"] == pytest.approx(5.0) and v["ego_mean_speed"].score is None
    assert v["ego_expert_l2_error"].details == pytest.approx({"max": 1.0, "mean": 1.0, "p90": 1.0})
    assert v["ego_expert_l2_error_with_yaw"].details == pytest.approx({"max": 1.25, "mean": 1.25, "p90": 1.25})


def test_expert_one_frame_longer_than_the_ego(api):
    """The history has one frame fewer than the expert: the first T expert frames are compared."""
    ego = straight_ego(10.0, 5.0, 20)
    expert = np.vstack([ego.center_xy - [OX, OY], [[1e3, 1e3]]])
    v = compute_metrics(scenario(ego, expert_xy=expert, expert_heading=np.zeros(21)), api, metrics_config(), NAMES)
    assert v["ego_expert_l2_error"].details["max"] == pytest.approx(0.0, abs=1e-9)


def test_lateral_jerk_of_a_linear_lateral_acceleration(api):
    """a_y = 0.5 t over 40 frames: the savgol filter (8, poly 2) and its derivative (15, poly 2)
    keep a line, so the jerk is 0.5 m/s³ wherever the windows fit (the devkit's even window 8
    shifts the filtered line by half a frame, not its slope); the 'interp' edges tilt it
    symmetrically, so the mean stays 0.5."""
    from cafe_ad.sim.metrics.comfort import lateral_jerk

    ego = straight_ego(10.0, 5.0, 40, y=LANE1_Y)
    ego = dataclasses.replace(ego, center_ay=0.5 * ego.time_s)
    cfg = metrics_config()
    np.testing.assert_allclose(lateral_jerk(ego, cfg.comfort)[11:29], 0.5, atol=1e-6)
    v = compute_metrics(scenario(ego), api, cfg, NAMES)
    assert v["ego_lat_jerk"].details["mean"] == pytest.approx(0.5, abs=1e-6)
    assert v["ego_lat_jerk"].details["max"] + v["ego_lat_jerk"].details["min"] == pytest.approx(1.0, abs=1e-6)

"""drivable_area_compliance: the 0.3 m tolerance on constructed corner offsets."""

from __future__ import annotations

import pytest

from cafe_ad.sim.metrics import compute_metrics
from tests.sim.metric_fixtures import metrics_config, network, scenario, straight_ego


@pytest.fixture(scope="module")
def api():
    return network()


@pytest.mark.parametrize("outside_m, score", [(0.0, 1.0), (0.2, 1.0), (0.5, 0.0)])
def test_corner_outside_the_road(api, outside_m, score):
    # ego in lane 2 (y 0..3.5), its right corners outside_m below the road edge y = 0
    ego = straight_ego(10.0, 5.0, 5, y=2.297 / 2 - outside_m)
    m = compute_metrics(scenario(ego), api, metrics_config())
    assert m["drivable_area_compliance"].score == score


def test_carpark_counts_as_drivable(api):
    ego = straight_ego(5.0 - 1.461, 0.0, 6, y=25.0)  # inside the car park (0..10, 20..30), no lane
    m = compute_metrics(scenario(ego), api, metrics_config())
    assert m["drivable_area_compliance"].score == 1.0

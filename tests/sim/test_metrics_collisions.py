"""no_ego_at_fault_collisions: classification, fault, counting and score."""

from __future__ import annotations

import numpy as np
import pytest

from cafe_ad.sim.metrics import compute_metrics
from cafe_ad.sim.metrics.collisions import CollisionType, collision_score
from tests.sim.metric_fixtures import (
    CAR_LEN,
    CONE,
    LANE1_Y,
    PED,
    VEHICLE,
    W,
    metrics_config,
    network,
    scenario,
    straight_ego,
    tracks,
)

EGO_HALF = 5.176 / 2


@pytest.fixture(scope="module")
def api():
    return network()


@pytest.fixture(scope="module")
def cfg():
    return metrics_config()


def _run(api, cfg, ego, rows):
    from cafe_ad.sim.metrics.context import MetricContext

    ctx = MetricContext(scenario(ego, tracks(rows)), api, cfg)
    return ctx.collisions, compute_metrics(ctx.trace, api, cfg)


def test_collision_type_numbers_are_the_devkits():
    """devkit collision_utils.CollisionType: STOPPED_EGO 0, STOPPED_TRACK 1, ACTIVE_FRONT 2,
    ACTIVE_REAR 3, ACTIVE_LATERAL 4."""
    assert {t.name: int(t) for t in CollisionType} == {
        "STOPPED_EGO": 0,
        "STOPPED_TRACK": 1,
        "ACTIVE_FRONT": 2,
        "ACTIVE_REAR": 3,
        "ACTIVE_LATERAL": 4,
    }


def test_rear_end_by_other_car_is_not_at_fault(api, cfg):
    ego = straight_ego(10.0, 5.0, 10)
    # a faster car whose front overlaps the ego's rear bumper at frame 3
    x_ego3 = 10.0 + 5.0 * 0.3
    rows = [(3, "a", VEHICLE, x_ego3 - EGO_HALF - CAR_LEN / 2 + 0.3, LANE1_Y, 0.0, 10.0)]
    col, m = _run(api, cfg, ego, rows)
    assert col.kind.tolist() == [CollisionType.ACTIVE_REAR] == [3]
    assert not col.at_fault.any()
    assert m["no_ego_at_fault_collisions"].score == 1.0
    assert m["ego_collisions"].details["n_active_rear"] == 1.0


def test_driving_into_stopped_car_is_at_fault(api, cfg):
    ego = straight_ego(10.0, 5.0, 10)
    rows = [(k, "b", VEHICLE, 10.0 + 5.0 * 0.9 + EGO_HALF + CAR_LEN / 2 - 0.2, LANE1_Y, 0.0, 0.0) for k in range(10)]
    col, m = _run(api, cfg, ego, rows)
    assert col.kind.tolist() == [CollisionType.STOPPED_TRACK]
    assert col.frame.tolist() == [9]  # first contact only
    assert m["no_ego_at_fault_collisions"].score == 0.0
    assert m["time_to_collision_within_bound"].score == 0.0  # an at-fault collision forces TTC 0


@pytest.mark.parametrize("ego_y, at_fault", [(W, True), (LANE1_Y, False)])
def test_lateral_contact_depends_on_straddling(api, cfg, ego_y, at_fault):
    ego = straight_ego(10.0, 5.0, 6, y=ego_y)
    # a car alongside (same x, same speed) touching the ego's left side at frame 2
    x2 = 10.0 + 5.0 * 0.2
    rows = [(2, "c", VEHICLE, x2, ego_y + 2.297 / 2 + 1.9 / 2 - 0.1, 0.0, 5.0)]
    col, m = _run(api, cfg, ego, rows)
    assert col.kind.tolist() == [CollisionType.ACTIVE_LATERAL]
    assert col.at_fault.tolist() == [at_fault]
    assert m["no_ego_at_fault_collisions"].score == (0.0 if at_fault else 1.0)


def test_stopped_ego_is_never_at_fault(api, cfg):
    ego = straight_ego(10.0, 0.0, 5)
    rows = [(1, "d", VEHICLE, 10.0 + EGO_HALF + CAR_LEN / 2 - 0.3, LANE1_Y, np.pi, 3.0)]
    col, m = _run(api, cfg, ego, rows)
    assert col.kind.tolist() == [CollisionType.STOPPED_EGO]
    assert m["no_ego_at_fault_collisions"].score == 1.0


def test_score_by_group(api, cfg):
    c = cfg.collisions
    assert collision_score(1, 0, 0, c) == 0.0
    assert collision_score(0, 0, 1, c) == 0.5
    assert collision_score(0, 0, 2, c) == 0.0
    assert collision_score(0, 0, 0, c) == 1.0
    ego = straight_ego(10.0, 5.0, 10)
    front = lambda k: 10.0 + 5.0 * k / 10 + EGO_HALF  # noqa: E731  ego front bumper at frame k
    one_cone = [(5, "k1", CONE, front(5) + 0.1, LANE1_Y, 0.0, 0.0, 0.4, 0.4)]
    two_cones = one_cone + [(7, "k2", CONE, front(7) + 0.1, LANE1_Y + 0.5, 0.0, 0.0, 0.4, 0.4)]
    ped = [(4, "p", PED, front(4) + 0.2, LANE1_Y, np.pi / 2, 1.0, 0.6, 0.6)]
    for rows, expected in ((one_cone, 0.5), (two_cones, 0.0), (ped, 0.0)):
        _, m = _run(api, cfg, ego, rows)
        assert m["no_ego_at_fault_collisions"].score == expected

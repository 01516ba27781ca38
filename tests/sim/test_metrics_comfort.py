"""ego_is_comfortable bounds, the geometry kernel against shapely, and determinism."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.geometry import centred_box_corners, polygons_overlap
from cafe_ad.sim.metrics import compute_metrics
from cafe_ad.sim.metrics.comfort import comfort_signals, within_bounds
from tests.sim.metric_fixtures import DT_US, ego_trace, metrics_config, network, scenario, straight_ego


def _accel_profile(accel: np.ndarray):
    t = np.arange(len(accel)) * DT_US / 1e6
    v = 8.0 + np.concatenate([[0.0], np.cumsum(accel[:-1]) * 0.1])
    x = 2.0 + np.concatenate([[0.0], np.cumsum(v[:-1]) * 0.1])
    return ego_trace(x, np.full_like(t, 5.25), 0.0, v, ax=accel)


def test_gentle_drive_is_comfortable():
    cfg = metrics_config()
    accel = 1.0 * np.sin(np.linspace(0, 2 * np.pi, 150))  # |jerk| <= ~0.4 m/s^3
    ok = within_bounds(comfort_signals(_accel_profile(accel), cfg.comfort), cfg.comfort)
    assert all(ok.values())
    m = compute_metrics(scenario(_accel_profile(accel)), network(), cfg)
    assert m["ego_is_comfortable"].score == 1.0


def test_sustained_lon_jerk_is_uncomfortable():
    cfg = metrics_config()
    # acceleration ramps at 5 m/s^3 from -3.9 to +2.2 m/s^2, inside the accel bounds
    ramp = np.clip(-3.9 + 5.0 * (np.arange(150) * 0.1 - 5.0), -3.9, 2.2)
    s = comfort_signals(_accel_profile(ramp), cfg.comfort)
    ok = within_bounds(s, cfg.comfort)
    assert not ok["lon_jerk"]
    assert ok["lon_accel"] and ok["jerk"] and ok["yaw_rate"]
    assert np.max(np.abs(s.lon_jerk)) > cfg.comfort.max_abs_lon_jerk
    assert compute_metrics(scenario(_accel_profile(ramp)), network(), cfg)["ego_is_comfortable"].score == 0.0


def test_same_inputs_same_scores():
    api, cfg = network(), metrics_config()
    trace = scenario(straight_ego(5.0, 9.0, 40))
    a, b = compute_metrics(trace, api, cfg), compute_metrics(trace, api, cfg)
    assert a == b


box = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-np.pi, np.pi), st.floats(0.2, 6), st.floats(0.2, 3))


@settings(max_examples=200, deadline=None)
@given(box, box)
def test_overlap_matches_shapely(a, b):
    ca, cb = centred_box_corners(*a), centred_box_corners(*b)
    expected = shapely.Polygon(ca).intersects(shapely.Polygon(cb))
    distance = shapely.Polygon(ca).distance(shapely.Polygon(cb))
    if distance > 1e-9 or shapely.Polygon(ca).intersection(shapely.Polygon(cb)).area > 1e-9:
        assert bool(polygons_overlap(ca, cb)) == expected

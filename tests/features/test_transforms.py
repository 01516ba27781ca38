"""Frame transforms, heading wrap, resampling and projection (float64 geometry)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.features.transforms import (
    global_to_local,
    local_to_global,
    polyline_arclength,
    project_to_polyline,
    ragged_resample,
    resample_polyline,
    wrap_angle,
)

coord = st.floats(-1e6, 1e6, allow_nan=False)
angle = st.floats(-20.0, 20.0, allow_nan=False)


@given(x=coord, y=coord, yaw=angle, dist=st.floats(0.0, 200.0))
def test_point_straight_ahead_is_on_the_x_axis(x, y, yaw, dist):
    ahead = np.array([x + dist * np.cos(yaw), y + dist * np.sin(yaw)])
    local = global_to_local(ahead, np.array([x, y]), yaw)
    np.testing.assert_allclose(local, [dist, 0.0], atol=1e-6)


@given(x=coord, y=coord, yaw=angle, px=coord, py=coord)
def test_local_global_roundtrip(x, y, yaw, px, py):
    p = np.array([px, py])
    back = local_to_global(global_to_local(p, np.array([x, y]), yaw), np.array([x, y]), yaw)
    np.testing.assert_allclose(back, p, atol=1e-6)


@given(a=st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a):
    w = float(wrap_angle(a))
    assert -np.pi <= w < np.pi
    assert np.isclose(np.cos(w), np.cos(a), atol=1e-6) and np.isclose(np.sin(w), np.sin(a), atol=1e-6)


def test_wrap_angle_pi_maps_to_minus_pi():
    assert float(wrap_angle(np.pi)) == -np.pi


@settings(max_examples=50)
@given(n=st.integers(2, 30), num=st.integers(2, 40), seed=st.integers(0, 1000))
def test_resample_is_even_in_arclength_and_keeps_ends(n, num, seed):
    rng = np.random.default_rng(seed)
    pts = np.cumsum(rng.uniform(0.5, 3.0, (n, 2)), axis=0)  # strictly progressing polyline
    out = resample_polyline(pts, num)
    np.testing.assert_allclose(out[0], pts[0])
    np.testing.assert_allclose(out[-1], pts[-1])
    # every output point lies on the input polyline at the expected arc length
    total = polyline_arclength(pts)[-1]
    arc, lat = project_to_polyline(pts[None], np.ones((1, n), bool), out)
    np.testing.assert_allclose(lat[0], 0.0, atol=1e-6)
    np.testing.assert_allclose(arc[0], np.linspace(0, total, num), atol=1e-6)


def test_ragged_resample_keeps_polylines_apart():
    a = np.array([[0.0, 0.0], [10.0, 0.0]])
    b = np.array([[100.0, 100.0]])  # a single vertex is repeated
    c = np.array([[0.0, 5.0], [0.0, 6.0], [0.0, 9.0]])
    out = ragged_resample(np.concatenate([a, b, c]), np.array([0, 2, 3, 6]), 5)
    np.testing.assert_allclose(out[0, :, 0], [0, 2.5, 5, 7.5, 10])
    np.testing.assert_allclose(out[1], np.tile([100.0, 100.0], (5, 1)))
    np.testing.assert_allclose(out[2, :, 1], [5, 6, 7, 8, 9])


def test_projection_sign_left_positive():
    line = np.array([[[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]]])
    arc, lat = project_to_polyline(line, np.ones((1, 3), bool), np.array([[5.0, 2.0], [15.0, -1.0]]))
    np.testing.assert_allclose(arc[0], [5.0, 15.0])
    np.testing.assert_allclose(lat[0], [2.0, -1.0])

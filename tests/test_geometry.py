"""cafe_ad.geometry: the one home of angles, ego frames, box corners and the overlap test."""

from __future__ import annotations

import numpy as np
import shapely
import torch

from cafe_ad.geometry import (
    Corner,
    box_corners,
    boxes_overlap,
    centred_box_corners,
    corner_polygons,
    polygons_overlap,
    to_ego_frame,
    wrap_angle,
)


def test_wrap_angle_range_and_torch_agrees_with_numpy():
    a = np.linspace(-20.0, 20.0, 2001)
    w = wrap_angle(a)
    assert w.dtype == np.float64 and np.all(w >= -np.pi) and np.all(w < np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    assert wrap_angle(np.pi) == -np.pi
    t = wrap_angle(torch.tensor(a))
    assert isinstance(t, torch.Tensor) and np.array_equal(t.numpy(), w)


def test_to_ego_frame_puts_a_point_ahead_and_left():
    lon, lat = to_ego_frame(np.array([10.0, 10.0]), np.array([22.0, 20.0]), 10.0, 20.0, np.pi / 2)
    np.testing.assert_allclose(lon, [2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(lat, [0.0, 0.0], atol=1e-12)
    lon, lat = to_ego_frame(1.0, 0.0, 0.0, 0.0, 0.0)
    assert (lon, lat) == (1.0, 0.0)


def test_corners_are_a_counter_clockwise_ring_in_devkit_order():
    c = box_corners(0.0, 0.0, 0.0, 3.0, 1.0, 0.5)
    assert c[Corner.FRONT_LEFT].tolist() == [3.0, 0.5] and c[Corner.REAR_LEFT].tolist() == [-1.0, 0.5]
    assert c[Corner.REAR_RIGHT].tolist() == [-1.0, -0.5] and c[Corner.FRONT_RIGHT].tolist() == [3.0, -0.5]
    poly = corner_polygons(c)
    assert poly.is_valid and shapely.is_ccw(poly.exterior) and poly.area == 4.0 * 1.0


def test_centred_corners_are_the_reference_point_corners_with_half_lengths():
    rng = np.random.default_rng(0)
    x, y, h, length, width = rng.normal(size=(5, 50))
    assert np.array_equal(
        centred_box_corners(x, y, h, length, width), box_corners(x, y, h, length / 2, length / 2, width / 2)
    )


def _boxes(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random boxes, a third of them axis-aligned on a 1 m grid (edge and corner contacts)."""
    x, y, h = rng.normal(0, 3, (3, n))
    length, width = rng.uniform(0.1, 6, n), rng.uniform(0.1, 3, n)
    grid = rng.random(n) < 0.3
    h[grid], x[grid], y[grid] = 0.0, np.round(x[grid]), np.round(y[grid])
    length[grid], width[grid] = np.round(length[grid]) + 1, np.round(width[grid]) + 1
    return centred_box_corners(x, y, h, length, width)


def test_boxes_overlap_is_polygons_overlap_touching_included():
    rng = np.random.default_rng(1)
    a, b = _boxes(rng, 20_000), _boxes(rng, 20_000)
    full = polygons_overlap(a, b)
    assert np.array_equal(boxes_overlap(a, b), full)
    clear = np.array(
        [
            shapely.distance(p, q) > 1e-9 or shapely.intersection(p, q).area > 1e-9
            for p, q in zip(corner_polygons(a), corner_polygons(b))
        ]
    )
    assert np.array_equal(full[clear], shapely.intersects(corner_polygons(a), corner_polygons(b))[clear])


def test_corner_contact_counts_as_overlap():
    a = centred_box_corners(0.0, 0.0, 0.0, 2.0, 2.0)
    b = centred_box_corners(2.0, 2.0, 0.0, 2.0, 2.0)  # shares the corner (1, 1)
    c = centred_box_corners(2.0, 2.0 + 1e-6, 0.0, 2.0, 2.0)
    assert boxes_overlap(a, b) and polygons_overlap(a, b) and not boxes_overlap(a, c)


def test_segment_against_box():
    box = centred_box_corners(0.0, 0.0, 0.3, 4.0, 2.0)
    crossing = np.array([[-5.0, 0.0], [5.0, 0.0]])
    apart = np.array([[-5.0, 3.0], [5.0, 3.0]])
    assert polygons_overlap(crossing, box) and boxes_overlap(crossing, box)
    assert not polygons_overlap(apart, box) and not boxes_overlap(apart, box)

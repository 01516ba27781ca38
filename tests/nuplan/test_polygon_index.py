"""PolygonIndex answers exactly what shapely's ``intersects`` answers, edges included."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import affinity

from cafe_ad.nuplan.polygon_index import PolygonIndex

coord = st.floats(-50.0, 50.0, allow_nan=False)


def _brute(geoms: list, xy: np.ndarray) -> set[tuple[int, int]]:
    pts = shapely.points(xy)
    return {(i, j) for i in range(len(pts)) for j in range(len(geoms)) if shapely.intersects(pts[i], geoms[j])}


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(coord, coord, st.floats(0.5, 30.0), st.floats(0.5, 30.0), st.floats(0, 3.1)), min_size=0, max_size=6
    ),
    st.lists(st.tuples(coord, coord), min_size=0, max_size=40),
)
def test_pairs_match_brute_force(boxes: list, points: list) -> None:
    geoms = [
        affinity.rotate(shapely.box(x, y, x + w, y + h), a, origin="centroid", use_radians=True)
        for x, y, w, h, a in boxes
    ]
    xy = np.array(points, dtype=np.float64).reshape(-1, 2)
    q, g = PolygonIndex(geoms).pairs(xy)
    assert set(zip(q.tolist(), g.tolist())) == _brute(geoms, xy)
    assert np.all(np.diff(q) >= 0)  # sorted by point, then geometry
    cov = PolygonIndex(geoms).covered(xy)
    assert cov.tolist() == [any(i == k for k, _ in _brute(geoms, xy)) for i in range(len(xy))]


def test_vertices_and_edges_count_as_inside() -> None:
    index = PolygonIndex([shapely.box(0, 0, 10, 10), shapely.box(10, 0, 20, 10)])
    q, g = index.pairs(np.array([[10.0, 5.0], [0.0, 0.0], [5.0, 5.0], [30.0, 5.0]]))
    assert list(zip(q.tolist(), g.tolist())) == [(0, 0), (0, 1), (1, 0), (2, 0)]


def test_empty_index_and_empty_query() -> None:
    assert PolygonIndex([]).covered(np.array([[1.0, 2.0]])).tolist() == [False]
    q, g = PolygonIndex([shapely.box(0, 0, 1, 1)]).pairs(np.zeros((0, 2)))
    assert q.shape == g.shape == (0,)

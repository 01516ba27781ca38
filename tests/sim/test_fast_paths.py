"""The planners' and the reactive observation's fast paths equal the literal computations they
replaced (kept below as references), on random inputs. Exact (``array_equal``) unless a
tolerance is stated: the savgol operator differs by summation order only (asserted 1e-10)."""

from __future__ import annotations

from collections import deque
from types import SimpleNamespace

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import savgol_filter

from cafe_ad.geometry import box_corners, corner_polygons
from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.sim.idm_path import Path2D, _close
from cafe_ad.sim.planner import SimulationIteration
from cafe_ad.sim.planners.boxes import box_polygon
from cafe_ad.sim.planners.idm import _touches_any
from cafe_ad.sim.planners.path import PathArray
from cafe_ad.sim.planners.pdm.comfort import _savgol
from cafe_ad.sim.planners.pdm.map_index import DrivableIndex
from cafe_ad.sim.planners.pdm.proposals import LeadIndex, _PathStack, ego_boxes, find_leads
from cafe_ad.sim.planners.pdm.scorer import N_CORNERS, ego_areas
from cafe_ad.sim.simulator import HistoryBuffer
from cafe_ad.sim.state import EgoStateArray
from tests.sim.planner_world import world_api
from tests.support.feature_world import OX, OY

seeds = st.integers(0, 2**16)


def _random_path(rng, n: int) -> PathArray:
    return PathArray.from_points(np.cumsum(rng.normal(size=(n, 2)) * 5.0, axis=0))


# -- paths ------------------------------------------------------------------------------------
def ref_interpolate(path: PathArray, progress):
    p = np.clip(np.asarray(progress, dtype=np.float64), 0.0, path.length)
    seg = np.clip(np.searchsorted(path.s, p, side="right") - 1, 0, len(path.s) - 2)
    t = (p - path.s[seg]) / (path.s[seg + 1] - path.s[seg])
    xy = path.xy[seg] + t[..., None] * (path.xy[seg + 1] - path.xy[seg])
    return xy[..., 0], xy[..., 1], path.heading[seg]


@settings(max_examples=30, deadline=None)
@given(seed=seeds, shape=st.sampled_from([(1,), (15,), (15, 41)]))
def test_path_interpolation_and_stack_equal_reference(seed, shape):
    rng = np.random.default_rng(seed)
    paths = tuple(_random_path(rng, n) for n in rng.integers(2, 40, 3))
    path_index = rng.integers(0, 3, shape[0])
    progress = rng.uniform(-5.0, 1.1 * max(p.length for p in paths), shape)
    for r in range(min(3, shape[0])):  # exactly on a vertex: first, last, inner
        progress[r] = paths[path_index[r]].s[[0, -1, 1][r]]
    for q in (progress, float(progress.reshape(-1)[0])):  # arrays and a scalar
        for got, exp in zip(paths[0].interpolate(q), ref_interpolate(paths[0], q)):
            assert np.array_equal(got, exp) and np.shape(got) == np.shape(exp)
    stacked = _PathStack.of(paths).poses(path_index, progress)
    for r in range(shape[0]):
        for got, exp in zip(stacked, ref_interpolate(paths[path_index[r]], progress[r])):
            assert np.array_equal(got[r], exp)


@settings(max_examples=30, deadline=None)
@given(seed=seeds, n=st.integers(1, 30))
def test_path2d_pose_is_numpy_interp(seed, n):
    rng = np.random.default_rng(seed)
    path = Path2D(np.cumsum(rng.normal(size=(n, 2)) * 5.0, axis=0))
    for q in np.r_[rng.uniform(-3.0, path.length + 3.0, 30), path.s]:
        s = path.clamp(q)
        expect = tuple(float(np.interp(s, path.s, col)) for col in (path.xy[:, 0], path.xy[:, 1], path.heading))
        assert path.pose_at(q) == expect


@settings(max_examples=50, deadline=None)
@given(
    a=st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)), d=st.tuples(st.floats(-1e-3, 1e-3), st.floats(-1e-3, 1e-3))
)
def test_close_is_allclose(a, d):
    a = np.array(a)
    for b in (a + np.array(d), a + np.array(d) * 1e-5, a.copy()):
        assert _close(a, b) == bool(np.allclose(a, b))


# -- boxes and lead search --------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(seed=seeds)
def test_box_polygon_equals_box_corners(seed):
    rng = np.random.default_rng(seed)
    x, y, h = rng.uniform(-1e5, 1e5), rng.uniform(-1e5, 1e5), rng.uniform(-4.0, 4.0)
    half_l, half_w = rng.uniform(0.1, 10.0, 2)
    expect = corner_polygons(box_corners(x, y, h, half_l, half_l, half_w))
    assert np.array_equal(
        shapely.get_coordinates(box_polygon(x, y, h, half_l, half_w)), shapely.get_coordinates(expect)
    )


@settings(max_examples=30, deadline=None)
@given(seed=seeds)
def test_touches_any_equals_union_intersects(seed):
    rng = np.random.default_rng(seed)
    corridor = _random_path(rng, 6).corridor(0.0, 30.0, PACIFICA.half_width)
    footprint = box_polygon(0.0, 0.0, rng.uniform(-3, 3), 0.5 * PACIFICA.length, PACIFICA.half_width)
    objects = corner_polygons(box_corners(*rng.uniform(-30, 30, (2, 60)), rng.uniform(-3, 3, 60), 2.0, 2.0, 1.0))
    expect = shapely.intersects(shapely.union(corridor, footprint), objects)
    assert np.array_equal(_touches_any((corridor, footprint), objects), expect)


def ref_find_leads(index, path_index, progress, x, y, heading, map_idx, free_gap):
    gap, lead_v = free_gap.copy(), np.zeros_like(progress)
    rows, objs = [], []
    for p in range(len(progress)):
        m, o, s = index.hits[path_index[p]]
        ahead = (m == map_idx) & (s > progress[p])
        rows.append(np.full(int(ahead.sum()), p))
        objs.append(o[ahead])
    rows, objs = np.concatenate(rows).astype(np.int64), np.concatenate(objs).astype(np.int64)
    if len(rows) == 0:
        return gap, lead_v
    dist = shapely.distance(ego_boxes(x[rows], y[rows], heading[rows]), index.polygons[objs])
    order = np.lexsort((dist, rows))
    first = order[np.r_[True, rows[order][1:] != rows[order][:-1]]]
    r, j = rows[first], objs[first]
    gap[r] = dist[first]
    h = heading[r]
    lead_v[r] = index.speed_xy[j, 0] * np.cos(h) + index.speed_xy[j, 1] * np.sin(h)
    return gap, lead_v


@settings(max_examples=40, deadline=None)
@given(seed=seeds, n_hits=st.integers(0, 30))
def test_find_leads_equals_per_proposal_loop(seed, n_hits):
    rng = np.random.default_rng(seed)
    n_obj, n_maps, P = 12, 5, 15
    polygons = corner_polygons(box_corners(*rng.uniform(0, 60, (2, n_obj)), rng.uniform(-3, 3, n_obj), 2.0, 2.0, 1.0))
    hits = tuple(
        (rng.integers(0, n_maps, n_hits), rng.integers(0, n_obj, n_hits), rng.uniform(0, 60, n_hits)) for _ in range(3)
    )
    index = LeadIndex(polygons, rng.normal(size=(n_obj, 2)), hits)
    path_index = np.repeat(np.arange(3), 5)
    progress = rng.uniform(0, 40, P)
    x, y, h = rng.uniform(0, 60, P), rng.uniform(0, 60, P), rng.uniform(-3, 3, P)
    free = rng.uniform(50, 100, P)
    for m in range(n_maps):
        got = find_leads(index, path_index, progress, x, y, h, m, free)
        expect = ref_find_leads(index, path_index, progress, x, y, h, m, free)
        assert np.array_equal(got[0], expect[0]) and np.array_equal(got[1], expect[1])


# -- scorer -----------------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(seed=seeds, window=st.sampled_from([3, 5, 8, 15, 41, 60]), order=st.integers(1, 3), deriv=st.integers(0, 2))
def test_savgol_operator_equals_scipy(seed, window, order, deriv):
    x = np.random.default_rng(seed).normal(size=(15, 41)) * 3.0
    w = min(window, 41)
    if w <= order:
        return
    expect = savgol_filter(x, w, order, deriv=deriv, delta=0.1, axis=-1)
    np.testing.assert_allclose(
        _savgol(x, window, order, deriv, 0.1), expect, rtol=0, atol=1e-10 * max(1.0, np.abs(expect).max())
    )


def _ref_multiple_lanes(corners, center, index):
    """The scorer's in-multiple-lanes flag as first written (``np.unique(axis=0)`` on the pairs)."""
    P, T = center.shape[:2]
    hits = index.hits(np.concatenate([corners, center[:, :, None]], axis=2).reshape(-1, 2))
    frame, which, poly = hits.point // (N_CORNERS + 1), hits.point % (N_CORNERS + 1), hits.polygon
    n, is_corner = P * T, which < N_CORNERS
    pairs, counts = np.unique(np.stack([frame[is_corner], poly[is_corner]], axis=1), axis=0, return_counts=True)
    n_polys = np.bincount(pairs[:, 0], minlength=n) if len(pairs) else np.zeros(n, int)
    single = np.zeros(n, dtype=bool)
    if len(pairs):
        single[pairs[counts == N_CORNERS, 0]] = True
    return ((n_polys > 1) & ~single).reshape(P, T)


def test_ego_areas_multiple_lanes_equals_pairwise_unique():
    index = DrivableIndex(world_api())
    rng = np.random.default_rng(0)
    P, T = 6, 41
    rear = np.stack([OX + rng.uniform(-20, 200, (P, T)), OY + rng.uniform(-5, 12, (P, T))], axis=-1)
    heading = rng.uniform(-0.6, 0.6, (P, T))
    states = EgoStateArray.build(0, rear[..., 0], rear[..., 1], heading, 5.0)
    corners = states.corners()
    cx, cy, _ = states.center()
    center = np.stack([cx, cy], axis=-1)
    areas = ego_areas(corners, center, rear, index, np.ones(len(index.ids), dtype=bool))
    expect = _ref_multiple_lanes(corners, center, index)
    assert expect.any() and (~expect).any()  # the sample covers both cases
    assert np.array_equal(areas.multiple_lanes, expect)


# -- history buffer ---------------------------------------------------------------------------
def test_history_buffer_equals_full_concatenation():
    past = EgoStateArray.build(np.arange(5) * 100_000, np.arange(5.0), 0.0, 0.0, 1.0)
    scenario = SimpleNamespace(past_ego=past, past_observations=[None] * 5, buffer_size=8)
    buffer = HistoryBuffer(scenario)
    reference: deque = deque((past[i] for i in range(5)), maxlen=8)
    for k in range(12):
        got = buffer.planner_input(SimulationIteration(k, 0), None).ego_history
        expect = EgoStateArray.concat(list(reference))
        for f in EgoStateArray.__dataclass_fields__:
            assert (
                np.array_equal(getattr(got, f), getattr(expect, f))
                and getattr(got, f).dtype == getattr(expect, f).dtype
            )
        state = EgoStateArray.build((5 + k) * 100_000, 5.0 + k, 0.1 * k, 0.0, 1.0 + k)
        buffer.append(state, None)
        reference.append(state)

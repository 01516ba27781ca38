"""Vectorized oriented-box geometry for the scorers: overlap tests without shapely.

Boxes are (..., 4, 2) corner arrays in ``cafe_ad.sim.state.Corner`` order (FL, FR, RL, RR). A
front edge is the degenerate box (FL, FR, FR, FL). Overlap uses the separating-axis theorem on
the two boxes' edge directions; touching counts as overlapping (shapely ``intersects``).
"""

from __future__ import annotations

import numpy as np
import shapely

from cafe_ad.sim.state import Corner

# footprint ring order (counter-clockwise), as ``cafe_ad.sim.state.corner_polygons``
_RING = (Corner.FRONT_LEFT, Corner.REAR_LEFT, Corner.REAR_RIGHT, Corner.FRONT_RIGHT)
_LON = {Corner.FRONT_LEFT: 1.0, Corner.FRONT_RIGHT: 1.0, Corner.REAR_LEFT: -1.0, Corner.REAR_RIGHT: -1.0}
_LAT = {Corner.FRONT_LEFT: 1.0, Corner.FRONT_RIGHT: -1.0, Corner.REAR_LEFT: 1.0, Corner.REAR_RIGHT: -1.0}


def _axes(corners: np.ndarray) -> np.ndarray:
    """(..., 2, 2) unit axes of each box: along FL->FR (lateral) and its perpendicular."""
    d = corners[..., Corner.FRONT_RIGHT, :] - corners[..., Corner.FRONT_LEFT, :]
    n = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])[..., None]
    u = d / np.where(n > 0, n, 1.0)
    return np.stack([u, np.stack([-u[..., 1], u[..., 0]], axis=-1)], axis=-2)


def _max4(a: np.ndarray) -> np.ndarray:
    """Max over a last axis of length 4 (elementwise on slices: numpy's reductions over short
    axes are many times slower at these sizes)."""
    return np.maximum(np.maximum(a[..., 0], a[..., 1]), np.maximum(a[..., 2], a[..., 3]))


def _min4(a: np.ndarray) -> np.ndarray:
    return np.minimum(np.minimum(a[..., 0], a[..., 1]), np.minimum(a[..., 2], a[..., 3]))


def _bounding_circles(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 2) centres and (...) radii of circles that contain each box (or segment)."""
    x, y = corners[..., 0], corners[..., 1]  # (..., 4)
    cx = 0.25 * (x[..., 0] + x[..., 1] + x[..., 2] + x[..., 3])
    cy = 0.25 * (y[..., 0] + y[..., 1] + y[..., 2] + y[..., 3])
    dx, dy = x - cx[..., None], y - cy[..., None]
    return np.stack([cx, cy], axis=-1), np.sqrt(_max4(dx * dx + dy * dy))


def _separating_axis_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M,) bool for (M, 4, 2) box pairs: no axis of either box separates them."""
    axes = np.concatenate([_axes(a), _axes(b)], axis=-2)  # (M, 4 axes, 2)
    pa = axes @ np.swapaxes(a, -1, -2)  # (M, 4 axes, 4 corners): batched 2x2 products
    pb = axes @ np.swapaxes(b, -1, -2)
    separated = (_max4(pa) < _min4(pb)) | (_max4(pb) < _min4(pa))  # (M, 4 axes)
    return ~_max4(separated)


def boxes_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...) bool: do boxes ``a`` (..., 4, 2) and ``b`` (..., 4, 2) (broadcast) overlap or touch.

    Exact: the separating-axis test runs only on the pairs whose bounding circles meet (a pair
    whose circles are apart cannot overlap); in a scene most pairs are far apart.
    """
    ca, ra = _bounding_circles(a)
    cb, rb = _bounding_circles(b)
    dx, dy = ca[..., 0] - cb[..., 0], ca[..., 1] - cb[..., 1]
    near = dx * dx + dy * dy <= (ra + rb) ** 2  # broadcast (...)
    out = np.zeros(near.shape, dtype=bool)
    if near.any():
        shape = near.shape + (4, 2)
        out[near] = _separating_axis_overlap(np.broadcast_to(a, shape)[near], np.broadcast_to(b, shape)[near])
    return out


def front_edges(corners: np.ndarray) -> np.ndarray:
    """(..., 4, 2) degenerate boxes of the front edges FL-FR (for ACTIVE_FRONT classification)."""
    fl, fr = corners[..., Corner.FRONT_LEFT, :], corners[..., Corner.FRONT_RIGHT, :]
    return np.stack([fl, fr, fr, fl], axis=-2)


def relative_angle(origin_xy: np.ndarray, heading: np.ndarray, target_xy: np.ndarray) -> np.ndarray:
    """(...) absolute angle (rad, [0, pi]) between ``heading`` and the vector origin -> target."""
    d = np.asarray(target_xy) - np.asarray(origin_xy)
    ang = np.arctan2(d[..., 1], d[..., 0]) - heading
    return np.abs((ang + np.pi) % (2.0 * np.pi) - np.pi)


def translate(corners: np.ndarray, offset_xy: np.ndarray) -> np.ndarray:
    """(..., 4, 2) corners moved by (..., 2) offsets."""
    return corners + offset_xy[..., None, :]


def box_polygon(x: float, y: float, heading: float, half_length: float, half_width: float) -> shapely.Polygon:
    """One box centred at (x, y): ``corner_polygons(box_corners(x, y, heading, half_length,
    half_length, half_width))`` with the same arithmetic, without the array broadcasting (it is
    built once per agent and step on the IDM hot paths)."""
    c, s = np.cos(heading), np.sin(heading)
    ring = []
    for k in _RING:
        lon, lat = _LON[k] * half_length, _LAT[k] * half_width
        ring.append((x + lon * c - lat * s, y + lon * s + lat * c))
    return shapely.polygons(np.array(ring, dtype=np.float64))

"""Plane geometry shared by every package: angles, ego frames, oriented boxes and their overlap.

Ground floor (imports numpy and shapely only). Coordinates are float64 metres, headings radians
CCW from +x. Boxes are (..., 4, 2) corner arrays in ``Corner`` order, which is the devkit's
``OrientedBox.all_corners()`` order and a counter-clockwise ring: FRONT_LEFT, REAR_LEFT,
REAR_RIGHT, FRONT_RIGHT (so ``corners[..., [Corner.FRONT_LEFT, Corner.FRONT_RIGHT], :]`` is the
front edge, and the corners are a polygon's exterior as they stand).

Overlap is the separating-axis test on rectangles (a segment is a degenerate one), exact;
touching counts as overlapping, like shapely's ``intersects`` that the devkit's ``in_collision``
uses.
"""

from __future__ import annotations

import enum
import math

import numpy as np
import shapely

TWO_PI = 2.0 * np.pi


class Corner(enum.IntEnum):
    """Index of a box corner in the (..., 4, 2) corner arrays (devkit order, a CCW ring)."""

    FRONT_LEFT = 0
    REAR_LEFT = 1
    REAR_RIGHT = 2
    FRONT_RIGHT = 3


# (longitudinal, lateral) sign of each corner, in Corner order
CORNER_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def wrap_angle(angle):
    """Radians wrapped to [-pi, pi) (the devkit's ``principal_value``).

    Arrays and scalars come back as float64 numpy values; a torch tensor stays a tensor of its
    dtype (same arithmetic; torch is not imported here).
    """
    if hasattr(angle, "remainder"):  # torch.Tensor
        return (angle + math.pi) % (2.0 * math.pi) - math.pi
    return (np.asarray(angle, dtype=np.float64) + np.pi) % TWO_PI - np.pi


def to_ego_frame(
    px: np.ndarray, py: np.ndarray, ex: np.ndarray, ey: np.ndarray, heading: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Global points -> (longitudinal forward, lateral left) in the frame at (ex, ey, heading);
    all inputs broadcast."""
    c, s = np.cos(heading), np.sin(heading)
    dx, dy = px - ex, py - ey
    return c * dx + s * dy, -s * dx + c * dy


def box_corners(
    x: np.ndarray, y: np.ndarray, heading: np.ndarray, front: np.ndarray, rear: np.ndarray, half_width: np.ndarray
) -> np.ndarray:
    """Corners of oriented boxes given a reference point and its distances to the box edges.

    Args: any broadcastable shapes S. ``front``/``rear`` are the distances (m) from the reference
        point to the front / rear edge along the heading, ``half_width`` to each side.
    Returns: (*S, 4, 2) float64 corners in ``Corner`` order.
    """
    x, y, heading, front, rear, half_width = np.broadcast_arrays(
        *(np.asarray(a, dtype=np.float64) for a in (x, y, heading, front, rear, half_width))
    )
    c, s = np.cos(heading), np.sin(heading)
    lon = np.stack([front, -rear, -rear, front], axis=-1)
    lat = np.stack([half_width, half_width, -half_width, -half_width], axis=-1)
    cx, cy, cc, ss = (a[..., None] for a in (x, y, c, s))
    return np.stack([cx + lon * cc - lat * ss, cy + lon * ss + lat * cc], axis=-1)


def centred_box_corners(
    x: np.ndarray, y: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray
) -> np.ndarray:
    """(..., 4, 2) corners of boxes centred at (x, y), ``length`` along the heading."""
    half_length = np.asarray(length, dtype=np.float64) / 2.0
    return box_corners(x, y, heading, half_length, half_length, np.asarray(width, dtype=np.float64) / 2.0)


def corner_polygons(corners: np.ndarray) -> np.ndarray:
    """(*S, 4, 2) corners (``Corner`` order) -> (*S,) shapely Polygons, one vectorized call."""
    return shapely.polygons(corners)


def _edge_normals(poly: np.ndarray) -> np.ndarray:
    """(..., K, 2) edge normals of (..., K, 2) polygon vertices (not normalised)."""
    edges = np.roll(poly, -1, axis=-2) - poly
    return np.stack([-edges[..., 1], edges[..., 0]], axis=-1)


def _reduce_last(fn, a: np.ndarray) -> np.ndarray:
    """``fn`` folded over the (short) last axis slice by slice: numpy's reductions over axes of
    2 to 8 elements are several times slower than these elementwise calls."""
    out = a[..., 0]
    for k in range(1, a.shape[-1]):
        out = fn(out, a[..., k])
    return out


def polygons_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...) bool: do convex polygons a (..., Ka, 2) and b (..., Kb, 2) touch or overlap.

    Leading dimensions broadcast. A 2-vertex "polygon" is a segment.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    shape = np.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    a = np.broadcast_to(a, shape + a.shape[-2:])
    b = np.broadcast_to(b, shape + b.shape[-2:])
    axes = np.concatenate([_edge_normals(a), _edge_normals(b)], axis=-2)  # (..., Ka+Kb, 2)
    ax, ay = axes[..., :, None, 0], axes[..., :, None, 1]
    pa = ax * a[..., None, :, 0] + ay * a[..., None, :, 1]  # (..., axes, Ka)
    pb = ax * b[..., None, :, 0] + ay * b[..., None, :, 1]
    separated = (_reduce_last(np.maximum, pa) < _reduce_last(np.minimum, pb)) | (
        _reduce_last(np.maximum, pb) < _reduce_last(np.minimum, pa)
    )
    # a degenerate axis (zero-length edge) separates nothing
    degenerate = (axes[..., 0] == 0.0) & (axes[..., 1] == 0.0)
    return ~_reduce_last(np.logical_or, separated & ~degenerate)


def _bounding_circles(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 2) centres and (...) radii of circles that contain each (..., K, 2) polygon."""
    x, y = poly[..., 0], poly[..., 1]
    cx, cy = _reduce_last(np.add, x) / x.shape[-1], _reduce_last(np.add, y) / y.shape[-1]
    dx, dy = x - cx[..., None], y - cy[..., None]
    return np.stack([cx, cy], axis=-1), np.sqrt(_reduce_last(np.maximum, dx * dx + dy * dy))


def boxes_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...) bool: ``polygons_overlap`` of a (..., Ka, 2) and b (..., Kb, 2) (broadcast), run only
    on the pairs whose bounding circles meet (a pair whose circles are apart cannot overlap; in a
    scene most pairs are far apart). The circle test has a relative slack of 1e-9 so that
    rounding never drops a touching pair."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    ca, ra = _bounding_circles(a)
    cb, rb = _bounding_circles(b)
    dx, dy = ca[..., 0] - cb[..., 0], ca[..., 1] - cb[..., 1]
    near = dx * dx + dy * dy <= ((ra + rb) * (1.0 + 1e-9)) ** 2  # broadcast (...)
    out = np.zeros(near.shape, dtype=bool)
    if near.any():
        sa, sb = near.shape + a.shape[-2:], near.shape + b.shape[-2:]
        out[near] = polygons_overlap(np.broadcast_to(a, sa)[near], np.broadcast_to(b, sb)[near])
    return out

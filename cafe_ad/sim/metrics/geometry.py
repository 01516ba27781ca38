"""Vectorized oriented-box geometry for the metrics: corners, box/box and segment/box overlap.

Boxes are given by centre (x, y), heading (rad, CCW from +x), length (along the heading) and
width. Corners follow the devkit's ``OrientedBox.all_corners()`` order: FRONT_LEFT, REAR_LEFT,
REAR_RIGHT, FRONT_RIGHT, so ``corners[..., [0, 3], :]`` is the front edge.

Overlap is the separating-axis test on convex polygons, exact for rectangles and segments.
Touching counts as overlapping, like shapely's ``intersects`` that the devkit's
``in_collision`` uses.
"""

from __future__ import annotations

import enum

import numpy as np


class Corner(enum.IntEnum):
    """Index of a box corner in the (..., 4, 2) corner arrays (devkit order)."""

    FRONT_LEFT = 0
    REAR_LEFT = 1
    REAR_RIGHT = 2
    FRONT_RIGHT = 3


# unit-box corner signs (longitudinal, lateral) in Corner order
_CORNER_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def box_corners(x: np.ndarray, y: np.ndarray, heading: np.ndarray, length: np.ndarray,
                width: np.ndarray) -> np.ndarray:
    """(..., 4, 2) float64 corners of boxes; all inputs broadcast to one shape (...)."""
    x, y, heading, length, width = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64)
                                                         for a in (x, y, heading, length, width)))
    c, s = np.cos(heading)[..., None], np.sin(heading)[..., None]
    lon = _CORNER_SIGNS[:, 0] * (length[..., None] / 2.0)  # (..., 4)
    lat = _CORNER_SIGNS[:, 1] * (width[..., None] / 2.0)
    return np.stack([x[..., None] + c * lon - s * lat, y[..., None] + s * lon + c * lat], axis=-1)


def _edge_normals(poly: np.ndarray) -> np.ndarray:
    """(..., K, 2) edge normals of (..., K, 2) polygon vertices (not normalised)."""
    edges = np.roll(poly, -1, axis=-2) - poly
    return np.stack([-edges[..., 1], edges[..., 0]], axis=-1)


def polygons_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(...) bool: do convex polygons a (..., Ka, 2) and b (..., Kb, 2) touch or overlap.

    Leading dimensions broadcast. A 2-vertex "polygon" is a segment.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    shape = np.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    a = np.broadcast_to(a, shape + a.shape[-2:])
    b = np.broadcast_to(b, shape + b.shape[-2:])
    axes = np.concatenate([_edge_normals(a), _edge_normals(b)], axis=-2)  # (..., Ka+Kb, 2)
    pa = np.einsum("...kd,...jd->...kj", axes, a)  # (..., axes, Ka)
    pb = np.einsum("...kd,...jd->...kj", axes, b)
    separated = (pa.max(-1) < pb.min(-1)) | (pb.max(-1) < pa.min(-1))
    # a degenerate axis (zero-length edge) separates nothing
    degenerate = ~np.any(axes != 0.0, axis=-1)
    return ~np.any(separated & ~degenerate, axis=-1)


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def bearing_angle(ego_x: np.ndarray, ego_y: np.ndarray, ego_heading: np.ndarray,
                  px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """|angle| (rad, in [0, pi]) between the ego heading and the vector ego -> point.

    The devkit's ``is_agent_ahead`` / ``is_agent_behind`` compare this with 30 / 150 degrees,
    measured from the ego rear axle to the track's box centre.
    """
    direction = np.arctan2(np.asarray(py) - ego_y, np.asarray(px) - ego_x)
    return np.abs(wrap_angle(ego_heading - direction))

"""Box helpers of the scorers and the IDM hot paths, on cafe_ad.geometry's boxes and overlap test.

Boxes are (..., 4, 2) corner arrays in ``cafe_ad.geometry.Corner`` order. A front edge is the
degenerate box (FL, FR, FR, FL); touching counts as overlapping (shapely ``intersects``).
"""

from __future__ import annotations

import numpy as np
import shapely

from cafe_ad.geometry import CORNER_SIGNS, Corner, wrap_angle


def front_edges(corners: np.ndarray) -> np.ndarray:
    """(..., 4, 2) degenerate boxes of the front edges FL-FR (for ACTIVE_FRONT classification)."""
    fl, fr = corners[..., Corner.FRONT_LEFT, :], corners[..., Corner.FRONT_RIGHT, :]
    return np.stack([fl, fr, fr, fl], axis=-2)


def relative_angle(origin_xy: np.ndarray, heading: np.ndarray, target_xy: np.ndarray) -> np.ndarray:
    """(...) absolute angle (rad, [0, pi]) between ``heading`` and the vector origin -> target."""
    d = np.asarray(target_xy) - np.asarray(origin_xy)
    return np.abs(wrap_angle(np.arctan2(d[..., 1], d[..., 0]) - heading))


def translate(corners: np.ndarray, offset_xy: np.ndarray) -> np.ndarray:
    """(..., 4, 2) corners moved by (..., 2) offsets."""
    return corners + offset_xy[..., None, :]


def box_polygon(x: float, y: float, heading: float, half_length: float, half_width: float) -> shapely.Polygon:
    """One box centred at (x, y): ``corner_polygons(box_corners(x, y, heading, half_length,
    half_length, half_width))`` with the same arithmetic, without the array broadcasting (it is
    built once per agent and step on the IDM hot paths)."""
    c, s = np.cos(heading), np.sin(heading)
    ring = []
    for lon_sign, lat_sign in CORNER_SIGNS:
        lon, lat = lon_sign * half_length, lat_sign * half_width
        ring.append((x + lon * c - lat * s, y + lon * s + lat * c))
    return shapely.polygons(np.array(ring, dtype=np.float64))

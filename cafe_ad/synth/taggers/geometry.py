"""Small vectorized geometry for the taggers: ego-frame transforms, the ego box, runs of masks."""

from __future__ import annotations

import numpy as np
import shapely

from cafe_ad import geometry
from cafe_ad.synth.recording import Pacifica


def to_ego_frame(
    px: np.ndarray, py: np.ndarray, ex: np.ndarray, ey: np.ndarray, heading: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Points (t, N) in the frame of the ego rear axle (t,): (lon forward, lat left), metres."""
    return geometry.to_ego_frame(px, py, ex[:, None], ey[:, None], heading[:, None])


def distance_to_ego_box(lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
    """Distance (m) of ego-frame points to the Pacifica box (0 inside); any broadcastable shape."""
    dx = np.maximum(np.maximum(lon - Pacifica.FRONT_LENGTH, -Pacifica.REAR_LENGTH - lon), 0.0)
    dy = np.maximum(np.abs(lat) - 0.5 * Pacifica.WIDTH, 0.0)
    return np.hypot(dx, dy)


def ego_boxes(
    x: np.ndarray, y: np.ndarray, heading: np.ndarray, front: float, rear: float, half_width: float
) -> np.ndarray:
    """(T,) shapely Polygons: rectangles from ``rear`` behind to ``front`` ahead of the rear axle.

    ``front``/``rear`` are signed distances along the heading (rear is subtracted), so the ego
    footprint is ``(FRONT_LENGTH, REAR_LENGTH, WIDTH/2)`` and a probe ahead of the bumper is
    ``(FRONT_LENGTH + d, -FRONT_LENGTH, WIDTH/2)``.
    """
    c, s = np.cos(heading), np.sin(heading)
    lon = np.array([front, front, -rear, -rear, front])  # (5,) closed ring
    lat = np.array([half_width, -half_width, -half_width, half_width, half_width])
    cx = x[:, None] + c[:, None] * lon - s[:, None] * lat  # (T, 5)
    cy = y[:, None] + s[:, None] * lon + c[:, None] * lat
    return shapely.polygons(np.stack([cx, cy], axis=-1))


def ego_footprints(x: np.ndarray, y: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """(T,) shapely Polygons of the Pacifica box from rear-axle poses."""
    return ego_boxes(x, y, heading, Pacifica.FRONT_LENGTH, Pacifica.REAR_LENGTH, 0.5 * Pacifica.WIDTH)


def hits(geoms: np.ndarray, tree: shapely.STRtree | None, predicate: str = "intersects") -> np.ndarray:
    """(len(geoms),) bool: geometry i meets any geometry of ``tree``."""
    out = np.zeros(len(geoms), dtype=bool)
    if tree is not None and len(geoms):
        out[tree.query(geoms, predicate=predicate)[0]] = True
    return out


def run_starts(mask: np.ndarray) -> np.ndarray:
    """(T,) bool: True at the first frame of every run of True."""
    prev = np.concatenate([[False], mask[:-1]])
    return mask & ~prev


def broadcast_run_start(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Copy ``values`` at each run's first frame over the whole run (outside runs: unchanged)."""
    idx = np.arange(mask.shape[0])
    start_idx = np.maximum.accumulate(np.where(run_starts(mask), idx, 0))
    return np.where(mask, values[start_idx], values)


def distance_since_run_start(step: np.ndarray, key: np.ndarray) -> np.ndarray:
    """(T,) metres travelled since ``key`` last changed value; ``step`` (T,) metres per frame."""
    travelled = np.concatenate([[0.0], np.cumsum(step[:-1])])
    change = np.concatenate([[True], key[1:] != key[:-1]])
    start_idx = np.maximum.accumulate(np.where(change, np.arange(key.shape[0]), 0))
    return travelled - travelled[start_idx]


def nearest(cond: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of (t, N) arrays: column of the smallest ``dist`` where ``cond`` (-1 if none), and it.

    Returns (t,) int64 column (NO_AGENT = -1 where no column qualifies) and (t,) float64 distance
    (inf there).
    """
    masked = np.where(cond, dist, np.inf)
    if masked.shape[1] == 0:
        return np.full(masked.shape[0], -1, np.int64), np.full(masked.shape[0], np.inf)
    col = np.argmin(masked, axis=1)
    d = masked[np.arange(masked.shape[0]), col]
    return np.where(np.isfinite(d), col, -1).astype(np.int64), d


def pick(values: np.ndarray, col: np.ndarray, fill: float) -> np.ndarray:
    """(t,) ``values[i, col[i]]`` of a (t, N) array, ``fill`` where ``col`` is -1."""
    if values.shape[1] == 0:
        return np.full(values.shape[0], fill)
    got = np.take_along_axis(values, col.clip(0)[:, None], axis=1)[:, 0]
    return np.where(col >= 0, got, fill)

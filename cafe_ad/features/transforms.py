"""Pure float64 geometry: frames, heading wrap, polyline arclength resampling and projection.

Every function is vectorized numpy over leading axes; none of them keeps state. A "pose" is
(x, y, yaw) in metres and radians; the ego frame of a pose has +x along yaw and +y to its left, so
``local = R(-yaw) @ (global - origin)`` and ``global = R(yaw) @ local + origin``.
"""

from __future__ import annotations

import numpy as np

from cafe_ad.geometry import wrap_angle


def rotate(vectors: np.ndarray, yaw: float | np.ndarray) -> np.ndarray:
    """Rotate (..., 2) vectors counter-clockwise by ``yaw`` (scalar or broadcastable to (...))."""
    v = np.asarray(vectors, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = v[..., 0], v[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def global_to_local(points: np.ndarray, origin_xy: np.ndarray, origin_yaw: float) -> np.ndarray:
    """(..., 2) global points -> the frame at pose (origin_xy, origin_yaw)."""
    p = np.asarray(points, dtype=np.float64) - np.asarray(origin_xy, dtype=np.float64)
    return rotate(p, -origin_yaw)


def local_to_global(points: np.ndarray, origin_xy: np.ndarray, origin_yaw: float) -> np.ndarray:
    """Inverse of ``global_to_local``."""
    return rotate(points, origin_yaw) + np.asarray(origin_xy, dtype=np.float64)


def heading_of(vectors: np.ndarray) -> np.ndarray:
    """(..., 2) vectors -> (...) headings in [-pi, pi) (atan2; a zero vector gives 0)."""
    v = np.asarray(vectors, dtype=np.float64)
    return wrap_angle(np.arctan2(v[..., 1], v[..., 0]))


def ragged_resample(points: np.ndarray, offsets: np.ndarray, num: int) -> np.ndarray:
    """Resample K polylines, stored flat, to ``num`` points evenly spaced in arc length.

    Args:
        points: (N, 2) float64, the polylines' vertices concatenated.
        offsets: (K + 1,) int64, polyline k is ``points[offsets[k]:offsets[k + 1]]``; every
            polyline needs at least one vertex (a single vertex is repeated).
        num: number of output points per polyline (>= 2); the first and last vertices are kept.

    Returns:
        (K, num, 2) float64.
    """
    pts = np.asarray(points, dtype=np.float64)
    off = np.asarray(offsets, dtype=np.int64)
    counts = np.diff(off)
    if np.any(counts < 1):
        raise ValueError("every polyline needs at least one vertex")
    k = counts.shape[0]
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1) if len(pts) > 1 else np.zeros(0)
    # Zero the segments that join the end of one polyline to the start of the next.
    if len(seg):
        seg[off[1:-1] - 1] = 0.0
    cum = np.concatenate([[0.0], np.cumsum(seg)])  # (N,) arc length along the flat array
    start_s = cum[off[:-1]]
    length = cum[off[1:] - 1] - start_s  # (K,)
    frac = np.linspace(0.0, 1.0, num)
    target = start_s[:, None] + length[:, None] * frac[None, :]  # (K, num)
    # Segment i..i+1 containing each target, restricted to its own polyline.
    idx = np.searchsorted(cum, target, side="right") - 1
    lo = off[:-1, None]
    hi = np.maximum(off[1:, None] - 2, lo)  # last segment start of the polyline
    idx = np.clip(idx, lo, hi)
    nxt = np.minimum(idx + 1, off[1:, None] - 1)
    span = cum[nxt] - cum[idx]
    t = np.where(span > 0.0, (target - cum[idx]) / np.where(span > 0.0, span, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)[..., None]
    out = pts[idx] * (1.0 - t) + pts[nxt] * t
    return out.reshape(k, num, 2)


def resample_polyline(points: np.ndarray, num: int) -> np.ndarray:
    """Resample one (N, 2) polyline to (num, 2) points evenly spaced in arc length."""
    pts = np.asarray(points, dtype=np.float64)
    return ragged_resample(pts, np.array([0, len(pts)]), num)[0]


def polyline_arclength(points: np.ndarray) -> np.ndarray:
    """(..., N, 2) -> (..., N) cumulative arc length from the first point."""
    p = np.asarray(points, dtype=np.float64)
    seg = np.linalg.norm(np.diff(p, axis=-2), axis=-1)
    zeros = np.zeros(seg.shape[:-1] + (1,))
    return np.concatenate([zeros, np.cumsum(seg, axis=-1)], axis=-1)


def project_to_polyline(polyline: np.ndarray, valid: np.ndarray, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project points onto polylines: arc length of the foot point and signed lateral offset.

    Args:
        polyline: (R, L, 2) float64 vertices. valid: (R, L) bool, a prefix of valid vertices.
        queries: (Q, 2) float64 points.

    Returns:
        (arc, lateral): (R, Q) float64 each; lateral > 0 left of the line. Lines with fewer
        than two valid vertices give 0.
    """
    line = np.asarray(polyline, dtype=np.float64)
    q = np.asarray(queries, dtype=np.float64)
    a, b = line[:, :-1], line[:, 1:]  # (R, L-1, 2)
    seg_ok = valid[:, :-1] & valid[:, 1:]
    d = b - a
    seg_len2 = np.sum(d * d, axis=-1)  # (R, L-1)
    rel = q[:, None, None, :] - a[None]  # (Q, R, L-1, 2)
    t = np.sum(rel * d[None], axis=-1) / np.where(seg_len2 > 0, seg_len2, 1.0)[None]
    t = np.clip(t, 0.0, 1.0)
    foot = a[None] + t[..., None] * d[None]
    dist2 = np.sum((q[:, None, None, :] - foot) ** 2, axis=-1)
    dist2 = np.where(seg_ok[None], dist2, np.inf)
    best = np.argmin(dist2, axis=-1)  # (Q, R)
    cum = polyline_arclength(line)  # (R, L)
    r_idx = np.arange(line.shape[0])[None, :]
    seg_len = np.sqrt(seg_len2)
    t_best = np.take_along_axis(t, best[..., None], axis=-1)[..., 0]
    arc = cum[r_idx, best] + t_best * seg_len[r_idx, best]
    rel_best = np.take_along_axis(rel, best[..., None, None], axis=-2)[..., 0, :]
    d_best = d[r_idx, best]
    cross = d_best[..., 0] * rel_best[..., 1] - d_best[..., 1] * rel_best[..., 0]
    ok = seg_ok.any(axis=-1)[None, :]
    dist2_best = np.take_along_axis(dist2, best[..., None], axis=-1)[..., 0]
    dist = np.sqrt(np.where(ok, dist2_best, 0.0))  # lines without a valid segment: no distance
    lateral = np.sign(cross) * dist
    return np.where(ok, arc, 0.0).T, np.where(ok, lateral, 0.0).T

"""Pure, vectorized polyline geometry for the town builder (float64 metres, radians)."""

from __future__ import annotations

import numpy as np
import shapely

from cafe_ad.geometry import wrap_angle
from cafe_ad.synth.roadnet import polyline_s

# Dense samples per metre of chord taken from a Bezier before resampling by arclength.
_BEZIER_OVERSAMPLE_PER_M = 8
# Heading change below which a connector counts as straight for the control-point rule.
_STRAIGHT_EPS_RAD = 1e-3


def resample(xy: np.ndarray, spacing_m: float) -> np.ndarray:
    """An (N, 2) polyline resampled at equal arclength steps of about ``spacing_m`` (ends kept)."""
    s = polyline_s(xy)
    n = max(2, int(np.ceil(s[-1] / spacing_m)) + 1)
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])], axis=1)


def tangents(xy: np.ndarray) -> np.ndarray:
    """(N, 2) unit tangents of a polyline (central differences, one-sided at the ends)."""
    d = np.gradient(xy, axis=0)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def left_normals(xy: np.ndarray) -> np.ndarray:
    """(N, 2) unit normals pointing left of the driving direction."""
    t = tangents(xy)
    return np.stack([-t[:, 1], t[:, 0]], axis=1)


def offset(xy: np.ndarray, lateral_m: float) -> np.ndarray:
    """The polyline shifted ``lateral_m`` to its left (negative: right)."""
    return xy + lateral_m * left_normals(xy)


def straight(p0: np.ndarray, p1: np.ndarray, spacing_m: float) -> np.ndarray:
    """A straight polyline from p0 to p1 sampled about every ``spacing_m``."""
    n = max(2, int(np.ceil(np.linalg.norm(p1 - p0) / spacing_m)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return (1.0 - t) * p0 + t * p1


def bezier_control_distance(p0, h0, p3, h3) -> float:
    """Control-arm length making a cubic Bezier close to a circular arc between two poses.

    For an arc of angle a and radius R the arm is 4/3 tan(a/4) R, and the chord is 2 R sin(a/2);
    a straight connection uses a third of the chord.
    """
    chord = float(np.linalg.norm(np.asarray(p3) - np.asarray(p0)))
    a = abs(float(wrap_angle(h3 - h0)))
    if a < _STRAIGHT_EPS_RAD:
        return chord / 3.0
    radius = chord / (2.0 * np.sin(a / 2.0))
    return 4.0 / 3.0 * np.tan(a / 4.0) * radius


def bezier(p0, h0: float, p3, h3: float, arm_m: float, spacing_m: float) -> np.ndarray:
    """Cubic Bezier from pose (p0, h0) to pose (p3, h3), resampled about every ``spacing_m``.

    The first and last points are exactly p0 and p3, so the curve joins its lanes without a gap.
    """
    p0, p3 = np.asarray(p0, float), np.asarray(p3, float)
    p1 = p0 + arm_m * np.array([np.cos(h0), np.sin(h0)])
    p2 = p3 - arm_m * np.array([np.cos(h3), np.sin(h3)])
    chord = np.linalg.norm(p3 - p0) + 2 * arm_m
    t = np.linspace(0.0, 1.0, max(16, int(chord * _BEZIER_OVERSAMPLE_PER_M)))[:, None]
    dense = (1 - t) ** 3 * p0 + 3 * (1 - t) ** 2 * t * p1 + 3 * (1 - t) * t**2 * p2 + t**3 * p3
    out = resample(dense, spacing_m)
    out[0], out[-1] = p0, p3
    return out


def strip_polygon(left: np.ndarray, right: np.ndarray) -> shapely.Polygon:
    """The polygon between a left and a right boundary (both in the driving direction)."""
    poly = shapely.Polygon(np.concatenate([left, right[::-1]]))
    if poly.is_valid:
        return poly
    # A tight turn (u-turn) folds its inner boundary: repair, else fall back to the hull.
    fixed = poly.buffer(0)
    return fixed if isinstance(fixed, shapely.Polygon) and not fixed.is_empty else poly.convex_hull


def oriented_rect(center, direction, length_m: float, width_m: float) -> shapely.Polygon:
    """A rectangle centred at ``center``, ``length_m`` along unit ``direction``, ``width_m`` across."""
    u = np.asarray(direction, float)
    n = np.array([-u[1], u[0]])
    c = np.asarray(center, float)
    hl, hw = 0.5 * length_m * u, 0.5 * width_m * n
    return shapely.Polygon([c - hl - hw, c + hl - hw, c + hl + hw, c - hl + hw])

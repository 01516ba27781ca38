"""Lateral control of the expert: path curvature feedforward plus critically damped feedback.

Pure pursuit towards a point a lookahead ahead cuts every curve (its arc through the target point
runs inside the path), by about ld^2 / (8 R): 0.3-0.4 m on the junction connectors of the towns,
enough to leave the lane and sideswipe a neighbour. This law steers the rear axle along the path's
own curvature instead and closes the remaining error like a critically damped spring over a
distance ``d`` (the kinematic bicycle at the rear axle, small-angle, per metre of path):

    e_y' = e_h,   e_h' = kappa - kappa_ref,   kappa = kappa_ref - e_y / d^2 - 2 e_h / d
    => e_y'' + (2 / d) e_y' + e_y / d^2 = 0.

The curvature is read at the rear axle's own projection: a preview ahead starts the turn early and
cuts the curve's entry (0.3 m with 0.3 s on a left-turn connector), while the curvature step at a
connector's start is followed within the steering-rate limit.
"""

from __future__ import annotations

import numpy as np


def vertex_headings(pts: np.ndarray) -> np.ndarray:
    """(P,) unwrapped heading (rad) at each polyline vertex: the mean of the adjacent segments."""
    d = np.diff(pts, axis=0)
    h = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    if not len(h):
        return np.zeros(len(pts))
    return np.concatenate([[h[0]], 0.5 * (h[:-1] + h[1:]), [h[-1]]])


def vertex_curvature(heading: np.ndarray, cum: np.ndarray) -> np.ndarray:
    """(P,) signed curvature (1/m, + left) at each vertex: d heading / d arclength."""
    if len(heading) < 2:
        return np.zeros(len(heading))
    return np.gradient(heading, np.maximum(cum, 0.0) + 1e-9 * np.arange(len(cum)))


def curvature_command(
    lateral_error: np.ndarray | float,
    heading_error: np.ndarray | float,
    kappa_ref: np.ndarray | float,
    settle_m: np.ndarray | float,
) -> np.ndarray:
    """Commanded path curvature (1/m) of the critically damped law in the module docstring.

    ``lateral_error``: m, + left of the desired line; ``heading_error``: rad, + left of the path
    direction; ``kappa_ref``: the path curvature (previewed); ``settle_m``: the distance ``d``.
    """
    d = np.asarray(settle_m, np.float64)
    return np.asarray(kappa_ref) - np.asarray(lateral_error) / d**2 - 2.0 * np.asarray(heading_error) / d

"""Angles of the metrics (the boxes, their overlap and ``wrap_angle`` are in cafe_ad.geometry)."""

from __future__ import annotations

import numpy as np

from cafe_ad.geometry import wrap_angle


def bearing_angle(
    ego_x: np.ndarray, ego_y: np.ndarray, ego_heading: np.ndarray, px: np.ndarray, py: np.ndarray
) -> np.ndarray:
    """|angle| (rad, in [0, pi]) between the ego heading and the vector ego -> point.

    The devkit's ``is_agent_ahead`` / ``is_agent_behind`` compare this with 30 / 150 degrees,
    measured from the ego rear axle to the track's box centre.
    """
    direction = np.arctan2(np.asarray(py) - ego_y, np.asarray(px) - ego_x)
    return np.abs(wrap_angle(ego_heading - direction))

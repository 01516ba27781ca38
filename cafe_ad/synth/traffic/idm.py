"""The background traffic's IDM (Treiber, Hennecke & Helbing 2000), vectorized over agents."""

from __future__ import annotations

import numpy as np

from cafe_ad.idm import IdmLaw, clip_acceleration, idm_acceleration

FREE_ROAD_GAP_M = 1e6  # gap used where nothing is ahead
_TARGET_FLOOR_MPS = 0.1  # v0 floor: a stopped lane (v0 = 0) brakes instead of dividing by zero
_GAP_FLOOR_M = 0.05  # gap floor: overlapping vehicles brake at the clip instead of dividing by zero


def idm_accel(
    v: np.ndarray,
    v_des: np.ndarray,
    gap: np.ndarray,
    v_lead: np.ndarray,
    *,
    max_accel: np.ndarray | float,
    comfort_decel: np.ndarray | float,
    min_gap: np.ndarray | float,
    headway: np.ndarray | float,
    delta: float,
    max_decel: np.ndarray | float,
) -> np.ndarray:
    """IDM acceleration (m/s²) of agents with speed ``v`` towards an obstacle ``gap`` metres ahead
    (bumper to bumper) moving at ``v_lead``; all arrays broadcast. Clipped to [-max_decel, max_accel].

    The project's one law (``cafe_ad.idm``) with the background traffic's parameters: Treiber's
    s* = s0 + max(0, v T + v dv / (2 sqrt(a b))), the comfort deceleration b apart from the
    clip, and small numerical floors on v0 and the gap instead of the devkit's s = max(gap, s0).
    """
    law = IdmLaw(
        min_gap_m=min_gap,
        headway_s=headway,
        accel_max_mps2=max_accel,
        decel_comfort_mps2=comfort_decel,
        decel_limit_mps2=max_decel,
        exponent=delta,
        gap_floor_m=_GAP_FLOOR_M,
        target_floor_mps=_TARGET_FLOOR_MPS,
        interaction_nonnegative=True,
        clip_negative_speed=True,
    )
    return clip_acceleration(idm_acceleration(v, v_des, gap, v_lead, law), law)


def integrate_speed(v: np.ndarray, a: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One semi-implicit step: new speed clamped at 0 and the distance travelled (m).

    The synthetic world's own integration (mean of the old and new speeds), kept as the world
    was recorded with it; the simulator's IDM drivers step the devkit's way (``cafe_ad.idm``)."""
    v_new = np.maximum(v + a * dt, 0.0)
    return v_new, 0.5 * (v + v_new) * dt

"""The one Intelligent Driver Model law of the project (Treiber, Hennecke & Helbing 2000).

    v' = a [1 - (|v| / v0)^delta - (s* / s)^2],   s* = s0 + v T + v (v - v_lead) / (2 sqrt(a b)),
    s = max(gap, gap_floor),  v0 = max(v0, target_floor)

Three callers, each with its own parameters (``IdmLaw``): the IDM planner and PDM-Closed's
proposals (devkit ``IDMPolicy`` / tuplan ``BatchIDMPolicy``), the reactive agents of CLS-R
(devkit ``IDMAgent``) and the synthetic world's traffic (``cafe_ad.synth.traffic``). The step
integrates as the devkit does (``solve_forward_euler_idm_policy``, tuplan's ``propagate``):
explicit Euler, the progress advances with the speed *before* the update, then the speed is
updated with the clipped acceleration.

Every argument broadcasts (floats or arrays), so one call steps a batch of proposals or a fleet.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

ArrayLike = Union[float, np.ndarray]
_NO_TARGET_FLOOR = float(np.finfo(np.float64).tiny)  # devkit divides by v0 as is: only 0 is guarded


@dataclass(frozen=True)
class IdmLaw:
    """Parameters of one IDM law; each is a float or an (N,) float64 array broadcasting with the state.

    Attributes:
        min_gap_m: s0 (m). headway_s: T (s). accel_max_mps2: a (m/s^2), also the upper clip.
        decel_comfort_mps2: b (m/s^2) of the s* interaction term.
        decel_limit_mps2: the lower clip of the acceleration is -this (m/s^2, > 0).
        exponent: delta. gap_floor_m: s = max(gap, this) (devkit: s0).
        target_floor_mps: v0 = max(v0, this) (devkit: no floor but 0).
        interaction_nonnegative: s* = s0 + max(0, v T + v dv / (2 sqrt(ab))) (Treiber's
            variant; the devkit has no clamp: False).
        clip_negative_speed: v >= 0 after each step (devkit True, tuplan's batch IDM False).
    """

    min_gap_m: ArrayLike
    headway_s: ArrayLike
    accel_max_mps2: ArrayLike
    decel_comfort_mps2: ArrayLike
    decel_limit_mps2: ArrayLike
    exponent: float
    gap_floor_m: ArrayLike
    target_floor_mps: float
    interaction_nonnegative: bool
    clip_negative_speed: bool


def devkit_law(
    min_gap_m: float,
    headway_s: float,
    accel_max_mps2: float,
    decel_max_mps2: float,
    exponent: float,
    clip_negative_speed: bool,
) -> IdmLaw:
    """The devkit's law: b is both the comfort deceleration and the clip, s = max(gap, s0)."""
    return IdmLaw(
        min_gap_m=min_gap_m,
        headway_s=headway_s,
        accel_max_mps2=accel_max_mps2,
        decel_comfort_mps2=decel_max_mps2,
        decel_limit_mps2=decel_max_mps2,
        exponent=exponent,
        gap_floor_m=min_gap_m,
        target_floor_mps=_NO_TARGET_FLOOR,
        interaction_nonnegative=False,
        clip_negative_speed=clip_negative_speed,
    )


def desired_gap(
    v: ArrayLike,
    lead_v: ArrayLike,
    min_gap_m: ArrayLike,
    headway_s: ArrayLike,
    accel_max_mps2: ArrayLike,
    decel_comfort_mps2: ArrayLike,
    interaction_nonnegative: bool,
) -> np.ndarray:
    """Treiber's desired gap s* (m) = s0 + v T + v (v - v_lead) / (2 sqrt(a b)), with the speed
    term floored at 0 when ``interaction_nonnegative`` (see ``IdmLaw``)."""
    v = np.asarray(v, dtype=np.float64)
    root = 2.0 * np.sqrt(accel_max_mps2 * decel_comfort_mps2)
    if interaction_nonnegative:
        return min_gap_m + np.maximum(v * headway_s + v * (v - lead_v) / root, 0.0)
    # written as the devkit sums it (s0 + vT first), so its floats are reproduced
    return min_gap_m + v * headway_s + v * (v - lead_v) / root


def idm_acceleration(v: ArrayLike, target_v: ArrayLike, gap: ArrayLike, lead_v: ArrayLike, law: IdmLaw) -> np.ndarray:
    """Unclipped IDM acceleration (m/s^2) for speed ``v``, desired speed ``target_v``, bumper gap
    ``gap`` (m) and lead speed ``lead_v`` (m/s) along the path."""
    v = np.asarray(v, dtype=np.float64)
    target = np.maximum(np.asarray(target_v, dtype=np.float64), law.target_floor_mps)
    s_star = desired_gap(
        v, lead_v, law.min_gap_m, law.headway_s, law.accel_max_mps2, law.decel_comfort_mps2, law.interaction_nonnegative
    )
    s = np.maximum(np.asarray(gap, dtype=np.float64), law.gap_floor_m)
    return law.accel_max_mps2 * (1.0 - (np.abs(v) / target) ** law.exponent - (s_star / s) ** 2)


def clip_acceleration(a: np.ndarray, law: IdmLaw) -> np.ndarray:
    """``a`` clipped to [-decel_limit, accel_max] (np.clip's values without its per-call overhead)."""
    return np.minimum(np.maximum(a, -np.asarray(law.decel_limit_mps2)), law.accel_max_mps2)


def idm_step(
    progress: ArrayLike, v: ArrayLike, target_v: ArrayLike, gap: ArrayLike, lead_v: ArrayLike, dt: float, law: IdmLaw
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One explicit-Euler step of ``dt`` seconds, the devkit's way: progress += v dt with the speed
    before the step, then v += a dt with the clipped acceleration a (and v >= 0 when the law clips).

    Returns:
        (progress, v, accel) after the step; accel is the clipped acceleration applied.
    """
    a = clip_acceleration(idm_acceleration(v, target_v, gap, lead_v, law), law)
    v_new = v + a * dt
    if law.clip_negative_speed:
        v_new = np.maximum(v_new, 0.0)
    return progress + v * dt, v_new, a

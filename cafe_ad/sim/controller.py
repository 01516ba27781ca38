"""nuPlan's two-stage ego controller: LQR tracker + kinematic bicycle (closed-loop reference §3).

Same computation as the devkit's ``LQRTracker`` / ``tracker_utils`` / ``KinematicBicycleModel``,
vectorized over a batch of B trajectories (PDM-Closed tracks 15 proposals with it):

1. The reference trajectory is resampled every ``dt`` (0.1 s) from its start to its end, poses only.
2. Velocity and curvature profiles are fitted to the poses by regularised least squares.
3. Longitudinal one-step LQR toward the fitted velocity ``tracking_horizon * dt`` ahead; lateral
   LQR on [lateral error, heading error, steering angle] over the linear time-varying model;
   a P controller near standstill.
4. The commands pass first-order lags and an explicit-Euler kinematic bicycle step.

Times here are seconds relative to "now" (the iteration at which the trajectory was planned).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cafe_ad.nuplan.vehicle import PACIFICA, VehicleParameters
from cafe_ad.sim.config import BicycleConfig, LQRConfig
from cafe_ad.sim.state import EgoStateArray, Trajectory, wrap_angle

_US = 1_000_000


@dataclass(frozen=True)
class Reference:
    """Resampled reference trajectories and their fitted profiles (batch of B, K samples).

    Attributes:
        time_s: (K,) sample times, s relative to now (devkit resamples on integer µs).
        poses: (B, K, 3) x, y, heading (heading unwrapped along K).
        velocity: (B, K-1) fitted speed at time_s[:-1], m/s.
        curvature: (B, K-1) fitted curvature at time_s[:-1], 1/m.
    """

    time_s: np.ndarray
    poses: np.ndarray
    velocity: np.ndarray
    curvature: np.ndarray


def resample_times(start_s: float, end_s: float, dt_s: float) -> np.ndarray:
    """(K,) times from start to end every dt, as get_interpolated_reference_trajectory_poses:
    integer µs, ``arange`` excluding the end plus one more step if it still fits."""
    start, end, step = round(start_s * _US), round(end_s * _US), int(dt_s * _US)
    t = np.arange(start, end, step, dtype=np.int64)
    if t[-1] + step <= end:
        t = np.append(t, t[-1] + step)
    return t / _US


@lru_cache(maxsize=64)
def _integration_matrix(m: int, dt: float) -> np.ndarray:
    """(M, M) L with L[k, 0] = dt and L[k, j] = dt² for 1 <= j <= k: displacement k of a profile
    with initial value x0 and rates r_0.. is L @ [x0, r_0, ..., r_{M-2}] (per unit of direction)."""
    mat = np.tril(np.full((m, m), dt * dt))
    mat[:, 0] = dt
    return mat


@lru_cache(maxsize=64)
def _velocity_solver(m: int, dt: float, jerk_penalty: float) -> np.ndarray:
    """(M, M) pinv(A'A + λ R'R) of the velocity fit. With unit heading vectors A'A = L'L does not
    depend on the headings, so the inverse is shared by every trajectory of length M."""
    lmat = _integration_matrix(m, dt)
    diff = np.zeros((max(m - 2, 0), m))  # jerk = differences of the M-1 accelerations
    idx = np.arange(m - 2)
    diff[idx, idx + 1], diff[idx, idx + 2] = -1.0, 1.0
    return np.linalg.pinv(lmat.T @ lmat + jerk_penalty * diff.T @ diff)


def _profile(initial: np.ndarray, rates: np.ndarray, dt: float) -> np.ndarray:
    """(B, M) initial + cumulative integral of (B, M-1) rates, starting with the initial value."""
    return initial[:, None] + np.concatenate([np.zeros((len(initial), 1)), np.cumsum(rates * dt, axis=1)], axis=1)


def fit_profiles(poses: np.ndarray, cfg: LQRConfig) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and curvature fits of (B, K, 3) poses sampled every ``cfg.discretization_time_s``.

    Returns velocity (B, K-1) and curvature (B, K-1) (devkit
    ``get_velocity_curvature_profiles_with_derivatives_from_poses``).
    """
    dt = cfg.discretization_time_s
    disp = np.diff(poses, axis=1)  # (B, M, 3), M = K - 1
    m = disp.shape[1]
    heading = poses[:, :-1, 2]
    along = disp[..., 0] * np.cos(heading) + disp[..., 1] * np.sin(heading)  # (B, M)
    lmat = _integration_matrix(m, dt)
    sol = (_velocity_solver(m, dt, cfg.jerk_penalty) @ (lmat.T @ along.T)).T  # (B, M)
    velocity = _profile(sol[:, 0], sol[:, 1:], dt)  # (B, M)

    dpsi = wrap_angle(disp[..., 2])
    a = velocity[:, :, None] * lmat[None]  # (B, M, M): row k scaled by v_k
    q = np.diag(np.r_[cfg.initial_curvature_penalty, np.full(m - 1, cfg.curvature_rate_penalty)])
    normal = np.einsum("bki,bkj->bij", a, a) + q
    rhs = np.einsum("bki,bk->bi", a, dpsi)
    sol = np.linalg.solve(normal, rhs[..., None])[..., 0]  # Q > 0: same minimiser as the devkit's pinv
    curvature = _profile(sol[:, 0], sol[:, 1:], dt)
    return velocity, curvature


def build_reference(time_s: np.ndarray, x: np.ndarray, y: np.ndarray, heading: np.ndarray,
                    cfg: LQRConfig) -> Reference:
    """Resample B trajectories sharing the time grid ``time_s`` (K0,) with poses (B, K0) and fit them."""
    t = resample_times(float(time_s[0]), float(time_s[-1]), cfg.discretization_time_s)
    x, y, heading = (np.atleast_2d(a) for a in (x, y, heading))
    unwrapped = np.unwrap(heading, axis=1)
    interp = lambda v: np.stack([np.interp(t, time_s, row) for row in v])  # noqa: E731  (B small)
    poses = np.stack([interp(x), interp(y), interp(unwrapped)], axis=-1)
    if len(t) < 3:
        raise ValueError(f"reference trajectory too short to track: {len(t)} samples at "
                         f"{cfg.discretization_time_s} s (needs >= 3)")
    velocity, curvature = fit_profiles(poses, cfg)
    return Reference(t, poses, velocity, curvature)


def reference_from_trajectory(traj: Trajectory, cfg: LQRConfig) -> Reference:
    """The (B = 1) reference of one planner trajectory."""
    return build_reference(traj.time_s, traj.x, traj.y, traj.heading, cfg)


def lqr_commands(state: EgoStateArray, now_s: float, ref: Reference, cfg: LQRConfig,
                 vehicle: VehicleParameters = PACIFICA) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration (B,) and steering-rate (B,) commands tracking ``ref`` from ``state`` (B,).

    ``now_s`` is the current time on the reference's clock (0 at the planning iteration).
    """
    dt, horizon = cfg.discretization_time_s, cfg.tracking_horizon
    t, poses = ref.time_s, ref.poses
    n = poses.shape[0]
    # initial pose error at the current time (trajectory.get_state_at_time)
    rx = np.array([np.interp(now_s, t, poses[b, :, 0]) for b in range(n)])
    ry = np.array([np.interp(now_s, t, poses[b, :, 1]) for b in range(n)])
    rh = np.array([np.interp(now_s, t, poses[b, :, 2]) for b in range(n)])
    ex, ey = state.x - rx, state.y - ry
    lateral = -ex * np.sin(rh) + ey * np.cos(rh)
    heading_err = wrap_angle(state.heading - rh)
    v0 = np.asarray(state.vx, dtype=np.float64)

    t_fit = t[:-1]
    v_ref = np.array([np.interp(now_s + horizon * dt, t_fit, ref.velocity[b]) for b in range(n)])
    k_times = now_s + dt * np.arange(horizon)
    kappa = np.stack([np.interp(k_times, t_fit, ref.curvature[b]) for b in range(n)])  # (B, H)

    # longitudinal: v_N = v_0 + (N dt) a, one-step LQR
    b_lon, q_lon, r_lon = horizon * dt, cfg.q_longitudinal[0], cfg.r_longitudinal[0]
    accel = b_lon * q_lon * (v_ref - v0) / (b_lon * q_lon * b_lon + r_lon)

    # lateral: compose the LTV dynamics over the horizon with the velocity implied by accel
    v_prof = v0[:, None] + accel[:, None] * dt * np.arange(horizon)[None, :]  # (B, H)
    a_mat = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    b_vec = np.zeros((n, 3))
    g_vec = np.zeros((n, 3))
    for k in range(horizon):  # 10 steps, vectorized over the batch
        step = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
        step[:, 0, 1] = v_prof[:, k] * dt
        step[:, 1, 2] = v_prof[:, k] * dt / vehicle.wheel_base
        a_mat = step @ a_mat
        b_vec = np.einsum("bij,bj->bi", step, b_vec)
        b_vec[:, 2] += dt
        g_vec = np.einsum("bij,bj->bi", step, g_vec)
        g_vec[:, 1] -= v_prof[:, k] * kappa[:, k] * dt
    x0 = np.stack([lateral, heading_err, np.asarray(state.steering_angle, dtype=np.float64)], axis=1)
    err = np.einsum("bij,bj->bi", a_mat, x0) + g_vec
    err[:, 1:] = wrap_angle(err[:, 1:])  # heading and steering are angle differences
    q_lat = np.asarray(cfg.q_lateral)
    steer_rate = -(b_vec * q_lat * err).sum(1) / ((b_vec * q_lat * b_vec).sum(1) + cfg.r_lateral[0])

    stop = (v_ref <= cfg.stopping_velocity_mps) & (v0 <= cfg.stopping_velocity_mps)
    accel = np.where(stop, -cfg.stopping_proportional_gain * (v0 - v_ref), accel)
    steer_rate = np.where(stop, 0.0, steer_rate)
    return accel, steer_rate


def propagate(state: EgoStateArray, accel_cmd: np.ndarray, steer_rate_cmd: np.ndarray, dt_s: float,
              cfg: BicycleConfig, vehicle: VehicleParameters = PACIFICA) -> EgoStateArray:
    """One explicit-Euler kinematic-bicycle step of ``dt_s`` (devkit KinematicBicycleModel).

    Position and heading integrate the *current* speed and steering; speed integrates the lagged
    acceleration; lateral velocity and acceleration are 0 (rear-axle reference).
    """
    a0, delta0 = np.asarray(state.ax, dtype=np.float64), np.asarray(state.steering_angle, dtype=np.float64)
    accel = a0 + dt_s / (dt_s + cfg.accel_time_constant_s) * (accel_cmd - a0)
    ideal_delta = delta0 + dt_s * steer_rate_cmd
    delta_lag = delta0 + dt_s / (dt_s + cfg.steering_angle_time_constant_s) * (ideal_delta - delta0)
    steer_rate = (delta_lag - delta0) / dt_s
    v = np.asarray(state.vx, dtype=np.float64)
    x = state.x + v * np.cos(state.heading) * dt_s
    y = state.y + v * np.sin(state.heading) * dt_s
    heading = wrap_angle(state.heading + v * np.tan(delta0) / vehicle.wheel_base * dt_s)
    v_next = v + accel * dt_s
    delta = np.clip(delta0 + steer_rate * dt_s, -cfg.max_steering_angle_rad, cfg.max_steering_angle_rad)
    yaw_rate = v_next * np.tan(delta) / vehicle.wheel_base
    yaw_accel = (yaw_rate - state.yaw_rate) / dt_s
    time_us = np.asarray(state.time_us) + int(round(dt_s * _US))
    zero = np.zeros_like(x)
    return EgoStateArray(time_us, x, y, heading, v_next, zero, accel, zero.copy(), delta, steer_rate,
                         yaw_rate, yaw_accel)


@dataclass(frozen=True)
class TwoStageController:
    """LQR tracker + kinematic bicycle with the devkit's parameters."""

    lqr: LQRConfig
    bicycle: BicycleConfig
    vehicle: VehicleParameters = PACIFICA

    def step(self, state: EgoStateArray, trajectory: Trajectory, dt_s: float) -> EgoStateArray:
        """The next ego state (0-d fields) after tracking ``trajectory`` (planned now) for ``dt_s``."""
        ref = reference_from_trajectory(trajectory, self.lqr)
        s1 = state[None] if np.ndim(state.x) == 0 else state
        accel, rate = lqr_commands(s1, 0.0, ref, self.lqr, self.vehicle)
        return propagate(s1, accel, rate, dt_s, self.bicycle, self.vehicle)[0]

    def simulate(self, state: EgoStateArray, time_s: np.ndarray, x: np.ndarray, y: np.ndarray,
                 heading: np.ndarray, n_steps: int) -> EgoStateArray:
        """Track B references (poses (B, K) on the shared grid ``time_s`` (K,), s from now) from
        the same initial ``state`` (0-d) for ``n_steps`` steps of ``discretization_time_s``.

        Returns (B, n_steps + 1) states, column 0 = the initial state (PDM-Closed's proposal
        simulation). The fitted profiles are computed once per reference, as PDM's batch tracker.
        """
        ref = build_reference(time_s, x, y, heading, self.lqr)
        n, dt = ref.poses.shape[0], self.lqr.discretization_time_s
        cur = EgoStateArray(*(np.repeat(np.atleast_1d(getattr(state, f)), n) for f in EgoStateArray.__dataclass_fields__))
        out = [cur]
        for k in range(n_steps):
            accel, rate = lqr_commands(cur, k * dt, ref, self.lqr, self.vehicle)
            cur = propagate(cur, accel, rate, dt, self.bicycle, self.vehicle)
            out.append(cur)
        return EgoStateArray(*(np.stack([getattr(s, f) for s in out], axis=1) for f in EgoStateArray.__dataclass_fields__))

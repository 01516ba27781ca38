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

from cafe_ad.constants import US_PER_S
from cafe_ad.geometry import wrap_angle
from cafe_ad.nuplan.vehicle import PACIFICA, VehicleParameters
from cafe_ad.sim.config import BicycleConfig, LQRConfig
from cafe_ad.sim.state import EgoStateArray, Trajectory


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
    start, end, step = round(start_s * US_PER_S), round(end_s * US_PER_S), int(dt_s * US_PER_S)
    t = np.arange(start, end, step, dtype=np.int64)
    if t[-1] + step <= end:
        t = np.append(t, t[-1] + step)
    return t / US_PER_S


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


def _integration_weights(m: int, dt: float) -> np.ndarray:
    """(M,) l with L[k, i] = l_i [k >= i] for the integration matrix L (l_0 = dt, l_i = dt²)."""
    return np.r_[dt, np.full(m - 1, dt * dt)]


def _reverse_cumsum(a: np.ndarray) -> np.ndarray:
    """(B, M) r with r[:, i] = sum_{k >= i} a[:, k]."""
    return np.cumsum(a[:, ::-1], axis=1)[:, ::-1]


def fit_profiles(poses: np.ndarray, cfg: LQRConfig) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and curvature fits of (B, K, 3) poses sampled every ``cfg.discretization_time_s``.

    Returns velocity (B, K-1) and curvature (B, K-1) (devkit
    ``get_velocity_curvature_profiles_with_derivatives_from_poses``).

    Equivalent-but-different computation: the curvature normal matrix (v L)'(v L) + Q and its
    right-hand side use L's structure (L[k, i] = l_i for k >= i), i.e. (l_i l_j) sum_{k >= max(i, j)}
    v_k², instead of a dense (M, M, M) product; the same minimiser up to rounding
    (tests/sim/test_controller_equivalence.py).
    """
    dt = cfg.discretization_time_s
    disp = np.diff(poses, axis=1)  # (B, M, 3), M = K - 1
    m = disp.shape[1]
    heading = poses[:, :-1, 2]
    along = disp[..., 0] * np.cos(heading) + disp[..., 1] * np.sin(heading)  # (B, M)
    lw = _integration_weights(m, dt)
    sol = _reverse_cumsum(along) * lw @ _velocity_solver(m, dt, cfg.jerk_penalty).T  # L'along, solved
    velocity = _profile(sol[:, 0], sol[:, 1:], dt)  # (B, M)

    dpsi = wrap_angle(disp[..., 2])
    tail = _reverse_cumsum(velocity * velocity)  # (B, M): sum_{k >= i} v_k²
    idx = np.arange(m)
    normal = tail[:, np.maximum(idx[:, None], idx[None, :])] * np.outer(lw, lw)
    normal[:, 0, 0] += cfg.initial_curvature_penalty
    normal[:, idx[1:], idx[1:]] += cfg.curvature_rate_penalty
    rhs = _reverse_cumsum(velocity * dpsi) * lw
    sol = np.linalg.solve(normal, rhs[..., None])[..., 0]  # Q > 0: same minimiser as the devkit's pinv
    curvature = _profile(sol[:, 0], sol[:, 1:], dt)
    return velocity, curvature


def interp_rows(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """(B, Q): ``np.interp(x, xp, fp[b])`` for every row of ``fp`` (B, K) on the shared grid ``xp``
    (K,) at the query points ``x`` (Q,). Same arithmetic as numpy's interp (slope form, ends clamped,
    the last grid point exact), so the values are identical; one vectorized gather for all rows."""
    x = np.atleast_1d(np.asarray(x, dtype=np.float64))
    if len(xp) < 2:
        return np.repeat(fp[:, :1], len(x), axis=1)
    j = np.clip(np.searchsorted(xp, x, side="right") - 1, 0, len(xp) - 2)
    slope = (fp[:, j + 1] - fp[:, j]) / (xp[j + 1] - xp[j])
    out = slope * (x - xp[j]) + fp[:, j]
    out = np.where(x < xp[0], fp[:, :1], out)
    return np.where(x >= xp[-1], fp[:, -1:], out)


def build_reference(time_s: np.ndarray, x: np.ndarray, y: np.ndarray, heading: np.ndarray, cfg: LQRConfig) -> Reference:
    """Resample B trajectories sharing the time grid ``time_s`` (K0,) with poses (B, K0) and fit them."""
    t = resample_times(float(time_s[0]), float(time_s[-1]), cfg.discretization_time_s)
    x, y, heading = (np.atleast_2d(np.asarray(a, dtype=np.float64)) for a in (x, y, heading))
    unwrapped = np.unwrap(heading, axis=1)
    n = len(x)
    rows = interp_rows(t, np.asarray(time_s, dtype=np.float64), np.concatenate([x, y, unwrapped]))  # (3B, K)
    poses = np.moveaxis(rows.reshape(3, n, len(t)), 0, -1)
    if len(t) < 3:
        raise ValueError(
            f"reference trajectory too short to track: {len(t)} samples at {cfg.discretization_time_s} s (needs >= 3)"
        )
    velocity, curvature = fit_profiles(poses, cfg)
    return Reference(t, poses, velocity, curvature)


def reference_from_trajectory(traj: Trajectory, cfg: LQRConfig) -> Reference:
    """The (B = 1) reference of one planner trajectory."""
    return build_reference(traj.time_s, traj.x, traj.y, traj.heading, cfg)


@dataclass(frozen=True)
class _Targets:
    """What the LQR reads from the reference at Q query times ("now"), per trajectory (B rows).

    Attributes: x, y, heading: (B, Q) reference pose at now; v_ref: (B, Q) fitted speed at
    now + horizon dt; kappa: (B, Q, H) fitted curvature at now + k dt, k < H.
    """

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    v_ref: np.ndarray
    kappa: np.ndarray


def _targets(ref: Reference, now_s: np.ndarray, cfg: LQRConfig) -> _Targets:
    """Interpolate the reference at all (Q,) query times at once (trajectory.get_state_at_time)."""
    dt, horizon = cfg.discretization_time_s, cfg.tracking_horizon
    now = np.atleast_1d(np.asarray(now_s, dtype=np.float64))
    n, q = ref.poses.shape[0], len(now)
    pose = interp_rows(now, ref.time_s, np.moveaxis(ref.poses, -1, 0).reshape(3 * n, -1)).reshape(3, n, q)
    # speed 1 s ahead and curvature over the horizon share the fit grid: one interpolation
    ahead = np.concatenate([now + horizon * dt, (now[:, None] + dt * np.arange(horizon)[None, :]).reshape(-1)])
    fit = interp_rows(ahead, ref.time_s[:-1], np.concatenate([ref.velocity, ref.curvature]))  # (2B, Q + Q H)
    return _Targets(pose[0], pose[1], pose[2], fit[:n, :q], fit[n:, q:].reshape(n, q, horizon))


def _exclusive_cumsum(a: np.ndarray) -> np.ndarray:
    """(B, H) sums of a[:, :k] for k < H."""
    return np.cumsum(a, axis=1) - a


def _lqr(
    x: np.ndarray,
    y: np.ndarray,
    heading: np.ndarray,
    v0: np.ndarray,
    steer: np.ndarray,
    rx: np.ndarray,
    ry: np.ndarray,
    rh: np.ndarray,
    v_ref: np.ndarray,
    kappa: np.ndarray,
    cfg: LQRConfig,
    wheel_base: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(accel, steering rate) (B,) from the state (B,) and the reference targets (B,) / (B, H).

    The lateral model x_{k+1} = S_k x_k + dt·u e_2 - v_k κ_k dt e_1 (x = [lateral, heading,
    steering] errors, u the steering rate) has S_k = I + v_k dt (E_01 + E_12 / L) unitriangular, so
    its H-step composition is written with cumulative sums instead of H 3x3 matrix products
    (equivalent-but-different computation, same values up to rounding:
    tests/sim/test_controller_equivalence.py).
    """
    dt, horizon = cfg.discretization_time_s, cfg.tracking_horizon
    sin_h, cos_h = np.sin(rh), np.cos(rh)
    lateral = (y - ry) * cos_h - (x - rx) * sin_h
    heading_err = wrap_angle(heading - rh)

    # longitudinal: v_N = v_0 + (N dt) a, one-step LQR
    b_lon, q_lon, r_lon = horizon * dt, cfg.q_longitudinal[0], cfg.r_longitudinal[0]
    accel = b_lon * q_lon * (v_ref - v0) / (b_lon * q_lon * b_lon + r_lon)

    # lateral: compose the LTV dynamics over the horizon with the velocity implied by accel
    steps = np.arange(horizon)
    a_k = (v0[:, None] + accel[:, None] * dt * steps) * dt  # (B, H) lateral error <- heading error
    b_k = a_k / wheel_base  # heading error <- steering angle
    c_k = a_k * kappa  # heading error <- reference curvature
    # free response from [lateral, heading_err, steer]: the steering stays, the heading error
    # integrates steering and curvature, the lateral error integrates the heading error
    heading_k = heading_err[:, None] + steer[:, None] * _exclusive_cumsum(b_k) - _exclusive_cumsum(c_k)
    e_lat = lateral + (a_k * heading_k).sum(1)
    e_head = wrap_angle(heading_err + steer * b_k.sum(1) - c_k.sum(1))  # angle differences
    e_steer = wrap_angle(steer)
    # response to a unit steering rate: steering H dt, heading sum_k b_k k dt, lateral sum_k a_k (heading at k)
    steer_in = dt * steps
    g_head = (b_k * steer_in).sum(1)
    g_lat = (a_k * _exclusive_cumsum(b_k * steer_in)).sum(1)
    g_steer = horizon * dt
    q0, q1, q2 = cfg.q_lateral
    num = q0 * g_lat * e_lat + q1 * g_head * e_head + q2 * g_steer * e_steer
    steer_rate = -num / (q0 * g_lat * g_lat + q1 * g_head * g_head + q2 * g_steer * g_steer + cfg.r_lateral[0])

    stop = (v_ref <= cfg.stopping_velocity_mps) & (v0 <= cfg.stopping_velocity_mps)
    accel = np.where(stop, -cfg.stopping_proportional_gain * (v0 - v_ref), accel)
    steer_rate = np.where(stop, 0.0, steer_rate)
    return accel, steer_rate


def lqr_commands(
    state: EgoStateArray, now_s: float, ref: Reference, cfg: LQRConfig, vehicle: VehicleParameters = PACIFICA
) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration (B,) and steering-rate (B,) commands tracking ``ref`` from ``state`` (B,).

    ``now_s`` is the current time on the reference's clock (0 at the planning iteration).
    """
    tg = _targets(ref, np.array([now_s]), cfg)
    f64 = lambda a: np.asarray(a, dtype=np.float64)  # noqa: E731
    return _lqr(
        f64(state.x),
        f64(state.y),
        f64(state.heading),
        f64(state.vx),
        f64(state.steering_angle),
        tg.x[:, 0],
        tg.y[:, 0],
        tg.heading[:, 0],
        tg.v_ref[:, 0],
        tg.kappa[:, 0],
        cfg,
        vehicle.wheel_base,
    )


def _bicycle(
    x,
    y,
    heading,
    v,
    a0,
    delta0,
    yaw_rate0,
    accel_cmd,
    steer_rate_cmd,
    dt_s: float,
    cfg: BicycleConfig,
    wheel_base: float,
) -> tuple[np.ndarray, ...]:
    """Array form of ``propagate``: (x, y, heading, v, accel, delta, steer_rate, yaw_rate, yaw_accel)."""
    accel = a0 + dt_s / (dt_s + cfg.accel_time_constant_s) * (accel_cmd - a0)
    ideal_delta = delta0 + dt_s * steer_rate_cmd
    delta_lag = delta0 + dt_s / (dt_s + cfg.steering_angle_time_constant_s) * (ideal_delta - delta0)
    steer_rate = (delta_lag - delta0) / dt_s
    x_next = x + v * np.cos(heading) * dt_s
    y_next = y + v * np.sin(heading) * dt_s
    heading_next = wrap_angle(heading + v * np.tan(delta0) / wheel_base * dt_s)
    v_next = v + accel * dt_s
    delta = np.clip(delta0 + steer_rate * dt_s, -cfg.max_steering_angle_rad, cfg.max_steering_angle_rad)
    yaw_rate = v_next * np.tan(delta) / wheel_base
    yaw_accel = (yaw_rate - yaw_rate0) / dt_s
    return x_next, y_next, heading_next, v_next, accel, delta, steer_rate, yaw_rate, yaw_accel


def propagate(
    state: EgoStateArray,
    accel_cmd: np.ndarray,
    steer_rate_cmd: np.ndarray,
    dt_s: float,
    cfg: BicycleConfig,
    vehicle: VehicleParameters = PACIFICA,
) -> EgoStateArray:
    """One explicit-Euler kinematic-bicycle step of ``dt_s`` (devkit KinematicBicycleModel).

    Position and heading integrate the *current* speed and steering; speed integrates the lagged
    acceleration; lateral velocity and acceleration are 0 (rear-axle reference).
    """
    f64 = lambda a: np.asarray(a, dtype=np.float64)  # noqa: E731
    x, y, heading, v, accel, delta, steer_rate, yaw_rate, yaw_accel = _bicycle(
        state.x,
        state.y,
        state.heading,
        f64(state.vx),
        f64(state.ax),
        f64(state.steering_angle),
        state.yaw_rate,
        accel_cmd,
        steer_rate_cmd,
        dt_s,
        cfg,
        vehicle.wheel_base,
    )
    time_us = np.asarray(state.time_us) + int(round(dt_s * US_PER_S))
    zero = np.zeros_like(x)
    return EgoStateArray(time_us, x, y, heading, v, zero, accel, zero.copy(), delta, steer_rate, yaw_rate, yaw_accel)


# EgoStateArray fields the bicycle step updates, in ``_bicycle``'s return order
_DYNAMIC_FIELDS = ("x", "y", "heading", "vx", "ax", "steering_angle", "steering_rate", "yaw_rate", "yaw_accel")


@dataclass(frozen=True)
class TwoStageController:
    """LQR tracker + kinematic bicycle with the devkit's parameters."""

    lqr: LQRConfig
    bicycle: BicycleConfig
    vehicle: VehicleParameters = PACIFICA

    def step(self, state: EgoStateArray, trajectory: Trajectory, dt_s: float) -> EgoStateArray:
        """The next ego state (0-d fields) after tracking ``trajectory`` (planned now) for ``dt_s``."""
        ref = reference_from_trajectory(trajectory, self.lqr)
        tg = _targets(ref, np.zeros(1), self.lqr)
        s = {f: np.atleast_1d(np.asarray(getattr(state, f), dtype=np.float64)) for f in _DYNAMIC_FIELDS}
        wb = self.vehicle.wheel_base
        accel, rate = _lqr(
            s["x"],
            s["y"],
            s["heading"],
            s["vx"],
            s["steering_angle"],
            tg.x[:, 0],
            tg.y[:, 0],
            tg.heading[:, 0],
            tg.v_ref[:, 0],
            tg.kappa[:, 0],
            self.lqr,
            wb,
        )
        nxt = _bicycle(
            s["x"],
            s["y"],
            s["heading"],
            s["vx"],
            s["ax"],
            s["steering_angle"],
            s["yaw_rate"],
            accel,
            rate,
            dt_s,
            self.bicycle,
            wb,
        )
        cols = {f: v[0] for f, v in zip(_DYNAMIC_FIELDS, nxt)}
        cols["time_us"] = np.atleast_1d(np.asarray(state.time_us))[0] + int(round(dt_s * US_PER_S))
        cols["vy"], cols["ay"] = np.float64(0.0), np.float64(0.0)  # rear-axle reference: no lateral motion
        return EgoStateArray(**cols)

    def simulate(
        self, state: EgoStateArray, time_s: np.ndarray, x: np.ndarray, y: np.ndarray, heading: np.ndarray, n_steps: int
    ) -> EgoStateArray:
        """Track B references (poses (B, K) on the shared grid ``time_s`` (K,), s from now) from
        the same initial ``state`` (0-d) for ``n_steps`` steps of ``discretization_time_s``.

        Returns (B, n_steps + 1) states, column 0 = the initial state (PDM-Closed's proposal
        simulation). The fitted profiles are computed once per reference, as PDM's batch tracker;
        the reference is read at every step's time in one vectorized interpolation up front.
        """
        ref = build_reference(time_s, x, y, heading, self.lqr)
        n, dt, wb = ref.poses.shape[0], self.lqr.discretization_time_s, self.vehicle.wheel_base
        init = {f: np.repeat(np.atleast_1d(getattr(state, f)), n) for f in EgoStateArray.__dataclass_fields__}
        tg = _targets(ref, np.arange(n_steps) * dt, self.lqr)
        cur = tuple(init[f].astype(np.float64) for f in _DYNAMIC_FIELDS)
        out = [cur]
        for k in range(n_steps):
            px, py, ph, pv, _, pdelta, _, pyaw, _ = cur
            accel, rate = _lqr(
                px,
                py,
                ph,
                pv,
                pdelta,
                tg.x[:, k],
                tg.y[:, k],
                tg.heading[:, k],
                tg.v_ref[:, k],
                tg.kappa[:, k],
                self.lqr,
                wb,
            )
            cur = _bicycle(px, py, ph, pv, cur[4], pdelta, pyaw, accel, rate, dt, self.bicycle, wb)
            out.append(cur)
        cols = {f: np.stack([s[i] for s in out], axis=1) for i, f in enumerate(_DYNAMIC_FIELDS)}
        step_us = np.arange(n_steps + 1, dtype=np.int64) * int(round(dt * US_PER_S))
        cols["time_us"] = np.asarray(init["time_us"], dtype=np.int64)[:, None] + step_us[None, :]
        zero = np.zeros((n, n_steps + 1))
        for f in ("vy", "ay"):  # simulated states have no lateral velocity / acceleration
            cols[f] = zero.copy()
            cols[f][:, 0] = init[f]
        return EgoStateArray(**cols)

"""The vectorized two-stage controller equals its first, literal implementation (kept below as the
reference): per-row ``np.interp``, the dense (M, M, M) curvature normal matrix and the H-step
3x3 LTV matrix products. Tolerances: poses are interpolated with numpy's own arithmetic (exact);
the fits and the closed loop differ by summation order only (measured <= 2e-12, asserted 1e-9)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.geometry import wrap_angle
from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.controller import (
    TwoStageController,
    _integration_matrix,
    _profile,
    _velocity_solver,
    build_reference,
    fit_profiles,
    interp_rows,
    lqr_commands,
    propagate,
    resample_times,
)
from cafe_ad.sim.state import EgoStateArray, Trajectory
from tests.support.feature_world import PARAMS

CFG = load_sim_config(PARAMS)
CTRL = TwoStageController(CFG.lqr, CFG.bicycle)
TOL = 1e-9


# -- the reference implementation (the controller as first written) ----------------------------
def ref_fit_profiles(poses, cfg):
    dt = cfg.discretization_time_s
    disp = np.diff(poses, axis=1)
    m = disp.shape[1]
    heading = poses[:, :-1, 2]
    along = disp[..., 0] * np.cos(heading) + disp[..., 1] * np.sin(heading)
    lmat = _integration_matrix(m, dt)
    sol = (_velocity_solver(m, dt, cfg.jerk_penalty) @ (lmat.T @ along.T)).T
    velocity = _profile(sol[:, 0], sol[:, 1:], dt)
    dpsi = wrap_angle(disp[..., 2])
    a = velocity[:, :, None] * lmat[None]
    q = np.diag(np.r_[cfg.initial_curvature_penalty, np.full(m - 1, cfg.curvature_rate_penalty)])
    normal = np.einsum("bki,bkj->bij", a, a) + q
    rhs = np.einsum("bki,bk->bi", a, dpsi)
    sol = np.linalg.solve(normal, rhs[..., None])[..., 0]
    return velocity, _profile(sol[:, 0], sol[:, 1:], dt)


def ref_poses(time_s, x, y, heading, cfg):
    t = resample_times(float(time_s[0]), float(time_s[-1]), cfg.discretization_time_s)
    x, y, heading = (np.atleast_2d(a) for a in (x, y, heading))
    interp = lambda v: np.stack([np.interp(t, time_s, row) for row in v])  # noqa: E731
    return t, np.stack([interp(x), interp(y), interp(np.unwrap(heading, axis=1))], axis=-1)


def ref_lqr(state, now_s, t, poses, velocity, curvature, cfg, vehicle=PACIFICA):
    dt, horizon = cfg.discretization_time_s, cfg.tracking_horizon
    n = poses.shape[0]
    rx = np.array([np.interp(now_s, t, poses[b, :, 0]) for b in range(n)])
    ry = np.array([np.interp(now_s, t, poses[b, :, 1]) for b in range(n)])
    rh = np.array([np.interp(now_s, t, poses[b, :, 2]) for b in range(n)])
    ex, ey = state.x - rx, state.y - ry
    lateral = -ex * np.sin(rh) + ey * np.cos(rh)
    heading_err = wrap_angle(state.heading - rh)
    v0 = np.asarray(state.vx, dtype=np.float64)
    t_fit = t[:-1]
    v_ref = np.array([np.interp(now_s + horizon * dt, t_fit, velocity[b]) for b in range(n)])
    k_times = now_s + dt * np.arange(horizon)
    kappa = np.stack([np.interp(k_times, t_fit, curvature[b]) for b in range(n)])
    b_lon, q_lon, r_lon = horizon * dt, cfg.q_longitudinal[0], cfg.r_longitudinal[0]
    accel = b_lon * q_lon * (v_ref - v0) / (b_lon * q_lon * b_lon + r_lon)
    v_prof = v0[:, None] + accel[:, None] * dt * np.arange(horizon)[None, :]
    a_mat = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    b_vec, g_vec = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(horizon):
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
    err[:, 1:] = wrap_angle(err[:, 1:])
    q_lat = np.asarray(cfg.q_lateral)
    steer_rate = -(b_vec * q_lat * err).sum(1) / ((b_vec * q_lat * b_vec).sum(1) + cfg.r_lateral[0])
    stop = (v_ref <= cfg.stopping_velocity_mps) & (v0 <= cfg.stopping_velocity_mps)
    accel = np.where(stop, -cfg.stopping_proportional_gain * (v0 - v_ref), accel)
    return accel, np.where(stop, 0.0, steer_rate)


def ref_simulate(state, time_s, x, y, heading, n_steps, cfg=CFG):
    t, poses = ref_poses(time_s, x, y, heading, cfg.lqr)
    velocity, curvature = ref_fit_profiles(poses, cfg.lqr)
    n, dt = poses.shape[0], cfg.lqr.discretization_time_s
    cur = EgoStateArray(*(np.repeat(np.atleast_1d(getattr(state, f)), n) for f in EgoStateArray.__dataclass_fields__))
    out = [cur]
    for k in range(n_steps):
        accel, rate = ref_lqr(cur, k * dt, t, poses, velocity, curvature, cfg.lqr)
        cur = propagate(cur, accel, rate, dt, cfg.bicycle)
        out.append(cur)
    return EgoStateArray(*(np.stack([getattr(s, f) for s in out], axis=1) for f in EgoStateArray.__dataclass_fields__))


# -- random references ------------------------------------------------------------------------
def _references(seed: int, batch: int, samples: int, slow: bool):
    """(time_s, x, y, heading, initial state) for ``batch`` noisy arcs at 0.1 s (near standstill if slow)."""
    rng = np.random.default_rng(seed)
    t = np.arange(samples) * 0.1
    v = rng.uniform(0.0, 0.3, (batch, 1)) if slow else rng.uniform(0.0, 15.0, (batch, 1))
    acc = np.zeros((batch, 1)) if slow else rng.uniform(-3.0, 3.0, (batch, 1))
    speed = np.maximum(v + acc * t, 0.0)
    h = rng.uniform(-np.pi, np.pi, (batch, 1)) + rng.uniform(-0.1, 0.1, (batch, 1)) * np.cumsum(speed * 0.1, axis=1)
    h = h + rng.normal(0.0, 0.01, h.shape)
    x = 1000.0 + np.cumsum(np.cos(h) * speed * 0.1, axis=1) + rng.normal(0.0, 0.05, h.shape)
    y = -500.0 + np.cumsum(np.sin(h) * speed * 0.1, axis=1)
    state = EgoStateArray.build(
        0,
        x[0, 0] + rng.normal(0, 0.5),
        y[0, 0] + rng.normal(0, 0.5),
        h[0, 0] + rng.normal(0, 0.1),
        max(float(v[0, 0]) + rng.normal(0, 1.0), 0.0),
        ax=rng.normal(),
        steering_angle=rng.normal(0, 0.1),
        yaw_rate=rng.normal(0, 0.1),
    )
    return t, x, y, wrap_angle(h), state


@settings(max_examples=40, deadline=None)
@given(xq=st.lists(st.floats(-2.0, 12.0), min_size=1, max_size=20), seed=st.integers(0, 2**16))
def test_interp_rows_is_numpy_interp(xq, seed):
    rng = np.random.default_rng(seed)
    xp = np.cumsum(rng.uniform(0.01, 1.0, 12))
    xq = np.r_[xq, xp[[0, 5, -1]]]  # grid points exactly, including both ends
    fp = rng.normal(size=(4, 12)) * 100.0
    expect = np.stack([np.interp(xq, xp, row) for row in fp])
    assert np.array_equal(interp_rows(xq, xp, fp), expect)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), batch=st.integers(1, 15), samples=st.integers(3, 81), slow=st.booleans())
def test_reference_fit_equals_dense_fit(seed, batch, samples, slow):
    t, x, y, h, _ = _references(seed, batch, samples, slow)
    ref = build_reference(t, x, y, h, CFG.lqr)
    t0, poses = ref_poses(t, x, y, h, CFG.lqr)
    assert np.array_equal(ref.time_s, t0) and np.array_equal(ref.poses, poses)
    velocity, curvature = ref_fit_profiles(poses, CFG.lqr)
    np.testing.assert_allclose(ref.velocity, velocity, rtol=0, atol=TOL)
    np.testing.assert_allclose(ref.curvature, curvature, rtol=0, atol=TOL)
    np.testing.assert_allclose(fit_profiles(poses, CFG.lqr)[1], curvature, rtol=0, atol=TOL)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    batch=st.integers(1, 15),
    samples=st.integers(5, 81),
    steps=st.integers(1, 40),
    slow=st.booleans(),
)
def test_batch_simulation_equals_reference_loop(seed, batch, samples, steps, slow):
    t, x, y, h, state = _references(seed, batch, samples, slow)
    got = CTRL.simulate(state, t, x, y, h, steps)
    expect = ref_simulate(state, t, x, y, h, steps)
    for f in EgoStateArray.__dataclass_fields__:
        a, b = getattr(got, f), getattr(expect, f)
        assert a.shape == b.shape and a.dtype == b.dtype, f
        diff = wrap_angle(a - b) if f == "heading" else a - b
        np.testing.assert_allclose(diff, 0.0, rtol=0, atol=TOL, err_msg=f)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), samples=st.integers(3, 81), slow=st.booleans(), now_steps=st.integers(0, 30))
def test_step_and_commands_equal_reference(seed, samples, slow, now_steps):
    t, x, y, h, state = _references(seed, 1, samples, slow)
    traj = Trajectory.from_arrays(t, x[0], y[0], h[0])
    t0, poses = ref_poses(t, x, y, h, CFG.lqr)
    velocity, curvature = ref_fit_profiles(poses, CFG.lqr)
    s1 = state[None]
    now = now_steps * CFG.lqr.discretization_time_s
    accel, rate = lqr_commands(s1, now, build_reference(t, x, y, h, CFG.lqr), CFG.lqr)
    accel0, rate0 = ref_lqr(s1, now, t0, poses, velocity, curvature, CFG.lqr)
    np.testing.assert_allclose(accel, accel0, rtol=0, atol=TOL)
    np.testing.assert_allclose(rate, rate0, rtol=0, atol=TOL)
    got = CTRL.step(state, traj, 0.1)
    a0, r0 = ref_lqr(s1, 0.0, t0, poses, velocity, curvature, CFG.lqr)
    expect = propagate(s1, a0, r0, 0.1, CFG.bicycle)[0]
    for f in EgoStateArray.__dataclass_fields__:
        assert np.shape(getattr(got, f)) == (), f
        np.testing.assert_allclose(getattr(got, f), getattr(expect, f), rtol=0, atol=TOL, err_msg=f)

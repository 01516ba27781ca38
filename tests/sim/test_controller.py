"""The two-stage controller tracks references; profile fit and bicycle step behave as the devkit's."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.sim.config import load_sim_config
from cafe_ad.sim.controller import TwoStageController, fit_profiles, propagate, resample_times
from cafe_ad.sim.state import EgoStateArray, Trajectory
from tests.support.feature_world import PARAMS

CFG = load_sim_config(PARAMS)
CTRL = TwoStageController(CFG.lqr, CFG.bicycle)
HORIZON = np.arange(0.0, 8.01, 0.5)  # a planner's 8 s at 0.5 s


def _closed_loop(state, make_traj, steps=150):
    out = []
    for _ in range(steps):
        state = CTRL.step(state, make_traj(state), 0.1)
        out.append(state)
    return EgoStateArray.concat(out)


def test_straight_line_converges_from_an_offset():
    v = 8.0
    traj = lambda s: Trajectory.from_arrays(HORIZON, s.x + v * HORIZON, 0.0 * HORIZON, 0.0 * HORIZON)  # noqa: E731
    states = _closed_loop(EgoStateArray.build(0, 0.0, 0.5, 0.0, v), traj)
    assert (
        np.abs(states.y[50:]).max() < 0.06 and np.abs(states.y[100:]).max() < 0.015
    )  # 0.5 m offset: 5.2 cm after 5 s, 1.0 cm after 10 s
    assert np.abs(states.vx[-50:] - v).max() < 0.05


def test_arc_tracking_within_30cm():
    radius, v = 30.0, 8.0

    def traj(s):
        s0 = np.arctan2(s.x, radius - s.y) * radius  # arc length of the ego's projection
        th = (s0 + v * HORIZON) / radius
        return Trajectory.from_arrays(HORIZON, radius * np.sin(th), radius - radius * np.cos(th), th)

    steady = np.arctan(CTRL.vehicle.wheel_base / radius)
    states = _closed_loop(EgoStateArray.build(0, 0.0, 0.0, 0.0, v, steering_angle=steady), traj)
    lateral = radius - np.hypot(states.x, radius - states.y)
    assert np.abs(lateral[30:]).max() < 0.3  # measured 0.15-0.3 m (outward bias of the one-step LQR)
    assert np.abs(states.vx[30:] - v).max() < 0.1


def test_stopping_controller_near_standstill():
    traj = Trajectory.from_arrays(HORIZON, np.zeros_like(HORIZON), 0 * HORIZON, 0 * HORIZON)
    nxt = CTRL.step(EgoStateArray.build(0, 0.0, 0.0, 0.0, 0.1, steering_angle=0.2), traj, 0.1)
    # P controller: a_cmd = -0.5 * 0.1, lagged by dt / (dt + 0.2); steering rate 0 keeps the angle
    np.testing.assert_allclose(nxt.ax, -0.05 * 0.1 / 0.3)
    np.testing.assert_allclose(nxt.steering_angle, 0.2)


@settings(max_examples=30, deadline=None)
@given(v0=st.floats(0.0, 20.0), a=st.floats(-3.0, 3.0), kappa=st.floats(-0.1, 0.1))
def test_profile_fit_recovers_constant_accel_and_curvature(v0, a, kappa):
    dt = CFG.lqr.discretization_time_s
    t = np.arange(81) * dt
    s = v0 * t + 0.5 * a * t**2
    speed = v0 + a * t
    if np.any(speed < 0.5):
        return
    th = kappa * s
    x = np.concatenate([[0.0], np.cumsum(np.cos(th[:-1]) * np.diff(s))])
    y = np.concatenate([[0.0], np.cumsum(np.sin(th[:-1]) * np.diff(s))])
    velocity, curvature = fit_profiles(np.stack([x, y, th], axis=-1)[None], CFG.lqr)
    np.testing.assert_allclose(velocity[0], speed[:-1] + 0.5 * a * dt, atol=0.02)
    np.testing.assert_allclose(curvature[0, 5:], kappa, atol=2e-3)


def test_bicycle_step_matches_hand_computation():
    s = EgoStateArray.build(0, [1.0], [2.0], [0.3], [5.0], ax=[1.0], steering_angle=[0.1], yaw_rate=[0.2])
    n = propagate(s, np.array([2.0]), np.array([0.5]), 0.1, CFG.bicycle)
    a = 1.0 + 0.1 / 0.3 * (2.0 - 1.0)
    delta = 0.1 + 0.1 / 0.15 * (0.1 * 0.5)
    np.testing.assert_allclose(n.x, 1.0 + 5.0 * np.cos(0.3) * 0.1)
    np.testing.assert_allclose(n.heading, 0.3 + 5.0 * np.tan(0.1) / 3.089 * 0.1)
    np.testing.assert_allclose(n.vx, 5.0 + a * 0.1)
    np.testing.assert_allclose(n.steering_angle, delta)
    np.testing.assert_allclose(n.yaw_rate, (5.0 + a * 0.1) * np.tan(delta) / 3.089)
    assert n.vy[0] == 0.0 and n.ay[0] == 0.0 and n.time_us[0] == 100_000


def test_batch_simulation_equals_single_runs():
    t = np.arange(0.0, 4.01, 0.1)
    offsets = np.array([-1.0, 0.0, 1.0])
    x = np.tile(6.0 * t, (3, 1))
    y = offsets[:, None] + 0.0 * t
    init = EgoStateArray.build(0, 0.0, 0.0, 0.0, 6.0)
    batch = CTRL.simulate(init, t, x, y, np.zeros_like(x), 40)
    assert batch.shape == (3, 41)
    for b in range(3):
        single = CTRL.simulate(init, t, x[b : b + 1], y[b : b + 1], np.zeros_like(x[:1]), 40)
        np.testing.assert_allclose(batch.y[b], single.y[0], atol=1e-12)
    assert batch.y[0, -1] < -0.5 and batch.y[2, -1] > 0.5  # moving toward the offset references


def test_resample_times_includes_aligned_end():
    np.testing.assert_allclose(resample_times(0.0, 1.0, 0.1), np.arange(11) * 0.1)
    np.testing.assert_allclose(resample_times(0.0, 0.95, 0.1), np.arange(10) * 0.1)

"""nuPlan's open-loop metrics and score (OLS) on constructed plans, values computed by hand."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.sim.metrics import compute_metrics
from cafe_ad.sim.metrics.aggregate import scenario_score
from cafe_ad.sim.metrics.inputs import OpenLoopSource
from tests.sim.metric_fixtures import metrics_config, network, scenario, straight_ego

OLS_METRICS = (
    "planner_expert_average_l2_error_within_bound",
    "planner_expert_final_l2_error_within_bound",
    "planner_expert_average_heading_error_within_bound",
    "planner_expert_final_heading_error_within_bound",
    "planner_miss_rate_within_bound",
)
D = PACIFICA.rear_axle_to_center


@pytest.fixture(scope="module")
def api():
    return network()


def _expert(frames: int):
    """Box centre at 10 m/s along +x, heading 0, at the 10 Hz iteration spacing."""
    t = np.arange(frames) * 0.1
    return np.stack([10.0 * t, np.zeros_like(t)], axis=-1), np.zeros(frames)


def _plan(lateral_mps: float, heading: float, frame: int = 0):
    """A plan made at ``frame`` whose box centre is at (the expert's x, lateral_mps t) with a
    constant heading, 8 s at 0.5 s (rear-axle poses, as planners return them)."""
    t = np.arange(17) * 0.5
    x = 10.0 * (frame * 0.1 + t)
    return t, x - D * np.cos(heading), lateral_mps * t - D * np.sin(heading), np.full(17, heading)


def _run(api, plans: dict[int, tuple], ego_frames: int, expert_frames: int):
    """Metrics of a run of ``ego_frames`` frames whose plans are ``plans`` {frame: plan} (the log
    expert's own otherwise) and whose expert is known for ``expert_frames`` frames."""
    xy, h = _expert(expert_frames)
    chosen = [plans.get(f, _plan(0.0, 0.0, f)) for f in range(ego_frames)]
    src = OpenLoopSource(
        tuple(p[0] for p in chosen),
        tuple(p[1] for p in chosen),
        tuple(p[2] for p in chosen),
        tuple(p[3] for p in chosen),
        xy,
        h,
        D,
    )
    ego = straight_ego(0.0, 10.0, ego_frames)
    trace = dataclasses.replace(scenario(ego), open_loop=src)
    cfg = metrics_config()
    values = compute_metrics(trace, api, cfg, OLS_METRICS)
    return values, scenario_score({n: v.score for n, v in values.items()}, cfg.open_loop)


def test_devkit_horizons_thresholds_and_aggregation(api):
    """One sampled frame (a 5-frame run at 10 Hz samples frame 0 only). The plan drifts 0.5 m/s
    sideways with a 0.2 rad heading error: displacements 0.5 k m at k = 1..8 s.
    ADE: mean over horizons 3, 5, 8 of (1.0, 1.5, 2.25) = 1.58333 -> 1 - 1.58333 / 8 = 0.802083;
    FDE: mean(1.5, 2.5, 4.0) = 2.66667 -> 0.666667; AHE = FHE = 0.2 -> 1 - 0.2 / 0.8 = 0.75;
    largest displacements 1.5, 2.5, 4 m under 6, 8, 16 m: no miss -> 1.
    OLS = 1 x (0.802083 + 0.666667 + 2 x 0.75 + 2 x 0.75) / 6 = 0.744792."""
    values, ols = _run(api, {0: _plan(0.5, 0.2)}, ego_frames=5, expert_frames=100)
    got = {n: v.score for n, v in values.items()}
    assert got["planner_expert_average_l2_error_within_bound"] == pytest.approx(1 - (1.0 + 1.5 + 2.25) / 3 / 8)
    assert got["planner_expert_final_l2_error_within_bound"] == pytest.approx(1 - (1.5 + 2.5 + 4.0) / 3 / 8)
    assert got["planner_expert_average_heading_error_within_bound"] == pytest.approx(0.75)
    assert got["planner_expert_final_heading_error_within_bound"] == pytest.approx(0.75)
    assert got["planner_miss_rate_within_bound"] == 1.0
    assert ols == pytest.approx(0.744792, abs=1e-6)


def test_a_miss_rate_over_the_bound_zeroes_the_score(api):
    """Frames 0 and 10 sampled; frame 0's plan drifts 3 m/s sideways: 9 m > 6 m within 3 s,
    so horizon 3's miss rate is 1/2 > 0.3 -> 0, and OLS = 0."""
    values, ols = _run(api, {0: _plan(3.0, 0.0)}, ego_frames=20, expert_frames=100)
    assert values["planner_miss_rate_within_bound"].details["horizon_3"] == 0.5
    assert values["planner_miss_rate_within_bound"].score == 0.0 and ols == 0.0
    # ADE: frame 0 (1 s ... 8 s at 3 m/s: 6, 9, 13.5 mean per horizon), frame 10 exact -> halved
    ade = np.mean([[6.0, 9.0, 13.5], [0.0, 0.0, 0.0]])
    assert values["planner_expert_average_l2_error_within_bound"].score == pytest.approx(1 - ade / 8)


def test_frames_without_the_expert_future_are_left_out(api):
    """Expert known for 85 frames: frame 10 would need frame 90, so only frame 0 counts; with
    no frame left (expert 80 frames) the metrics are invalid."""
    values, _ = _run(api, {10: _plan(3.0, 0.0, 10)}, ego_frames=20, expert_frames=85)
    assert values["planner_miss_rate_within_bound"].score == 1.0  # the drifting frame 10 is not compared
    assert values["planner_expert_average_l2_error_within_bound"].score == pytest.approx(1.0)
    values, _ = _run(api, {}, ego_frames=20, expert_frames=80)
    assert all(not v.valid and np.isnan(v.score) for v in values.values())

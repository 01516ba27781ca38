"""Build the metrics' ScenarioTrace from the simulator's ``SimulationHistory``."""

from __future__ import annotations

import numpy as np

from cafe_ad.nuplan.vehicle import PACIFICA, VehicleParameters
from cafe_ad.sim.history import SimulationHistory
from cafe_ad.sim.metrics.inputs import EgoTrace, OpenLoopSource, ScenarioTrace, TrackFrames
from cafe_ad.sim.state import EgoStateArray


def trace_from_history(history: SimulationHistory, vehicle: VehicleParameters = PACIFICA) -> ScenarioTrace:
    """The ego (rear-axle states, devkit centre acceleration), the per-frame observations and the
    expert's centre positions of one simulated scenario."""
    e = history.ego
    cax, cay = e.center_acceleration(vehicle)
    ego = EgoTrace(
        timestamp_us=np.asarray(e.time_us, np.int64),
        x=np.asarray(e.x, np.float64),
        y=np.asarray(e.y, np.float64),
        heading=np.asarray(e.heading, np.float64),
        speed=np.asarray(e.speed, np.float64),
        center_ax=np.asarray(cax, np.float64),
        center_ay=np.asarray(cay, np.float64),
        accel_magnitude=np.hypot(e.ax, e.ay),
        length=vehicle.length,
        width=vehicle.width,
        rear_axle_to_center=vehicle.rear_axle_to_center,
    )
    obs = history.observations
    counts = [len(o) for o in obs]
    if sum(counts):
        cat = lambda name: np.concatenate([getattr(o, name) for o in obs])  # noqa: E731
        tracks = TrackFrames.build(
            np.repeat(np.arange(len(obs)), counts),
            cat("track_token"),
            cat("category"),
            cat("x"),
            cat("y"),
            cat("heading"),
            cat("length"),
            cat("width"),
            cat("vx"),
            cat("vy"),
        )
    else:
        tracks = TrackFrames.empty()
    ex, ey, eh = history.expert.center(vehicle)
    return ScenarioTrace(
        ego, tracks, np.stack([ex, ey], axis=-1), np.asarray(eh, np.float64), _open_loop_source(history, vehicle)
    )


def _open_loop_source(history: SimulationHistory, vehicle: VehicleParameters) -> OpenLoopSource:
    """Every frame's plan and the expert over the window and after it (``expert_future``)."""
    expert = (
        history.expert
        if history.expert_future is None or not len(history.expert_future)
        else EgoStateArray.concat([history.expert, history.expert_future])
    )
    ex, ey, eh = expert.center(vehicle)
    plans = history.trajectories
    return OpenLoopSource(
        plan_time_s=tuple(p.time_s for p in plans),
        plan_x=tuple(p.x for p in plans),
        plan_y=tuple(p.y for p in plans),
        plan_heading=tuple(p.heading for p in plans),
        expert_xy=np.stack([ex, ey], axis=-1),
        expert_heading=np.asarray(eh, np.float64),
        rear_axle_to_center=vehicle.rear_axle_to_center,
    )

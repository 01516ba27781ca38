"""The learned planner (CAFE-AD / PLUTO model, no post-processing) and the simulation feature adapter.

The feature builder (``cafe_ad.features``) reads logs through ``LogFrames`` (ego states and boxes
by frame). ``SimFeatureBuilder`` feeds it the simulation instead: the planner input's ego history
and observation history become a ``LogFrames`` of H frames at 10 Hz whose last frame is "now"
(future frames are outside the window, so their masks are False), and the cache's own assembly
(``cafe_ad.features.builder.assemble_sample``) makes the ``FeatureSample``. The features follow
the configuration the model was trained with (carried in its ``model.pt``). The
model's ego-frame trajectory is mapped back with the sample's origin (the current rear axle).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cafe_ad.features.agents import LogFrames
from cafe_ad.features.builder import MapContext, assemble_sample
from cafe_ad.features.config import FeatureConfig
from cafe_ad.features.containers import FeatureSample
from cafe_ad.features.dataset import collate_samples
from cafe_ad.features.map_features import MapPolylines
from cafe_ad.features.reference_lines import ReferencePaths
from cafe_ad.features.transforms import local_to_global
from cafe_ad.geometry import wrap_angle
from cafe_ad.model.export import load_exported
from cafe_ad.nuplan.containers import EgoStates, TrackedObjects
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.planner import Planner, PlannerInitialization, PlannerInput
from cafe_ad.sim.planners.config import LearnedConfig
from cafe_ad.sim.planners.lane_follow import lane_follow_trajectory
from cafe_ad.sim.planners.route import RouteLanes
from cafe_ad.sim.state import Trajectory

_POLYLINES: dict[int, tuple[MapAPI, MapContext]] = {}
# the label of a simulated sample (no lidar_pc row, no scenario type, no split)
SIM_LABEL = {
    "token": "0" * 16,
    "log_name": "simulation",
    SCENARIO_TYPE: "unknown",
    "type_id": 0,
    "dominant": False,
    "split": "sim",
}


def map_context(api: MapAPI, points_per_side: int) -> MapContext:
    """The map's resampled polylines, built once per live MapAPI."""
    hit = _POLYLINES.get(id(api))
    if hit is None or hit[0] is not api:
        hit = (api, MapContext(api, MapPolylines.from_map(api, points_per_side)))
        _POLYLINES[id(api)] = hit
    return hit[1]


def frames_from_history(inp: PlannerInput, sample_rate_hz: int) -> LogFrames:
    """The planner input's history as a ``LogFrames`` (one frame per history entry)."""
    eh = inp.ego_history
    n = len(eh)
    tokens = np.array([f"{i:016x}" for i in range(n)], dtype=object)
    ego = EgoStates(
        token=tokens,
        timestamp_us=np.asarray(eh.time_us, np.int64),
        x=eh.x,
        y=eh.y,
        heading=eh.heading,
        vx=eh.vx,
        vy=eh.vy,
        ax=eh.ax,
        ay=eh.ay,
    )
    obs = inp.observation_history
    counts = np.array([len(o) for o in obs], dtype=np.int64)
    frame = np.repeat(np.arange(n), counts)

    def cat(f, dtype=None):
        if counts.sum():
            return np.concatenate([np.asarray(getattr(o, f)) for o in obs])
        return np.zeros(0, dtype=dtype or np.float64)

    track = cat("track_token", object).astype(str).astype(object)
    m = len(frame)
    boxes = TrackedObjects(
        frame=frame,
        lidar_pc_token=tokens[frame],
        timestamp_us=np.asarray(eh.time_us, np.int64)[frame],
        token=np.array([f"{i:016x}" for i in range(m)], dtype=object),
        track_token=track,
        category=cat("category", np.int8).astype(np.int8),
        x=cat("x"),
        y=cat("y"),
        z=np.zeros(m),
        heading=cat("heading"),
        width=cat("width"),
        length=cat("length"),
        height=cat("height"),
        vx=cat("vx"),
        vy=cat("vy"),
    )
    return LogFrames.build(ego, boxes, sample_rate_hz)


class SimFeatureBuilder:
    """Builds the model's ``FeatureSample`` from a ``PlannerInput``."""

    def __init__(self, api: MapAPI, route_roadblock_ids: tuple[str, ...], cfg: FeatureConfig):
        self.cfg, self.ctx = cfg, map_context(api, cfg.points_per_side)
        self.route = np.array([int(r) for r in route_roadblock_ids], dtype=np.int64)
        self.route_lane_ids = RouteLanes.build(api, tuple(route_roadblock_ids)).lane_ids

    def fallback(self, ego, n_steps: int, dt_s: float) -> Trajectory:
        """The plan without a reference line: the current speed along the lane graph
        (``lane_follow``), with the reference lines' start-lane heading bound and lane cap."""
        rl = self.cfg.reference_line
        return lane_follow_trajectory(
            self.ctx.api, ego, self.route_lane_ids, n_steps, dt_s, rl.start_max_heading_error_rad, rl.max_lanes
        )

    def build(self, inp: PlannerInput) -> tuple[FeatureSample, ReferencePaths]:
        """The sample of the input's current step (the last history entry), through the cache's
        own assembly (``cafe_ad.features.builder.assemble_sample``)."""
        log = frames_from_history(inp, self.cfg.sample_rate_hz)
        tl = inp.traffic_lights
        tl_ids = np.array([int(i) for i in tl.lane_connector_id], dtype=np.int64)
        return assemble_sample(
            log, log.num_frames - 1, self.ctx, self.route, tl_ids, np.asarray(tl.status, np.int8), self.cfg, SIM_LABEL
        )


def to_global_trajectory(local_xyh: np.ndarray, origin: np.ndarray, yaw: float, dt_s: float) -> Trajectory:
    """(T, 3) ego-frame (x, y, heading) future poses -> a global Trajectory starting at the origin."""
    xy = local_to_global(np.concatenate([[[0.0, 0.0]], local_xyh[:, :2]]), origin, yaw)
    heading = wrap_angle(np.concatenate([[0.0], local_xyh[:, 2]]) + yaw)
    t = np.arange(len(xy)) * dt_s
    return Trajectory.from_arrays(t, xy[:, 0], xy[:, 1], heading)


def resolve_model(
    model: Any, cfg: LearnedConfig, feature_cfg: FeatureConfig | None = None
) -> tuple[Any, FeatureConfig]:
    """(model in eval mode, the feature configuration to build its inputs with).

    A given ``model`` needs its ``feature_cfg`` (the ``cache:`` section it was trained on);
    otherwise both come from the exported ``cfg.checkpoint`` (``cafe_ad.model.export``), never
    from the working directory's params.yaml."""
    if model is not None:
        if feature_cfg is None:
            raise ValueError(
                "a learned planner's model was given without the feature configuration it was trained with"
            )
        return model.eval(), feature_cfg
    if cfg.checkpoint is None:
        raise ValueError("planners.learned.checkpoint is null and no model was given")
    exported = load_exported(Path(cfg.checkpoint), cfg.device)
    return exported.model, exported.feature_config


class LearnedPlanner(Planner):
    """Runs ``model.plan`` on features built from the simulation; outputs the argmax candidate.
    ``no_reference_line_calls`` counts calls without a reference line (the lane-graph fallback)."""

    name = "learned"

    def __init__(self, model: Any, cfg: LearnedConfig, feature_cfg: FeatureConfig):
        self.model, self.cfg, self.feature_cfg = model, cfg, feature_cfg
        self._builder: SimFeatureBuilder | None = None
        self.no_reference_line_calls = 0

    def initialize(self, init: PlannerInitialization) -> None:
        self._builder = SimFeatureBuilder(init.map_api, tuple(init.route_roadblock_ids), self.feature_cfg)

    def compute_trajectory(self, inp: PlannerInput) -> Trajectory:
        sample, _ = self._builder.build(inp)
        if sample.reference_lines.position.shape[0] == 0:
            self.no_reference_line_calls += 1
            return self._builder.fallback(inp.ego_state, self.model.cfg.future_steps, self.feature_cfg.dt_s)
        batch = collate_samples([sample]).to(self.cfg.device)
        traj, _ = self.model.plan(batch)
        m = sample.meta
        return to_global_trajectory(
            traj[0].cpu().numpy().astype(np.float64),
            np.array([m.origin_x, m.origin_y]),
            m.origin_yaw,
            self.feature_cfg.dt_s,
        )

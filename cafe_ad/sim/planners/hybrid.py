"""PLUTO's hybrid post-processing (CAFE-AD method §5) around the learned model.

Per call: the model's top-``top_k`` candidates (softmax over logits = learning score) plus the
ref-free trajectory (learning score ``ref_free_score``) are tracked 4 s by the batch LQR + bicycle
and scored by ``pdm.scorer`` with PLUTO's knobs against a world built from the model's agent
predictions, static obstacles and red route lights; final = rule score + ``learning_weight`` x
learning score; argmax; PLUTO's emergency brake. Without a centreline or reference line the
evaluator has nothing to score: the learned argmax is returned and ``fallback_count`` grows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from cafe_ad.features.config import FeatureConfig
from cafe_ad.features.containers import AgentCategory, FeatureSample
from cafe_ad.features.dataset import collate_samples
from cafe_ad.features.transforms import local_to_global, rotate
from cafe_ad.geometry import wrap_angle
from cafe_ad.model.planner_model import TrajectoryChannel
from cafe_ad.nuplan.map_api import MapAPI
from cafe_ad.sim.controller import TwoStageController
from cafe_ad.sim.planner import Planner, PlannerInitialization, PlannerInput
from cafe_ad.sim.planners.config import HybridConfig, PlannerConfig
from cafe_ad.sim.planners.idm import red_route_polygons
from cafe_ad.sim.planners.learned import SimFeatureBuilder, to_global_trajectory
from cafe_ad.sim.planners.path import PathArray
from cafe_ad.sim.planners.pdm.centerline import pdm_centerline
from cafe_ad.sim.planners.pdm.emergency import (
    hybrid_brake_mode,
    hybrid_brake_trajectory,
)
from cafe_ad.sim.planners.pdm.forecast import Forecast
from cafe_ad.sim.planners.pdm.map_index import DrivableIndex
from cafe_ad.sim.planners.pdm.planner import drivable_index, prepare_forecast
from cafe_ad.sim.planners.pdm.scorer import ScoreResult, score_proposals
from cafe_ad.sim.planners.route import RouteLanes
from cafe_ad.sim.state import EgoStateArray, Observation, Trajectory


@dataclass(frozen=True)
class Candidates:
    """K candidate trajectories in global coordinates.

    Attributes:
        time_s: (T + 1,) from 0 (the current pose) every dt.
        x, y, heading: (K, T + 1) rear-axle poses. learning_score: (K,).
    """

    time_s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    learning_score: np.ndarray

    def trajectory(self, k: int) -> Trajectory:
        return Trajectory.from_arrays(self.time_s, self.x[k], self.y[k], self.heading[k])


def select(rule_score: np.ndarray, learning_score: np.ndarray, learning_weight: float) -> int:
    """argmax of rule + weight x learning (the first on ties)."""
    return int(np.argmax(rule_score + learning_weight * learning_score))


def candidates_from_output(out: Any, origin: np.ndarray, yaw: float, cfg: HybridConfig, dt_s: float) -> Candidates:
    """Top-k learned candidates + the ref-free one, global, from one sample's model output."""
    logits = out.logits[0].reshape(-1)
    traj = out.trajectory[0].reshape(logits.shape[0], *out.trajectory.shape[3:])
    prob = logits.softmax(dim=0)
    k = min(cfg.top_k, int(logits.shape[0]))
    top = torch.topk(prob, k).indices
    sel = traj[top].cpu().numpy().astype(np.float64)  # (k, T, 6)
    rf = out.ref_free[0].cpu().numpy().astype(np.float64)  # (T, 4)
    local = np.concatenate([sel[..., :4], rf[None]], axis=0)
    heading = np.arctan2(local[..., TrajectoryChannel.SIN], local[..., TrajectoryChannel.COS])
    xy = local_to_global(local[..., :2], origin, yaw)
    n = local.shape[1]
    x = np.concatenate([np.full((k + 1, 1), origin[0]), xy[..., 0]], axis=1)
    y = np.concatenate([np.full((k + 1, 1), origin[1]), xy[..., 1]], axis=1)
    h = wrap_angle(np.concatenate([np.zeros((k + 1, 1)), heading], axis=1) + yaw)
    score = np.concatenate([prob[top].cpu().numpy().astype(np.float64), [cfg.ref_free_score]])
    return Candidates(np.arange(n + 1) * dt_s, x, y, h, score)


def prediction_forecast(
    sample: FeatureSample,
    out: Any,
    obs: Observation,
    red: list,
    n_maps: int,
    dt_s: float,
    static_radius_m: float,
    h_now: int,
) -> Forecast:
    """The evaluator's world: predicted agents (constant velocity where the model kept none),
    the current static objects within ``static_radius_m`` and the red lights. ``h_now`` is the
    current frame's index in the agent tracks (the feature history length H)."""
    a = sample.agents
    origin, yaw = np.array([sample.meta.origin_x, sample.meta.origin_y]), sample.meta.origin_yaw
    rows = np.nonzero(a.valid_mask[1:, h_now])[0] + 1
    pos = a.position[rows, h_now].astype(np.float64)
    vel = a.velocity[rows, h_now].astype(np.float64)
    head = a.heading[rows, h_now].astype(np.float64)
    t = np.arange(n_maps) * dt_s
    rel = t[None, :, None] * vel[:, None, :]  # constant velocity fallback, (N, K, 2) ego axes
    hk = np.repeat(head[:, None], n_maps, axis=1)
    vk = np.repeat(vel[:, None], n_maps, axis=1)
    kept = out.kept.agent[0].cpu().numpy() + 1
    pred = out.agent_prediction[0].cpu().numpy().astype(np.float64)  # (ka, T, 6), relative to now
    slot = {int(r): i for i, r in enumerate(rows)}
    steps = min(n_maps - 1, pred.shape[1])
    for j, r in enumerate(kept.tolist()):  # <= max_agents rows
        i = slot.get(r)
        if i is None or j >= pred.shape[0]:
            continue
        rel[i, 1 : steps + 1] = pred[j, :steps, :2]
        hk[i, 1 : steps + 1] = np.arctan2(pred[j, :steps, 3], pred[j, :steps, 2])
        vk[i, 1 : steps + 1] = pred[j, :steps, 4:6]
    glob = local_to_global(pos[:, None] + rel, origin, yaw)  # (N, K, 2)
    gv = rotate(vk, yaw)
    static = obs.select(~obs.is_agent & (np.hypot(obs.x - origin[0], obs.y - origin[1]) <= static_radius_m))
    ns = len(static)
    size = a.shape[rows, h_now].astype(np.float64)  # (width, length)
    tile = lambda v: np.repeat(np.asarray(v, np.float64)[None], n_maps, axis=0)  # noqa: E731
    return Forecast(
        time_s=t,
        x=np.concatenate([glob[..., 0].T, tile(static.x)], axis=1),
        y=np.concatenate([glob[..., 1].T, tile(static.y)], axis=1),
        heading=np.concatenate([wrap_angle(hk + yaw).T, tile(static.heading)], axis=1),
        vx=np.concatenate([gv[..., 0].T, np.zeros((n_maps, ns))], axis=1),
        vy=np.concatenate([gv[..., 1].T, np.zeros((n_maps, ns))], axis=1),
        length=np.concatenate([size[:, 1], static.length]),
        width=np.concatenate([size[:, 0], static.width]),
        is_agent=np.concatenate(
            [
                np.isin(a.category[rows], [c.value for c in AgentCategory if c != AgentCategory.EGO]),
                np.zeros(ns, dtype=bool),
            ]
        ),
        token=np.concatenate([np.array([f"agent{r}" for r in rows], dtype=object), static.track_token]),
        red_light_polygons=np.array(red, dtype=object).reshape(-1),
    )


class HybridEvaluator:
    """Tracks and scores candidates (PLUTO ``TrajectoryEvaluator``), reusing ``pdm.scorer``."""

    def __init__(self, cfg: HybridConfig, controller: TwoStageController, index: DrivableIndex, route_mask: np.ndarray):
        self.cfg, self.controller, self.index, self.route_mask = cfg, controller, index, route_mask

    @property
    def steps(self) -> int:
        return int(round(self.cfg.horizon_s / self.controller.lqr.discretization_time_s))

    def evaluate(
        self, ego: EgoStateArray, cand: Candidates, forecast: Forecast, centerline: PathArray
    ) -> tuple[int, ScoreResult, np.ndarray]:
        """(best index, rule scores, final scores)."""
        dt = self.controller.lqr.discretization_time_s
        states = self.controller.simulate(ego, cand.time_s, cand.x, cand.y, cand.heading, self.steps)
        rule = score_proposals(
            states, prepare_forecast(forecast, ego), self.index, self.route_mask, centerline, dt, self.cfg.scorer
        )
        final = rule.score + self.cfg.learning_weight * cand.learning_score
        return select(rule.score, cand.learning_score, self.cfg.learning_weight), rule, final


class HybridPlanner(Planner):
    """Learned candidates + rule-based rescoring + emergency brake. ``fallback_count`` counts calls
    that returned the learned argmax because there was nothing to score; ``emergency_brakes`` the
    brake outputs."""

    name = "hybrid"

    def __init__(self, model: Any, cfg: PlannerConfig, controller: TwoStageController, feature_cfg: FeatureConfig):
        self.model, self.cfg, self.controller, self.feature_cfg = model, cfg, controller, feature_cfg
        self.fallback_count = 0
        self.emergency_brakes = 0
        self.last_final: np.ndarray | None = None

    def initialize(self, init: PlannerInitialization) -> None:
        self._api: MapAPI = init.map_api
        self._builder = SimFeatureBuilder(init.map_api, tuple(init.route_roadblock_ids), self.feature_cfg)
        self._route = RouteLanes.build(init.map_api, tuple(init.route_roadblock_ids))
        index = drivable_index(init.map_api)
        self._evaluator = HybridEvaluator(
            self.cfg.hybrid, self.controller, index, index.route_mask(self._route.lane_ids)
        )
        self._centerline: PathArray | None = None
        self._centerline_tried = False

    def compute_trajectory(self, inp: PlannerInput) -> Trajectory:
        ego, hc = inp.ego_state, self.cfg.hybrid
        dt = self.feature_cfg.dt_s  # the model's steps are its feature frames apart
        if not self._centerline_tried and len(self._route):
            self._centerline, _ = pdm_centerline(
                self._api,
                self._route,
                np.array([float(ego.x), float(ego.y)]),
                float(ego.heading),
                self.cfg.pdm.lookahead_roadblocks,
            )
            self._centerline_tried = True
        sample, _ = self._builder.build(inp)
        if sample.reference_lines.position.shape[0] == 0:
            # no reference line: the model's decoder has nothing to decode either, so keep the
            # current speed along the lane graph (counted as a fallback too)
            self.fallback_count += 1
            return self._builder.fallback(ego, self.model.cfg.future_steps, dt)
        batch = collate_samples([sample]).to(self.cfg.learned.device)
        with torch.no_grad():
            prune = self.model.variant.apt and self.model.cfg.apt.prune_at_inference
            out = self.model.forward(batch, prune=prune)
        origin, yaw = np.array([sample.meta.origin_x, sample.meta.origin_y]), sample.meta.origin_yaw
        if self._centerline is None:
            self.fallback_count += 1
            traj, _ = self.model.plan(batch)
            return to_global_trajectory(traj[0].cpu().numpy().astype(np.float64), origin, yaw, dt)
        cand = candidates_from_output(out, origin, yaw, hc, dt)
        red = red_route_polygons(self._api, inp.traffic_lights, self._route.lane_ids)
        forecast = prediction_forecast(
            sample,
            out,
            inp.observation,
            red,
            self._evaluator.steps + 1,
            dt,
            self.feature_cfg.radius_m,
            self.feature_cfg.history_steps,
        )
        best, rule, final = self._evaluator.evaluate(ego, cand, forecast, self._centerline)
        self.last_final = final
        mode = hybrid_brake_mode(float(rule.collision_time_s[best]), float(ego.speed), hc.emergency)
        if mode is not None:
            self.emergency_brakes += 1
            path = np.stack([cand.x[best, 1:], cand.y[best, 1:]], axis=1)
            return hybrid_brake_trajectory(ego, path, len(cand.time_s) - 1, dt, mode, hc.emergency)
        return cand.trajectory(best)

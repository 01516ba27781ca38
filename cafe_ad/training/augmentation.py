"""PLUTO's contrastive scenario generator: one positive and one negative per anchor sample.

Positive (the same driving situation, so the plan should not change):
  uniform noise on the 7-D ``current_state`` within +-``state_noise`` (v >= 0), halved up to
  ``max_halvings`` times until the perturbed ego box overlaps none of the nearest
  ``collision_agents`` agents; the sample is re-expressed in the perturbed ego frame (targets,
  expert projection and cost map recomputed); then, with ``drop_probability``, a
  U(``drop_fraction``) share of the non-interacting, non-leading agents is dropped.
Negative (a causally different situation), one applicable generator drawn uniformly:
  (a) ``REMOVE_LEADERS``: remove the leading agents and those with 0 < interaction label <
      ``interaction_max_steps``;
  (b) ``FLIP_RED_LIGHT``: waiting at a red light without a lead: the relevant red connectors
      turn GREEN or UNKNOWN;
  (c) ``INSERT_AGENT``: a copy of a vehicle is placed on a free-path point (heading of the path,
      constant speed = its own x U(``insert_speed_scale``), shape x U(``insert_shape_scale``)).
  With none applicable the negative is the anchor itself and ``negative_valid`` is False.

Randomness: every draw of a sample comes from ``numpy.random.default_rng([seed, epoch, token])``,
so a sample's augmentation does not depend on the batch, the worker or the DDP rank.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np
import shapely

from cafe_ad.features.causal import box_polygons
from cafe_ad.features.containers import AgentCategory, FeatureSample, StateIndex
from cafe_ad.nuplan.schema import TrafficLightStatusType
from cafe_ad.nuplan.vehicle import PACIFICA
from cafe_ad.training.config import AugmentationConfig
from cafe_ad.training.sample_ops import append_agent, keep_agents, to_frame

TOKEN_HEX_DIGITS = 15  # the token's first 15 hex digits fit a non-negative int64 seed word
FLIP_TO = np.array([TrafficLightStatusType.GREEN, TrafficLightStatusType.UNKNOWN], np.int8)


class Negative(enum.IntEnum):
    """The negative generators (``NONE``: no negative could be made)."""

    NONE = -1
    REMOVE_LEADERS = 0
    FLIP_RED_LIGHT = 1
    INSERT_AGENT = 2


def sample_rng(seed: int, epoch: int, token: str) -> np.random.Generator:
    return np.random.default_rng([seed, epoch, int(token[:TOKEN_HEX_DIGITS], 16)])


def ego_collides(sample: FeatureSample, pose: np.ndarray, history: int, n_nearest: int) -> bool:
    """The ego box at ``pose`` (rear axle, current frame) overlaps one of the nearest agents."""
    a = sample.agents
    others = np.flatnonzero(a.valid_mask[1:, history])[:n_nearest] + 1  # rows are sorted by distance
    if len(others) == 0:
        return False
    heading = np.array([pose[2]])
    centre = pose[None, :2] + PACIFICA.rear_axle_to_center * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    ego = box_polygons(centre, heading, np.array([[PACIFICA.width, PACIFICA.length]]))[0]
    boxes = box_polygons(
        a.position[others, history].astype(np.float64),
        a.heading[others, history].astype(np.float64),
        a.shape[others, history].astype(np.float64),
    )
    return bool(shapely.intersects(ego, boxes).any())


def perturb_state(
    sample: FeatureSample, cfg: AugmentationConfig, history: int, rng: np.random.Generator
) -> tuple[FeatureSample, np.ndarray]:
    """The positive's noisy state: the edited sample (still in the old frame) and the new ego pose."""
    bounds = np.asarray(cfg.state_noise)
    noise = rng.uniform(-1.0, 1.0, size=bounds.shape) * bounds
    for _ in range(cfg.max_halvings):
        if not ego_collides(sample, noise[: StateIndex.YAW + 1], history, cfg.collision_agents):
            break
        noise = noise / 2.0
    state = sample.current_state.astype(np.float64) + noise
    state[StateIndex.V_LONG] = max(state[StateIndex.V_LONG], 0.0)
    pose = state[: StateIndex.YAW + 1].copy()
    a = sample.agents
    # the ego's current row becomes the perturbed pose and speed (PLUTO's StatePerturbation)
    pos, head, vel = a.position.copy(), a.heading.copy(), a.velocity.copy()
    pos[0, history], head[0, history] = pose[:2], pose[2]
    vel[0, history] = state[StateIndex.V_LONG] * np.array([np.cos(pose[2]), np.sin(pose[2])])
    edited = dataclasses.replace(sample, agents=dataclasses.replace(a, position=pos, heading=head, velocity=vel))
    state[: StateIndex.YAW + 1] = 0.0
    edited = dataclasses.replace(edited, current_state=state.astype(np.float32))
    return edited, pose


def make_positive(
    sample: FeatureSample,
    cfg: AugmentationConfig,
    history: int,
    rng: np.random.Generator,
    cost_map_resolution_m: float | None,
) -> FeatureSample:
    edited, pose = perturb_state(sample, cfg, history, rng)
    out = to_frame(edited, pose, history, cost_map_resolution_m)
    if rng.random() < cfg.drop_probability:
        c = out.causal
        droppable = ~c.leading_agent_mask & (c.interaction_label == 0)
        droppable[0] = False
        drop = droppable & (rng.random(len(droppable)) < rng.uniform(*cfg.drop_fraction))
        out = keep_agents(out, ~drop)
    return out


def applicable_negatives(sample: FeatureSample, cfg: AugmentationConfig, history: int) -> list[Negative]:
    c, a = sample.causal, sample.agents
    out = []
    label = c.interaction_label
    causal_agents = c.leading_agent_mask | ((label > 0) & (label < cfg.interaction_max_steps))
    if causal_agents[1:].any():
        out.append(Negative.REMOVE_LEADERS)
    if c.ego_care_red_light_mask.any() and not c.leading_agent_mask.any():
        out.append(Negative.FLIP_RED_LIGHT)
    vehicles = (a.category == AgentCategory.VEHICLE) & a.valid_mask[:, history]
    if c.free_path_valid_mask.any() and vehicles.any():
        out.append(Negative.INSERT_AGENT)
    return out


def _remove_leaders(sample: FeatureSample, cfg: AugmentationConfig) -> FeatureSample:
    c = sample.causal
    label = c.interaction_label
    remove = c.leading_agent_mask | ((label > 0) & (label < cfg.interaction_max_steps))
    remove[0] = False
    return keep_agents(sample, ~remove)


def _flip_red_lights(sample: FeatureSample, rng: np.random.Generator) -> FeatureSample:
    m = sample.map
    status = m.polygon_tl_status.copy()
    status[sample.causal.ego_care_red_light_mask] = FLIP_TO[rng.integers(len(FLIP_TO))]
    return dataclasses.replace(sample, map=dataclasses.replace(m, polygon_tl_status=status))


def _insert_agent(
    sample: FeatureSample, cfg: AugmentationConfig, history: int, dt_s: float, rng: np.random.Generator
) -> FeatureSample:
    a, c = sample.agents, sample.causal
    vehicles = np.flatnonzero((a.category == AgentCategory.VEHICLE) & a.valid_mask[:, history])
    src = int(rng.choice(vehicles))
    point = c.free_path_points[rng.choice(np.flatnonzero(c.free_path_valid_mask))].astype(np.float64)
    speed = float(np.linalg.norm(a.velocity[src, history])) * rng.uniform(*cfg.insert_speed_scale)
    direction = np.array([np.cos(point[2]), np.sin(point[2])])
    t = (np.arange(a.position.shape[1]) - history) * dt_s
    row = {
        "position": point[:2] + t[:, None] * speed * direction,
        "heading": np.full(len(t), point[2]),
        "velocity": np.broadcast_to(speed * direction, (len(t), 2)),
        "shape": np.broadcast_to(a.shape[src, history] * rng.uniform(*cfg.insert_shape_scale), (len(t), 2)),
        "category": np.array(a.category[src]),
        "valid_mask": np.ones(len(t), bool),
    }
    row["target"] = np.concatenate(
        [row["position"][history + 1 :] - row["position"][history], np.zeros((len(t) - history - 1, 1))], axis=-1
    )
    return append_agent(sample, row, leading_distance=float(np.hypot(*point[:2])))


def make_negative(
    sample: FeatureSample, cfg: AugmentationConfig, history: int, dt_s: float, rng: np.random.Generator
) -> tuple[FeatureSample, Negative]:
    choices = applicable_negatives(sample, cfg, history)
    if not choices:
        return sample, Negative.NONE
    kind = choices[rng.integers(len(choices))]
    if kind == Negative.REMOVE_LEADERS:
        return _remove_leaders(sample, cfg), kind
    if kind == Negative.FLIP_RED_LIGHT:
        return _flip_red_lights(sample, rng), kind
    return _insert_agent(sample, cfg, history, dt_s, rng), kind


@dataclasses.dataclass(frozen=True)
class ContrastiveGenerator:
    """Makes (positive, negative, negative kind) for anchors; picklable for DataLoader workers.

    Attributes:
        cfg: the generator's parameters. seed: ``train.seed``. history: index of the current
        frame. dt_s: frame interval. cost_map_resolution_m: the cache's (None without maps).
    """

    cfg: AugmentationConfig
    seed: int
    history: int
    dt_s: float
    cost_map_resolution_m: float | None

    def __call__(self, sample: FeatureSample, epoch: int) -> tuple[FeatureSample, FeatureSample, Negative]:
        rng = sample_rng(self.seed, epoch, sample.meta.token)
        positive = make_positive(sample, self.cfg, self.history, rng, self.cost_map_resolution_m)
        negative, kind = make_negative(sample, self.cfg, self.history, self.dt_s, rng)
        return positive, negative, kind

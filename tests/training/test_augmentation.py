"""PLUTO's contrastive generator: positives keep the situation, negatives change its cause."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cafe_ad.features.containers import AgentCategory, StateIndex
from cafe_ad.nuplan.schema import TrafficLightStatusType
from cafe_ad.training.augmentation import ContrastiveGenerator, Negative, make_negative, make_positive, sample_rng
from cafe_ad.training.config import load_train_config
from cafe_ad.training.data import collate_triplets
from tests.support.feature_world import random_sample
from tests.support.training import PARAMS

H = 20
CFG = load_train_config(PARAMS).augmentation


def scene(seed: int, leading=(), labels=None, red=(), free: bool = False, n_agents: int = 8):
    """A random sample whose agents are identifiable (width = row index) and causal labels set."""
    s = random_sample(seed, n_agents, 6, 2, 2, 3, seed=seed)
    a = s.agents
    n = a.position.shape[0]
    shape = np.broadcast_to(np.stack([np.arange(n), np.full(n, 4.5)], -1)[:, None], a.shape.shape).astype(np.float32)
    valid = np.ones_like(a.valid_mask)
    cat = np.full(n, AgentCategory.VEHICLE, np.int8)
    cat[0] = AgentCategory.EGO
    pos = (a.position * 3 + np.float32(15.0)) * valid[..., None]  # agents 15 m away: the ego rarely hits them
    pos[0] = 0.0
    agents = dataclasses.replace(a, shape=shape, valid_mask=valid, category=cat, position=pos)
    lead = np.zeros(n, bool)
    lead[list(leading)] = True
    label = np.zeros(n, np.int16) if labels is None else np.asarray(labels, np.int16)
    m = s.map
    red_mask = np.zeros(m.polygon_type.shape[0], bool)
    red_mask[list(red)] = True
    status = np.where(red_mask, TrafficLightStatusType.RED, TrafficLightStatusType.GREEN).astype(np.int8)
    causal = dataclasses.replace(
        s.causal,
        leading_agent_mask=lead,
        interaction_label=label,
        ego_care_red_light_mask=red_mask,
        free_path_valid_mask=np.full(s.causal.free_path_points.shape[0], free),
    )
    current = s.current_state.copy()
    current[: StateIndex.YAW + 1] = 0.0
    current[StateIndex.V_LONG] = 5.0
    return dataclasses.replace(
        s, agents=agents, causal=causal, current_state=current, map=dataclasses.replace(m, polygon_tl_status=status)
    )


def ids(sample) -> set[int]:
    return {int(w) for w in sample.agents.shape[:, 0, 0]}


@pytest.mark.parametrize("seed", range(12))
def test_positive_drops_only_non_interacting_non_leading_agents(seed):
    labels = [0, 0, 12, 0, 0, -5, 0, 0, 0]
    s = scene(seed, leading=(1,), labels=labels)
    pos = make_positive(s, CFG, H, sample_rng(0, 0, s.meta.token), None)
    kept = ids(pos)
    protected = {0, 1, 2, 5}  # ego, the leader, the two interacting agents
    assert protected <= kept
    assert kept <= ids(s)
    # re-normalised: the ego sits at the origin of the perturbed frame, v >= 0, noise within bounds
    assert np.allclose(pos.current_state[: StateIndex.YAW + 1], 0.0)
    assert np.allclose(pos.agents.position[0, H], 0.0, atol=1e-5) and abs(pos.agents.heading[0, H]) < 1e-6
    assert pos.current_state[StateIndex.V_LONG] >= 0.0
    shift = np.hypot(pos.meta.origin_x - s.meta.origin_x, pos.meta.origin_y - s.meta.origin_y)
    assert shift <= np.hypot(*CFG.state_noise[:2]) + 1e-6
    # a rigid motion: distances between kept agents are unchanged, targets follow the tracks
    keep = np.array([int(w) for w in pos.agents.shape[:, 0, 0]])
    i, j = keep[1], keep[-1]
    d_old = np.linalg.norm(s.agents.position[i, H] - s.agents.position[j, H])
    d_new = np.linalg.norm(pos.agents.position[1, H] - pos.agents.position[-1, H])
    assert d_new == pytest.approx(d_old, abs=1e-4)
    a = pos.agents
    assert np.allclose(a.target[..., :2], a.position[:, H + 1 :] - a.position[:, H : H + 1], atol=1e-4)


def test_some_positives_drop_agents_and_some_keep_all():
    counts = set()
    for seed in range(20):
        s = scene(seed)
        counts.add(len(make_positive(s, CFG, H, sample_rng(0, 0, s.meta.token), None).agents.category))
    assert 9 in counts and min(counts) < 9


def test_negative_removes_leading_and_interacting_agents():
    s = scene(1, leading=(2,), labels=[0, 0, 0, 30, 0, 55, -3, 0, 0])
    neg, kind = make_negative(s, CFG, H, 0.1, sample_rng(0, 0, s.meta.token))
    assert kind == Negative.REMOVE_LEADERS
    assert ids(neg) == ids(s) - {2, 3}  # label 55 >= 40 and -3 < 0 stay


def test_negative_flips_red_lights_when_waiting_without_lead():
    s = scene(2, red=(1, 4))
    neg, kind = make_negative(s, CFG, H, 0.1, sample_rng(0, 0, s.meta.token))
    assert kind == Negative.FLIP_RED_LIGHT
    status = neg.map.polygon_tl_status
    assert status[1] == status[4] and status[1] in (TrafficLightStatusType.GREEN, TrafficLightStatusType.UNKNOWN)
    others = np.setdiff1d(np.arange(len(status)), [1, 4])
    assert np.array_equal(status[others], s.map.polygon_tl_status[others])


def test_red_light_with_a_lead_removes_the_lead_instead():
    s = scene(3, leading=(1,), red=(0,))
    neg, kind = make_negative(s, CFG, H, 0.1, sample_rng(0, 0, s.meta.token))
    assert kind == Negative.REMOVE_LEADERS and np.array_equal(neg.map.polygon_tl_status, s.map.polygon_tl_status)


def test_negative_inserts_an_agent_on_the_free_path():
    s = scene(4, free=True)
    neg, kind = make_negative(s, CFG, H, 0.1, sample_rng(0, 0, s.meta.token))
    assert kind == Negative.INSERT_AGENT
    assert len(neg.agents.category) == len(s.agents.category) + 1
    new = neg.agents.position[-1, H]
    assert np.min(np.linalg.norm(s.causal.free_path_points[:, :2] - new, axis=1)) < 1e-5
    assert neg.causal.leading_agent_mask[-1] and neg.agents.valid_mask[-1].all()
    speed = np.linalg.norm(neg.agents.velocity[-1, H])
    src_speeds = np.linalg.norm(s.agents.velocity[1:, H], axis=-1)
    assert speed <= CFG.insert_speed_scale[1] * src_speeds.max() + 1e-5


def test_no_applicable_generator_gives_an_invalid_negative():
    s = scene(5)
    gen = ContrastiveGenerator(CFG, 0, H, 0.1, None)
    anchor_pos, neg, kind = gen(s, 0)
    assert kind == Negative.NONE and neg is s
    s2 = scene(6, leading=(1,))
    items = [(s, *gen(s, 0)), (s2, *gen(s2, 0))]
    batch = collate_triplets(items)
    assert batch.features.batch_size == 6 and batch.triplet.negative_valid.tolist() == [False, True]
    assert batch.features.meta.type_id.tolist() == [s.meta.type_id, s2.meta.type_id] * 3


def test_draws_are_seeded_per_sample_and_epoch():
    s = scene(7, leading=(1,), free=True)
    gen = ContrastiveGenerator(CFG, 0, H, 0.1, None)
    a, b, c = gen(s, 3), gen(s, 3), gen(s, 4)
    assert np.array_equal(a[0].current_state, b[0].current_state) and a[2] == b[2]
    assert not np.array_equal(a[0].current_state, c[0].current_state)

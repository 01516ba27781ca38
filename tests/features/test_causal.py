"""PLUTO's per-agent interaction labels against a brute-force double loop over frame pairs."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.features.causal import interaction_labels
from cafe_ad.features.containers import AgentFeatures

HISTORY = 3  # frames 0 .. 3 are the past and present; futures start at frame 4


def _agents(rng: np.random.Generator, a: int, t: int, p_valid: float) -> AgentFeatures:
    pos = rng.uniform(-15.0, 15.0, size=(a, t, 2)).astype(np.float32)
    valid = rng.random((a, t)) < p_valid
    z = np.zeros((a, t), np.float32)
    return AgentFeatures(
        position=pos,
        heading=z,
        velocity=np.zeros((a, t, 2), np.float32),
        shape=np.ones((a, t, 2), np.float32),
        category=np.zeros(a, np.int8),
        valid_mask=valid,
        target=np.zeros((a, t - HISTORY - 1, 3), np.float32),
    )


def _brute(agents: AgentFeatures, distance_m: float) -> np.ndarray:
    pos, ok = agents.position.astype(np.float64), agents.valid_mask
    out = np.zeros(len(pos), np.int16)
    frames = range(HISTORY + 1, pos.shape[1])
    for i in range(1, len(pos)):
        best, arg = np.inf, None
        for te in frames:  # row-major order of (ego frame, agent frame): the first minimum wins
            for ta in frames:
                if ok[0, te] and ok[i, ta]:
                    d = np.linalg.norm(pos[0, te] - pos[i, ta])
                    if d < best:
                        best, arg = d, te - ta
        out[i] = arg if best < distance_m else 0
    return out


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    a=st.integers(1, 6),
    t=st.integers(HISTORY + 1, 12),
    p_valid=st.sampled_from([0.0, 0.3, 0.9, 1.0]),
    distance=st.floats(0.5, 20.0),
)
def test_interaction_labels_match_the_pairwise_definition(seed, a, t, p_valid, distance):
    agents = _agents(np.random.default_rng(seed), a, t, p_valid)
    np.testing.assert_array_equal(interaction_labels(agents, HISTORY, distance), _brute(agents, distance))


def test_no_known_future_gives_zero_labels():
    """Simulation: no agent's and no ego's future is known; every label is 0 (no pair)."""
    agents = _agents(np.random.default_rng(0), 5, 10, 1.0)
    agents.valid_mask[:, HISTORY + 1 :] = False
    labels = interaction_labels(agents, HISTORY, 100.0)
    assert labels.dtype == np.int16 and labels.shape == (5,) and not labels.any()

import math

import numpy as np
import pandas as pd

from cafe_ad.analysis.pruning import (
    Group,
    LayerCapture,
    PruningTrace,
    agent_rows,
    final_kept,
    group_rows,
    kept_fractions,
    kept_vs_pruned,
    trace_batch,
    trace_from_captures,
    within_group_rank,
)
from cafe_ad.features.dataset import collate_samples
from tests.analysis.builders import make_sample


def test_rank_puts_padding_last():
    r = within_group_rank(np.array([[0.1, 0.5, 0.9, 0.7]]), np.array([[False, False, True, False]]))
    assert r.tolist() == [[2, 1, 3, 0]]


def test_composed_layers_map_back_to_original_indices():
    # sequence [ego, a0..a3, m0, m1, (no static)]; layer 1 keeps a2, a0 and m1; layer 2 keeps a0
    pad = np.zeros((1, 7), bool)
    pad[0, 4] = True  # a3 is padding
    att1 = np.array([[0.0, 0.3, 0.1, 0.4, 0.0, 0.1, 0.2]])
    cap1 = LayerCapture(1, att1, pad, (np.array([[2, 0]]), np.array([[1]]), np.zeros((1, 0), np.int64)))
    att2 = np.array([[0.0, 0.1, 0.6, 0.3]])  # [ego, a2, a0, m1]
    cap2 = LayerCapture(3, att2, np.zeros((1, 4), bool), (np.array([[1]]), np.array([[0]]), np.zeros((1, 0), np.int64)))
    tr = trace_from_captures([cap1, cap2], (4, 2, 0))
    assert tr.valid[Group.AGENT].tolist() == [[True, True, True, False]]
    assert tr.kept[0][Group.AGENT].tolist() == [[True, False, True, False]]
    assert tr.kept[1][Group.AGENT].tolist() == [[True, False, False, False]]
    assert tr.rank[1][Group.AGENT].tolist() == [[0, -1, 1, -1]]  # a1, a3 were gone before layer 2
    assert tr.rank[0][Group.AGENT].tolist() == [[1, 2, 0, 3]]


def test_kept_fractions_on_a_real_pass_follow_ceil_of_the_ratio(cfg_model):
    model, cfg = cfg_model
    samples = [make_sample(f"{i:016x}", "stationary", 1, seed=i, agents=10 + 5 * i) for i in range(3)]
    batch = collate_samples(samples)
    tr = trace_batch(model, batch)
    n = batch.agents.position.shape[1] - 1
    k1 = math.ceil(cfg.apt.keep_ratio * n)
    assert tr.kept[0][Group.AGENT].sum(axis=1).tolist() == [k1] * 3
    assert tr.kept[1][Group.AGENT].sum(axis=1).tolist() == [math.ceil(cfg.apt.keep_ratio * k1)] * 3
    groups = group_rows(tr, batch)
    agents = groups[(groups.group == "agent") & (groups.layer == 0)].set_index("token")
    # the fullest sample loses n - k1 of its n valid agents; the others lose only padding
    assert agents.loc[samples[2].meta.token, "kept_fraction_valid"] == k1 / n
    assert agents.loc[samples[0].meta.token, "kept_fraction_valid"] == 1.0
    fr = kept_fractions(groups)
    assert set(fr["scenario_type"]) == {"stationary", "all"}
    rows = agent_rows(tr, batch, current_index=20)
    assert len(rows) == 2 * sum(10 + 5 * i for i in range(3))
    summary = kept_vs_pruned(rows)
    assert {True, False} <= set(summary["kept"])


def test_kept_vs_pruned_rates():
    rows = pd.DataFrame(
        {
            "scenario_type": "x",
            "layer": 0,
            "index": range(4),
            "rank": [0, 1, 2, 3],
            "kept": [True, True, False, False],
            "distance_m": [5.0, 15.0, 40.0, 60.0],
            "is_lead": [True, False, False, False],
            "is_interacting": [False, True, False, True],
        }
    )
    s = kept_vs_pruned(rows)
    kept = s[(s.scenario_type == "x") & s.kept].iloc[0]
    pruned = s[(s.scenario_type == "x") & ~s.kept].iloc[0]
    assert kept.distance_m == 10.0 and kept.lead_rate == 0.5 and pruned.interacting_rate == 0.5


def test_final_kept_never_returns_a_padded_slot():
    # batch of 2: row 0 has 2 valid map tokens of the 4 padded slots; the model kept slot 3 (padding)
    valid = np.array([[True, True, False, False], [True, True, True, True]])
    kept = np.array([[True, False, False, True], [False, True, True, False]])
    none = np.zeros((2, 0), bool)
    trace = PruningTrace(
        (1,), (none, valid, none), ((none, np.zeros((2, 4), np.int64), none),), ((none, kept, none),), ((0, 4, 0),)
    )
    assert final_kept(trace, Group.MAP, 0).tolist() == [0]
    assert final_kept(trace, Group.MAP, 1).tolist() == [1, 2]
    no_layers = PruningTrace((), (none, valid, none), (), (), ())
    assert final_kept(no_layers, Group.MAP, 0).tolist() == [0, 1]

import numpy as np
import pandas as pd
import torch

from cafe_ad.analysis.relevance import (
    Contributions,
    channel_table,
    group_overlap,
    jaccard_matrix,
    jaccard_table,
    relevant_mask,
    stability_table,
    type_means,
)
from cafe_ad.model.csfi import relevant_channels


def test_relevant_set_at_a_quantile_is_the_top_channels():
    c = np.array([[0.0, 5.0, 1.0, 4.0, 2.0, 3.0, -1.0, 6.0, -2.0, 7.0]])
    # quantile 0.7 of these 10 values (linear) is 4.3: channels 1, 7, 9 exceed it
    assert np.flatnonzero(relevant_mask(c, 0.7)[0]).tolist() == [1, 7, 9]
    assert relevant_mask(c, 0.5)[0].sum() == 5


def test_numpy_rule_equals_the_models_torch_rule():
    c = np.random.default_rng(0).normal(size=(6, 64))
    for q in (0.5, 0.6, 0.7, 0.8, 0.9):
        assert np.array_equal(relevant_mask(c, q), relevant_channels(torch.from_numpy(c), q).numpy())


def test_jaccard_of_known_sets():
    m = np.array([[1, 1, 0, 0], [0, 1, 1, 0], [0, 0, 0, 0], [0, 0, 0, 0]], bool)
    j = jaccard_matrix(m)
    assert j[0, 1] == j[1, 0] == 1 / 3
    assert j[0, 0] == 1.0 and j[0, 2] == 0.0
    assert j[2, 3] == 1.0  # two empty sets


def test_group_overlap_separates_dominant_and_rare_pairs():
    j = np.array([[1.0, 0.8, 0.1], [0.8, 1.0, 0.3], [0.1, 0.3, 1.0]])
    g = group_overlap(j, np.array([True, True, False]))
    assert g["dominant_vs_dominant"] == 0.8
    assert np.isclose(g["dominant_vs_rare"], 0.2)
    assert np.isnan(g["rare_vs_rare"])


def test_type_means_and_channel_table():
    values = np.array([[1.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 5.0]])
    means, counts = type_means(values, np.array([2, 2, 0]), np.array([0, 1, 2]))
    assert counts.tolist() == [1, 0, 2]
    assert means[2, 0] == 2.0 and np.isnan(means[1]).all()
    table = channel_table(
        Contributions(np.array(["a", "b", "c"], object), np.array([2, 2, 0]), values),
        ["t0", "t1", "t2"],
        [0, 1, 2],
        [True, False, False],
        [0.5],
    )
    assert sorted(table["scenario_type"].unique()) == ["t0", "t2"]  # t1 has no sample
    t2 = table[table["scenario_type"] == "t2"]
    assert t2.loc[t2["relevant"], "channel"].tolist() == [0]
    assert t2["sample_fraction"].tolist() == [1.0, 0.0, 0.0, 0.0]


def _table(masks: dict[str, list[int]], q: float = 0.5) -> pd.DataFrame:
    rows = [
        {"scenario_type": t, "type_id": i, "dominant": i == 0, "quantile": q, "channel": c, "relevant": bool(v)}
        for i, (t, m) in enumerate(masks.items())
        for c, v in enumerate(m)
    ]
    return pd.DataFrame(rows)


def test_jaccard_table_and_stability_across_epochs():
    e0 = _table({"a": [1, 1, 0, 0], "b": [1, 0, 1, 0]})
    e1 = _table({"a": [1, 1, 0, 0], "b": [0, 0, 1, 1]})
    j = jaccard_table(e0, [0.5])
    assert j[(j.type_a == "a") & (j.type_b == "b")]["jaccard"].item() == 1 / 3
    s = stability_table([(1, e1), (0, e0)], [0.5])
    prev = s[s.reference == "previous"].set_index("scenario_type")["jaccard"]
    assert prev["a"] == 1.0 and prev["b"] == 1 / 3
    assert set(s["epoch_a"]) == {0} and set(s["epoch_b"]) == {1}

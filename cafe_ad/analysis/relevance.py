"""Scenario-relevant feature channels of a trained CSFI classifier (CAFE-AD §3b).

For every sample b of the evaluation sample, C_b = mean over tokens of dL_CE/dF * F (D,), from
``cafe_ad.model.csfi.channel_contribution`` on the encoder features the classifier was trained
on (pruned for an APT variant). Per scenario type k, C_k is the mean of C_b over its samples; the
relevant set at pi_o is {c : C_k[c] > quantile(C_k, pi_o)} (the model's rule, ``relevant_channels``,
applied to the type mean), and ``sample_fraction`` is how often channel c is relevant per sample.

Jaccard overlaps compare the relevant sets of two types (J = |A & B| / |A | B|, 1 for two empty
sets); "stability" compares one type's set across epoch checkpoints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
import pandas as pd

from cafe_ad.outputs import SCENARIO_TYPE

# numpy's default quantile interpolation is the same as torch.quantile's ('linear')
QUANTILE_METHOD = "linear"


@dataclass(frozen=True)
class Contributions:
    """Per-sample channel contributions of one checkpoint.

    Attributes:
        token: (N,) object scenario tokens. type_id: (N,) int64 labels.
        values: (N, D) float64 C_b.
    """

    token: np.ndarray
    type_id: np.ndarray
    values: np.ndarray


def relevant_mask(contribution: np.ndarray, quantile: float) -> np.ndarray:
    """(..., D) bool: C > quantile of C over the last axis (``csfi.relevant_channels`` in numpy)."""
    c = np.asarray(contribution, np.float64)
    tau = np.quantile(c, quantile, axis=-1, keepdims=True, method=QUANTILE_METHOD)
    return c > tau


def type_means(values: np.ndarray, type_id: np.ndarray, types: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, D) mean of the rows of each type id in ``types`` (K,), and (K,) counts; a type without
    rows has a NaN row. Rows of ids not in ``types`` are ignored."""
    types = np.asarray(types, np.int64)
    type_id = np.asarray(type_id, np.int64)
    k, d = len(types), values.shape[1] if values.ndim == 2 else 0
    sums, counts = np.zeros((k, d)), np.zeros(k, np.int64)
    if k and len(type_id):
        order = np.argsort(types)
        pos = np.clip(np.searchsorted(types[order], type_id), 0, k - 1)
        known = types[order][pos] == type_id
        rows = order[pos[known]]
        np.add.at(sums, rows, values[known])
        np.add.at(counts, rows, 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums / counts[:, None], counts


def jaccard_matrix(masks: np.ndarray) -> np.ndarray:
    """(K, K) Jaccard overlap of K boolean sets (K, D); two empty sets overlap 1."""
    m = np.asarray(masks, np.float64)
    inter = m @ m.T
    sizes = m.sum(axis=1)
    union = sizes[:, None] + sizes[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 1.0)


def paired_jaccard(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K,) Jaccard of row k of ``a`` with row k of ``b`` (both (K, D) bool)."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    inter = (a & b).sum(axis=1)
    union = (a | b).sum(axis=1)
    return np.where(union > 0, inter / np.maximum(union, 1), 1.0)


def group_overlap(jaccard: np.ndarray, dominant: np.ndarray) -> dict[str, float]:
    """Mean off-diagonal Jaccard within and between the dominant and the rare types.

    Keys: dominant_vs_rare, dominant_vs_dominant, rare_vs_rare (NaN where no pair exists).
    """
    dom = np.asarray(dominant, bool)
    off = ~np.eye(len(dom), dtype=bool)

    def mean(sel: np.ndarray) -> float:
        return float(jaccard[sel].mean()) if sel.any() else float("nan")

    return {
        "dominant_vs_rare": mean(dom[:, None] & ~dom[None, :]),
        "dominant_vs_dominant": mean(dom[:, None] & dom[None, :] & off),
        "rare_vs_rare": mean(~dom[:, None] & ~dom[None, :] & off),
    }


def channel_table(
    contrib: Contributions,
    type_names: Sequence[str],
    type_ids: Sequence[int],
    dominant: Sequence[bool],
    quantiles: Iterable[float],
) -> pd.DataFrame:
    """Long table: one row per (type, quantile, channel) of the types present in the sample.

    Columns: scenario_type, type_id, dominant, num_samples, quantile, channel, contribution
    (type mean), relevant (type-mean rule), sample_fraction (share of the type's samples for
    which the channel is relevant).
    """
    ids = np.asarray(type_ids, np.int64)
    means, counts = type_means(contrib.values, contrib.type_id, ids)
    present = counts > 0
    frames = []
    d = contrib.values.shape[1]
    for q in quantiles:
        per_sample = relevant_mask(contrib.values, q).astype(np.float64)
        fraction, _ = type_means(per_sample, contrib.type_id, ids)
        rel = relevant_mask(np.nan_to_num(means), q)
        k = int(present.sum())
        frames.append(
            pd.DataFrame(
                {
                    SCENARIO_TYPE: np.repeat(np.asarray(type_names, object)[present], d),
                    "type_id": np.repeat(ids[present], d),
                    "dominant": np.repeat(np.asarray(dominant, bool)[present], d),
                    "num_samples": np.repeat(counts[present], d),
                    "quantile": np.full(k * d, float(q)),
                    "channel": np.tile(np.arange(d), k),
                    "contribution": means[present].ravel(),
                    "relevant": rel[present].ravel(),
                    "sample_fraction": fraction[present].ravel(),
                }
            )
        )
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def masks_of(table: pd.DataFrame, quantile: float) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(types, dominant (K,), relevant masks (K, D)) of one checkpoint's channel table at ``quantile``."""
    t = table[np.isclose(table["quantile"], quantile)].sort_values(["type_id", "channel"])
    types = t.drop_duplicates("type_id")
    k = len(types)
    masks = t["relevant"].to_numpy(bool).reshape(k, -1) if k else np.zeros((0, 0), bool)
    return types[SCENARIO_TYPE].tolist(), types["dominant"].to_numpy(bool), masks


def jaccard_table(table: pd.DataFrame, quantiles: Iterable[float]) -> pd.DataFrame:
    """Pairwise type overlaps per quantile: quantile, type_a, type_b, dominant_a, dominant_b, jaccard."""
    frames = []
    for q in quantiles:
        types, dom, masks = masks_of(table, q)
        if not types:
            continue
        j = jaccard_matrix(masks)
        k = len(types)
        a, b = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
        frames.append(
            pd.DataFrame(
                {
                    "quantile": np.full(k * k, float(q)),
                    "type_a": np.asarray(types, object)[a.ravel()],
                    "type_b": np.asarray(types, object)[b.ravel()],
                    "dominant_a": dom[a.ravel()],
                    "dominant_b": dom[b.ravel()],
                    "jaccard": j.ravel(),
                }
            )
        )
    return (
        pd.concat(frames, ignore_index=True)
        if frames
        else pd.DataFrame(columns=["quantile", "type_a", "type_b", "dominant_a", "dominant_b", "jaccard"])
    )


def overlap_summary(table: pd.DataFrame, quantiles: Iterable[float]) -> dict[str, dict[str, float]]:
    """{quantile: group_overlap(...)} of one checkpoint's channel table."""
    out = {}
    for q in quantiles:
        types, dom, masks = masks_of(table, q)
        if types:
            out[f"{q:g}"] = group_overlap(jaccard_matrix(masks), dom)
    return out


def stability_table(tables: Sequence[tuple[int, pd.DataFrame]], quantiles: Iterable[float]) -> pd.DataFrame:
    """Jaccard of each type's relevant set between consecutive epoch checkpoints and vs the last.

    ``tables``: (epoch, channel table) sorted by epoch. Columns: quantile, scenario_type,
    epoch_a, epoch_b, reference ('previous' | 'last'), jaccard. Types missing from either
    checkpoint's sample are skipped.
    """
    rows = []
    tables = sorted(tables, key=lambda t: t[0])
    for q in quantiles:
        sets = []
        for epoch, table in tables:
            types, _dom, masks = masks_of(table, q)
            sets.append((epoch, dict(zip(types, masks))))
        if len(sets) < 2:
            continue
        last_epoch, last = sets[-1]
        for i, (epoch, cur) in enumerate(sets[:-1]):
            nxt_epoch, nxt = sets[i + 1]
            for ref, ref_epoch, other in (("previous", nxt_epoch, nxt), ("last", last_epoch, last)):
                common = sorted(set(cur) & set(other))
                if not common:
                    continue
                j = paired_jaccard(np.stack([cur[t] for t in common]), np.stack([other[t] for t in common]))
                rows += [(float(q), t, epoch, ref_epoch, ref, float(v)) for t, v in zip(common, j)]
    return pd.DataFrame(rows, columns=["quantile", SCENARIO_TYPE, "epoch_a", "epoch_b", "reference", "jaccard"])


def collect_contributions(model, batches: Iterable, device: str) -> Contributions:
    """C_b of every sample of ``batches`` (FeatureBatch) under ``model`` (a CafeModel with a classifier).

    The features are the ones the classifier is trained on: pruned when the variant has an APT
    encoder (CAFE-AD's ``get_feature`` with keep ratio pi_p), unpruned otherwise.
    """
    import torch

    from cafe_ad.model.csfi import channel_contribution

    if getattr(model, "classifier", None) is None:
        raise ValueError(f"variant {model.variant.name!r} has no scenario classifier")
    tokens, labels, values = [], [], []
    model.eval()
    with torch.no_grad():
        for batch in batches:
            batch = batch.to(device)
            out = model(batch, prune=model.variant.apt)
            c = channel_contribution(model.classifier, out.encoder.x, batch.meta.type_id)
            tokens += list(batch.meta.token)
            labels.append(batch.meta.type_id.cpu().numpy())
            values.append(c.cpu().double().numpy())
    if not values:
        return Contributions(np.zeros(0, object), np.zeros(0, np.int64), np.zeros((0, 0)))
    return Contributions(np.asarray(tokens, object), np.concatenate(labels).astype(np.int64), np.concatenate(values))

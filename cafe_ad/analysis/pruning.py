"""What the APT-Encoder prunes (CAFE-AD §3a): kept fractions per layer and group, and who is kept.

A forward pass with ``prune=True`` is observed through forward hooks on the pruning blocks (the
model code is untouched): each block's attention gives the ego-query row (head-averaged) and the
key padding, and the block's output gives the kept positions per group. Composing them layer by
layer maps every token back to its original index, so for each pruning layer l and each original
token we know its ego-attention rank within its group (0 = most attended, padded tokens last;
-1 when already pruned before l) and whether it survives l.

Tables (one row per valid token and pruning layer): ``agent_rows`` (distance to the ego rear
axle, category, lead / interacting from the causal labels), ``map_rows`` (polygon type, on-route);
``group_rows`` counts per (sample, layer, group).
"""

from __future__ import annotations

import contextlib
import enum
from dataclasses import dataclass
from typing import Iterator

import numpy as np
import pandas as pd

from cafe_ad.model.apt import EGO_POSITION
from cafe_ad.outputs import SCENARIO_TYPE


class Group(enum.IntEnum):
    """Token groups after the ego, in sequence order."""

    AGENT = 0
    MAP = 1
    STATIC = 2


GROUP_NAMES = tuple(g.name.lower() for g in Group)


@dataclass(frozen=True)
class LayerCapture:
    """Raw observation of one pruning block in one pass (sequence positions of that block).

    Attributes:
        block: 0-based encoder block index.
        ego_attention: (B, N) head-averaged attention of the ego query.
        key_padding: (B, N) bool.
        local: per group, (B, k_g) kept positions within the group (descending attention).
    """

    block: int
    ego_attention: np.ndarray
    key_padding: np.ndarray
    local: tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class PruningTrace:
    """Per pruning layer, per group, arrays over the ORIGINAL token indices (B, n_g).

    Attributes:
        blocks: (L,) block index of each pruning layer.
        valid: per group (B, n_g) bool, the token carries data (not padding).
        rank: per layer, per group (B, n_g) int64 ego-attention rank within the group at that
            layer, -1 when the token was pruned at an earlier layer.
        kept: per layer, per group (B, n_g) bool, still in the sequence after that layer.
        group_size: per layer, per group, the padded group size entering that layer.
    """

    blocks: tuple[int, ...]
    valid: tuple[np.ndarray, ...]
    rank: tuple[tuple[np.ndarray, ...], ...]
    kept: tuple[tuple[np.ndarray, ...], ...]
    group_size: tuple[tuple[int, ...], ...]


def within_group_rank(score: np.ndarray, padding: np.ndarray) -> np.ndarray:
    """(B, n) rank of each position by descending score, padded positions ranked after all others."""
    s = np.where(padding, -np.inf, np.asarray(score, np.float64))
    order = np.argsort(-s, axis=1, kind="stable")
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(s.shape[1])[None].repeat(s.shape[0], 0), axis=1)
    return rank


def trace_from_captures(captures: list[LayerCapture], sizes: tuple[int, int, int]) -> PruningTrace:
    """Compose the layer captures of one pass into a ``PruningTrace`` (``sizes``: original groups)."""
    b = captures[0].ego_attention.shape[0] if captures else 0
    cur = [np.broadcast_to(np.arange(n), (b, n)).copy() for n in sizes]
    rows = np.arange(b)[:, None]
    valid = None
    ranks, kepts, group_sizes = [], [], []
    for cap in captures:
        n_now = [c.shape[1] for c in cur]
        starts = np.cumsum([1, *n_now[:-1]])
        layer_rank, layer_kept = [], []
        for g, (start, n) in enumerate(zip(starts, n_now)):
            pad = cap.key_padding[:, start : start + n]
            rank = np.full((b, sizes[g]), -1, np.int64)
            rank[rows, cur[g]] = within_group_rank(cap.ego_attention[:, start : start + n], pad)
            kept = np.zeros((b, sizes[g]), bool)
            new = np.take_along_axis(cur[g], cap.local[g], axis=1)
            kept[rows, new] = True
            layer_rank.append(rank)
            layer_kept.append(kept)
            cur[g] = new
        if valid is None:  # the first pruning layer sees every token in original order
            valid = tuple(~cap.key_padding[:, s : s + n] for s, n in zip(starts, n_now))
        ranks.append(tuple(layer_rank))
        kepts.append(tuple(layer_kept))
        group_sizes.append(tuple(n_now))
    return PruningTrace(
        tuple(c.block for c in captures),
        valid or tuple(np.zeros((b, n), bool) for n in sizes),
        tuple(ranks),
        tuple(kepts),
        tuple(group_sizes),
    )


@contextlib.contextmanager
def capture_pruning(model) -> Iterator[list[LayerCapture]]:
    """Hook the encoder's pruning blocks; the yielded list fills with one capture per block per pass."""
    captures: list[LayerCapture] = []
    pending: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    handles = []
    blocks = model.encoder.blocks
    for i in sorted(model.encoder.prune_after):

        def on_attention(_module, args, output, i=i):
            probs = output[1].detach().mean(dim=1)  # (B, N, N) head average
            pending[i] = (probs[:, EGO_POSITION].cpu().double().numpy(), args[1].detach().cpu().numpy())

        def on_block(_module, _args, output, i=i):
            if output.local is None:
                pending.pop(i, None)
                return
            attention, padding = pending.pop(i)
            local = tuple(t.detach().cpu().numpy() for t in output.local)
            captures.append(LayerCapture(i, attention, padding, local))

        handles.append(blocks[i].attn.register_forward_hook(on_attention))
        handles.append(blocks[i].register_forward_hook(on_block))
    try:
        yield captures
    finally:
        for h in handles:
            h.remove()


def trace_batch(model, batch) -> PruningTrace:
    """One pruned forward pass of ``batch`` (the APT training pass) and its trace."""
    import torch

    if not model.variant.apt:
        raise ValueError(f"variant {model.variant.name!r} has no APT-Encoder")
    model.eval()
    sizes = (
        batch.agents.position.shape[1] - 1,
        batch.map.point_position.shape[1],
        batch.static_objects.position.shape[1],
    )
    with torch.no_grad(), capture_pruning(model) as captures:
        model(batch, prune=True)
    return trace_from_captures(list(captures), sizes)


def _token_frame(
    trace: PruningTrace, group: Group, ident: dict[str, np.ndarray], attrs: dict[str, np.ndarray]
) -> pd.DataFrame:
    """Rows of the valid tokens of ``group`` for every layer; ``ident`` (B,), ``attrs`` (B, n)."""
    valid = trace.valid[group]
    b_idx, t_idx = np.nonzero(valid)
    frames = []
    for l, block in enumerate(trace.blocks):
        cols = {k: v[b_idx] for k, v in ident.items()}
        cols.update(layer=np.full(len(b_idx), l), block=np.full(len(b_idx), block), index=t_idx)
        cols.update({k: v[b_idx, t_idx] for k, v in attrs.items()})
        cols.update(rank=trace.rank[l][group][b_idx, t_idx], kept=trace.kept[l][group][b_idx, t_idx])
        frames.append(pd.DataFrame(cols))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _ident(batch) -> dict[str, np.ndarray]:
    m = batch.meta
    return {
        "token": np.asarray(m.token, object),
        SCENARIO_TYPE: np.asarray(m.scenario_type, object),
        "dominant": m.dominant.cpu().numpy().astype(bool),
    }


def agent_rows(trace: PruningTrace, batch, current_index: int) -> pd.DataFrame:
    """One row per valid agent and layer: distance_m, category, is_lead, is_interacting, rank, kept."""
    ag, causal = batch.agents, batch.causal
    pos = ag.position[:, 1:, current_index].cpu().numpy().astype(np.float64)
    attrs = {
        "distance_m": np.hypot(pos[..., 0], pos[..., 1]),
        "category": ag.category[:, 1:].cpu().numpy(),
        "is_lead": causal.leading_agent_mask[:, 1:].cpu().numpy().astype(bool),
        "is_interacting": causal.interaction_label[:, 1:].cpu().numpy() != 0,
    }
    return _token_frame(trace, Group.AGENT, _ident(batch), attrs)


def map_rows(trace: PruningTrace, batch) -> pd.DataFrame:
    """One row per valid map polygon and layer: polygon_type, on_route, distance_m, rank, kept."""
    mp = batch.map
    centre = mp.polygon_center[..., :2].cpu().numpy().astype(np.float64)
    attrs = {
        "polygon_type": mp.polygon_type.cpu().numpy(),
        "on_route": mp.polygon_on_route.cpu().numpy().astype(bool),
        "distance_m": np.hypot(centre[..., 0], centre[..., 1]),
    }
    return _token_frame(trace, Group.MAP, _ident(batch), attrs)


def group_rows(trace: PruningTrace, batch) -> pd.DataFrame:
    """One row per (sample, layer, group): padded size in, kept, valid in, valid kept, fractions.

    ``kept_fraction_padded`` = kept / padded size entering the layer (ceil(pi_p n) / n by
    construction); ``kept_fraction_valid`` = valid tokens kept / valid tokens entering the layer.
    """
    ident = _ident(batch)
    frames = []
    for l, block in enumerate(trace.blocks):
        for g in Group:
            alive = trace.valid[g] & (trace.rank[l][g] >= 0)
            kept = trace.kept[l][g]
            valid_in, valid_kept = alive.sum(axis=1), (alive & kept).sum(axis=1)
            size = trace.group_size[l][g]
            n_kept = kept.sum(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                frames.append(
                    pd.DataFrame(
                        {
                            **ident,
                            "layer": l,
                            "block": block,
                            "group": GROUP_NAMES[g],
                            "padded_in": size,
                            "kept": n_kept,
                            "valid_in": valid_in,
                            "valid_kept": valid_kept,
                            "kept_fraction_padded": n_kept / size if size else np.nan,
                            "kept_fraction_valid": np.where(valid_in > 0, valid_kept / np.maximum(valid_in, 1), np.nan),
                        }
                    )
                )
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def kept_fractions(groups: pd.DataFrame) -> pd.DataFrame:
    """Mean kept fractions per (scenario_type, layer, group) and over all types ('all')."""
    keys = ["layer", "group"]
    cols = {"kept_fraction_valid": "mean", "kept_fraction_padded": "mean", "token": "nunique"}
    per_type = groups.groupby([SCENARIO_TYPE, *keys], sort=True).agg(cols).reset_index()
    overall = groups.groupby(keys, sort=True).agg(cols).reset_index().assign(scenario_type="all")
    return pd.concat([per_type, overall], ignore_index=True).rename(columns={"token": "num_samples"})


def kept_vs_pruned(agents: pd.DataFrame) -> pd.DataFrame:
    """Per (scenario_type, layer, kept) among the tokens alive at the layer: count, mean distance,
    lead and interacting rates, mean rank (also over all types: 'all')."""
    alive = agents[agents["rank"] >= 0]
    cols = dict(
        count=("index", "size"),
        distance_m=("distance_m", "mean"),
        lead_rate=("is_lead", "mean"),
        interacting_rate=("is_interacting", "mean"),
        mean_rank=("rank", "mean"),
    )
    per_type = alive.groupby([SCENARIO_TYPE, "layer", "kept"], sort=True).agg(**cols).reset_index()
    overall = alive.groupby(["layer", "kept"], sort=True).agg(**cols).reset_index().assign(scenario_type="all")
    return pd.concat([per_type, overall], ignore_index=True)


def route_pruning(maps: pd.DataFrame) -> pd.DataFrame:
    """Per (scenario_type, layer, on_route): alive polygons, pruned share (also 'all' types)."""
    alive = maps[maps["rank"] >= 0].assign(pruned=lambda d: ~d["kept"])
    cols = dict(count=("index", "size"), pruned_rate=("pruned", "mean"), distance_m=("distance_m", "mean"))
    per_type = alive.groupby([SCENARIO_TYPE, "layer", "on_route"], sort=True).agg(**cols).reset_index()
    overall = alive.groupby(["layer", "on_route"], sort=True).agg(**cols).reset_index().assign(scenario_type="all")
    return pd.concat([per_type, overall], ignore_index=True)


def final_kept(trace: PruningTrace, group: Group, sample: int) -> np.ndarray:
    """Original indices of ``group`` tokens of batch row ``sample`` kept after the last layer
    (valid tokens only: a padded slot of the batch is never a token of the sample)."""
    valid = np.asarray(trace.valid[group][sample], bool)
    if not trace.blocks:
        return np.flatnonzero(valid)
    return np.flatnonzero(np.asarray(trace.kept[-1][group][sample], bool) & valid)

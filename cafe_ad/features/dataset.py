"""Torch data loading of the feature cache: a sharded, deterministic iterable dataset and a
padding collate.

Epoch order: the row groups of every shard are permuted with ``(seed, epoch)`` and taken in
windows of ``window_groups`` consecutive groups; the rows of a window are permuted together. This
gives one global sequence of samples. A row group holds consecutive frames of one log (the cache
writes one log per shard), so with one group a window (the order before the window existed) a
batch is a few seconds of a single log and the next tens of batches come from the same snippet:
the training stream is so correlated that the planner learns the mode prior and not the scene
(a window of 16 groups mixes 16 snippets; memory: window x row_group_size decoded samples per
worker). DDP rank ``r``
of ``W`` takes a contiguous slice of the samples of the wanted splits: ``[r * n // W, (r + 1) * n // W)``
(disjoint and covering) or, with ``equal_ranks`` (training: every DDP step all-reduces one batch
of every rank, so the ranks must have as many batches), ``n // W`` each, the last ``n mod W``
left out of that epoch. Each DataLoader worker takes a contiguous sub-slice of its rank's, so
every row group is read whole (``ParquetFile.read_row_group``) at most once per worker and epoch.
One process (W = 1) reads the epoch order as it is and skips the other splits' rows as it goes.
``tokens`` keeps only the listed samples of those splits (a curated training split,
``cafe_ad/curation``): the order is the same global sequence with the other rows left out, and
row groups holding none of them are not read.
"""

from __future__ import annotations

import dataclasses
from typing import Iterator, Optional, Sequence

import numpy as np
import torch
from torch.utils.data import IterableDataset, get_worker_info

from cafe_ad.features.containers import (
    AgentBatch,
    BatchMeta,
    CausalBatch,
    FeatureBatch,
    FeatureSample,
    MapBatch,
    ReferenceLineBatch,
    StaticBatch,
)
from cafe_ad.features.store import FeatureStore, RowGroupRef


def epoch_order(sizes: Sequence[int], seed: int, epoch: int, shuffle: bool, window_groups: int = 1) -> np.ndarray:
    """(n, 2) int64 (row-group index, row) of every sample in the epoch's order.

    Shuffled: the groups in a permuted order, cut into windows of ``window_groups`` consecutive
    groups, the rows of each window permuted together (``window_groups = 1``: each group's rows
    permuted on their own). Unshuffled: every group's rows in order, groups in order.
    """
    if window_groups < 1:
        raise ValueError(f"window_groups must be >= 1, got {window_groups}")
    sizes = np.asarray(sizes, dtype=np.int64)
    rng = np.random.default_rng([seed, epoch])
    if not shuffle:
        parts = [np.stack([np.full(sizes[g], g), np.arange(sizes[g])], axis=1) for g in range(len(sizes))]
        return np.concatenate(parts) if parts else np.zeros((0, 2), np.int64)
    groups = rng.permutation(len(sizes))
    parts = []
    for start in range(0, len(groups), window_groups):  # one entry per window, not per sample
        window = groups[start : start + window_groups]
        pairs = np.concatenate([np.stack([np.full(sizes[g], g), np.arange(sizes[g])], axis=1) for g in window])
        parts.append(pairs[rng.permutation(len(pairs))])
    return np.concatenate(parts) if parts else np.zeros((0, 2), np.int64)


def contiguous_slice(n: int, part: int, parts: int) -> slice:
    """Part ``part`` of ``parts`` near-equal contiguous slices of range(n)."""
    return slice(part * n // parts, (part + 1) * n // parts)


class ShardedFeatureDataset(IterableDataset):
    """Iterates ``FeatureSample`` of a cache folder, for one DDP rank.

    Args:
        store: the cache. seed: shuffle seed (``cache.seed``). shuffle: permute per epoch.
        rank, world_size: DDP position (0, 1 without DDP).
        splits: keep only samples whose ``split`` is in it (None: all).
        equal_ranks: every rank gets the same number of samples (see the module docstring).
        window_groups: row groups whose rows are shuffled together (``train.shuffle_window_groups``);
            a reader holds that many decoded groups at a time.
        tokens: keep only these scenario tokens (of ``splits``); None: every sample of them.
    Call ``set_epoch(e)`` before each epoch for a fresh order.
    """

    def __init__(
        self,
        store: FeatureStore,
        seed: int,
        shuffle: bool,
        rank: int = 0,
        world_size: int = 1,
        splits: Optional[Sequence[str]] = None,
        equal_ranks: bool = False,
        window_groups: int = 1,
        tokens: Optional[frozenset[str]] = None,
    ):
        if not 0 <= rank < world_size:
            raise ValueError(f"rank {rank} is not in [0, {world_size})")
        self.store, self.seed, self.shuffle = store, seed, shuffle
        self.rank, self.world_size, self.equal_ranks = rank, world_size, equal_ranks
        if window_groups < 1:
            raise ValueError(f"window_groups must be >= 1, got {window_groups}")
        self.window_groups = window_groups
        self.splits = None if splits is None else frozenset(splits)
        self.tokens = None if tokens is None else frozenset(tokens)
        self._token_array = None if tokens is None else np.array(sorted(self.tokens), dtype=object)
        self.refs: list[RowGroupRef] = store.row_groups()
        sizes = np.array([r.num_rows for r in self.refs], dtype=np.int64)
        self._offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        # several ranks split the wanted samples themselves, and a token list picks rows, so both
        # need every row's verdict: (total rows,) bool, row ``row`` of group ``g`` at ``_offsets[g] + row``
        self._row_wanted: Optional[np.ndarray] = None
        if world_size > 1 or self.tokens is not None:
            per_group = [self._rows_wanted(r) for r in self.refs]
            self._row_wanted = np.concatenate(per_group) if per_group else np.zeros(0, bool)
            self.wanted = np.array([w.any() for w in per_group], dtype=bool)
        else:
            # row groups holding none of ``splits`` are skipped unread (the cache writes one log per
            # row group, so most are split-pure); the epoch order is still drawn over every group,
            # so the samples yielded and their order are those of reading everything and filtering
            self.wanted = np.array(
                [self.splits is None or not self.splits.isdisjoint(store.row_group_splits(r)) for r in self.refs],
                dtype=bool,
            )
        self.epoch = 0

    def _rows_wanted(self, ref: RowGroupRef) -> np.ndarray:
        """(num_rows,) bool: the rows of one group in ``splits`` and ``tokens``."""
        keep = np.ones(ref.num_rows, bool)
        if self.splits is not None:
            keep &= np.isin(self.store.row_splits(ref), list(self.splits))
        if self.tokens is not None:
            keep &= np.isin(self.store.row_column(ref, "token"), self._token_array)
        return keep

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def _rank_order(self) -> np.ndarray:
        order = epoch_order([r.num_rows for r in self.refs], self.seed, self.epoch, self.shuffle, self.window_groups)
        if self._row_wanted is None:
            return order
        if len(order):
            order = order[self._row_wanted[self._offsets[order[:, 0]] + order[:, 1]]]
        if self.equal_ranks:
            per_rank = len(order) // self.world_size
            return order[self.rank * per_rank : (self.rank + 1) * per_rank]
        return order[contiguous_slice(len(order), self.rank, self.world_size)]

    def __len__(self) -> int:
        """Samples of this rank (one process: before the split filter)."""
        return len(self._rank_order())

    def __iter__(self) -> Iterator[FeatureSample]:
        order = self._rank_order()
        info = get_worker_info()
        if info is not None:
            order = order[contiguous_slice(len(order), info.id, info.num_workers)]
        # the decoded groups of the current window (insertion order: the oldest is evicted first);
        # a window's rows are contiguous in the order, so each group is read once per window
        cached: dict[int, list[FeatureSample]] = {}
        order = order[self.wanted[order[:, 0]]] if len(order) else order
        for g, row in order.tolist():
            if g not in cached:
                if len(cached) >= self.window_groups:
                    del cached[next(iter(cached))]
                cached[g] = self.store.read_row_group(self.refs[g])
            sample = cached[g][row]
            if (self.splits is None or sample.meta.split in self.splits) and (
                self.tokens is None or sample.meta.token in self.tokens
            ):
                yield sample


def _pad_stack(arrays: Sequence[np.ndarray], dtype: torch.dtype) -> torch.Tensor:
    """Stack arrays that differ only in their first axis, zero-padded to the largest."""
    n = max((a.shape[0] for a in arrays), default=0)
    out = np.zeros((len(arrays), n) + arrays[0].shape[1:], dtype=arrays[0].dtype)
    for i, a in enumerate(arrays):  # one copy per sample and field
        out[i, : a.shape[0]] = a
    return torch.from_numpy(out).to(dtype)


def _present(counts: Sequence[int]) -> torch.Tensor:
    n = max(counts, default=0)
    return torch.arange(n)[None, :] < torch.tensor(counts)[:, None]


_INT_FIELDS = {"category", "polygon_type", "polygon_tl_status", "polygon_id", "interaction_label"}


def _group(samples: Sequence[FeatureSample], name: str, cls: type, with_present: bool):
    objs = [getattr(s, name) for s in samples]
    kwargs = {}
    for f in dataclasses.fields(objs[0]):
        arrays = [getattr(o, f.name) for o in objs]
        if arrays[0].dtype == np.bool_:
            dtype = torch.bool
        elif f.name in _INT_FIELDS:
            dtype = torch.int64
        else:
            dtype = torch.float32
        kwargs[f.name] = _pad_stack(arrays, dtype)
    if with_present:
        first = dataclasses.fields(objs[0])[0].name
        kwargs["present"] = _present([getattr(o, first).shape[0] for o in objs])
    return cls(**kwargs)


def collate_samples(samples: Sequence[FeatureSample]) -> FeatureBatch:
    """Pad every variable axis to the batch maximum; padded rows are 0 with masks False."""
    if not samples:
        raise ValueError("cannot collate an empty batch")
    metas = [s.meta for s in samples]
    meta = BatchMeta(
        token=[m.token for m in metas],
        log_name=[m.log_name for m in metas],
        scenario_type=[m.scenario_type for m in metas],
        split=[m.split for m in metas],
        type_id=torch.tensor([m.type_id for m in metas], dtype=torch.int64),
        dominant=torch.tensor([m.dominant for m in metas], dtype=torch.bool),
        origin=torch.tensor([[m.origin_x, m.origin_y, m.origin_yaw] for m in metas], dtype=torch.float64),
    )
    with_cost = [s.cost_map is not None for s in samples]
    if any(with_cost) and not all(with_cost):
        raise ValueError("a batch mixes samples with and without a cost map")
    cost = torch.from_numpy(np.stack([s.cost_map for s in samples])) if all(with_cost) else None
    return FeatureBatch(
        meta=meta,
        current_state=torch.from_numpy(np.stack([s.current_state for s in samples])).float(),
        agents=_group(samples, "agents", AgentBatch, True),
        map=_group(samples, "map", MapBatch, True),
        static_objects=_group(samples, "static_objects", StaticBatch, True),
        reference_lines=_group(samples, "reference_lines", ReferenceLineBatch, True),
        causal=_group(samples, "causal", CausalBatch, False),
        cost_map=cost,
    )

"""Training data: the feature store as Lightning data, with PLUTO's contrastive triplets.

A training batch is ``TrainBatch``: the ``FeatureBatch`` of [anchors; positives; negatives]
(B each, padded over all 3B) and its ``TripletLayout``, or the plain anchors without the
contrastive generator. Epoch e reads the store in ``ShardedFeatureDataset``'s (seed, e) order;
the data loaders are rebuilt every epoch (``reload_dataloaders_every_n_epochs=1``) so the epoch
reaches the worker processes. DDP: each rank reads its own contiguous slice of that order
(the dataset's rank / world_size); Lightning's sampler replacement is not used.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Optional, Sequence

import lightning as L
import torch
from torch.utils.data import DataLoader, IterableDataset

from cafe_ad.features.containers import FeatureBatch, FeatureSample
from cafe_ad.features.dataset import ShardedFeatureDataset, collate_samples
from cafe_ad.features.store import FeatureStore
from cafe_ad.model.losses import TripletLayout
from cafe_ad.training.augmentation import ContrastiveGenerator, Negative


@dataclass(frozen=True)
class TrainBatch:
    """What a training or validation step consumes.

    Attributes:
        features: (B or 3B) samples; with ``triplet`` packed as [anchors; positives; negatives].
        triplet: the contrastive layout (``negative_valid`` (B,) bool), None for plain batches.
        negative_kind: (B,) int64 ``Negative`` of each anchor's negative (-1 = none), or None.
    """

    features: FeatureBatch
    triplet: TripletLayout | None
    negative_kind: torch.Tensor | None

    @property
    def anchors(self) -> int:
        return self.triplet.size if self.triplet is not None else self.features.batch_size

    def to(self, device: Any, non_blocking: bool = False) -> "TrainBatch":
        trip = None if self.triplet is None else TripletLayout(self.triplet.negative_valid.to(device))
        kind = None if self.negative_kind is None else self.negative_kind.to(device)
        return TrainBatch(self.features.to(device, non_blocking=non_blocking), trip, kind)


class TripletDataset(IterableDataset):
    """Yields (anchor, positive, negative, kind) from a ``ShardedFeatureDataset``."""

    def __init__(self, base: ShardedFeatureDataset, generator: ContrastiveGenerator) -> None:
        self.base, self.generator = base, generator

    def set_epoch(self, epoch: int) -> None:
        self.base.set_epoch(epoch)

    def __iter__(self) -> Iterator[tuple[FeatureSample, FeatureSample, FeatureSample, Negative]]:
        for anchor in self.base:
            positive, negative, kind = self.generator(anchor, self.base.epoch)
            yield anchor, positive, negative, kind


def collate_triplets(items: Sequence[tuple[FeatureSample, FeatureSample, FeatureSample, Negative]]) -> TrainBatch:
    """[anchors; positives; negatives], padded over all 3B samples."""
    anchors, positives, negatives, kinds = zip(*items)
    kind = torch.tensor([int(k) for k in kinds], dtype=torch.int64)
    features = collate_samples([*anchors, *positives, *negatives])
    return TrainBatch(features, TripletLayout(kind != Negative.NONE), kind)


def collate_plain(samples: Sequence[FeatureSample]) -> TrainBatch:
    return TrainBatch(collate_samples(samples), None, None)


class FeatureDataModule(L.LightningDataModule):
    """Train / val loaders over a feature store.

    Args:
        store_root: the cache folder. seed: shuffle seed. batch_size: anchors per rank.
        num_workers: loader workers. train_splits / val_splits: ``split`` values.
        generator: the contrastive generator, None for plain batches.
        window_groups: row groups shuffled together in the training order (``epoch_order``).
        train_tokens: train on these tokens of ``train_splits`` only (a curated split); None: all.
    """

    def __init__(
        self,
        store_root: Path,
        seed: int,
        batch_size: int,
        num_workers: int,
        train_splits: Sequence[str],
        val_splits: Sequence[str],
        generator: ContrastiveGenerator | None,
        window_groups: int,
        train_tokens: Optional[frozenset[str]] = None,
    ) -> None:
        super().__init__()
        self.window_groups, self.train_tokens = window_groups, train_tokens
        self.store = FeatureStore(Path(store_root))
        self.seed, self.batch_size, self.num_workers = seed, batch_size, num_workers
        self.train_splits, self.val_splits, self.generator = tuple(train_splits), tuple(val_splits), generator

    def _rank(self) -> tuple[int, int]:
        trainer = getattr(self, "trainer", None)
        return (trainer.global_rank, trainer.world_size) if trainer is not None else (0, 1)

    def _epoch(self) -> int:
        trainer = getattr(self, "trainer", None)
        return trainer.current_epoch if trainer is not None else 0

    def _loader(self, dataset: IterableDataset, collate) -> DataLoader:
        return DataLoader(
            dataset,
            batch_size=self.batch_size,
            num_workers=self.num_workers,
            collate_fn=collate,
            persistent_workers=False,
            pin_memory=torch.cuda.is_available(),
        )

    def train_dataloader(self) -> DataLoader:
        rank, world = self._rank()
        base = ShardedFeatureDataset(
            self.store,
            self.seed,
            True,
            rank,
            world,
            self.train_splits,
            equal_ranks=True,
            window_groups=self.window_groups,
            tokens=self.train_tokens,
        )
        base.set_epoch(self._epoch())
        if self.generator is None:
            return self._loader(base, collate_plain)
        return self._loader(TripletDataset(base, self.generator), collate_triplets)

    def val_dataloader(self) -> DataLoader:
        rank, world = self._rank()
        base = ShardedFeatureDataset(self.store, self.seed, False, rank, world, self.val_splits)
        return self._loader(base, collate_plain)

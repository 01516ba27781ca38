"""Collate padding, deterministic shuffling, DDP sharding, DataLoader workers."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from cafe_ad.features.dataset import ShardedFeatureDataset, collate_samples, epoch_order
from cafe_ad.features.store import FeatureStore, write_shard


def _store(tmp_path, make_sample, n=23, rg=4):
    store = FeatureStore(tmp_path)
    samples = [make_sample(i, i % 5, (3 * i) % 7, i % 3, i % 2, i % 4, seed=i) for i in range(n)]
    write_shard(store.shards_dir / "a-0000.parquet", samples[:10], [], rg)
    write_shard(store.shards_dir / "b-0000.parquet", samples[10:], [], rg)
    return store, samples


def test_collate_pads_to_batch_max_with_masks(make_sample):
    samples = [make_sample(0, 1, 4, 0, 2, 3, seed=0), make_sample(1, 3, 2, 2, 0, 0, seed=1)]
    b = collate_samples(samples)
    assert b.agents.position.shape == (2, 4, 101, 2)
    assert b.map.point_position.shape == (2, 4, 3, 20, 2)
    assert b.static_objects.position.shape == (2, 2, 2)
    assert b.reference_lines.position.shape == (2, 2, 120, 2)
    assert b.causal.free_path_points.shape == (2, 3, 3)
    assert b.agents.present.tolist() == [[True, True, False, False], [True] * 4]
    assert b.map.present.tolist() == [[True] * 4, [True, True, False, False]]
    assert not b.agents.valid_mask[0, 2:].any() and not b.map.valid_mask[1, 2:].any()
    assert torch.all(b.agents.position[0, 2:] == 0)
    np.testing.assert_array_equal(b.agents.position[1].numpy(), samples[1].agents.position)
    assert b.agents.category.dtype == torch.int64 and b.agents.valid_mask.dtype == torch.bool
    assert b.meta.type_id.tolist() == [4, 4] and b.cost_map is None
    assert b.to("cpu").agents.position.shape == b.agents.position.shape


def test_epoch_order_deterministic_and_a_permutation():
    sizes = [4, 4, 2, 4, 1]
    a, b = epoch_order(sizes, 7, 3, True), epoch_order(sizes, 7, 3, True)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, epoch_order(sizes, 7, 4, True))
    pairs = {tuple(x) for x in a.tolist()}
    assert pairs == {(g, r) for g, n in enumerate(sizes) for r in range(n)}


def test_epoch_order_window_of_one_permutes_each_group_on_its_own():
    sizes = [4, 3, 4, 2]
    order = epoch_order(sizes, 11, 0, True, window_groups=1)
    assert order.tolist() == epoch_order(sizes, 11, 0, True).tolist()  # the default
    groups = order[:, 0].tolist()
    # every group's rows are one contiguous block: exactly len(sizes) - 1 group changes
    assert sum(a != b for a, b in zip(groups, groups[1:])) == len(sizes) - 1


@pytest.mark.parametrize("window", [2, 3, 5])
def test_epoch_order_windows_mix_their_groups_and_only_theirs(window):
    sizes = [8, 8, 5, 8, 8, 8, 3, 8]
    order = epoch_order(sizes, 4, 2, True, window_groups=window)
    assert {tuple(x) for x in order.tolist()} == {(g, r) for g, n in enumerate(sizes) for r in range(n)}
    first_seen = list(dict.fromkeys(order[:, 0].tolist()))  # the groups in the order they start
    start = 0
    for w in range(0, len(sizes), window):
        members = first_seen[w : w + window]
        n = sum(sizes[g] for g in members)
        block = order[start : start + n, 0].tolist()
        assert set(block) == set(members)  # a window is one contiguous block of its groups' rows
        changes = sum(a != b for a, b in zip(block, block[1:]))
        assert len(members) == 1 or changes > len(members) - 1  # rows interleave, not group after group
        start += n
    assert epoch_order(sizes, 4, 2, True, window).tolist() == order.tolist()
    with pytest.raises(ValueError, match="window_groups must be >= 1"):
        epoch_order(sizes, 4, 2, True, window_groups=0)


@pytest.mark.parametrize("window", [1, 3])
def test_windowed_reader_reads_each_group_once_in_the_epoch_order_and_covers_the_ranks(tmp_path, make_sample, window):
    store, samples = _store(tmp_path, make_sample)
    reads = []
    original = store.read_row_group
    store.read_row_group = lambda ref: reads.append(ref) or original(ref)
    for world in (1, 2, 3):
        seen = []
        for rank in range(world):
            ds = ShardedFeatureDataset(store, 1, True, rank, world, window_groups=window)
            ds.set_epoch(3)
            reads.clear()
            toks = [s.meta.token for s in ds]
            assert len(reads) == len(set(reads))  # no group decoded twice in the epoch
            seen += toks
        assert sorted(seen) == sorted(s.meta.token for s in samples) and len(seen) == len(set(seen))
    one = ShardedFeatureDataset(store, 1, True, window_groups=window)
    one.set_epoch(3)
    expected = [tuple(x) for x in epoch_order([r.num_rows for r in one.refs], 1, 3, True, window).tolist()]
    by_key = {(i, r): s.meta.token for i, ref in enumerate(one.refs) for r, s in enumerate(original(ref))}
    assert [s.meta.token for s in one] == [by_key[k] for k in expected]


def test_ddp_ranks_disjoint_and_covering(tmp_path, make_sample):
    store, samples = _store(tmp_path, make_sample)
    for world in (1, 2, 3, 5):
        seen = []
        for rank in range(world):
            ds = ShardedFeatureDataset(store, seed=1, shuffle=True, rank=rank, world_size=world)
            ds.set_epoch(2)
            toks = [s.meta.token for s in ds]
            assert len(toks) == len(ds)
            seen += toks
        assert sorted(seen) == sorted(s.meta.token for s in samples) and len(seen) == len(set(seen))


def test_shuffle_is_deterministic_for_seed_and_epoch(tmp_path, make_sample):
    store, _ = _store(tmp_path, make_sample)

    def order(seed, epoch):
        ds = ShardedFeatureDataset(store, seed=seed, shuffle=True)
        ds.set_epoch(epoch)
        return [s.meta.token for s in ds]

    assert order(0, 0) == order(0, 0)
    assert order(0, 0) != order(0, 1)
    plain = ShardedFeatureDataset(store, seed=0, shuffle=False)
    assert [s.meta.token for s in plain] == sorted(order(0, 0))


def test_dataloader_workers_cover_each_sample_once(tmp_path, make_sample):
    store, samples = _store(tmp_path, make_sample)
    ds = ShardedFeatureDataset(store, seed=0, shuffle=True)
    dl = DataLoader(ds, batch_size=4, num_workers=2, collate_fn=collate_samples)
    toks = [t for batch in dl for t in batch.meta.token]
    assert sorted(toks) == sorted(s.meta.token for s in samples)


def test_split_filter_skips_other_splits_row_groups_unread_and_keeps_the_order(tmp_path, make_sample):
    import dataclasses

    store = FeatureStore(tmp_path)
    split_of = ["train"] * 8 + ["val"] * 4 + ["train"] * 4 + ["test"] * 3 + ["val", "train"]  # last group mixed
    samples = [make_sample(i, 2, 3, 1, 1, 1, seed=i) for i in range(len(split_of))]
    samples = [dataclasses.replace(s, meta=dataclasses.replace(s.meta, split=sp)) for s, sp in zip(samples, split_of)]
    write_shard(store.shards_dir / "a-0000.parquet", samples, [], 4)
    reads = []
    original = store.read_row_group
    store.read_row_group = lambda ref: reads.append(ref.row_group) or original(ref)
    for splits in (("train",), ("val",), ("val", "test")):
        for rank, world in ((0, 1), (0, 2), (1, 2)):
            for epoch in (0, 1):
                every = ShardedFeatureDataset(store, seed=3, shuffle=True)  # one process: filter as it reads
                every.set_epoch(epoch)
                wanted = [s.meta.token for s in every if s.meta.split in splits]
                n = len(wanted)  # several ranks: a contiguous part of the wanted samples each
                expected = wanted[rank * n // world : (rank + 1) * n // world]
                ds = ShardedFeatureDataset(store, seed=3, shuffle=True, rank=rank, world_size=world, splits=splits)
                ds.set_epoch(epoch)
                reads.clear()
                got = [s.meta.token for s in ds]
                assert got == expected
                groups = [set(split_of[4 * g : 4 * g + 4]) for g in range(len(ds.refs))]
                assert all(not groups[g].isdisjoint(splits) for g in reads)  # no other split's group read
    assert ShardedFeatureDataset(store, 0, False, splits=("train",)).wanted.tolist() == [
        True,
        True,
        False,
        True,
        False,
        True,
    ]


def test_ddp_training_ranks_get_equal_shares_of_the_wanted_split(tmp_path, make_sample):
    """Every DDP step all-reduces one batch per rank: with equal_ranks each rank gets n // W of the
    split's samples (disjoint; the remainder sits the epoch out), however the split's rows lie in
    the shards (here: all val rows at the end, which a slice of all rows would give to one rank)."""
    import dataclasses

    store = FeatureStore(tmp_path)
    split_of = ["train"] * 11 + ["val"] * 6
    samples = [make_sample(i, 2, 3, 1, 1, 1, seed=i) for i in range(len(split_of))]
    samples = [dataclasses.replace(s, meta=dataclasses.replace(s.meta, split=sp)) for s, sp in zip(samples, split_of)]
    write_shard(store.shards_dir / "a-0000.parquet", samples, [], 4)
    for splits, n in ((("train",), 11), (("val",), 6)):
        for world in (2, 3, 4):
            seen = []
            for rank in range(world):
                ds = ShardedFeatureDataset(store, 5, True, rank, world, splits, equal_ranks=True)
                ds.set_epoch(1)
                toks = [s.meta.token for s in ds]
                assert len(toks) == len(ds) == n // world
                seen += toks
            assert len(set(seen)) == len(seen) == world * (n // world)
            val = [len(list(ShardedFeatureDataset(store, 5, False, r, world, splits))) for r in range(world)]
            assert sum(val) == n and max(val) - min(val) <= 1 and min(val) >= 1


@pytest.mark.parametrize("window", [1, 3])
def test_a_token_list_keeps_its_samples_in_the_epoch_order_and_skips_groups_without_them(tmp_path, make_sample, window):
    """A curated split: the wanted samples are the listed tokens of the split, in the order of the
    whole epoch with the others left out; DDP ranks cover them disjointly; a group holding none of
    them is not read."""
    import dataclasses

    from cafe_ad.features.store import cached_tokens

    store = FeatureStore(tmp_path)
    split_of = ["train"] * 16 + ["val"] * 4 + ["train"] * 4
    samples = [make_sample(i, 2, 3, 1, 1, 1, seed=i) for i in range(len(split_of))]
    samples = [dataclasses.replace(s, meta=dataclasses.replace(s.meta, split=sp)) for s, sp in zip(samples, split_of)]
    write_shard(store.shards_dir / "a-0000.parquet", samples, [], 4)
    tokens = [s.meta.token for s in samples]
    keep = frozenset(tokens[i] for i in (0, 2, 3, 9, 13, 17, 21))  # 17 is a val row: not a training sample
    keep_train = [t for i, t in enumerate(tokens) if t in keep and split_of[i] == "train"]
    assert cached_tokens(tmp_path, ("train",)) == frozenset(t for t, sp in zip(tokens, split_of) if sp == "train")
    reads = []
    original = store.read_row_group
    store.read_row_group = lambda ref: reads.append(ref.row_group) or original(ref)
    every = ShardedFeatureDataset(store, seed=3, shuffle=True, window_groups=window)
    every.set_epoch(2)
    expected = [s.meta.token for s in every if s.meta.token in keep and s.meta.split == "train"]
    assert sorted(expected) == sorted(keep_train)
    reads.clear()
    one = ShardedFeatureDataset(store, 3, True, splits=("train",), window_groups=window, tokens=keep)
    one.set_epoch(2)
    assert [s.meta.token for s in one] == expected and len(one) == len(expected)
    assert set(reads) == {0, 2, 3, 5}  # groups 1 (rows 4-7) and 4 (the val rows) hold no kept training token
    seen = []
    for rank in range(2):
        ds = ShardedFeatureDataset(store, 3, True, rank, 2, ("train",), window_groups=window, tokens=keep)
        ds.set_epoch(2)
        seen += [s.meta.token for s in ds]
    assert seen == expected  # two contiguous halves of the same sequence

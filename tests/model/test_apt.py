"""APT-Encoder: token ranking, per-group top-k, index composition, gathered targets."""

from __future__ import annotations

import dataclasses

import torch

from cafe_ad.model.apt import KeptTokens, TokenGroups, kept_count, select_tokens
from cafe_ad.model.encoder import PruneSettings, SceneEncoder
from tests.model.fake_batch import make_batch


def test_kept_count_is_exact_ceil():
    assert kept_count(48, 0.9) == 44 and kept_count(44, 0.9) == 40
    assert kept_count(150, 0.9) == 135 and kept_count(135, 0.9) == 122
    assert kept_count(5, 0.9) == 5 and kept_count(0, 0.9) == 0
    assert kept_count(10, 0.7) == 7  # 0.7 * 10 == 7.000000000000001 in floating point


def test_select_tokens_ranks_per_group_and_prunes_padding_first():
    g = torch.Generator().manual_seed(0)
    groups = TokenGroups(agents=6, map=10, static=2)
    b = 3
    attn = torch.rand(b, groups.total, generator=g)
    pad = torch.zeros(b, groups.total, dtype=torch.bool)
    pad[0, 1:4] = True  # three padded agents in sample 0 ...
    attn[0, 1:4] = 10.0  # ... with (impossibly) the highest attention: still ranked last
    order, (ia, im, is_) = select_tokens(attn, pad, groups, 0.5)
    assert ia.shape == (b, 3) and im.shape == (b, 5) and is_.shape == (b, 1)
    assert (order[:, 0] == 0).all()  # ego first, always
    score = attn.masked_fill(pad, float("-inf"))
    for start, size, idx in zip(groups.starts(), groups.sizes, (ia, im, is_)):
        grp = score[:, start : start + size]
        picked = grp.gather(1, idx)
        assert (picked[:, :-1] >= picked[:, 1:]).all()  # sorted by descending attention
        dropped = grp.clone().scatter_(1, idx, float("-inf"))
        # every kept token beats every dropped one
        assert (picked.min(1).values >= dropped.max(1).values).all()
    assert set(ia[0].tolist()) == {3, 4, 5}  # the three real agents, padding pruned first
    sequence = torch.cat([torch.zeros(b, 1, dtype=torch.long), ia + 1, im + 7, is_ + 17], dim=1)
    assert torch.equal(order, sequence)


def test_indices_compose_over_two_blocks():
    g = torch.Generator().manual_seed(1)
    b = 2
    kept = KeptTokens.identity(b, TokenGroups(8, 6, 4), torch.device("cpu"))
    first = tuple(
        torch.stack([torch.randperm(n, generator=g)[:k] for _ in range(b)]) for n, k in ((8, 6), (6, 5), (4, 4))
    )
    second = tuple(
        torch.stack([torch.randperm(n, generator=g)[:k] for _ in range(b)]) for n, k in ((6, 3), (5, 2), (4, 3))
    )
    composed = kept.compose(first).compose(second)
    for got, i1, i2 in zip((composed.agent, composed.map, composed.static), first, second):
        for s in range(b):
            assert got[s].tolist() == [i1[s][j].item() for j in i2[s]]


def test_gathered_agent_targets_match_manual_indexing():
    batch = make_batch(b=3, a=7)
    kept = KeptTokens(
        agent=torch.tensor([[5, 0, 2], [1, 3, 4], [0, 1, 2]]),
        map=torch.zeros(3, 0, dtype=torch.long),
        static=torch.zeros(3, 0, dtype=torch.long),
    )
    got = kept.gather_agents(batch.agents)
    for f in dataclasses.fields(batch.agents):
        full, gathered = getattr(batch.agents, f.name), getattr(got, f.name)
        for s in range(3):
            rows = [0] + [i + 1 for i in kept.agent[s].tolist()]
            assert torch.equal(gathered[s], full[s, rows]), f.name


def _encoder(cfg):
    torch.manual_seed(0)
    enc = SceneEncoder(cfg, qkv_bias=False)
    return enc.eval()  # no drop path / state dropout: passes are comparable


def test_encoder_pruning_keeps_consistent_masks(cfg):
    batch = make_batch(b=4, a=11, m=15, s=3)
    enc = _encoder(cfg)
    with torch.no_grad():
        out = enc(batch, PruneSettings(cfg.apt.keep_ratio, cfg.apt.attention_keep_ratio))
        _, pad0, groups = enc.tokens(batch)
    n = groups.sizes
    for _ in cfg.apt.prune_after_blocks:
        n = tuple(kept_count(x, cfg.apt.keep_ratio) for x in n)
    assert out.groups.sizes == n
    # the key-padding mask travelled with the composed indices
    agent_pad, map_pad, static_pad = (
        pad0[:, 1 : 1 + groups.agents],
        pad0[:, 1 + groups.agents : 1 + groups.agents + groups.map],
        pad0[:, -groups.static :],
    )
    expect = torch.cat(
        [
            pad0[:, :1],
            agent_pad.gather(1, out.kept.agent),
            map_pad.gather(1, out.kept.map),
            static_pad.gather(1, out.kept.static),
        ],
        dim=1,
    )
    assert torch.equal(out.key_padding, expect)
    # padded tokens go first: a group keeps every real token it has room for
    for real, kept_pad, k in ((~agent_pad, out.key_padding[:, 1 : 1 + n[0]], n[0]),):
        assert torch.equal((~kept_pad).sum(1), real.sum(1).clamp(max=k))


def test_attention_pruning_with_equal_ratio_is_a_noop(cfg):
    batch = make_batch(b=3, a=11, m=15, s=3, seed=2)
    enc = _encoder(cfg)
    with torch.no_grad():
        with_mask = enc(batch, PruneSettings(cfg.apt.keep_ratio, cfg.apt.keep_ratio))
        without = enc(batch, PruneSettings(cfg.apt.keep_ratio, None))
        tighter = enc(batch, PruneSettings(cfg.apt.keep_ratio, cfg.apt.keep_ratio / 2))
    assert torch.equal(with_mask.x, without.x)
    assert torch.equal(with_mask.kept.agent, without.kept.agent)
    assert not torch.equal(tighter.x, without.x)  # a smaller ratio does mask keys


def test_full_keep_ratio_only_reorders(cfg):
    batch = make_batch(b=2, a=9, m=10, s=2, seed=4)
    enc = _encoder(cfg)
    with torch.no_grad():
        plain = enc(batch, PruneSettings(None, None))
        reordered = enc(batch, PruneSettings(1.0, 1.0))
    assert reordered.x.shape == plain.x.shape
    # same token set: the order-invariant mean pool (the classifier's input) agrees
    torch.testing.assert_close(reordered.x.mean(1), plain.x.mean(1), rtol=1e-4, atol=1e-5)

"""``CafeModel.forward_pair``: the CSFI step's two passes from one shared encoder prefix."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from cafe_ad.model.csfi import CsfiInputs
from cafe_ad.model.encoder import PruneSettings
from cafe_ad.model.losses import planner_loss
from cafe_ad.model.planner_model import CafeModel, PlannerOutput
from cafe_ad.model.variants import get_variant
from tests.model.fake_batch import make_batch

N_TYPES = 5
COST_MAP_RES = 0.2
OUTPUT_TENSORS = ("trajectory", "logits", "line_valid", "agent_prediction", "ref_free", "hidden", "scenario_logits")


def _no_randomness(cfg):
    """Every dropout-like rate 0: the model stays in training mode (batch-statistics BatchNorm,
    gradients on) but draws nothing, so shared and separate passes must agree."""
    return dataclasses.replace(cfg, drop_path=0.0, decoder_dropout=0.0, state_dropout=0.0)


def _csfi(batch, seed: int) -> CsfiInputs:
    return CsfiInputs(batch.meta.type_id, torch.arange(N_TYPES) < 3, 0.7, torch.Generator().manual_seed(seed))


def _step_loss(model, batch, pair: tuple[PlannerOutput, PlannerOutput]) -> torch.Tensor:
    l1, l2 = (planner_loss(o, batch, model.cfg, None, COST_MAP_RES).total for o in pair)
    return 0.5 * (l1 + l2)


def _grads(model) -> list[torch.Tensor]:
    return [p.grad.clone() if p.grad is not None else torch.zeros_like(p) for p in model.parameters()]


def _assert_outputs_close(got: PlannerOutput, want: PlannerOutput, exact: bool = False) -> None:
    check = torch.equal if exact else (lambda a, b: torch.allclose(a, b, rtol=1e-5, atol=1e-6))
    for name in OUTPUT_TENSORS:
        a, b = getattr(got, name), getattr(want, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert a.shape == b.shape and check(a, b), name
    assert check(got.encoder.x, want.encoder.x)
    for g in ("agent", "map", "static"):
        assert torch.equal(getattr(got.kept, g), getattr(want.kept, g)), g
    assert torch.equal(got.encoder.key_padding, want.encoder.key_padding)
    if want.csfi is not None:
        assert torch.equal(got.csfi.partner, want.csfi.partner) and check(got.csfi.features, want.csfi.features)


@pytest.mark.parametrize("name", ["csfi", "cafe"])
def test_shared_prefix_equals_two_forward_passes_without_dropout(cfg, name):
    cfg = _no_randomness(cfg)
    assert cfg.share_encoder_prefix
    variant = get_variant(name)
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, variant).train()
    batch = make_batch(b=4, a=9, m=12, s=3, r=3, seed=3, cost_map=40)

    pair = model.forward_pair(batch, _csfi(batch, 5))
    _step_loss(model, batch, pair).backward()
    pair_grads = _grads(model)
    model.zero_grad(set_to_none=True)

    separate = (model(batch, prune=False), model(batch, prune=variant.apt, csfi=_csfi(batch, 5)))
    _step_loss(model, batch, separate).backward()
    separate_grads = _grads(model)

    for got, want in zip(pair, separate):
        _assert_outputs_close(got, want)
    assert (pair[1].encoder.x.shape[1] < pair[0].encoder.x.shape[1]) == variant.apt  # E' really pruned
    assert any(g.abs().sum() > 0 for g in pair_grads)
    for p, s in zip(pair_grads, separate_grads):
        # float32 sums in another order (one shared prefix vs two passes): ~1e-6 absolute at 12 modes
        torch.testing.assert_close(p, s, rtol=1e-4, atol=1e-5)


def _count_calls(module: torch.nn.Module) -> list[int]:
    calls = [0]
    module.register_forward_hook(lambda *_: calls.__setitem__(0, calls[0] + 1))
    return calls


@pytest.mark.parametrize("share", [True, False])
def test_prefix_runs_once_when_shared_and_twice_otherwise(cfg, share):
    cfg = dataclasses.replace(cfg, share_encoder_prefix=share)
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, get_variant("cafe"))
    token_calls = _count_calls(model.encoder.pose)
    first_block_calls = _count_calls(model.encoder.blocks[0])
    line_calls = _count_calls(model.decoder.line_points)
    batch = make_batch(seed=1)
    model.forward_pair(batch, _csfi(batch, 0))
    runs = 1 if share else 2
    assert token_calls[0] == first_block_calls[0] == line_calls[0] == runs


def test_flag_false_is_exactly_two_forward_passes(cfg):
    """With dropout on: same global seed -> bit-identical to forward(E) then forward(E')."""
    cfg = dataclasses.replace(cfg, share_encoder_prefix=False)
    assert cfg.drop_path > 0 and cfg.decoder_dropout > 0 and cfg.state_dropout > 0
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, get_variant("cafe")).train()
    batch = make_batch(seed=2)
    torch.manual_seed(11)
    pair = model.forward_pair(batch, _csfi(batch, 4))
    torch.manual_seed(11)
    separate = (model(batch, prune=False), model(batch, prune=True, csfi=_csfi(batch, 4)))
    for got, want in zip(pair, separate):
        _assert_outputs_close(got, want, exact=True)


def test_csfi_variant_shares_the_whole_encoder(cfg):
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, get_variant("csfi"))
    batch = make_batch(seed=4)
    plain, augmented = model.forward_pair(batch, _csfi(batch, 0))
    assert augmented.encoder is plain.encoder  # one encoder pass; CSFI then mixes its output
    assert augmented.csfi is not None and plain.csfi is None
    assert not torch.equal(augmented.hidden, plain.hidden)


def test_forward_pair_needs_csfi(cfg):
    batch = make_batch()
    for name in ("pluto", "apt"):
        with pytest.raises(ValueError, match="no CSFI"):
            CafeModel(cfg, N_TYPES, get_variant(name)).forward_pair(batch, _csfi(batch, 0))


def test_encoder_resumes_from_any_prefix_up_to_the_first_pruning_block(cfg):
    torch.manual_seed(0)
    model = CafeModel(cfg, N_TYPES, get_variant("cafe")).eval()
    enc, batch = model.encoder, make_batch(seed=6)
    pruned = PruneSettings(cfg.apt.keep_ratio, cfg.apt.attention_keep_ratio)
    with torch.no_grad():
        for settings, last in ((pruned, enc.first_prune_block), (PruneSettings(None, None), cfg.encoder_depth)):
            want = enc(batch, settings)
            for split in range(last + 1):
                got = enc.resume(enc.prefix(batch, split), settings)
                torch.testing.assert_close(got.x, want.x)
                assert torch.equal(got.kept.agent, want.kept.agent) and torch.equal(got.key_padding, want.key_padding)
        with pytest.raises(ValueError, match="cannot resume"):
            enc.resume(enc.prefix(batch, enc.first_prune_block + 1), pruned)

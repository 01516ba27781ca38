"""PlannerModule: overfitting, the warm-up / CSFI phase switch and the classifier's isolation."""

from __future__ import annotations

import dataclasses

import lightning as L
import pytest
import torch
import torch.nn.functional as F
from lightning.pytorch.callbacks import Callback

from cafe_ad.training.module import PlannerModule
from tests.support.training import N_TYPES, fake_train_batch, fast_model_config, loader, train_config

DOMINANT = torch.tensor([True, True, False, False, False])
TYPES = [f"type_{i}" for i in range(N_TYPES)]


class StepLog(Callback):
    """Records every step's logged metrics."""

    def __init__(self) -> None:
        self.steps: list[dict[str, float]] = []

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        self.steps.append({k: float(v) for k, v in trainer.callback_metrics.items()})


def fit(variant: str, epochs: int, warmup: int, batches: int, lr: float = 1e-3) -> tuple[PlannerModule, StepLog]:
    torch.manual_seed(0)
    cfg = train_config(optim={"epochs": epochs, "warmup_epochs": warmup, "lr": lr})
    module = PlannerModule(fast_model_config(), cfg, variant, TYPES, DOMINANT, None, 0.1)
    log = StepLog()
    trainer = L.Trainer(
        max_epochs=epochs,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        num_sanity_val_steps=0,
        callbacks=[log],
    )
    trainer.fit(module, train_dataloaders=loader([fake_train_batch()] * batches))
    return module, log


@pytest.mark.parametrize("variant", ["pluto", "apt", "csfi", "cafe"])
def test_tiny_set_loss_falls(variant):
    # 4 epochs x 8 steps on one fixed batch; warm-up 1 epoch, so csfi / cafe also train on 1/2(L(E) + L(E'))
    _, log = fit(variant, epochs=4, warmup=1, batches=8, lr=1e-2)
    losses = [s["train/loss"] for s in log.steps]
    assert len(losses) == 32
    assert sum(losses[-4:]) / 4 < 0.8 * sum(losses[:4]) / 4


@pytest.mark.parametrize("variant", ["csfi", "cafe"])
def test_phase_switch_and_classifier_steps(variant):
    module, log = fit(variant, epochs=2, warmup=1, batches=3)
    passes = [s["train/passes"] for s in log.steps]
    assert passes == [1.0] * 3 + [2.0] * 3  # warm-up: L(E) only; then L(E) and L(E')
    for s in log.steps[3:]:  # the planner loss is the mean of the two
        assert s["train/loss"] == pytest.approx(0.5 * (s["train/e/total"] + s["train/e_prime/total"]), rel=1e-5)
    for s in log.steps[:3]:
        assert s["train/loss"] == pytest.approx(s["train/e/total"], rel=1e-6)
    assert module.relevance_step == 3
    planner_opt, cls_opt = module.optimizers()
    steps = {int(st["step"]) for st in cls_opt.optimizer.state.values()}
    assert steps == {6} and module.planner_steps() == 6  # the classifier steps every step


@pytest.mark.parametrize("variant", ["pluto", "apt"])
def test_single_pass_variants(variant):
    module, log = fit(variant, epochs=2, warmup=1, batches=2)
    assert [s["train/passes"] for s in log.steps] == [1.0] * 4
    assert module.model.classifier is None and len(module.configure_optimizers()[0]) == 1


def test_classifier_loss_never_reaches_the_encoder():
    module = PlannerModule(fast_model_config(), train_config(), "cafe", TYPES, DOMINANT, None, 0.1)
    batch = fake_train_batch()
    out = module.model(batch.features, prune=True)
    ce = F.cross_entropy(out.scenario_logits, batch.features.meta.type_id)
    encoder = list(module.model.encoder.parameters())
    grads = torch.autograd.grad(ce, encoder + list(module.model.classifier.parameters()), allow_unused=True)
    assert all(g is None for g in grads[: len(encoder)])
    assert all(g is not None and g.abs().sum() > 0 for g in grads[len(encoder) :])
    # and the planner optimiser does not hold the classifier's parameters
    planner_opt = module.configure_optimizers()[0][0]
    held = {id(p) for g in planner_opt.param_groups for p in g["params"]}
    assert not held & {id(p) for p in module.model.classifier.parameters()}
    assert len(held) == len(module.model.planner_parameters())


@pytest.mark.parametrize("variant", ["pluto", "cafe"])
def test_foreach_adamw_takes_the_single_tensor_steps_bit_for_bit(variant):
    """The optimisers run torch's multi-tensor AdamW: the same weights as the per-tensor loop."""
    torch.manual_seed(0)
    module = PlannerModule(fast_model_config(), train_config(), variant, TYPES, DOMINANT, None, 0.1)
    reference = PlannerModule(fast_model_config(), train_config(), variant, TYPES, DOMINANT, None, 0.1)
    reference.load_state_dict(module.state_dict())
    opts, _ = module.configure_optimizers()
    assert all(g["foreach"] for o in opts for g in o.param_groups)
    names = dict((id(p), n) for n, p in module.named_parameters())
    ref_params = dict(reference.named_parameters())
    ref_opts = [
        torch.optim.AdamW(
            [
                {
                    **{k: v for k, v in g.items() if k != "params"},
                    "foreach": False,
                    "params": [ref_params[names[id(p)]] for p in g["params"]],
                }
                for g in o.param_groups
            ],
            lr=o.defaults["lr"],
        )
        for o in opts
    ]
    gen = torch.Generator().manual_seed(1)
    for _ in range(3):
        for p, q in zip(module.parameters(), reference.parameters()):
            p.grad = torch.randn(p.shape, generator=gen)
            q.grad = p.grad.clone()
        for o in (*opts, *ref_opts):
            o.step()
    for (n, p), q in zip(module.named_parameters(), reference.parameters()):
        assert torch.equal(p, q), n


def test_train_loader_shuffles_in_windows_of_the_configured_row_groups(tmp_path):
    from cafe_ad.training.data import FeatureDataModule

    cfg = train_config()
    assert cfg.shuffle_window_groups >= 1
    with pytest.raises(ValueError, match="shuffle_window_groups must be >= 1"):
        dataclasses.replace(cfg, shuffle_window_groups=0).validate()
    dm = FeatureDataModule(tmp_path, 0, 2, 0, ("train",), ("val",), None, window_groups=3)
    loader = dm.train_dataloader()
    assert loader.dataset.window_groups == 3
    assert dm.val_dataloader().dataset.shuffle is False

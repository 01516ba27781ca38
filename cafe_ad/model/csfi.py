"""CSFI: the scenario classifier and cross-scenario feature interpolation (CAFE-AD §3b).

For every sample b of the batch (all vectorized, no per-sample loop):

1. the classifier (mean-pool over all tokens, padded included, + Linear(D -> n_types)) gives
   L_CE on the *detached* features; g = dL_CE / dF (never reaches the encoder);
2. the channel contribution C_b = mean over tokens of g_b * F_b, signed, shape (D,);
   with mean-pool + linear, g_b is the same for every token, so C_b = g_b * mean_tokens(F_b);
3. tau_b = quantile(C_b, pi_o) over the D channels; relevant mask r_b = C_b > tau_b;
4. samples of a dominant type get F_g + (1 - lam) F_r + lam F_r' with lam ~ U(0, 1) per sample,
   F_r = F r, F_g = F (1 - r), and F_r' = F_d r_d of a random partner d of a *different*
   type, with the partner's own mask; others pass through bit-identical.

Partner draw: the release draws batch samples with replacement until one of a different type
comes up (at most 4 x batch tries). The first such draw is uniform over the different-type
samples, so we sample that distribution directly (``torch.multinomial``): the same law, without
the (tiny) chance of giving up when a partner exists. With no different-type sample in the
batch, the partner is the sample itself.

Simplification: the release computes g on one encoder pass and multiplies it with F of a
second, independent pass (they differ only by dropout draws); we use one pass for both.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn


class ScenarioClassifier(nn.Module):
    """(B, N, D) tokens -> (B, n_types) logits: mean over all tokens, then Linear."""

    def __init__(self, dim: int, n_types: int) -> None:
        super().__init__()
        self.linear = nn.Linear(dim, n_types)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.linear(x.mean(dim=1))


@dataclass(frozen=True)
class CsfiInputs:
    """Per-step inputs of CSFI.

    Attributes:
        labels: (B,) int64 scenario-type ids.
        dominant: (n_types,) bool, True for the dominant (above-average count) types.
        quantile: pi_o of this step (``schedule.relevance_quantile``).
        generator: CPU generator of the partner and lambda draws (seeded from params).
    """

    labels: torch.Tensor
    dominant: torch.Tensor
    quantile: float
    generator: torch.Generator


@dataclass(frozen=True)
class CsfiResult:
    """Interpolated features and what was drawn.

    Attributes:
        features: (B, N, D) F' (rows of non-dominant samples are the input rows).
        contribution: (B, D) C.
        relevant: (B, D) bool r.
        partner: (B,) int64 partner index d.
        lam: (B,) float32 lambda.
        augmented: (B,) bool, the sample is of a dominant type.
    """

    features: torch.Tensor
    contribution: torch.Tensor
    relevant: torch.Tensor
    partner: torch.Tensor
    lam: torch.Tensor
    augmented: torch.Tensor


def channel_contribution(classifier: nn.Module, features: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """(B, D) C = mean over tokens of dL_CE/dF * F, the gradient taken w.r.t. detached F."""
    f = features.detach()
    with torch.enable_grad():
        probe = f.clone().requires_grad_(True)
        loss = F.cross_entropy(classifier(probe), labels)
        (grad,) = torch.autograd.grad(loss, probe)
    return (grad * f).mean(dim=1)


def relevant_channels(contribution: torch.Tensor, quantile: float) -> torch.Tensor:
    """(B, D) bool: channels whose contribution exceeds the sample's ``quantile`` over channels."""
    tau = torch.quantile(contribution, quantile, dim=1, keepdim=True)
    return contribution > tau


def draw_partners(labels: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """(B,) index of a uniformly drawn batch sample of a different label; itself if none."""
    lab = labels.cpu()
    weights = (lab[:, None] != lab[None, :]).float()
    alone = weights.sum(dim=1) == 0
    weights[alone] = torch.eye(len(lab))[alone]
    return torch.multinomial(weights, 1, generator=generator).squeeze(1).to(labels.device)


def interpolate(features: torch.Tensor, classifier: nn.Module, inputs: CsfiInputs) -> CsfiResult:
    """Apply CSFI to (B, N, D) encoder features (see the module docstring)."""
    contribution = channel_contribution(classifier, features, inputs.labels)
    relevant = relevant_channels(contribution, inputs.quantile)
    partner = draw_partners(inputs.labels, inputs.generator)
    lam = torch.rand(len(partner), generator=inputs.generator).to(features.device, features.dtype)
    r = relevant.to(features.dtype).unsqueeze(1)  # (B, 1, D) broadcast over tokens
    own_r = features * r
    partner_r = features[partner] * r[partner]
    lam3 = lam[:, None, None]
    mixed = features * (1.0 - r) + (1.0 - lam3) * own_r + lam3 * partner_r
    augmented = inputs.dominant.to(features.device)[inputs.labels]
    out = torch.where(augmented[:, None, None], mixed, features)
    return CsfiResult(out, contribution, relevant, partner, lam, augmented)

"""``CafeModel``: PLUTO's planner with CAFE-AD's APT-Encoder and CSFI, per ``Variant``."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from cafe_ad.features.containers import FeatureBatch
from cafe_ad.model.apt import KeptTokens
from cafe_ad.model.config import ModelConfig
from cafe_ad.model.csfi import CsfiInputs, CsfiResult, ScenarioClassifier, interpolate
from cafe_ad.model.decoder import LineQueries, PlanningDecoder
from cafe_ad.model.encoder import EncoderOutput, PruneSettings, SceneEncoder
from cafe_ad.model.heads import AgentPredictor, HiddenProjection, RefFreeHead
from cafe_ad.model.variants import Variant


class TrajectoryChannel:
    """Last axis of the planned trajectories (B, R, M, T, 6)."""

    X, Y, COS, SIN, VX, VY = range(6)


@dataclass(frozen=True)
class PlannerOutput:
    """Everything one forward pass produces.

    R' = max(R, 1): a batch without reference lines gets one padded candidate line
    (``decoder.at_least_one_line``), so every sample has a row to take the argmax over.

    Attributes:
        trajectory: (B, R', M, T, 6) [x, y, cos, sin, vx, vy], ego frame, m and m/s.
        logits: (B, R', M) candidate scores; padded lines -1e6 (a sample without any line has
            no valid plan: all its logits are -1e6).
        line_valid: (B, R') bool, the candidate line has data (not padding).
        agent_prediction: (B, K, T, 6) for the K agents kept in the encoder output, in the
            order of ``kept.agent`` (all agents when not pruned), relative to their current
            positions.
        ref_free: (B, T, 4) [x, y, cos, sin] of the reference-free head.
        hidden: (B, D) projected ego token for the contrastive loss.
        encoder: the encoder output before CSFI (tokens, key padding, kept indices).
        scenario_logits: (B, n_types) classifier logits on the *detached* encoder tokens (the
            classifier's own loss; never reaches the encoder), None without a classifier.
        csfi: what CSFI drew, None when it did not run.
    """

    trajectory: torch.Tensor
    logits: torch.Tensor
    line_valid: torch.Tensor
    agent_prediction: torch.Tensor
    ref_free: torch.Tensor
    hidden: torch.Tensor
    encoder: EncoderOutput
    scenario_logits: torch.Tensor | None
    csfi: CsfiResult | None

    @property
    def kept(self) -> KeptTokens:
        return self.encoder.kept


class CafeModel(nn.Module):
    """The planner. ``variant`` decides which modules exist and may be used.

    ``pluto``'s blocks carry a qkv bias (nn.MultiheadAttention's in-projection), CAFE-AD's
    prune blocks none, as in the two releases; ``csfi`` / ``cafe`` own the scenario classifier.
    """

    def __init__(self, cfg: ModelConfig, n_types: int, variant: Variant) -> None:
        super().__init__()
        self.cfg, self.variant = cfg, variant
        d, t = cfg.dim, cfg.future_steps
        self.encoder = SceneEncoder(cfg, qkv_bias=not variant.apt)
        self.decoder = PlanningDecoder(
            d, cfg.num_heads, cfg.decoder_depth, cfg.num_modes, t, cfg.mlp_ratio,
            cfg.decoder_dropout, cfg.points_hidden, cfg.fourier_frequencies, cfg.trajectory_frame,
        )  # fmt: skip
        self.predictor = AgentPredictor(d, t)
        self.ref_free = RefFreeHead(d, t)
        self.hidden_proj = HiddenProjection(d)
        self.classifier = ScenarioClassifier(d, n_types) if variant.csfi else None

    def planner_parameters(self) -> list[nn.Parameter]:
        """Every parameter except the classifier's (which has its own optimiser)."""
        skip = {id(p) for p in self.classifier.parameters()} if self.classifier is not None else set()
        return [p for p in self.parameters() if id(p) not in skip]

    def _prune_settings(self, prune: bool) -> PruneSettings:
        apt = self.cfg.apt
        return PruneSettings(apt.keep_ratio, apt.attention_keep_ratio) if prune else PruneSettings(None, None)

    def forward(self, batch: FeatureBatch, prune: bool, csfi: CsfiInputs | None = None) -> PlannerOutput:
        """One pass. ``prune`` needs an APT variant, ``csfi`` a CSFI variant."""
        if prune and not self.variant.apt:
            raise ValueError(f"variant {self.variant.name!r} has no APT-Encoder: prune must be False")
        if csfi is not None and self.classifier is None:
            raise ValueError(f"variant {self.variant.name!r} has no CSFI: csfi must be None")
        enc = self.encoder(batch, self._prune_settings(prune))
        return self._heads(self.decoder.line_queries(batch.reference_lines), enc, csfi)

    def forward_pair(self, batch: FeatureBatch, csfi: CsfiInputs) -> tuple[PlannerOutput, PlannerOutput]:
        """The two passes of the post-warm-up CSFI step: (E, E').

        E is ``forward(batch, prune=False)`` (unpruned, no CSFI) and E' is
        ``forward(batch, prune=variant.apt, csfi=csfi)``; the step's planner loss is
        (L(E) + L(E')) / 2. Needs a CSFI variant.

        With ``cfg.share_encoder_prefix`` the passes share what they compute alike: the token
        embeddings and the encoder up to the first pruning point (block
        ``apt.prune_after_blocks[0]``'s attention; the whole encoder for ``csfi``, which never
        prunes), and the decoder's line queries. One semantic difference from two ``forward``
        calls (and from the release, whose passes are independent): the shared part draws its
        state dropout and drop-path masks once for both passes, not once per pass (the decoder's
        dropout is still drawn per pass), and BatchNorm running statistics of the shared part are
        updated once per step, not twice. With every such rate 0 the outputs and gradients equal
        two ``forward`` calls (tests/model/test_pair.py). Without the flag this is two ``forward``
        calls.
        """
        if self.classifier is None:
            raise ValueError(f"variant {self.variant.name!r} has no CSFI: forward_pair needs one")
        prune = self.variant.apt
        if not self.cfg.share_encoder_prefix:
            return self.forward(batch, prune=False), self.forward(batch, prune=prune, csfi=csfi)
        split = self.encoder.first_prune_block if prune else self.cfg.encoder_depth
        prefix = self.encoder.prefix(batch, split)
        plain = self.encoder.resume(prefix, self._prune_settings(False))
        augmented = self.encoder.resume(prefix, self._prune_settings(True)) if prune else plain
        queries = self.decoder.line_queries(batch.reference_lines)
        return self._heads(queries, plain, None), self._heads(queries, augmented, csfi)

    def _heads(self, queries: LineQueries, enc: EncoderOutput, csfi: CsfiInputs | None) -> PlannerOutput:
        """Everything after the encoder: classifier, CSFI, decoder and the other heads."""
        x = enc.x
        scenario_logits = self.classifier(x.detach()) if self.classifier is not None else None
        mixed = None
        if csfi is not None:
            mixed = interpolate(x, self.classifier, csfi)
            x = mixed.features
        trajectory, logits = self.decoder.decode(queries, x, enc.key_padding)
        ego = x[:, 0]
        n_agents = enc.groups.agents
        return PlannerOutput(
            trajectory=trajectory,
            logits=logits,
            line_valid=~queries.line_padding,
            agent_prediction=self.predictor(x[:, 1 : 1 + n_agents]),
            ref_free=self.ref_free(ego),
            hidden=self.hidden_proj(ego),
            encoder=enc,
            scenario_logits=scenario_logits,
            csfi=mixed,
        )

    @torch.no_grad()
    def plan(self, batch: FeatureBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """The best candidate for the simulator.

        Returns:
            trajectory: (B, T, 3) x, y (m), heading (rad) in the ego frame, of the argmax over
                the R' x M candidates (padded lines can never win: their logit is -1e6; a sample
                without any line gets its first padded candidate, see ``PlannerOutput.line_valid``).
            scores: (B, R' * M) softmax over the candidates' logits (uniform without a line).
        """
        prune = self.variant.apt and self.cfg.apt.prune_at_inference
        out = self.forward(batch, prune=prune)
        b = out.logits.shape[0]
        flat = out.logits.reshape(b, -1)
        best = flat.argmax(dim=1)
        traj = out.trajectory.reshape(b, flat.shape[1], *out.trajectory.shape[3:])[torch.arange(b), best]
        heading = torch.atan2(traj[..., TrajectoryChannel.SIN], traj[..., TrajectoryChannel.COS])
        xy = traj[..., TrajectoryChannel.X : TrajectoryChannel.Y + 1]
        return torch.cat([xy, heading.unsqueeze(-1)], dim=-1), flat.softmax(dim=1)

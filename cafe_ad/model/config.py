"""Typed model parameters: the ``model:`` section of params.yaml.

No field has a default here; every value (and its reason) lives in params.yaml, and the paper's
sizes in ``profiles/paper.yaml``. ``load_model_config()`` reads and validates the section.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, ParamsError, from_mapping, load_section, read_yaml

TRAJECTORY_FRAMES = ("ego", "reference_line")  # what the planning heads regress in (ModelConfig)


@dataclass(frozen=True)
class AgentEncoderConfig:
    """The temporal agent-history encoder (plain-torch stand-in for PLUTO's NAT + FPN).

    Attributes:
        stem_dim: channels of the Conv1d stem (PLUTO: 32).
        level_dims: channels per level (PLUTO: 32, 64, 128); the sequence halves between levels.
        level_depths: transformer blocks per level (PLUTO: 2 each).
        level_heads: attention heads per level (PLUTO: 2, 4, 8).
        mlp_ratio: hidden / dim of the level blocks' MLP (PLUTO: 3).
    """

    stem_dim: int
    level_dims: tuple[int, ...]
    level_depths: tuple[int, ...]
    level_heads: tuple[int, ...]
    mlp_ratio: float

    def validate(self) -> None:
        n = len(self.level_dims)
        if n == 0 or len(self.level_depths) != n or len(self.level_heads) != n:
            raise ValueError("level_dims, level_depths and level_heads must have the same non-zero length")
        if any(d % h for d, h in zip(self.level_dims, self.level_heads)):
            raise ValueError("every level dim must be divisible by its head count")


@dataclass(frozen=True)
class AptConfig:
    """APT-Encoder token pruning (CAFE-AD ``prune_block``).

    Attributes:
        prune_after_blocks: 0-based encoder blocks whose attention output is pruned before their
            FFN (released: [1, 3], i.e. after the 2nd and 4th block).
        keep_ratio: pi_p, per-group kept fraction of the padded group size (k = ceil(pi_p n)).
        attention_keep_ratio: per-query, per-group kept fraction of keys in the attention mask of
            later blocks; equal to ``keep_ratio`` it is a no-op (the released setting).
        prune_at_inference: prune in ``plan()`` too (released: False, inference never prunes).
    """

    prune_after_blocks: tuple[int, ...]
    keep_ratio: float
    attention_keep_ratio: float
    prune_at_inference: bool

    def validate(self) -> None:
        if not (0.0 < self.keep_ratio <= 1.0 and 0.0 < self.attention_keep_ratio <= 1.0):
            raise ValueError("keep ratios must lie in (0, 1]")


@dataclass(frozen=True)
class RelevanceScheduleConfig:
    """The cyclic CSFI quantile pi_o, in integer tenths so the cycle is exact.

    Attributes:
        start_tenths: first value x 10 (0.9 -> 9).
        floor_tenths: last value x 10 before the reset (0.5 -> 5).
        step_tenths: decrement x 10 (0.1 -> 1).
        steps_per_value: optimiser steps each value is held (100).
    """

    start_tenths: int
    floor_tenths: int
    step_tenths: int
    steps_per_value: int

    def validate(self) -> None:
        if not (self.floor_tenths <= self.start_tenths and self.step_tenths > 0 and self.steps_per_value > 0):
            raise ValueError("need floor_tenths <= start_tenths, step_tenths > 0, steps_per_value > 0")


@dataclass(frozen=True)
class LossConfig:
    """PLUTO's training objective (all term weights 1 in the release).

    Attributes:
        contrast_temperature: InfoNCE temperature (0.1).
        collision_circle_margin_m: subtracted from each ego circle's radius (0.2 m).
        weights: multiplier per term, keyed reg, cls, pred, contrast, collision, ref_free.
    """

    contrast_temperature: float
    collision_circle_margin_m: float
    weights: dict[str, float]

    def validate(self) -> None:
        expected = {"reg", "cls", "pred", "contrast", "collision", "ref_free"}
        if set(self.weights) != expected:
            raise ValueError(f"weights must have exactly the keys {sorted(expected)}")


@dataclass(frozen=True)
class OptimConfig:
    """AdamW and the WarmupCos learning-rate schedule (per epoch, like the release).

    Attributes:
        lr: peak learning rate (1e-3).
        min_lr: the cosine's floor (1e-6; a literal inside PLUTO's code).
        weight_decay: AdamW decay on Linear/Conv/attention weights only (1e-4).
        warmup_epochs: linear warm-up epochs; also the end of the CSFI-free phase (3).
        epochs: total epochs (25).
    """

    lr: float
    min_lr: float
    weight_decay: float
    warmup_epochs: int
    epochs: int

    def validate(self) -> None:
        if not (0 <= self.warmup_epochs < self.epochs and 0.0 <= self.min_lr <= self.lr):
            raise ValueError("need 0 <= warmup_epochs < epochs and 0 <= min_lr <= lr")


@dataclass(frozen=True)
class ModelConfig:
    """The CAFE-AD / PLUTO planner.

    Attributes:
        dim: token width D (paper 128).
        num_heads: attention heads of encoder and decoder (paper 4).
        encoder_depth, decoder_depth: blocks (paper 4 / 4).
        num_modes: longitudinal modes M (paper 12).
        reference_line_length_m: the reference lines' length; mode interval = length / M.
        history_frames: history frames incl. the current one (PLUTO 21 -> 20 difference steps);
            the index of the first future frame.
        future_steps: predicted frames (80 at 10 Hz).
            Both are the ``cache:`` section's horizons (``FeatureConfig.history_steps + 1``,
            ``FeatureConfig.future_steps``), filled in by ``load_model_config``, never restated.
        fourier_frequencies: learned frequencies per scalar of the Fourier embedding (64).
        mlp_ratio: encoder/decoder FFN hidden / dim (4).
        drop_path: the last encoder block's stochastic-depth rate (linspace from 0; 0.2).
        decoder_dropout: dropout in the planning decoder (0.1).
        state_dropout: p of key-masking each of v, a, steer in the ego encoder in training (0.75).
        points_hidden: PointsEncoder's first MLP widths (PLUTO 128, 256).
        trajectory_frame: what the planning heads regress in: ``ego`` (PLUTO: x, y, heading,
            velocity in the ego frame) or ``reference_line`` (arc length and lateral offset along
            each candidate's line, heading and velocity in its tangent frame;
            ``cafe_ad.model.line_frame``). The output trajectories are ego-frame either way.
        agent_encoder, apt, relevance_schedule, loss: see their classes. The optimiser and LR
            schedule (``OptimConfig``) live in ``train.optim`` (``cafe_ad.training.config``).
        csfi_seed: seed of the CSFI partner / lambda draws.
        share_encoder_prefix: ``CafeModel.forward_pair`` computes the part of the two CSFI-step
            passes that is alike (tokens, encoder up to the first pruning point, line queries)
            once; its state-dropout / drop-path masks are then one draw for both passes, where
            the release draws them per pass. False: two independent ``forward`` passes.
    """

    dim: int
    num_heads: int
    encoder_depth: int
    decoder_depth: int
    num_modes: int
    reference_line_length_m: float
    history_frames: int
    future_steps: int
    fourier_frequencies: int
    mlp_ratio: float
    drop_path: float
    decoder_dropout: float
    state_dropout: float
    points_hidden: tuple[int, int]
    trajectory_frame: str
    agent_encoder: AgentEncoderConfig
    apt: AptConfig
    relevance_schedule: RelevanceScheduleConfig
    loss: LossConfig
    csfi_seed: int
    share_encoder_prefix: bool

    @property
    def mode_interval_m(self) -> float:
        """Arc length covered by one longitudinal mode (PLUTO: 120 m / 12 = 10 m)."""
        return self.reference_line_length_m / self.num_modes

    def validate(self) -> None:
        if self.dim % self.num_heads:
            raise ValueError("dim must be divisible by num_heads")
        if self.trajectory_frame not in TRAJECTORY_FRAMES:
            raise ValueError(f"trajectory_frame {self.trajectory_frame!r}: expected one of {TRAJECTORY_FRAMES}")
        bad = [i for i in self.apt.prune_after_blocks if not 0 <= i < self.encoder_depth]
        if bad:
            raise ValueError(f"apt.prune_after_blocks {bad} outside 0..encoder_depth-1")


DERIVED = ("history_frames", "future_steps")  # from the cache: section, not written in model:


def load_model_config(path: Path = DEFAULT_PARAMS) -> ModelConfig:
    """Read ``model:`` from ``path`` (strict: unknown, missing or mistyped keys raise), with its
    horizons from ``cache:``: the model sees the frames the features hold."""
    from cafe_ad.features.config import FeatureConfig

    feat = load_section(FeatureConfig, "cache", path)
    data = read_yaml(path)
    if "model" not in data:
        raise ParamsError(f"{path}: missing section 'model'")
    restated = sorted(set(DERIVED) & set(data["model"]))
    if restated:
        raise ParamsError(f"{path}: model.{restated[0]} follows from the cache: section's horizons; remove it")
    derived = {"history_frames": feat.history_steps + 1, "future_steps": feat.future_steps}
    return from_mapping(ModelConfig, {**data["model"], **derived}, source=str(path), prefix="model.")

"""Typed training parameters: the ``train:`` section of params.yaml.

No field has a default here; every value (and its reason) lives in params.yaml, the paper's
values in ``profiles/paper.yaml`` and the end-to-end test's in ``profiles/tiny.yaml``.
``load_train_config()`` reads and validates the section.

The optimiser and learning-rate schedule (``train.optim``) reuse the model package's
``OptimConfig`` because ``cafe_ad.model.schedule`` consumes it; they moved here from
``model.optim`` so that one section holds everything about a training run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, load_section
from cafe_ad.model.config import OptimConfig

NOISE_DIMS = 7  # one bound per current_state column (StateIndex)


@dataclass(frozen=True)
class AugmentationConfig:
    """PLUTO's contrastive scenario generator (one positive and one negative per anchor).

    Attributes:
        state_noise: (7,) half-widths of the uniform noise on ``current_state`` (x m, y m,
            yaw rad, v m/s, a m/s^2, steer rad, yaw-rate rad/s).
        max_halvings: the noise is halved up to this many times until the perturbed ego box
            overlaps none of the ``collision_agents`` nearest agents.
        collision_agents: how many nearest agents the perturbed ego is checked against.
        drop_probability: chance that a positive drops agents at all.
        drop_fraction: (lo, hi) of the uniform share of droppable agents that is dropped
            (droppable = not leading and interaction label 0).
        interaction_max_steps: negative (a) removes agents with 0 < label < this (frames).
        insert_speed_scale: (lo, hi) of the uniform factor on an inserted agent's speed.
        insert_shape_scale: (lo, hi) of the uniform factor on its (width, length).
    """

    state_noise: tuple[float, ...]
    max_halvings: int
    collision_agents: int
    drop_probability: float
    drop_fraction: tuple[float, float]
    interaction_max_steps: int
    insert_speed_scale: tuple[float, float]
    insert_shape_scale: tuple[float, float]

    def validate(self) -> None:
        if len(self.state_noise) != NOISE_DIMS or min(self.state_noise) < 0:
            raise ValueError(f"state_noise needs {NOISE_DIMS} non-negative bounds")
        for name in ("drop_fraction", "insert_speed_scale", "insert_shape_scale"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo <= hi:
                raise ValueError(f"{name} must be (lo, hi) with 0 <= lo <= hi")


@dataclass(frozen=True)
class TrainConfig:
    """One training run of one variant.

    Attributes:
        optim: AdamW and the per-epoch WarmupCos schedule; ``optim.warmup_epochs`` also ends
            the CSFI-free phase and ``optim.epochs`` is the run length.
        batch_size: anchors per device and step (a contrastive batch holds 3x as many samples).
        seed: seeds Lightning's global RNGs, the per-epoch shuffle and the augmentation.
        shuffle_window_groups: cache row groups whose samples are shuffled together
            (``features.dataset.epoch_order``): a batch mixes that many log snippets.
        num_workers: DataLoader worker processes per device.
        accelerator: Lightning accelerator ('auto', 'cpu', 'gpu').
        devices: Lightning devices ('auto' or a count); several GPUs run DDP.
        num_nodes: machines that train together (DDP over all their devices; docs/scale.md).
        precision: Lightning precision ('32-true': the release trains in fp32).
        train_splits / val_splits: ``split`` values of the feature store used for each.
        limit_train_batches / limit_val_batches: batches per epoch, null = all (tiny runs).
        contrastive: build [anchor; positive; negative] batches (PLUTO's contrastive loss).
        augmentation: the contrastive generator.
        metric_horizons_s: open-loop ADE / FDE horizons.
        out_dir: checkpoints and the final model go to ``out_dir/<variant>/``.
        reports_dir: metrics json ``reports_dir/<variant>.json``, dvclive ``reports_dir/<variant>/``.
        log_every_n_steps: training-curve logging interval.
        torch_threads: intra-op threads of torch in the training process (0 = torch's default).
    """

    optim: OptimConfig
    batch_size: int
    seed: int
    shuffle_window_groups: int
    num_workers: int
    accelerator: str
    devices: int | str
    num_nodes: int
    precision: str
    train_splits: tuple[str, ...]
    val_splits: tuple[str, ...]
    limit_train_batches: int | None
    limit_val_batches: int | None
    contrastive: bool
    augmentation: AugmentationConfig
    metric_horizons_s: tuple[float, ...]
    out_dir: str
    reports_dir: str
    log_every_n_steps: int
    torch_threads: int

    def validate(self) -> None:
        if self.batch_size < 1 or self.num_workers < 0 or self.log_every_n_steps < 1:
            raise ValueError("need batch_size >= 1, num_workers >= 0, log_every_n_steps >= 1")
        if self.shuffle_window_groups < 1:
            raise ValueError(f"shuffle_window_groups must be >= 1, got {self.shuffle_window_groups}")
        if isinstance(self.devices, str) and self.devices != "auto":
            raise ValueError("devices must be 'auto' or a count")
        if self.num_nodes < 1:
            raise ValueError("num_nodes must be >= 1")
        if not self.metric_horizons_s or min(self.metric_horizons_s) <= 0:
            raise ValueError("metric_horizons_s must be positive")


def load_train_config(path: Path = DEFAULT_PARAMS) -> TrainConfig:
    """Read ``train:`` from ``path`` (strict: unknown, missing or mistyped keys raise)."""
    return load_section(TrainConfig, "train", path)

"""``curate`` section of params.yaml: the training-split strategies (values live in params.yaml)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from cafe_ad.outputs import OBSERVATIONS

STRATEGIES = ("uniform", "type_cap", "balanced", "dedup", "hard")


@dataclass(frozen=True)
class DedupConfig:
    """Near-duplicates: two scenarios of one log, the later within ``window_s`` of a kept one,
    with the same label and nearly the same ego motion and scene.

    Attributes:
        window_s: largest time gap (s) between near-duplicates.
        max_displacement_diff_m: largest difference of the expert's 8-s displacement (m).
        max_speed_diff_mps: largest difference of the ego speed (m/s).
        max_agent_count_diff: largest difference of the vehicle + pedestrian + cyclist count.
    """

    window_s: float
    max_displacement_diff_m: float
    max_speed_diff_mps: float
    max_agent_count_diff: int

    def validate(self) -> None:
        for name in ("window_s", "max_displacement_diff_m", "max_speed_diff_mps", "max_agent_count_diff"):
            if getattr(self, name) < 0:
                raise ValueError(f"dedup.{name} must be >= 0")


@dataclass(frozen=True)
class HardConfig:
    """Hard-case over-sampling by a proxy score in [0, 1] (low = hard).

    Attributes:
        hard_below: a scored scenario is hard when its proxy score is below this.
        weight: sampling weight of a hard scenario (the others weigh 1); > 1 over-samples.
        proxy_pool: how many training candidates get the proxy (a seeded uniform sample, since
            the proxy costs a simulation each); unscored ones weigh 1.
        planner, observation: the proxy: this planner's closed-loop score under this observation
            model (PDM-Closed's CLS-NR, as Test14-hard ranks its pool), through
            ``cafe_ad.sim.evaluation.simulate_table`` like the mine stage.
        workers: simulation processes of the proxy.
    """

    hard_below: float
    weight: float
    proxy_pool: int
    planner: str
    observation: str
    workers: int

    def validate(self) -> None:
        if not 0.0 < self.hard_below <= 1.0:
            raise ValueError("hard.hard_below must be in (0, 1]")
        if self.weight <= 0:
            raise ValueError("hard.weight must be > 0")
        if self.proxy_pool < 0:
            raise ValueError("hard.proxy_pool must be >= 0")
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"hard.observation must be one of {list(OBSERVATIONS)}, got {self.observation!r}")
        if self.workers < 1:
            raise ValueError("hard.workers must be >= 1")


@dataclass(frozen=True)
class CurateRunsConfig:
    """The planners trained on each curated split and evaluated in closed loop (the
    ``train_curated`` and ``evaluate_curated`` matrix stages read these lists).

    Attributes:
        strategies: the strategies trained (a subset of ``curate.strategies``; the paired
            differences of the report are taken against ``uniform``, so it must be among them).
        variants: the model variants trained on each (``train``'s optimiser steps and seed).
        planners: the planners evaluated (a variant, or its ``_hybrid`` with post-processing),
            each of a trained variant.
        splits: the mined splits they are evaluated on; observations: the observation models.
        root: ``<root>/<strategy>/``: ``train/<variant>/`` (the model), ``reports/<variant>.json``,
            ``eval/<planner>/`` (the evaluate stage's layout under its own root).
    """

    strategies: tuple[str, ...]
    variants: tuple[str, ...]
    planners: tuple[str, ...]
    splits: tuple[str, ...]
    observations: tuple[str, ...]
    root: str

    def validate(self) -> None:
        if self.strategies and "uniform" not in self.strategies:
            raise ValueError("runs.strategies must hold 'uniform' (the report pairs every strategy with it)")
        for name in ("strategies", "variants", "planners", "splits", "observations"):
            values = getattr(self, name)
            if len(set(values)) != len(values):
                raise ValueError(f"runs.{name} must not repeat")
        bad = sorted(set(self.observations) - set(OBSERVATIONS))
        if bad:
            raise ValueError(f"runs.observations: unknown {bad} (known: {list(OBSERVATIONS)})")


@dataclass(frozen=True)
class CurateConfig:
    """``curate`` section.

    Attributes:
        strategies: which strategies the stage writes (a subset of ``STRATEGIES``).
        size: training scenarios per strategy; null = ``split.train_size`` (capped by what the
            strategy leaves: ``type_cap`` and ``dedup`` may leave fewer).
        seed: every random choice of the strategies.
        type_cap: ``type_cap``'s most scenarios per type (the devkit's num_scenarios_per_type).
        balanced_alpha: ``balanced``'s exponent: a type's share of the split is proportional to
            count(type) ** (1 - alpha) (0 = uniform, 1 = equal per type).
        dedup, hard: those strategies' knobs.
        out_dir: folder of the curated splits and their manifests.
        runs: the planners trained and evaluated on the splits (``CurateRunsConfig``).
    """

    strategies: tuple[str, ...]
    size: Optional[int]
    seed: int
    type_cap: int
    balanced_alpha: float
    dedup: DedupConfig
    hard: HardConfig
    out_dir: str
    runs: CurateRunsConfig

    def validate(self) -> None:
        unknown = sorted(set(self.strategies) - set(STRATEGIES))
        if unknown:
            raise ValueError(f"unknown strategies {unknown} (known: {list(STRATEGIES)})")
        if len(set(self.strategies)) != len(self.strategies):
            raise ValueError("strategies must not repeat")
        if self.size is not None and self.size < 0:
            raise ValueError("size must be >= 0 or null")
        if self.type_cap < 1:
            raise ValueError("type_cap must be >= 1")
        self.dedup.validate()
        self.hard.validate()
        self.runs.validate()
        bad = sorted(set(self.runs.strategies) - set(self.strategies))
        if bad:
            raise ValueError(f"runs.strategies {bad} are not in strategies {list(self.strategies)}")
        if not 0.0 <= self.balanced_alpha <= 1.0:
            raise ValueError("balanced_alpha must be in [0, 1]")

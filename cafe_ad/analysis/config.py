"""``analyze:`` and ``report:`` sections of params.yaml.

No defaults here: every value and its reason lives in params.yaml. Planner names are the
evaluate stage's ``<planner>`` in ``data/eval/<planner>_<observation>_<split>.parquet``.
"""

from __future__ import annotations

from dataclasses import dataclass

OBSERVATIONS = ("nonreactive", "reactive")


@dataclass(frozen=True)
class SampleConfig:
    """The fixed evaluation sample drawn from the feature cache.

    Attributes:
        seed: the draw's seed.
        splits: cache ``split`` values it is drawn from (val/test: never the training data).
        per_type: at most this many samples per scenario type (uniform, seeded).
        batch_size: samples per forward pass.
    """

    seed: int
    splits: tuple[str, ...]
    per_type: int
    batch_size: int

    def validate(self) -> None:
        if self.per_type < 1 or self.batch_size < 1 or not self.splits:
            raise ValueError("per_type >= 1, batch_size >= 1 and a non-empty splits list are required")


@dataclass(frozen=True)
class RelevanceConfig:
    """Scenario-relevant channels of the CSFI classifier.

    Attributes:
        variants: trained variants with a classifier to analyse (csfi, cafe).
        quantiles: pi_o values; a channel is relevant when C > quantile(C, pi_o).
        heatmap_quantile: the pi_o of the Jaccard heatmap (one of ``quantiles``).
    """

    variants: tuple[str, ...]
    quantiles: tuple[float, ...]
    heatmap_quantile: float

    def validate(self) -> None:
        if not all(0.0 < q < 1.0 for q in self.quantiles):
            raise ValueError("every quantile must lie in (0, 1)")
        if self.heatmap_quantile not in self.quantiles:
            raise ValueError("heatmap_quantile must be one of quantiles")


@dataclass(frozen=True)
class PruningConfig:
    """APT token-pruning statistics.

    Attributes:
        variants: trained variants with an APT-Encoder to analyse (apt, cafe).
        distance_bins_m: bin edges of the distance-to-ego histograms (plots).
    """

    variants: tuple[str, ...]
    distance_bins_m: tuple[float, ...]


@dataclass(frozen=True)
class BootstrapConfig:
    """Percentile bootstrap: seed, number of resamples, two-sided confidence level."""

    seed: int
    resamples: int
    confidence: float

    def validate(self) -> None:
        if self.resamples < 1 or not 0.0 < self.confidence < 1.0:
            raise ValueError("resamples >= 1 and 0 < confidence < 1 are required")


@dataclass(frozen=True)
class EvalRunConfig:
    """Which evaluation outputs an analysis reads.

    Attributes:
        observation: 'nonreactive' or 'reactive'.
        split: the mine-stage split ('hard', 'random' or 'stationary').
        planners: {label: evaluate planner name}, e.g. {pluto: pluto, cafe: cafe}.
    """

    observation: str
    split: str
    planners: dict[str, str]

    def validate(self) -> None:
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}")


@dataclass(frozen=True)
class PerTypeConfig:
    """Per-type Test14 scores (the challenge types) of several planners.

    Attributes:
        observation: the run scored (nonreactive: CLS-NR). splits: mine-stage splits, one panel each.
        planners: {label: evaluate planner name}, in the figure's order.
    """

    observation: str
    splits: tuple[str, ...]
    planners: dict[str, str]

    def validate(self) -> None:
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}")
        if not self.splits or not self.planners:
            raise ValueError("per_type needs at least one split and one planner")


@dataclass(frozen=True)
class RenderConfig:
    """The bird's-eye-view pictures.

    Attributes:
        size_px: (width, height) of the PNG. dpi: figure resolution.
        view_m: half-width of the square view around the ego, m.
    """

    size_px: tuple[int, int]
    dpi: int
    view_m: float


@dataclass(frozen=True)
class AnalyzeConfig:
    """The analyze stage (its input and output paths are fixed: ``cafe_ad/analysis/outputs.py``).

    Attributes:
        device: torch device of the forward passes.
        sample, relevance, pruning, bootstrap, render: see their classes.
        stationary: the pluto-vs-cafe progress comparison (planners: {variant: planner}; the
            first entry is the baseline of the paired difference).
        long_tail: per-type score vs training frequency (planners: {variant: planner}).
        per_type: per-type Test14 scores of the challenge types, per planner and split.
        baseline_variant / compared_variant: the pair whose long-tail gaps are compared.
    """

    device: str
    sample: SampleConfig
    relevance: RelevanceConfig
    pruning: PruningConfig
    bootstrap: BootstrapConfig
    stationary: EvalRunConfig
    long_tail: EvalRunConfig
    per_type: PerTypeConfig
    render: RenderConfig
    baseline_variant: str
    compared_variant: str


@dataclass(frozen=True)
class TableRow:
    """One row of a report table: its label and the evaluate planner name behind it."""

    label: str
    planner: str


@dataclass(frozen=True)
class ReportConfig:
    """The report stage (it writes ``reports/README.md``; paths in ``cafe_ad/analysis/outputs.py``).

    Attributes:
        table1: Table I rows [label, planner]. table1_splits: splits, one table each.
        table2: Table II rows (the APT x CSFI ablation). table2_split: its split.
        metrics_observation: the run whose per-metric columns the tables show.
        pairs: (baseline, compared) evaluate planner names whose paired difference the report
            gives on each Table I split. interval_observations: the runs whose scores get
            intervals over scenarios (nonreactive: CLS-NR, reactive: CLS-R).
    """

    table1: tuple[tuple[str, str], ...]
    table1_splits: tuple[str, ...]
    table2: tuple[tuple[str, str], ...]
    table2_split: str
    metrics_observation: str
    pairs: tuple[tuple[str, str], ...]
    interval_observations: tuple[str, ...]

    def validate(self) -> None:
        for obs in (self.metrics_observation, *self.interval_observations):
            if obs not in OBSERVATIONS:
                raise ValueError(f"report observations must be among {OBSERVATIONS}, got {obs!r}")

    @property
    def table1_rows(self) -> tuple[TableRow, ...]:
        return tuple(TableRow(label, planner) for label, planner in self.table1)

    @property
    def table2_rows(self) -> tuple[TableRow, ...]:
        return tuple(TableRow(label, planner) for label, planner in self.table2)

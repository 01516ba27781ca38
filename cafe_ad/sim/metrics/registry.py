"""The metric registry: name -> how to compute it. Unknown or duplicate names fail loudly."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Optional

if TYPE_CHECKING:
    from cafe_ad.sim.metrics.context import MetricContext


@dataclass(frozen=True)
class MetricValue:
    """One metric's result on one scenario.

    Attributes:
        score: the metric score in [0, 1], or None for an unscored (informational) metric.
        valid: False when the metric could not be evaluated (e.g. no map objects); the score is
            then the devkit's fallback value.
        details: named statistics (counts, extremes, totals), float values.
    """

    score: Optional[float]
    valid: bool = True
    details: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class MetricSpec:
    """A registered metric: ``compute(ctx) -> MetricValue``; ``scored`` False for unscored ones."""

    name: str
    compute: Callable[["MetricContext"], MetricValue]
    scored: bool


_REGISTRY: dict[str, MetricSpec] = {}


def register(name: str, scored: bool = True):
    """Decorator registering ``fn(ctx) -> MetricValue`` under ``name``; a duplicate is an error."""

    def deco(fn: Callable[["MetricContext"], MetricValue]):
        if name in _REGISTRY:
            raise ValueError(f"metric {name!r} registered twice")
        _REGISTRY[name] = MetricSpec(name, fn, scored)
        return fn

    return deco


def get_metric(name: str) -> MetricSpec:
    """The spec of ``name``; KeyError naming the known metrics otherwise."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown metric {name!r}; known: {', '.join(sorted(_REGISTRY))}") from None


def metric_names() -> tuple[str, ...]:
    """Every registered metric, in registration order."""
    return tuple(_REGISTRY)

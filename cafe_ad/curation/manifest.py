"""What a curated training split holds: counts per type, its own dominant-type mask, the share
of static types (the split label's and any tag's), and a few sizes."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Optional, Sequence

import pandas as pd

from cafe_ad.config import from_mapping
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.scenarios.stats import count_types


@dataclass(frozen=True)
class ProxyCost:
    """What the ``hard`` proxy (``cafe_ad.curation.proxy``) ran and cost: kept here, with the
    manifest that records it, so reading a manifest does not import the simulator stack.

    Attributes:
        planner, observation: the proxy. pool: candidates drawn for it. scored: those simulated
        with a score. failed: simulations that failed (NaN). no_map: pool rows left out, their
        log's map does not load. hard: scored rows below ``hard_below``. cpu_s: CPU seconds
        (this process + its simulation workers). wall_s: wall seconds. mean_score: over scored
        (None with none).
    """

    planner: str
    observation: str
    pool: int
    scored: int
    failed: int
    no_map: int
    hard: int
    cpu_s: float
    wall_s: float
    mean_score: Optional[float]


@dataclass(frozen=True)
class Manifest:
    """One strategy's training split.

    Attributes:
        strategy: its name. size: training scenarios. candidates: the pool it drew from.
        counts: {type: training scenarios labelled so}, every label present.
        dominant_types: labels whose count is above the mean count per label (the split's rule).
        mean_count_per_type: that mean.
        static_share: share of training scenarios labelled with a static type.
        static_tag_share: share of training tokens with any static tag (a token may carry
            several tags; nuPlan's 40-50% static share counts tags).
        num_logs: logs the training split draws from. seconds: the strategy's wall time (the
            choice, labelling and table; the proxy apart).
        proxy: the ``hard`` proxy's run and cost (None for the other strategies).
    """

    strategy: str
    size: int
    candidates: int
    counts: dict[str, int]
    dominant_types: tuple[str, ...]
    mean_count_per_type: float
    static_share: float
    static_tag_share: float
    num_logs: int
    seconds: float
    proxy: Optional[ProxyCost]

    def to_json(self) -> dict:
        doc = asdict(self)
        doc["dominant_types"] = list(self.dominant_types)
        return doc

    @classmethod
    def from_json(cls, doc: dict, source: str = "<manifest>") -> "Manifest":
        """The manifest of a ``manifest.json``; a key missing or unknown is an error naming ``source``."""
        names = {f.name for f in fields(cls)}
        if set(doc) != names:
            raise ValueError(
                f"{source}: not a curation manifest (missing {sorted(names - set(doc))}, unknown {sorted(set(doc) - names)})"
            )
        proxy = None if doc["proxy"] is None else from_mapping(ProxyCost, doc["proxy"], source=source, prefix="proxy.")
        return cls(**{**doc, "dominant_types": tuple(doc["dominant_types"]), "proxy": proxy})


def manifest(
    strategy: str,
    chosen: pd.DataFrame,
    candidates: int,
    tags: pd.DataFrame,
    static_types: Sequence[str],
    seconds: float,
    proxy: Optional[ProxyCost] = None,
) -> Manifest:
    """``chosen``: the split's training rows (token, log_name, scenario_type = split label);
    ``tags``: every (token, scenario_type) tag row of the metadata (for the tag share)."""
    tc = count_types(chosen[SCENARIO_TYPE].to_numpy(dtype=object))
    static = set(static_types)
    n = len(chosen)
    tagged_static = set(tags.loc[tags[SCENARIO_TYPE].isin(static), "token"])
    return Manifest(
        strategy=strategy,
        size=n,
        candidates=int(candidates),
        counts={t: int(c) for t, c in zip(tc.types, tc.counts)},
        dominant_types=tuple(sorted(t for t, d in zip(tc.types, tc.dominant) if d)),
        mean_count_per_type=tc.mean,
        static_share=float(chosen[SCENARIO_TYPE].isin(static).mean()) if n else 0.0,
        static_tag_share=float(chosen["token"].isin(tagged_static).mean()) if n else 0.0,
        num_logs=int(chosen["log_name"].nunique()),
        seconds=float(seconds),
        proxy=proxy,
    )
